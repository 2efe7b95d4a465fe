//! What an N-robot run measures, the claims judged on it, and its trace columns.

use super::*;
use crate::output::claim::{Judged, Reach, Window};
use crate::output::columns::Cell;

/// Per-follower metrics of an N-robot run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FollowerMetrics {
    /// Samples where |e| ≥ ρ, e = κ(p_o − p_df) (PPC only), the first sample included.
    pub funnel_violations: u64,
    /// The same, after the first sample.
    pub funnel_violations_after_first: u64,
    pub max_abs_xi: f64,
    /// Over the last quarter: max |p_dl − p_df|.
    pub tail_max_abs_e_est_m: f64,
    /// Over the last quarter: max |p_o − p_df|, this follower's own impedance tracking error.
    pub tail_max_abs_e_track_m: f64,
    /// Over the last quarter: max |F − (F_int − c M_o (a + g))| (true M_o), as `load_share_residuals`.
    pub tail_max_abs_load_residual_n: f64,
    pub final_rho_m: Option<f64>,
}

/// The leader's object mass M̂_o over the run (constant without adaptation).
#[derive(Clone, Debug, Default, Serialize)]
pub struct MassMetrics {
    /// The plant's M_o (kg).
    pub true_kg: f64,
    pub initial_kg: f64,
    pub final_kg: f64,
    /// Over the last quarter: max |M̂_o − M_o| (kg).
    pub tail_max_abs_error_kg: f64,
    /// Ticks on which the leader reported `MASS_PROJECTED`.
    pub projection_ticks: u64,
    /// The first time after which |M̂_o − M_o| ≤ 1% of M_o for the rest of the run.
    pub within_1pct_from_s: Option<f64>,
}

impl MassMetrics {
    /// Before the first tick: M̂_o = `initial_kg`, the plant's M_o = `true_kg`.
    pub fn new(true_kg: f64, initial_kg: f64) -> Self {
        MassMetrics { true_kg, initial_kg, final_kg: initial_kg, ..Default::default() }
    }

    /// One tick at time `t`: the leader's M̂_o, whether it raised `MASS_PROJECTED`, and whether the
    /// tick is in the last quarter.
    pub fn observe(&mut self, t: f64, m_hat: f64, projected: bool, tail: bool) {
        if projected {
            self.projection_ticks += 1;
        }
        self.final_kg = m_hat;
        let error = (m_hat - self.true_kg).abs();
        if error <= 0.01 * self.true_kg {
            self.within_1pct_from_s.get_or_insert(t);
        } else {
            self.within_1pct_from_s = None;
        }
        if tail {
            self.tail_max_abs_error_kg = self.tail_max_abs_error_kg.max(error);
        }
    }
}

/// Metrics of an N-robot run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamMetrics {
    pub steps: u64,
    pub robots: usize,
    /// κ of (N.5).
    pub kappa: f64,
    /// w_l of (N.3).
    pub leader_weight: f64,
    /// (1 − w_l)ρ_∞ of (N.8), PPC only.
    pub track_bound_m: Option<f64>,
    /// Samples in the last quarter of the run (0 when the run stopped before it: then every `tail_*`
    /// number here and in `followers` and `mass` measures nothing, and summary.json writes it as null).
    pub tail_samples: u64,
    /// Over the last quarter: max |p_o − p_dl|.
    pub tail_max_abs_e_track_m: f64,
    /// Over the last quarter: the leader's load-share residual (N).
    pub leader_tail_max_abs_load_residual_n: f64,
    pub max_abs_grasp_force_n: f64,
    /// Max over the run of |p_df,j − p_df,k| between any two followers (0 for one follower).
    pub max_follower_disagreement_m: f64,
    pub followers: Vec<FollowerMetrics>,
    /// The last quarter once ρ has settled, where the claims against ρ_∞ (N.7), (N.8) are judged.
    pub settled: crate::one_d::settled::Settled,
    pub mass: MassMetrics,
    /// The state left the physical range or went non-finite; the run was stopped there.
    pub diverged_at_s: Option<f64>,
    /// Ticks on which any robot reported a fault.
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
}

/// Runs an N-robot scenario to the end (or to divergence), handing each record to `sink`.
pub fn run(
    sc: &TeamScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&TeamRecord),
) -> anyhow::Result<TeamMetrics> {
    run_checked(sc, link, qemu, |r| {
        sink(r);
        Ok(())
    })
}

/// [`run`], stopping at the first error of `sink` (a failed trace write) and returning it.
pub fn run_checked(
    sc: &TeamScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&TeamRecord) -> anyhow::Result<()>,
) -> anyhow::Result<TeamMetrics> {
    let mut sim = TeamSim::open(sc, link, qemu)?;
    let steps = sim.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let nf = sc.followers.len();
    let (m_o, g) = (sc.plant.object_mass_kg, sc.plant.gravity_mps2);
    let m0 = sc.leader.impedance.object_mass_kg as f64;
    let mut m = TeamMetrics {
        robots: sc.robots(),
        kappa,
        leader_weight: sc.leader_weight(),
        track_bound_m: sc.track_bound(),
        followers: vec![FollowerMetrics::default(); nf],
        settled: crate::one_d::settled::Settled::new(&sc.followers[0].estimator, steps, sc.sim.control_rate_hz),
        mass: MassMetrics::new(m_o, m0),
        ..Default::default()
    };
    // What each robot should carry: c_i and F_int,i, leader first.
    let shares: Vec<(f64, f64)> = std::iter::once(&sc.leader.impedance)
        .chain(sc.followers.iter().map(|f| &f.impedance))
        .map(|i| (i.load_share as f64, i.internal_force_n as f64))
        .collect();
    let mut prev_a: Option<f64> = None;
    while let Some(r) = sim.step()? {
        m.steps += 1;
        sink(r)?;
        if !(r.p_o.is_finite()
            && r.p_o.abs() < crate::one_d::input::POSITION_LIMIT_M
            && r.forces.iter().all(|f| f.abs() < 1e6))
        {
            m.diverged_at_s = Some(r.t);
            break;
        }
        let tail = r.tick >= tail_from;
        m.tail_samples += u64::from(tail);
        for (k, fm) in m.followers.iter_mut().enumerate() {
            if let Some(rho) = r.rho {
                let xi = kappa * (r.p_o - r.p_df(k)) / rho;
                fm.max_abs_xi = fm.max_abs_xi.max(xi.abs());
                if xi.abs() >= 1.0 {
                    fm.funnel_violations += 1;
                    if r.tick > 0 {
                        fm.funnel_violations_after_first += 1;
                    }
                }
                fm.final_rho_m = Some(rho);
            }
            if tail {
                fm.tail_max_abs_e_est_m = fm.tail_max_abs_e_est_m.max((r.p_dl() - r.p_df(k)).abs());
                fm.tail_max_abs_e_track_m = fm.tail_max_abs_e_track_m.max((r.p_o - r.p_df(k)).abs());
            }
        }
        let e_est = (0..nf).map(|k| (r.p_dl() - r.p_df(k)).abs()).fold(0.0, f64::max);
        m.settled.observe(r.tick, e_est, (r.p_o - r.p_dl()).abs());
        for j in 1..nf {
            m.max_follower_disagreement_m = m.max_follower_disagreement_m.max((r.p_df(j) - r.p_df(0)).abs());
        }
        for f in &r.forces {
            m.max_abs_grasp_force_n = m.max_abs_grasp_force_n.max(f.abs());
        }
        if r.commands.iter().any(|c| c.status.mode == Mode::Fault) {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        let lc = &r.commands[0];
        m.mass.observe(r.t, lc.object_mass_kg as f64, lc.status.flags & flags::MASS_PROJECTED != 0, tail);
        if tail {
            m.tail_max_abs_e_track_m = m.tail_max_abs_e_track_m.max((r.p_o - r.p_dl()).abs());
            if let Some(a) = prev_a {
                let load = m_o * (a + g);
                for (i, (f, (c, fint))) in r.forces.iter().zip(&shares).enumerate() {
                    let res = (f - (fint - c * load)).abs();
                    if i == 0 {
                        m.leader_tail_max_abs_load_residual_n = m.leader_tail_max_abs_load_residual_n.max(res);
                    } else {
                        let fm = &mut m.followers[i - 1];
                        fm.tail_max_abs_load_residual_n = fm.tail_max_abs_load_residual_n.max(res);
                    }
                }
            }
        }
        prev_a = Some(r.a_o);
    }
    Ok(m)
}

/// Every claim the team kind makes (docs/n-followers.md, docs/adaptive-mass.md), judged on one run,
/// each with what was measured: bounded to the end with no fault; with PPC estimators, every
/// follower's funnel (Theorem 3.1 with κ of (N.5)), and the estimate within ρ_∞ (+5%) (N.7) and the
/// tracking within the final bound (1 − w_l)ρ_∞ (N.8) over the last quarter once ρ is within
/// [`SETTLED_TOLERANCE`] of ρ_∞ (not evaluated, "too short to settle", on a run that never gets
/// there); with N ≥ 3 the followers' agreement (§4); along gravity with the true mass, each robot's
/// load share; with the leader's adaptation, M̂_o within 1% of M_o. A claim over samples the run never
/// reached is not evaluated.
///
/// [`SETTLED_TOLERANCE`]: crate::output::claim::SETTLED_TOLERANCE
pub fn judge(sc: &TeamScenario, m: &TeamMetrics) -> Vec<Judged> {
    let reach = Reach::of(m.diverged_at_s, m.steps, sc.steps());
    let quarter = Window::last_quarter(m.tail_samples, tail_start_s(sc));
    let mut out = vec![
        reach.to_end("the closed chain stays bounded to the end", format!("ran all {} ticks", m.steps)),
        reach.every(
            "no controller fault",
            m.fault_ticks == 0,
            match m.first_fault_s {
                Some(t) => format!("{} fault ticks, the first at t = {t:.3} s", m.fault_ticks),
                None => "0 fault ticks".into(),
            },
        ),
    ];
    let nf = sc.followers.len();
    let rho_inf = match sc.followers[0].estimator {
        Estimator::Ppc { rho_inf_m, .. } => Some(rho_inf_m as f64),
        Estimator::Baseline { .. } => None,
    };
    if let (Some(rho_inf), Some(bound)) = (rho_inf, m.track_bound_m) {
        let violations: u64 = m.followers.iter().map(|f| f.funnel_violations).sum();
        let max_xi = m.followers.iter().map(|f| f.max_abs_xi).fold(0.0, f64::max);
        let settled = &m.settled;
        let w = settled.window();
        let at = |x: Option<f64>| format!("{:.4} m, {}", x.unwrap_or(f64::NAN), settled.describe());
        out.push(reach.every(
            format!(
                "every follower keeps |e| < ρ at every sample, e = κ(p_o − p_df), κ = {:.4} (Theorem 3.1, (N.5))",
                m.kappa
            ),
            violations == 0,
            format!("{violations} violations in {} samples, max |ξ| = {max_xi:.3}", m.steps),
        ));
        out.push(reach.over(
            &w,
            format!("|p_dl − p_df| settles within ρ_∞ = {rho_inf:.4} m (+5%) over the last quarter once ρ has settled (N.7)"),
            settled.max_abs_e_est_m.is_some_and(|e| e < 1.05 * rho_inf),
            at(settled.max_abs_e_est_m),
        ));
        out.push(reach.over(
            &w,
            format!("|p_o − p_dl| settles within (1 − w_l)ρ_∞ = {bound:.4} m over the last quarter once ρ has settled (N.8)"),
            settled.max_abs_e_track_m.is_some_and(|e| e < bound),
            at(settled.max_abs_e_track_m),
        ));
    }
    if nf >= 2 {
        out.push(reach.every(
            "the followers hold one estimate, |p_df,j − p_df,k| < 10⁻⁶ m at every sample (§4)",
            m.max_follower_disagreement_m < 1e-6,
            format!("max {:.1e} m", m.max_follower_disagreement_m),
        ));
    }
    let p = &sc.plant;
    let true_mass = std::iter::once(&sc.leader.impedance)
        .chain(sc.followers.iter().map(|f| &f.impedance))
        .all(|i| i.object_mass_kg as f64 == p.object_mass_kg);
    let weight = p.object_mass_kg * p.gravity_mps2.abs();
    if sc.leader.mass_adaptation.is_none() && true_mass && weight > 0.0 {
        let worst = m
            .followers
            .iter()
            .map(|f| f.tail_max_abs_load_residual_n)
            .fold(m.leader_tail_max_abs_load_residual_n, f64::max);
        out.push(reach.over(
            &quarter,
            format!(
                "each robot carries its share c_i of the load, residual < 1% of the weight {weight:.3} N over the \
                 last quarter (3.12)"
            ),
            worst < 0.01 * weight,
            format!("max residual {worst:.4} N"),
        ));
    }
    if sc.leader.mass_adaptation.is_some() {
        let ms = &m.mass;
        out.push(reach.over(
            &quarter,
            format!("M̂_o settles within 1% of M_o = {} kg over the last quarter (docs/adaptive-mass.md)", ms.true_kg),
            ms.tail_max_abs_error_kg < 0.01 * ms.true_kg,
            format!("max |M̂_o − M_o| = {:.4} kg", ms.tail_max_abs_error_kg),
        ));
    }
    out
}

/// The time of the last quarter's first sample.
fn tail_start_s(sc: &TeamScenario) -> f64 {
    let steps = sc.steps();
    (steps - steps / 4) as f64 / sc.sim.control_rate_hz
}

/// The `trace.csv` header of an N-robot run with `followers` followers.
pub fn trace_columns(followers: usize) -> Vec<String> {
    let mut c: Vec<String> = ["t", "p_o", "v_o", "p_dl", "e_track", "m_hat"].iter().map(|s| s.to_string()).collect();
    for k in 1..=followers {
        c.extend([format!("p_df{k}"), format!("e_est{k}"), format!("rho{k}")]);
    }
    c.push("F_l".into());
    c.extend((1..=followers).map(|k| format!("F_f{k}")));
    c.push("U_l".into());
    c.extend((1..=followers).map(|k| format!("U_f{k}")));
    c.push("status_l".into());
    c.extend((1..=followers).map(|k| format!("status_f{k}")));
    c
}

/// One N-robot `trace.csv` row of `r`, in [`trace_columns`] order, into `out` (cleared first).
pub fn trace_cells(r: &TeamRecord, out: &mut Vec<Cell>) {
    let p_dl = r.p_dl();
    out.clear();
    out.extend([r.t, r.p_o, r.v_o, p_dl, r.p_o - p_dl, r.commands[0].object_mass_kg as f64].map(Cell::F64));
    let rho = r.rho.unwrap_or(f64::NAN);
    for k in 0..r.commands.len() - 1 {
        out.extend([r.p_df(k), p_dl - r.p_df(k), rho].map(Cell::F64));
    }
    out.extend(r.forces.iter().map(|f| Cell::F64(*f)));
    out.extend(r.commands.iter().map(|c| Cell::F64(c.force_n as f64)));
    out.extend(r.commands.iter().map(|c| Cell::Word(c.status().word())));
}

/// Streams an N-robot `trace.csv` (columns of [`trace_columns`]).
pub struct TeamTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: std::io::Write> TeamTrace<W> {
    pub fn new(out: W, sc: &TeamScenario) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        let cols = trace_columns(sc.followers.len());
        w.write_record(&cols)?;
        Ok(TeamTrace { w, row: Vec::with_capacity(cols.len()) })
    }

    pub fn write(&mut self, r: &TeamRecord) -> csv::Result<()> {
        trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

impl MassMetrics {
    /// The line `tacit run` prints of the leader's object mass over a run (`adapting`: it adapts M̂_o); `reached`: the run reached its last quarter.
    pub fn line(&self, adapting: bool, reached: bool) -> String {
        let ms = self;
        if !adapting {
            return format!("  object mass: M̂_o = {:.4} kg fixed (true {:.4} kg)", ms.initial_kg, ms.true_kg);
        }
        format!(
            "  object mass: M̂_o {:.4} -> {:.4} kg (true {:.4} kg); last quarter {}; within 1% from {}; projection active on {} ticks",
            ms.initial_kg,
            ms.final_kg,
            ms.true_kg,
            if reached {
                format!("max |M̂_o − M_o| = {:.4} kg", ms.tail_max_abs_error_kg)
            } else {
                "not evaluated (never reached)".to_string()
            },
            ms.within_1pct_from_s.map_or("never".to_string(), |t| format!("t = {t:.2} s")),
            ms.projection_ticks
        )
    }
}
