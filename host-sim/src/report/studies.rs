//! The report's three studies: the lowest control rate at which the follower's funnel holds, the
//! closed loop's region of attraction against the open loop's, and the B1 estimator over (ρ_∞, k).
//!
//! Each is a grid of in-process runs in parallel (rayon), deterministic, built on [`crate::commands::sweep`].

use crate::commands::sweep::{self, Param, Shard, Spec};
use crate::output::figure::{Figure, Panel, Series, Style};
use anyhow::{anyhow, Context, Result};
use rayon::prelude::*;
use std::f64::consts::FRAC_PI_2;

/// How big the studies' grids are: the full report, or the reduced one CI runs.
#[derive(Clone, Debug)]
pub struct Grids {
    /// Study 1: k_f (m/s) and ρ_f,∞ (N), and the bisection's stopping ratio.
    pub k_f: Vec<f64>,
    pub rho_f_inf: Vec<f64>,
    pub rate_ratio: f64,
    /// Study 2: initial |x_l| (m), y_l (m) and θ (rad); each |x_l| is run forward and backward.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub theta: Vec<f64>,
    /// Study 3: ρ_∞ (m) and the estimator gain k (m/s).
    pub rho_inf: Vec<f64>,
    pub gain: Vec<f64>,
    /// Study 4: the robot-grade funnel over (k_f, ρ_f,∞, latency, noise).
    pub robot: super::robot_study::RobotGrid,
    /// Study 5: B1 and one unseen setting only (CI), or the whole grid of settings.
    pub discretisation_quick: bool,
}

impl Grids {
    pub fn full() -> Grids {
        Grids {
            k_f: vec![0.1, 0.2, 0.5, 1.0, 2.0],
            rho_f_inf: vec![0.1, 0.3, 1.0, 3.0],
            rate_ratio: 1.05,
            x: vec![2.0, 3.0, 4.0, 5.0, 6.0],
            y: vec![-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0],
            theta: vec![-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6],
            rho_inf: vec![0.002, 0.005, 0.01, 0.02, 0.05],
            gain: vec![0.1, 0.25, 0.5, 1.0],
            robot: super::robot_study::RobotGrid::full(),
            discretisation_quick: false,
        }
    }

    /// The reduced grids of `tacit report --quick` (CI).
    pub fn quick() -> Grids {
        Grids {
            k_f: vec![0.1, 1.0],
            rho_f_inf: vec![0.1, 1.0],
            rate_ratio: 1.25,
            x: vec![4.0],
            y: vec![-1.0, 1.0],
            theta: vec![-0.3, 0.3],
            rho_inf: vec![0.005, 0.02],
            gain: vec![0.25, 1.0],
            robot: super::robot_study::RobotGrid::quick(),
            discretisation_quick: true,
        }
    }

    /// Runs the studies will make, for a progress bar (the bisection's count is an estimate).
    pub fn runs(&self) -> u64 {
        let cells = (self.k_f.len() * self.rho_f_inf.len()) as f64;
        let bisect = 2.0 + ((RATE_HI / RATE_LO).ln() / self.rate_ratio.ln()).log2().ceil();
        let roa = 4 * self.x.len() * self.y.len() * self.theta.len();
        let b1 = self.rho_inf.len() * self.gain.len();
        // Study 5 ticks once per setting: B1 and 1 (quick) or 9 unseen ones.
        let disc = if self.discretisation_quick { 2 } else { 10 };
        (cells * bisect) as u64 + roa as u64 + b1 as u64 + self.robot.runs() + disc
    }
}

/// The bisection's rate range (Hz).
pub const RATE_LO: f64 = 50.0;
pub const RATE_HI: f64 = 64_000.0;

/// Study 1, one cell: the lowest rate found at which the funnel held, with the bracket.
#[derive(Clone, Debug, PartialEq)]
pub struct RateCell {
    pub k_f: f64,
    pub rho_f_inf: f64,
    /// Lowest rate tested at which the funnel held (None: not even at [`RATE_HI`]).
    pub holds_hz: Option<f64>,
    /// Highest rate tested at which it broke (None: it held at [`RATE_LO`]).
    pub breaks_hz: Option<f64>,
    /// The estimate 2·K_F·k_f/(ρ_∞(1 − ξ*²)), half the local rate a of SPEC, with ξ* = −tanh(v/2k_f).
    pub estimate_hz: f64,
    pub runs: u32,
}

/// ξ* at which the follower's speed −k_f ln((1+ξ)/(1−ξ)) (2.25) equals the leader's speed v.
pub fn steady_xi(v: f64, k_f: f64) -> f64 {
    -(v / (2.0 * k_f)).tanh()
}

/// The analytical rate estimate: the force loop's local rate a = 4·K_F·k_f/(ρ_∞(1 − ξ*²)) (SPEC), and a
/// sampled first-order loop stays stable for a·T < 2, so f ≳ a/2.
pub fn rate_estimate(stiffness: f64, k_f: f64, rho_inf: f64, v: f64) -> f64 {
    let xi = steady_xi(v, k_f);
    2.0 * stiffness * k_f / (rho_inf * (1.0 - xi * xi))
}

/// Study 1 over the A1 scenario text: for each (k_f, ρ_f,∞), bisect the control rate (geometric)
/// between [`RATE_LO`] and [`RATE_HI`] until the bracket's ratio is below `grids.rate_ratio`.
/// It assumes the funnel, once held, holds at every higher rate.
pub fn rate_study(a1_text: &str, origin: &str, grids: &Grids, tick: impl Fn() + Sync) -> Result<Vec<RateCell>> {
    let base = crate::dispatch::parse_as::<crate::Scenario>(a1_text, origin)?;
    let v = match base.leader {
        tacit_controllers::LeaderParams::Scripted(p) => p.speed_mps as f64,
        _ => return Err(anyhow!("{origin}: the rate study needs the scripted A1 leader")),
    };
    let k = base.plant.force_stiffness_n_per_m;
    let cells: Vec<(f64, f64)> =
        grids.k_f.iter().flat_map(|&kf| grids.rho_f_inf.iter().map(move |&r| (kf, r))).collect();
    cells
        .par_iter()
        .map(|&(k_f, rho)| {
            let mut runs = 0;
            let mut holds = |rate: f64| -> Result<bool> {
                runs += 1;
                let mut t: toml::Table = a1_text.parse()?;
                sweep::set_key(&mut t, "follower.k_f_mps", k_f)?;
                sweep::set_key(&mut t, "follower.rho_f_inf_n", rho)?;
                sweep::set_key(&mut t, "sim.control_rate_hz", rate)?;
                let o = sweep::evaluate(&toml::to_string(&t)?, &format!("{origin} at {rate:.0} Hz"))?;
                tick();
                Ok(o.metrics[0] == 0.0)
            };
            let (mut lo, mut hi) = (RATE_LO, RATE_HI);
            let cell = |holds_hz, breaks_hz, runs| RateCell {
                k_f,
                rho_f_inf: rho,
                holds_hz,
                breaks_hz,
                estimate_hz: rate_estimate(k, k_f, rho, v),
                runs,
            };
            if !holds(hi)? {
                return Ok(cell(None, Some(hi), runs));
            }
            if holds(lo)? {
                return Ok(cell(Some(lo), None, runs));
            }
            while hi / lo > grids.rate_ratio {
                let mid = (lo * hi).sqrt();
                if holds(mid)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            Ok(cell(Some(hi), Some(lo), runs))
        })
        .collect()
}

/// An integer with thousands separators ("20,349").
fn thousands(v: f64) -> String {
    let digits = format!("{:.0}", v.abs());
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if v < 0.0 {
        out.insert(0, '-');
    }
    out
}

/// Study 1 as the guide (book/src/studies.md) prints it: one row per k_f, one column per ρ_f,∞, each cell the lowest rate
/// that holds (Hz) with the estimate in brackets.
pub fn rate_table_markdown(cells: &[RateCell], k_f: &[f64], rho_f_inf: &[f64]) -> String {
    let mut out = String::from("| k_f (m/s) |");
    for (i, r) in rho_f_inf.iter().enumerate() {
        out += &if i == 0 { format!(" ρ_f,∞ = {r} N |") } else { format!(" {r} N |") };
    }
    out += "
|---|";
    out += &"---|".repeat(rho_f_inf.len());
    for &k in k_f {
        out += &format!("\n| {k} |");
        for &r in rho_f_inf {
            let cell = cells.iter().find(|c| c.k_f == k && c.rho_f_inf == r);
            out += &match cell {
                Some(c) => match c.holds_hz {
                    Some(h) => format!(" {} ({}) |", thousands(h), thousands(c.estimate_hz)),
                    None => format!(" > {} ({}) |", thousands(RATE_HI), thousands(c.estimate_hz)),
                },
                None => " - |".to_string(),
            };
        }
    }
    out
}

/// Study 1's figure: the lowest rate against k_f, one line per ρ_f,∞, with the estimate dashed.
pub fn rate_figure(cells: &[RateCell], rhos: &[f64]) -> Figure {
    let mut p = Panel::new(
        "lowest control rate at which 0 < F − F_d < ρ_f holds (A1, K_F = 500 N/m)",
        "k_f (m/s)",
        "rate (Hz)",
    );
    for &r in rhos {
        let mine: Vec<&RateCell> = cells.iter().filter(|c| c.rho_f_inf == r).collect();
        p.series.push(Series::new(
            &format!("measured, ρ_f,∞ = {r} N"),
            Style::Line,
            mine.iter().filter_map(|c| c.holds_hz.map(|h| (c.k_f, h))).collect(),
        ));
    }
    for &r in rhos {
        let mine: Vec<&RateCell> = cells.iter().filter(|c| c.rho_f_inf == r).collect();
        p.series.push(Series::new(
            &format!("estimate a/2, ρ_f,∞ = {r} N"),
            Style::Reference,
            mine.iter().map(|c| (c.k_f, c.estimate_hz)).collect(),
        ));
    }
    p.log_x = true;
    p.log_y = true;
    Figure::new(
        "study-rate",
        None,
        "Study 1. The lowest control rate at which the follower's funnel holds on A1, against k_f and ρ_f,∞ \
         (bisection over the rate; the torque loop at the thesis's values). Dashed: the estimate a/2 with \
         a = 4·K_F·k_f/(ρ_∞(1−ξ*²)) and ξ* = −tanh(v/2k_f), the steady ξ at the leader's speed v.",
        vec![p],
    )
}

/// Study 2's result for one law and direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Attraction {
    pub law: &'static str,
    pub backward: bool,
    pub starts: usize,
    /// Reached the goal with |φ_l| < π/2 throughout ([`crate::mobile::claims::reached_goal`]).
    pub converged: usize,
    /// Kept |φ_l| < π/2 throughout, goal or not.
    pub bounded: usize,
    /// Converged with φ_l settled within 0.05 rad too ([`crate::mobile::claims::converged`]).
    pub settled: usize,
    /// The follower's funnel held too.
    pub funnel_held: usize,
    /// The contact was never compressed past its limit.
    pub contact_kept: usize,
    /// Per initial θ: (θ, converged, starts).
    pub by_theta: Vec<(f64, usize, usize)>,
    /// Per initial y_l: (y, converged, starts).
    pub by_y: Vec<(f64, usize, usize)>,
}

impl Attraction {
    pub fn fraction(&self) -> f64 {
        self.converged as f64 / self.starts.max(1) as f64
    }
}

/// Study 2: the closed-loop and open-loop leaders from the same grid of starts, forward (x_l < 0,
/// facing the origin) and backward (x_l > 0, facing away), φ_l(0) = 0. `closed_text` is a closed-loop
/// Scenario A file; the open loop runs the same file with `open_leader`'s `[leader]` table.
pub fn attraction(
    closed_text: &str,
    open_leader_text: &str,
    grids: &Grids,
    tick: impl Fn() + Sync,
) -> Result<(Vec<Attraction>, Vec<sweep::Row>)> {
    let closed: toml::Table = closed_text.parse().context("the closed-loop base file")?;
    let open_src: toml::Table = open_leader_text.parse().context("the open-loop base file")?;
    let mut open = closed.clone();
    open.insert("leader".into(), open_src.get("leader").cloned().ok_or_else(|| anyhow!("no [leader] table"))?);
    let xs: Vec<f64> = grids.x.iter().flat_map(|x| [-x, *x]).collect();
    let mut out = Vec::new();
    let mut all_rows = Vec::new();
    for (law, table) in [("closed loop", closed), ("open loop", open)] {
        let params = vec![
            Param { key: "initial.x_l_m".into(), values: xs.clone() },
            Param { key: "initial.y_l_m".into(), values: grids.y.clone() },
            Param { key: "initial.theta_rad".into(), values: grids.theta.clone() },
        ];
        let spec = Spec::from_text(law, toml::to_string(&table)?, params, 1)?;
        let rows = sweep::run(&spec, Shard::ALL, &tick);
        let names = <crate::Scenario as crate::family::Family>::SWEEP_METRICS;
        let col = |n: &str| names.iter().position(|m| *m == n).unwrap_or(0);
        let (goal_col, settled_col, phi_col) = (col("reached_goal"), col("converged"), col("max_abs_phi_l_rad"));
        let contact_col = col("contact_failure_ticks");
        for backward in [false, true] {
            let mine: Vec<&sweep::Row> = rows.iter().filter(|r| (r.values[0] > 0.0) == backward).collect();
            let ok = |r: &sweep::Row| r.outcome.as_ref().is_ok_and(|o| o.metrics[goal_col] == 1.0);
            let settled = |r: &sweep::Row| r.outcome.as_ref().is_ok_and(|o| o.metrics[settled_col] == 1.0);
            let bounded = |r: &sweep::Row| r.outcome.as_ref().is_ok_and(|o| o.metrics[phi_col] < FRAC_PI_2);
            let held = |r: &sweep::Row| r.outcome.as_ref().is_ok_and(|o| o.metrics[0] == 0.0);
            let kept = |r: &sweep::Row| r.outcome.as_ref().is_ok_and(|o| o.metrics[contact_col] == 0.0);
            let by = |col: usize, values: &[f64]| -> Vec<(f64, usize, usize)> {
                values
                    .iter()
                    .map(|&v| {
                        let at: Vec<&&sweep::Row> = mine.iter().filter(|r| r.values[col] == v).collect();
                        (v, at.iter().filter(|r| ok(r)).count(), at.len())
                    })
                    .collect()
            };
            let by_theta = by(2, &grids.theta);
            let by_y = by(1, &grids.y);
            out.push(Attraction {
                law,
                backward,
                starts: mine.len(),
                converged: mine.iter().filter(|r| ok(r)).count(),
                bounded: mine.iter().filter(|r| bounded(r)).count(),
                settled: mine.iter().filter(|r| settled(r)).count(),
                funnel_held: mine.iter().filter(|r| held(r)).count(),
                contact_kept: mine.iter().filter(|r| kept(r)).count(),
                by_theta,
                by_y,
            });
        }
        all_rows.extend(rows);
    }
    Ok((out, all_rows))
}

/// Study 2's figure: the converged fraction against the initial θ and the initial y_l, forward and backward.
pub fn attraction_figure(res: &[Attraction]) -> Figure {
    let mut panels = Vec::new();
    for backward in [false, true] {
        for by_y in [false, true] {
            let dir = if backward { "backward starts (x_l > 0)" } else { "forward starts (x_l < 0)" };
            let mut p = Panel::new(
                &format!("{dir}, by initial {}", if by_y { "y_l" } else { "θ" }),
                if by_y { "initial y_l (m)" } else { "initial θ (rad)" },
                "fraction converged",
            );
            for a in res.iter().filter(|a| a.backward == backward) {
                let data = if by_y { &a.by_y } else { &a.by_theta };
                p.series.push(Series::new(
                    &format!("{} ({}/{})", a.law, a.converged, a.starts),
                    Style::Line,
                    data.iter().map(|&(v, c, n)| (v, c as f64 / n.max(1) as f64)).collect(),
                ));
            }
            p.y_range = Some((-0.05, 1.05));
            panels.push(p);
        }
    }
    let mut f = Figure::new(
        "study-attraction",
        None,
        "Study 2. Region of attraction: the fraction of starts from which the formation reaches the goal \
         (open loop: the leader within 0.1 m of the origin; closed loop: |z₁| ≤ b₁ and |θ| < 0.05 rad) with \
         |φ_l| < π/2 throughout and the contact never compressed past its limit, against the initial θ (over all x_l, y_l) and the initial y_l (over all x_l, θ).",
        panels,
    );
    f.size = (900, 1300);
    f
}

/// Study 3: one cell of the B1 grid.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorCell {
    pub rho_inf: f64,
    pub gain: f64,
    /// The sampled estimator's loop gain a·T, a = 2κk/ρ_∞ the local rate of (3.18) about e = 0.
    pub a_t: f64,
    pub tail_e_est: f64,
    pub funnel_violations: f64,
    pub diverged: bool,
}

/// Study 3 over the B1 PPC file (the baseline it is set against is the report's own B1 baseline run).
pub fn estimator_study(ppc_text: &str, grids: &Grids, tick: impl Fn() + Sync) -> Result<Vec<EstimatorCell>> {
    let params = vec![
        Param { key: "follower.estimator.rho_inf_m".into(), values: grids.rho_inf.clone() },
        Param { key: "follower.estimator.gain_mps".into(), values: grids.gain.clone() },
    ];
    let sc = crate::dispatch::parse_as::<crate::one_d::pair::ManipScenario>(ppc_text, "B1")?;
    let (kappa, dt) = (sc.kappa(), 1.0 / sc.sim.control_rate_hz);
    let spec = Spec::from_text("B1", ppc_text.to_string(), params, 1)?;
    let rows = sweep::run(&spec, Shard::ALL, &tick);
    let names = <crate::one_d::pair::ManipScenario as crate::family::Family>::SWEEP_METRICS;
    let col = |n: &str| names.iter().position(|m| *m == n).unwrap_or(0);
    let mut cells = Vec::new();
    for r in rows {
        let o = r.outcome.map_err(|e| anyhow!("B1 study point {}: {e}", r.index))?;
        cells.push(EstimatorCell {
            rho_inf: r.values[0],
            gain: r.values[1],
            a_t: 2.0 * kappa * r.values[1] * dt / r.values[0],
            tail_e_est: o.metrics[col("tail_max_abs_e_est_m")],
            funnel_violations: o.metrics[col("funnel_violations")],
            diverged: o.metrics[col("diverged")] == 1.0,
        });
    }
    Ok(cells)
}

/// Study 3's figure: the tail estimation error against ρ_∞, one line per k, the bound ρ_∞ and the baseline.
pub fn estimator_figure(cells: &[EstimatorCell], gains: &[f64], baseline: f64) -> Figure {
    let mut p = Panel::new("B1: max |p_dl − p_df| over the last quarter", "ρ_∞ (m)", "error (m)");
    for &k in gains {
        p.series.push(Series::new(
            &format!("PPC, k = {k} m/s"),
            Style::Line,
            cells
                .iter()
                .filter(|c| c.gain == k && c.funnel_violations == 0.0 && !c.diverged)
                .map(|c| (c.rho_inf, c.tail_e_est))
                .collect(),
        ));
    }
    let (lo, hi) = cells.iter().fold((f64::INFINITY, 0.0f64), |(l, h), c| (l.min(c.rho_inf), h.max(c.rho_inf)));
    p.series.push(Series::new("bound ρ_∞", Style::Bound, vec![(lo, lo), (hi, hi)]));
    p.series.push(Series::new("linear baseline", Style::Reference, vec![(lo, baseline), (hi, baseline)]));
    p.log_x = true;
    p.log_y = true;
    Figure::new(
        "study-estimator",
        None,
        "Study 3. The B1 estimation error over the last quarter against ρ_∞ and the estimator gain k of (3.18), \
         with the bound ρ_∞ and the linear baseline's error. Cells whose funnel broke (past the sampled-data \
         limit a·T ≈ 2) are left out of the lines.",
        vec![p],
    )
}
