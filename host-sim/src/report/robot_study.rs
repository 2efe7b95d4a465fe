//! Study 4: where the follower's force funnel holds at 1 kHz with a robot's sensor noise, latency and
//! motor lag, over (k_f, ρ_f,∞), against the linearised sampled loop's stability limit.
//!
//! The estimate. About the steady ξ* the force loop is first order with local rate
//! a = 4·K_F·k_f/(ρ_f,∞·(1 − ξ*²)) (SPEC). Sampled every T, with the sensor n ticks late and the wheels
//! lagging by a first-order τ, the error obeys (per period, exactly for the linear loop)
//!
//! e_{k+1} = e_k − p·e_{k−n} − (τ/T)(1 − β)(W_k − p·e_{k−n}),  W_{k+1} = β·W_k + (1 − β)·p·e_{k−n},
//!
//! with p = a·T, β = e^{−T/τ} and W the lagging wheel speed scaled to force per period. It is stable
//! for p below a limit p*(n, τ/T) found from its eigenvalues: with no lag, 2·sin(π/(2(2n + 1))) (2 at
//! n = 0, SPEC's a·T < 2; 1 at n = 1; 0.618 at n = 2).

use crate::commands::sweep;
use crate::output::figure::{Figure, Panel, Series, Style};
use anyhow::{anyhow, Result};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// The loop's matrix for p = a·T, an n-tick delay and a lag of `lag_periods` = τ/T (0: none), on
/// the state (e_k, e_{k−1}, …, e_{k−n}, W_k).
fn loop_matrix(p: f64, n: usize, lag_periods: f64) -> DMatrix<f64> {
    let (beta, carry) = if lag_periods > 0.0 {
        let beta = (-1.0 / lag_periods).exp();
        (beta, lag_periods * (1.0 - beta))
    } else {
        (0.0, 0.0)
    };
    let dim = n + 2;
    let w = n + 1;
    let mut m = DMatrix::zeros(dim, dim);
    m[(0, 0)] += 1.0;
    m[(0, n)] += -p + carry * p;
    m[(0, w)] += -carry;
    for i in 1..=n {
        m[(i, i - 1)] = 1.0;
    }
    m[(w, n)] += (1.0 - beta) * p;
    m[(w, w)] += beta;
    m
}

/// The largest |eigenvalue| of the loop: below 1, the linearised loop is stable.
pub fn spectral_radius(p: f64, n: usize, lag_periods: f64) -> f64 {
    loop_matrix(p, n, lag_periods).complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// p* = the largest a·T at which the loop with an n-tick delay and a τ/T = `lag_periods` motor lag
/// stays stable: the first unstable p of a geometric scan from 10⁻³ (steps of 5%), then bisection
/// to 10⁻⁶. (With a lag it can exceed 2: the wheels take part of the period's step away.)
pub fn loop_limit(n: usize, lag_periods: f64) -> f64 {
    let stable = |p: f64| spectral_radius(p, n, lag_periods) < 1.0;
    let (mut lo, mut hi) = (1e-3, 1e-3);
    while stable(hi) && hi < 1e3 {
        lo = hi;
        hi *= 1.05;
    }
    while hi - lo > 1e-6 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The local rate a = 4·K_F·k_f/(ρ_∞(1 − ξ*²)) with ξ* = tanh(v/2k_f), the steady ξ at speed v.
pub fn local_rate(stiffness: f64, k_f: f64, rho_inf: f64, v: f64) -> f64 {
    let c = (v / (2.0 * k_f)).cosh();
    4.0 * stiffness * k_f * c * c / rho_inf
}

/// The smallest ρ_f,∞ the estimate allows: a·T = p*.
pub fn rho_min(stiffness: f64, k_f: f64, v: f64, dt: f64, limit: f64) -> f64 {
    local_rate(stiffness, k_f, 1.0, v) * dt / limit
}

/// The study's grid.
#[derive(Clone, Debug)]
pub struct RobotGrid {
    pub k_f: Vec<f64>,
    pub rho_f_inf: Vec<f64>,
    pub latency: Vec<u32>,
    /// σ on the force (N); the torque gets σ/2 (N·m).
    pub noise: Vec<f64>,
}

impl RobotGrid {
    pub fn full() -> RobotGrid {
        RobotGrid {
            k_f: vec![0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0],
            rho_f_inf: vec![1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0],
            latency: vec![0, 1, 2, 3, 5],
            noise: vec![0.0, 0.2, 0.5, 1.0],
        }
    }

    pub fn quick() -> RobotGrid {
        RobotGrid { k_f: vec![0.2, 0.5, 2.0], rho_f_inf: vec![2.0, 10.0], latency: vec![0, 2], noise: vec![0.0, 0.5] }
    }

    pub fn runs(&self) -> u64 {
        (self.k_f.len() * self.rho_f_inf.len() * self.latency.len() * self.noise.len()) as u64
    }
}

/// One cell: a (k_f, ρ_f,∞, latency, σ) point, what it did and what the estimate says.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotCell {
    pub k_f: f64,
    pub rho_f_inf: f64,
    pub latency: u32,
    pub sigma: f64,
    /// 0 < F − F_d < ρ_f and |T| < ρ_τ after the first sample, and the contact intact.
    pub funnel: bool,
    /// Every claim of the run (the closed loop's convergence included).
    pub all_claims: bool,
    /// a·T at the steady ξ* of the peak speed.
    pub a_t: f64,
    /// p*(latency, τ/T).
    pub limit: f64,
}

impl RobotCell {
    /// What the estimate predicts: a·T below the sampled loop's limit.
    pub fn predicted(&self) -> bool {
        self.a_t < self.limit
    }
}

/// What the study ran on: the scenario's constants the estimate uses.
#[derive(Clone, Debug)]
pub struct RobotBase {
    pub stiffness: f64,
    pub dt: f64,
    pub lag_periods: f64,
    /// The follower's peak speed in the file's own clean run (m/s).
    pub peak_speed: f64,
}

/// Runs the study over the robot-grade A5 text (its own `[faults]` replaced by each cell's).
pub fn robot_study(
    text: &str,
    origin: &str,
    grid: &RobotGrid,
    tick: impl Fn() + Sync,
) -> Result<(RobotBase, Vec<RobotCell>)> {
    let mut clean: toml::Table = text.parse()?;
    clean.remove("faults");
    let sc = crate::dispatch::parse_as::<crate::Scenario>(&toml::to_string(&clean)?, origin)?;
    let opts = crate::RunOptions::in_memory(crate::LinkKind::InProc);
    let peak_speed = crate::run_scenario(&sc, &opts)?.summary.metrics.max_abs_u_f_mps;
    let dt = 1.0 / sc.sim.control_rate_hz;
    let base = RobotBase {
        stiffness: sc.plant.force_stiffness_n_per_m,
        dt,
        lag_periods: sc.plant.motor_lag_s / dt,
        peak_speed,
    };
    let limits: Vec<(u32, f64)> = grid.latency.iter().map(|&n| (n, loop_limit(n as usize, base.lag_periods))).collect();
    let mut jobs = Vec::new();
    for &k_f in &grid.k_f {
        for &rho in &grid.rho_f_inf {
            for &(n, limit) in &limits {
                for &sigma in &grid.noise {
                    jobs.push((k_f, rho, n, limit, sigma));
                }
            }
        }
    }
    let cells = jobs
        .par_iter()
        .map(|&(k_f, rho, latency, limit, sigma)| {
            let mut t = clean.clone();
            sweep::set_key(&mut t, "follower.k_f_mps", k_f)?;
            sweep::set_key(&mut t, "follower.rho_f_inf_n", rho)?;
            let faults = crate::commands::robustness::scenario_a_faults(sigma, latency, 1);
            t.insert("faults".into(), toml::Value::try_from(faults)?);
            let o = sweep::evaluate(&toml::to_string(&t)?, &format!("{origin}, k_f = {k_f}, ρ_f,∞ = {rho}"))?;
            tick();
            let funnel = o.metrics.first() == Some(&0.0) && o.metrics.get(7) == Some(&0.0);
            Ok(RobotCell {
                k_f,
                rho_f_inf: rho,
                latency,
                sigma,
                funnel,
                all_claims: o.claims_hold,
                a_t: local_rate(base.stiffness, k_f, rho, peak_speed) * dt,
                limit,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((base, cells))
}

/// Per (latency, σ): for each k_f, the smallest ρ_f,∞ of the grid from which the funnel holds at
/// every larger ρ_f,∞ too (None: not even at the largest).
pub fn smallest_holding(cells: &[RobotCell], latency: u32, sigma: f64, k_f: f64) -> Option<f64> {
    let mut mine: Vec<&RobotCell> =
        cells.iter().filter(|c| c.latency == latency && c.sigma == sigma && c.k_f == k_f).collect();
    mine.sort_by(|a, b| a.rho_f_inf.total_cmp(&b.rho_f_inf));
    let mut best = None;
    for c in mine.iter().rev() {
        if c.funnel {
            best = Some(c.rho_f_inf);
        } else {
            break;
        }
    }
    best
}

/// The study's figure: per latency, the cells where the funnel held with the noise, held only
/// without it, and broke, with the estimate's smallest ρ_f,∞.
pub fn robot_figure(base: &RobotBase, cells: &[RobotCell], grid: &RobotGrid) -> Result<Figure> {
    let mut latencies: Vec<u32> = [0, 2, 5].iter().copied().filter(|n| grid.latency.contains(n)).collect();
    if latencies.is_empty() {
        latencies = grid.latency.clone();
    }
    // The noisy level drawn: 0.5 N if the grid has it, else its largest.
    let noisy = if grid.noise.contains(&0.5) { 0.5 } else { grid.noise.iter().copied().fold(0.0, f64::max) };
    let (lo, hi) = grid.k_f.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &k| (lo.min(k), hi.max(k)));
    if !(lo.is_finite() && hi > 0.0) {
        return Err(anyhow!("study 4: empty k_f grid"));
    }
    let find = |k_f: f64, rho: f64, n: u32, sigma: f64| {
        cells.iter().find(|c| c.k_f == k_f && c.rho_f_inf == rho && c.latency == n && c.sigma == sigma)
    };
    let mut panels = Vec::new();
    for &n in &latencies {
        let limit = cells.iter().find(|c| c.latency == n).map_or(0.0, |c| c.limit);
        let mut with_noise = Vec::new();
        let mut clean_only = Vec::new();
        let mut breaks = Vec::new();
        for &k in &grid.k_f {
            for &r in &grid.rho_f_inf {
                let clean = find(k, r, n, 0.0).is_some_and(|c| c.funnel);
                let noisy_ok = find(k, r, n, noisy).is_some_and(|c| c.funnel);
                match (clean, noisy_ok) {
                    (true, true) => with_noise.push((k, r)),
                    (true, false) => clean_only.push((k, r)),
                    _ => breaks.push((k, r)),
                }
            }
        }
        let mut p = Panel::new(&format!("{n} ticks late: p* = {limit:.3}"), "k_f (m/s)", "ρ_f,∞ (N)");
        // (In the palette's order: blue, red, green.)
        p.series.push(Series::new(&format!("holds, also at σ = {noisy} N"), Style::Markers, with_noise));
        p.series.push(Series::new("breaks without noise", Style::Markers, breaks));
        p.series.push(Series::new("holds without noise only", Style::Markers, clean_only));
        let curve: Vec<(f64, f64)> = (0..=60)
            .map(|i| lo * (hi / lo).powf(i as f64 / 60.0))
            .map(|k| (k, rho_min(base.stiffness, k, base.peak_speed, base.dt, limit)))
            .filter(|&(_, r)| r <= 100.0)
            .collect();
        p.series.push(Series::new("estimate: a·T = p*", Style::Bound, curve));
        p.log_x = true;
        p.log_y = true;
        p.y_range = Some((0.5, 60.0));
        panels.push(p);
    }
    Ok(Figure::new(
        "study-robot",
        None,
        &format!(
            "Study 4. Where the follower's force funnel holds at {:.0} Hz on the robot-grade A5 (motor lag τ = {:.0} ms), \
             over k_f and ρ_f,∞, with both robots' sensors n ticks late, without noise and with white noise of σ = {noisy} N \
             on the force (σ/2 N·m on the torque). Dashed: the estimate's smallest ρ_f,∞, where a·T = p*(n, τ/T), the \
             sampled loop's stability limit, with a = 4·K_F·k_f/(ρ_f,∞(1 − ξ*²)) at the follower's peak speed {:.2} m/s.",
            1.0 / base.dt,
            base.lag_periods * base.dt * 1e3,
            base.peak_speed
        ),
        panels,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_lag_the_limit_is_the_closed_form() {
        for n in 0..7usize {
            let exact = 2.0 * (std::f64::consts::PI / (2.0 * (2 * n + 1) as f64)).sin();
            let got = loop_limit(n, 0.0);
            assert!((got - exact).abs() < 1e-5, "n = {n}: {got} vs {exact}");
        }
    }

    #[test]
    fn a_motor_lag_lowers_the_delayed_loops_limit_and_the_matrix_is_the_recurrence() {
        // n = 2 gives 0.618 with no lag and 0.408 at τ = 20 T (the continuous-time estimate, a delay of
        // 2.5 T with the lag, crosses over at a·T = 0.42). With no delay the limit stays
        // at or above 2 (a lag of about a period even raises it: the wheels take part of the step).
        for n in [1usize, 2, 3, 5] {
            let mut last = loop_limit(n, 0.0);
            for lag in [1.0, 5.0, 20.0, 50.0] {
                let l = loop_limit(n, lag);
                assert!(l < last, "n = {n}, τ/T = {lag}: {l} ≥ {last}");
                last = l;
            }
        }
        for lag in [0.0, 1.0, 5.0, 20.0, 50.0] {
            assert!(loop_limit(0, lag) >= 2.0 - 1e-5, "τ/T = {lag}");
        }
        assert!((loop_limit(2, 20.0) - 0.408).abs() < 1e-3);
        // One step of the matrix is one step of the recurrence in the module doc.
        let (p, n, r) = (0.3, 2usize, 20.0);
        let beta: f64 = (-1.0f64 / r).exp();
        let z = nalgebra::DVector::from_vec(vec![1.0, -0.5, 0.25, 0.7]);
        let next = loop_matrix(p, n, r) * &z;
        let e = z[0] - p * z[2] - r * (1.0 - beta) * (z[3] - p * z[2]);
        assert!((next[0] - e).abs() < 1e-15 && (next[1] - z[0]).abs() < 1e-15 && (next[2] - z[1]).abs() < 1e-15);
        assert!((next[3] - (beta * z[3] + (1.0 - beta) * p * z[2])).abs() < 1e-15);
    }
}
