//! The thesis's figures, rebuilt from tacit's own runs as [`Figure`] data, and the formation drawn to
//! scale at several instants.
//!
//! Each builder takes a run and returns the figure with the thesis's axes and quantities; the report
//! renders them, and the tests check the numbers behind them.

mod frames;

pub use frames::*;

use crate::mobile::metrics::Metrics;
use crate::one_d::pair::{ManipMetrics, ManipRecord, ManipScenario};
use crate::output::figure::{decimate, Figure, Panel, Series, Shape, Style};
use crate::{LinkKind, Record, Scenario, Simulation};
use anyhow::Result;
use std::f64::consts::FRAC_PI_2;
use tacit_controllers::LeaderParams;

/// Samples kept per run for the figures.
pub const POINTS: usize = 2500;

/// A Scenario A run: its metrics over every tick, and about [`POINTS`] records for figures.
#[derive(Clone, Debug)]
pub struct MobileRun {
    pub sc: Scenario,
    pub records: Vec<Record>,
    pub metrics: Metrics,
}

/// Runs a Scenario A file in-process, keeping every n-th record.
pub fn run_mobile(sc: &Scenario) -> Result<MobileRun> {
    let mut sim = Simulation::new(sc, LinkKind::InProc)?;
    let every = (sc.steps() / POINTS as u64).max(1);
    let last = sc.steps().saturating_sub(1);
    let mut metrics = Metrics::new(sc);
    let mut records = Vec::with_capacity(POINTS + 2);
    while let Some(r) = sim.step()? {
        metrics.add(r);
        if r.tick % every == 0 || r.tick == last {
            records.push(*r);
        }
    }
    if let Some(r) = sim.last_record() {
        metrics.finish(r);
    }
    Ok(MobileRun { sc: sc.clone(), records, metrics })
}

/// A run in motion (the player and the GIF of [`crate::output::animation`]), from its kept records.
pub fn animation(run: &MobileRun) -> crate::output::animation::Scene {
    let rs = &run.records;
    let mut rec = crate::output::animation::Recorder::new(rs.len() as u64);
    let f_d = run.sc.follower.force_desired_n as f64;
    for (k, r) in rs.iter().enumerate() {
        rec.offer(k as u64, || crate::mobile::animation::mobile_frame(r, f_d));
    }
    let dt = rec.frames.windows(2).map(|w| w[1].t - w[0].t).fold(0.0, f64::max);
    crate::mobile::animation::mobile_scene(&run.sc, rec.frames, dt)
}

/// A one-coordinate Scenario B run.
#[derive(Clone, Debug)]
pub struct ManipRun {
    pub sc: ManipScenario,
    pub records: Vec<ManipRecord>,
    pub metrics: ManipMetrics,
}

pub fn run_manip(sc: &ManipScenario) -> Result<ManipRun> {
    let mut all = Vec::with_capacity(sc.steps() as usize);
    let metrics = crate::one_d::pair::run(sc, LinkKind::InProc, |r| all.push(*r))?;
    Ok(ManipRun { sc: sc.clone(), records: decimate(&all, POINTS), metrics })
}

fn t_series(label: &str, style: Style, rs: &[Record], f: impl Fn(&Record) -> f64) -> Series {
    Series::new(label, style, rs.iter().map(|r| (r.t, f(r))).collect())
}

const TIME: &str = "t (s)";

/// Figure 2.6: F − F_d inside (0, ρ_f).
pub fn force_error(run: &MobileRun, number: &'static str) -> Figure {
    let fd = run.sc.follower.force_desired_n as f64;
    let rs = &run.records;
    let p = Panel::new(&format!("{}: force error", run.sc.name), TIME, "F − F_d (N)")
        .with(t_series("F − F_d", Style::Line, rs, |r| r.derived.force - fd))
        .with(t_series("ρ_f", Style::Bound, rs, |r| r.rho_f))
        .with(t_series("0", Style::Bound, rs, |_| 0.0));
    Figure::new(&format!("fig-{number}"), Some(number), "Force error convergence: 0 < F − F_d < ρ_f(t).", vec![p])
}

/// Figure 2.7: T inside (−ρ_τ, ρ_τ).
pub fn torque_error(run: &MobileRun, number: &'static str) -> Figure {
    let rs = &run.records;
    let p = Panel::new(&format!("{}: torque", run.sc.name), TIME, "T (N·m)")
        .with(t_series("T", Style::Line, rs, |r| r.derived.torque))
        .with(t_series("ρ_τ", Style::Bound, rs, |r| r.rho_tau))
        .with(t_series("−ρ_τ", Style::Bound, rs, |r| -r.rho_tau));
    Figure::new(&format!("fig-{number}"), Some(number), "Torque error convergence: |T| < ρ_τ(t).", vec![p])
}

/// The robots' paths in the plane, the bar drawn at about a dozen instants, to scale.
pub fn paths(run: &MobileRun, number: &'static str, caption: &str) -> Figure {
    let rs = &run.records;
    let mut p = Panel::new(&format!("{}: paths", run.sc.name), "x (m)", "y (m)")
        .with(Series::new("leader", Style::Line, rs.iter().map(|r| (r.state.x_l, r.state.y_l)).collect()))
        .with(Series::new("follower", Style::Line, rs.iter().map(|r| (r.state.x_f, r.state.y_f)).collect()));
    for r in decimate(rs, 12) {
        p.series.push(Series::new("", Style::Segment, vec![(r.state.x_f, r.state.y_f), (r.state.x_l, r.state.y_l)]));
    }
    if !matches!(run.sc.leader, LeaderParams::Scripted(_)) {
        p.series.push(Series::new("goal", Style::Markers, vec![(0.0, 0.0)]));
    }
    p.equal_aspect = true;
    Figure::new(&format!("fig-{number}"), Some(number), caption, vec![p])
}

/// Figure 2.9: the four input velocities.
pub fn inputs(run: &MobileRun, number: &'static str) -> Figure {
    let rs = &run.records;
    let u = Panel::new("forward speeds", TIME, "m/s")
        .with(t_series("u_l", Style::Line, rs, |r| r.leader.u_mps as f64))
        .with(t_series("u_f", Style::Line, rs, |r| r.follower.u_mps as f64));
    let w = Panel::new("turn rates", TIME, "rad/s")
        .with(t_series("r_l", Style::Line, rs, |r| r.leader.r_radps as f64))
        .with(t_series("r_f", Style::Line, rs, |r| r.follower.r_radps as f64));
    Figure::new(
        &format!("fig-{number}"),
        Some(number),
        "Input velocities. The follower does not overreact to the leader's movement.",
        vec![u, w],
    )
}

/// Figure 2.10: the leader's own state (x_l, y_l, θ_l).
pub fn leader_state(run: &MobileRun, number: &'static str) -> Figure {
    let rs = &run.records;
    let p = Panel::new(&format!("{}: leader state", run.sc.name), TIME, "m, rad")
        .with(t_series("x_l", Style::Line, rs, |r| r.state.x_l))
        .with(t_series("y_l", Style::Line, rs, |r| r.state.y_l))
        .with(t_series("θ_l", Style::Line, rs, |r| crate::mobile::plant::wrap(r.state.theta_l)));
    Figure::new(&format!("fig-{number}"), Some(number), "Typical convergence of the leader's state.", vec![p])
}

/// φ_l against ±π/2.
pub fn phi_l(run: &MobileRun, number: &'static str, caption: &str) -> Figure {
    let rs = &run.records;
    let p = Panel::new(&format!("{}: φ_l", run.sc.name), TIME, "φ_l (rad)")
        .with(t_series("φ_l", Style::Line, rs, |r| r.derived.phi_l))
        .with(t_series("π/2", Style::Bound, rs, |_| FRAC_PI_2))
        .with(t_series("−π/2", Style::Bound, rs, |_| -FRAC_PI_2));
    Figure::new(&format!("fig-{number}"), Some(number), caption, vec![p])
}

/// L_d of a closed-loop run (the car's wheelbase).
fn wheelbase(sc: &Scenario) -> f64 {
    match sc.leader {
        LeaderParams::ClosedLoop(p) => p.bar_length_desired_m as f64,
        _ => sc.plant.natural_length_m - sc.follower.force_desired_n as f64 / sc.plant.force_stiffness_n_per_m,
    }
}

/// The car-like state (x, y, θ, φ_l) of (2.58): (x, y) = p_l − L_d(cos θ, sin θ).
pub fn car_state(r: &Record, l: f64) -> [f64; 4] {
    let th = r.derived.theta;
    [r.state.x_l - l * th.cos(), r.state.y_l - l * th.sin(), th, r.derived.phi_l]
}

/// Chained form (2.59) of the car-like state: z = (x, sec³θ tan φ_l / L_d, tan θ, y).
pub fn chained(r: &Record, l: f64) -> [f64; 4] {
    let [x, y, th, phi] = car_state(r, l);
    let sec = 1.0 / th.cos();
    [x, sec * sec * sec * phi.tan() / l, th.tan(), y]
}

/// Figure 2.17: the car-like state.
pub fn state(run: &MobileRun, number: &'static str) -> Figure {
    let l = wheelbase(&run.sc);
    let rs = &run.records;
    let mut p = Panel::new(&format!("{}: state of the car-like formation", run.sc.name), TIME, "m, rad");
    for (k, name) in ["x", "y", "θ", "φ_l"].iter().enumerate() {
        p.series.push(t_series(name, Style::Line, rs, |r| car_state(r, l)[k]));
    }
    Figure::new(&format!("fig-{number}"), Some(number), "Evolution of the state (x, y, θ, φ_l).", vec![p])
}

/// Records until the leader first stopped (the chained-form law no longer runs after it).
fn until_stop(run: &MobileRun) -> &[Record] {
    let stop = run.metrics.leader_stopped_at_s.unwrap_or(f64::INFINITY);
    let n = run.records.iter().position(|r| r.t > stop).unwrap_or(run.records.len());
    &run.records[..n]
}

/// Figure 2.18: z₁…z₄ of (2.59).
pub fn chained_state(run: &MobileRun, number: &'static str) -> Figure {
    let l = wheelbase(&run.sc);
    let rs = until_stop(run);
    let mut p = Panel::new(&format!("{}: chained form (2.59)", run.sc.name), TIME, "z");
    for (k, name) in ["z₁", "z₂", "z₃", "z₄"].iter().enumerate() {
        p.series.push(t_series(name, Style::Line, rs, |r| chained(r, l)[k]));
    }
    Figure::new(
        &format!("fig-{number}"),
        Some(number),
        "Evolution of the state in chained form, until the b₁ stop.",
        vec![p],
    )
}

/// Figure 2.19: the σ-process coordinates (2.48)–(2.49), ξ = (z₂, z₃/z₁, z₄/z₁²), with z₁.
pub fn sigma_state(run: &MobileRun, number: &'static str) -> Figure {
    let l = wheelbase(&run.sc);
    let rs = until_stop(run);
    let mut p = Panel::new(&format!("{}: form (2.49)", run.sc.name), TIME, "");
    p.series.push(t_series("z₁", Style::Line, rs, |r| chained(r, l)[0]));
    p.series.push(t_series("ξ₂ = z₂", Style::Line, rs, |r| chained(r, l)[1]));
    p.series.push(t_series("ξ₃ = z₃/z₁", Style::Line, rs, |r| {
        let z = chained(r, l);
        z[2] / z[0]
    }));
    p.series.push(t_series("ξ₄ = z₄/z₁²", Style::Line, rs, |r| {
        let z = chained(r, l);
        z[3] / (z[0] * z[0])
    }));
    Figure::new(
        &format!("fig-{number}"),
        Some(number),
        "Evolution of the state in form (2.49), until the b₁ stop: ξ̇ = Λξ under (2.51).",
        vec![p],
    )
}

/// Figure 2.21: φ_l in the closed and the open loop, backward.
pub fn phi_l_compare(open: &MobileRun, closed: &MobileRun, number: &'static str) -> Figure {
    let mut p = Panel::new("backward motion: φ_l", TIME, "φ_l (rad)")
        .with(t_series("closed loop", Style::Line, &closed.records, |r| r.derived.phi_l))
        .with(t_series("open loop", Style::Line, &open.records, |r| r.derived.phi_l));
    let end = closed.records.last().map_or(1.0, |r| r.t).max(open.records.last().map_or(1.0, |r| r.t));
    p.series.push(Series::new("±π/2", Style::Bound, vec![(0.0, FRAC_PI_2), (end, FRAC_PI_2)]));
    p.series.push(Series::new("", Style::Bound, vec![(0.0, -FRAC_PI_2), (end, -FRAC_PI_2)]));
    Figure::new(
        &format!("fig-{number}"),
        Some(number),
        "φ_l in the closed- and the open-loop case, backward: the closed loop stays bounded where the open loop leaves (−π/2, π/2).",
        vec![p],
    )
}

fn manip_t(label: &str, style: Style, rs: &[ManipRecord], f: impl Fn(&ManipRecord) -> f64) -> Series {
    Series::new(label, style, rs.iter().map(|r| (r.t, f(r))).collect())
}

/// Figures 3.3 and 3.4: the estimation error p_dl − p_df (with ±ρ for the PPC estimator) and the
/// tracking error p_o − p_dl.
pub fn manip_errors(run: &ManipRun, number: &'static str, caption: &str) -> Figure {
    let rs = &run.records;
    let mut est = Panel::new(&format!("{}: estimation error", run.sc.name), TIME, "m").with(manip_t(
        "p_dl − p_df",
        Style::Line,
        rs,
        |r| r.p_dl() - r.p_df(),
    ));
    if rs.iter().any(|r| r.rho.is_some()) {
        // ρ bounds κ(p_o − p_df); shown here on the scale of p_dl − p_df, as the thesis plots it.
        est.series.push(manip_t("ρ", Style::Bound, rs, |r| r.rho.unwrap_or(f64::NAN)));
        est.series.push(manip_t("−ρ", Style::Bound, rs, |r| -r.rho.unwrap_or(f64::NAN)));
        est.y_range = Some((-0.06, 0.06));
    }
    let track =
        Panel::new("tracking error", TIME, "m").with(manip_t("p_o − p_dl", Style::Line, rs, |r| r.p_o - r.p_dl()));
    Figure::new(&format!("fig-{number}"), Some(number), caption, vec![est, track])
}

/// Figure 3.5: the two estimators' errors superimposed.
pub fn manip_superimposed(ppc: &ManipRun, base: &ManipRun, number: &'static str) -> Figure {
    let p = Panel::new("estimation error p_dl − p_df", TIME, "m")
        .with(manip_t("PPC (3.18)", Style::Line, &ppc.records, |r| r.p_dl() - r.p_df()))
        .with(manip_t("linear baseline", Style::Line, &base.records, |r| r.p_dl() - r.p_df()));
    Figure::new(
        &format!("fig-{number}"),
        Some(number),
        "Superimposed estimation errors: the prescribed-performance estimator against the linear baseline.",
        vec![p],
    )
}

/// One sample of a B2/B3 run for drawing: the object's grasp segment and both arms' joint origins.
#[derive(Clone, Debug)]
pub struct ArmFrame {
    pub t: f64,
    pub grasps: [[f64; 2]; 2],
    /// x-y of each robot's joint frames from the base (the yaw joint) out.
    pub arms: [Vec<(f64, f64)>; 2],
    pub object: [f64; 2],
}

/// A B2/B3 run kept for drawing, with its metrics and claims.
#[derive(Clone, Debug)]
pub struct ArmRun {
    pub name: String,
    pub frames: Vec<ArmFrame>,
    pub obstacles: Vec<[f64; 3]>,
    pub metrics: crate::arms::ArmMetrics,
    /// (claim, holds, measured).
    pub claims: Vec<crate::output::claim::Claim>,
}

/// Runs a B2/B3 scenario in-process, keeping about [`POINTS`] drawable samples.
pub fn run_arm<const R: usize, const N: usize>(sc: &crate::arms::ArmScenario<R, N>) -> Result<ArmRun> {
    let every = (sc.steps() / POINTS as u64).max(1);
    let mut frames = Vec::new();
    let chains = [sc.plant.robots[0].chain, sc.plant.robots[1].chain];
    let mut sim = crate::arms::ArmSim::new(sc, LinkKind::InProc)?;
    // The metrics come from the library's own run; this pass only keeps the drawable samples.
    while let Some(r) = sim.step()? {
        if r.tick % every == 0 {
            let (t, grasps, object) = (r.t, r.grasp_xy, [r.pose[0], r.pose[1]]);
            let s = sim.state();
            let arms = [0, 1].map(|i| {
                // From the base (the yaw joint's frame) out: the two prismatic frames before it are not bodies.
                chains[i].frames(&s.q[i]).iter().skip(2).map(|f| (f[(0, 3)], f[(1, 3)])).collect::<Vec<_>>()
            });
            frames.push(ArmFrame { t, grasps, arms, object });
        }
    }
    let metrics = crate::arms::run(sc, LinkKind::InProc, &Default::default(), |_| {})?;
    let claims = crate::arms::claims(sc, &metrics);
    Ok(ArmRun { name: sc.name.clone(), frames, obstacles: sc.obstacles(), metrics, claims })
}

/// A tracking run's paths: both robots, the reference rear point, the bar at a dozen instants.
pub fn tracking_paths(run: &MobileRun) -> Figure {
    let mut f = paths(run, "", "");
    f.thesis = None;
    f.slug = format!("tracking-{}", run.sc.name);
    let reference = crate::mobile::metrics::TrackingReference::of(&run.sc);
    if let Some(rf) = reference {
        let pts = run.records.iter().map(|r| rf.at(r.tick)).map(|(x, y, _)| (x, y)).collect();
        f.panels[0].series.insert(0, Series::new("reference (rear point)", Style::Reference, pts));
    }
    f.panels[0].series.retain(|s| s.label != "goal");
    f.caption = format!(
        "{}: the leader tracks the reference it generates on board (De Luca–Oriolo–Samson's chained-form \
         tracking law); the follower, behind, is the car's rear point.",
        run.sc.name
    );
    f
}

/// The tracking error of tracking runs: the follower's distance to the reference rear point and the
/// object's heading error.
pub fn tracking_errors(runs: &[&MobileRun]) -> Figure {
    let mut pos = Panel::new("position error |p_f − p_d|", TIME, "m");
    let mut head = Panel::new("heading error θ − θ_d", TIME, "rad");
    for run in runs {
        let Some(rf) = crate::mobile::metrics::TrackingReference::of(&run.sc) else { continue };
        let (mut p, mut h) = (Vec::new(), Vec::new());
        for r in &run.records {
            let (x, y, th) = rf.at(r.tick);
            p.push((r.t, (r.state.x_f - x).hypot(r.state.y_f - y)));
            h.push((r.t, crate::mobile::plant::wrap(r.derived.theta - th)));
        }
        pos.series.push(Series::new(&run.sc.name, Style::Line, p));
        head.series.push(Series::new(&run.sc.name, Style::Line, h));
    }
    let end = runs.iter().filter_map(|r| r.records.last()).map(|r| r.t).fold(1.0, f64::max);
    pos.series.push(Series::new("2 cm bound (last half)", Style::Bound, vec![(0.5 * end, 0.02), (end, 0.02)]));
    pos.log_y = true;
    Figure::new(
        "tracking-errors",
        None,
        "Trajectory tracking in Scenario A: the formation's tracking error, forward and reversing.",
        vec![pos, head],
    )
}

/// An N-robot Scenario B run.
#[derive(Clone, Debug)]
pub struct TeamRun {
    pub label: String,
    pub sc: crate::one_d::team::TeamScenario,
    pub records: Vec<crate::one_d::team::TeamRecord>,
    pub metrics: crate::one_d::team::TeamMetrics,
}

pub fn run_team(sc: &crate::one_d::team::TeamScenario, label: &str) -> Result<TeamRun> {
    let every = (sc.steps() / POINTS as u64).max(1);
    let mut records = Vec::new();
    let metrics = crate::one_d::team::run(sc, LinkKind::InProc, &Default::default(), |r| {
        if r.tick % every == 0 {
            records.push(r.clone());
        }
    })?;
    Ok(TeamRun { label: label.into(), sc: sc.clone(), records, metrics })
}

fn team_t(
    label: &str,
    style: Style,
    rs: &[crate::one_d::team::TeamRecord],
    f: impl Fn(&crate::one_d::team::TeamRecord) -> f64,
) -> Series {
    Series::new(label, style, rs.iter().map(|r| (r.t, f(r))).collect())
}

/// N robots: every follower's estimation error against ±ρ, and the object's tracking error against
/// the derived bound (1 − w_l)ρ_∞ (N.8).
pub fn team_errors(run: &TeamRun) -> Figure {
    let rs = &run.records;
    let mut est = Panel::new(&format!("{}: each follower's estimation error", run.sc.name), TIME, "m");
    for k in 0..run.sc.followers.len() {
        est.series
            .push(team_t(&format!("p_dl − p_df, follower {}", k + 1), Style::Line, rs, |r| r.p_dl() - r.p_df(k)));
    }
    est.series.push(team_t("ρ", Style::Bound, rs, |r| r.rho.unwrap_or(f64::NAN)));
    est.series.push(team_t("−ρ", Style::Bound, rs, |r| -r.rho.unwrap_or(f64::NAN)));
    est.y_range = Some((-0.06, 0.06));
    let mut track =
        Panel::new("the object's tracking error", TIME, "m")
            .with(team_t("p_o − p_dl", Style::Line, rs, |r| r.p_o - r.p_dl()));
    if let Some(b) = run.sc.track_bound() {
        track.series.push(team_t("±(1 − w_l)ρ_∞ (N.8)", Style::Bound, rs, |_| b));
        track.series.push(team_t("", Style::Bound, rs, |_| -b));
        track.y_range = Some((-4.0 * b, 4.0 * b));
    }
    Figure::new(
        &format!("team-{}", run.sc.name),
        None,
        &format!(
            "{}: {} robots carry one object, no messages; κ = {:.3} (N.5), w_l = {:.3} (N.3).",
            run.sc.name,
            run.sc.robots(),
            run.sc.kappa(),
            run.sc.leader_weight()
        ),
        vec![est, track],
    )
}

/// The leader's mass estimate M̂_o over time, and |p_o − p_dl| with and without adaptation.
pub fn mass_adaptation(runs: &[&TeamRun], bound: f64) -> Figure {
    let mut mass = Panel::new("the leader's object mass M̂_o", TIME, "kg");
    let mut track = Panel::new("|p_o − p_dl|", TIME, "m");
    for run in runs {
        let rs = &run.records;
        if run.sc.leader.mass_adaptation.is_some() {
            mass.series.push(team_t(&run.label, Style::Line, rs, |r| r.commands[0].object_mass_kg as f64));
        }
        track.series.push(team_t(&run.label, Style::Line, rs, |r| (r.p_o - r.p_dl()).abs().max(1e-6)));
    }
    if let Some(r) = runs.first() {
        let end = r.records.last().map_or(1.0, |x| x.t);
        mass.series.push(Series::new(
            "true M_o",
            Style::Reference,
            vec![(0.0, r.sc.plant.object_mass_kg), (end, r.sc.plant.object_mass_kg)],
        ));
        track.series.push(Series::new("B1's bound 1.1·((c_f+1)/3)ρ_∞", Style::Bound, vec![(0.0, bound), (end, bound)]));
    }
    track.log_y = true;
    Figure::new(
        "adaptive-mass",
        None,
        "Adaptive compensation of an unknown object mass (B5, lifted vertically): every robot starts 30% low or \
         high; the leader adapts M̂_o by a projected gradient law (docs/adaptive-mass.md), the followers keep theirs.",
        vec![mass, track],
    )
}
