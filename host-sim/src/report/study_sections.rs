//! The report's section of the three studies (control rate, region of attraction, B1 estimator):
//! their claims, appended to the table, and their tables and figures.

use super::discretisation::{self, FORMS};
use super::robot_study;
use super::studies::{self, Grids};
use super::thesis::ThesisRuns;
use super::thesis::{MANIP_FILES, MOBILE_FILES};
use super::{read, rows, Row, Section};
use crate::output::claim::{sig, Claim};
use anyhow::Result;
use std::fmt::Write as _;

/// The studies: their claims appended to `claims`, and their section.
pub fn studies(runs: &ThesisRuns, grids: &Grids, claims: &mut Vec<Row>, tick: &(dyn Fn() + Sync)) -> Result<Section> {
    let b1_base = &runs.b1_base;
    let (a1_text, a1_origin) = read(MOBILE_FILES[0])?;
    let cells = studies::rate_study(&a1_text, &a1_origin, grids, tick)?;
    let thesis_cell = cells.iter().find(|c| c.k_f == 0.1 && c.rho_f_inf == 0.1);
    if let Some(c) = thesis_cell {
        let in_band = c.holds_hz.is_some_and(|h| h > 2000.0 && h <= 5000.0);
        claims.extend(rows(
            "study 1",
            "study 1",
            vec![Claim {
                text: "with k_f = 0.1, ρ_∞ = 0.1 N the funnel breaks at ≤ 2 kHz and holds at 5 kHz (the user \
                       guide, \"Tuning for a real robot\")"
                    .into(),
                holds: in_band,
                measured: format!(
                    "lowest rate that holds: {}; highest that breaks: {}",
                    c.holds_hz.map_or("none up to 64 kHz".to_string(), |h| format!("{} Hz", sig(h, 4))),
                    c.breaks_hz.map_or("none down to 50 Hz".to_string(), |h| format!("{} Hz", sig(h, 4)))
                ),
            }],
        ));
    }
    let worst = cells
        .iter()
        .filter(|c| c.breaks_hz.is_some())
        .filter_map(|c| c.holds_hz.map(|h| (h / c.estimate_hz).max(c.estimate_hz / h)))
        .fold(1.0, f64::max);
    claims.extend(rows(
        "study 1",
        "study 1",
        vec![Claim {
            text: "the estimate a/2 is within a factor 1.5 of the measured lowest rate in every bracketed cell".into(),
            holds: worst <= 1.5 && cells.iter().all(|c| c.holds_hz.is_some()),
            measured: format!("worst ratio {worst:.2}"),
        }],
    ));
    let (closed_text, _) = read("mobile/a5-closed-loop-backward-pos-1khz.toml")?;
    let (open_text, _) = read("mobile/a3-open-loop-backward.toml")?;
    let (attraction, _) = studies::attraction(&closed_text, &open_text, grids, tick)?;
    let frac = |law: &str, backward: bool| {
        attraction.iter().find(|a| a.law == law && a.backward == backward).map_or(0.0, |a| a.fraction())
    };
    claims.extend(rows(
        "study 2",
        "study 2",
        vec![Claim {
            text: "backward, the closed loop converges from more starts than the open loop".into(),
            holds: frac("closed loop", true) > frac("open loop", true),
            measured: format!(
                "closed {:.0}%, open {:.0}% of backward starts",
                100.0 * frac("closed loop", true),
                100.0 * frac("open loop", true)
            ),
        }],
    ));
    let (ppc_text, _) = read(MANIP_FILES[0])?;
    let est = studies::estimator_study(&ppc_text, grids, tick)?;
    let baseline = b1_base.metrics.tail_max_abs_e_est_m;
    // The sampled estimator is a first-order loop of gain a·T about e = 0: stable for a·T < 2. The cells
    // inside that limit (2.5% margin) must keep Theorem 3.1; the ones past it are reported.
    let fast_enough: Vec<&studies::EstimatorCell> = est.iter().filter(|c| c.a_t < 1.95).collect();
    let inside = fast_enough.iter().filter(|c| !c.diverged && c.funnel_violations == 0.0).count();
    let past: Vec<String> = est
        .iter()
        .filter(|c| c.a_t >= 1.95)
        .map(|c| {
            let broke = c.diverged || c.funnel_violations > 0.0;
            format!(
                "ρ_∞ = {}, k = {} (a·T = {:.2}): {}",
                c.rho_inf,
                c.gain,
                c.a_t,
                if broke { "broke" } else { "held" }
            )
        })
        .collect();
    claims.extend(rows(
        "study 3",
        "study 3",
        vec![
            Claim {
                text: "the PPC estimator keeps |e| < ρ at every sample (Theorem 3.1) in every cell inside the \
                       sampled-data limit a·T = 2κkT/ρ_∞ < 2"
                    .into(),
                holds: inside == fast_enough.len(),
                measured: format!(
                    "{inside} of {} cells; past the limit: {}",
                    fast_enough.len(),
                    if past.is_empty() { "none".to_string() } else { past.join("; ") }
                ),
            },
            Claim {
                text: "in every cell that did not diverge, its error is below the linear baseline's".into(),
                // A diverged run has no last quarter to measure (NaN): it is named, not compared.
                holds: est.iter().filter(|c| !c.diverged).all(|c| c.tail_e_est < baseline),
                measured: format!(
                    "worst PPC {:.4} m, baseline {baseline:.4} m; diverged: {}",
                    est.iter().filter(|c| !c.diverged).map(|c| c.tail_e_est).fold(0.0, f64::max),
                    {
                        let d: Vec<String> = est
                            .iter()
                            .filter(|c| c.diverged)
                            .map(|c| format!("ρ_∞ = {}, k = {}", c.rho_inf, c.gain))
                            .collect();
                        if d.is_empty() {
                            "none".to_string()
                        } else {
                            d.join("; ")
                        }
                    }
                ),
            },
        ],
    ));
    let (robot_text, robot_origin) = read(ROBOT_FILE)?;
    let (robot_base, robot_cells) = robot_study::robot_study(&robot_text, &robot_origin, &grids.robot, tick)?;
    claims.extend(rows("study 4", "study 4", robot_claims(&robot_cells)));
    let b1 = &runs.b1.sc;
    let settings = discretisation::settings(b1, grids.discretisation_quick);
    let disc = discretisation::study(b1, &settings, b1.sim.duration_s, tick)?;
    let high = discretisation::high_rate(b1, HIGH_RATE_HZ, &HIGH_RATE_FORMS, b1.sim.duration_s)?;
    claims.extend(rows("study 5", "study 5", discretisation_claims(&disc, &high)));
    let mut prose = studies_prose(&cells, &attraction, &est, baseline);
    prose.push_str(&robot_prose(&robot_base, &robot_cells, &grids.robot));
    prose.push_str(&discretisation_prose(&disc, &high));
    Ok(Section {
        title: "Studies".into(),
        prose,
        figures: vec![
            studies::rate_figure(&cells, &grids.rho_f_inf),
            studies::attraction_figure(&attraction),
            studies::estimator_figure(&est, &grids.gain, baseline),
            robot_study::robot_figure(&robot_base, &robot_cells, &grids.robot)?,
        ],
        strip: false,
    })
}

/// The robot-grade A5 file study 4 runs on.
const ROBOT_FILE: &str = "mobile/a5-closed-loop-backward-pos-robot.toml";

/// Below this k_f (m/s) the follower saturates at the start of A5 and the estimate does not apply.
const SATURATION_K_F: f64 = 0.3;

/// The shipped tuning's point of study 4.
const ROBOT_TUNING: (f64, f64) = (0.5, 10.0);

/// Study 4's claims: the shipped tuning holds at the robot's faults, and how often the estimate
/// predicts the outcome.
fn robot_claims(cells: &[robot_study::RobotCell]) -> Vec<Claim> {
    let (k_f, rho) = ROBOT_TUNING;
    let shipped = cells.iter().find(|c| c.k_f == k_f && c.rho_f_inf == rho && c.latency == 2 && c.sigma == 0.5);
    let agree = |sigma: f64| {
        let mine: Vec<_> = cells.iter().filter(|c| c.sigma == sigma).collect();
        (mine.iter().filter(|c| c.predicted() == c.funnel).count(), mine.len())
    };
    let (clean_ok, clean_n) = agree(0.0);
    // Where the estimate says stable and the run broke: the cases a user would be misled by.
    let misled: Vec<&robot_study::RobotCell> =
        cells.iter().filter(|c| c.sigma == 0.0 && c.predicted() && !c.funnel).collect();
    vec![
        Claim {
            text: format!(
                "the robot tuning (k_f = {k_f} m/s, ρ_f,∞ = {rho} N) keeps the funnel and every claim with σ = 0.5 N, \
                 2 ticks of latency and the 20 ms motor lag"
            ),
            holds: shipped.is_some_and(|c| c.funnel && c.all_claims),
            measured: shipped.map_or("not in the grid".into(), |c| {
                format!("funnel {}, claims {}, a·T = {:.3} < p* = {:.3}", c.funnel, c.all_claims, c.a_t, c.limit)
            }),
        },
        Claim {
            text: format!(
                "with no noise, every cell with k_f ≥ {SATURATION_K_F} m/s that the estimate a·T < p*(n, τ/T) predicts \
                 to hold keeps its funnel (below, the follower saturates at k_f × 14.56 m/s in the first 0.1 s, which the \
                 linear estimate does not model)"
            ),
            holds: clean_n > 0 && misled.iter().all(|c| c.k_f < SATURATION_K_F),
            measured: format!(
                "the estimate agrees with {clean_ok} of {clean_n} cells; predicted to hold but broke: {}",
                if misled.is_empty() {
                    "none".to_string()
                } else {
                    misled
                        .iter()
                        .map(|c| format!("k_f = {}, ρ = {} N, {} ticks", c.k_f, c.rho_f_inf, c.latency))
                        .collect::<Vec<_>>()
                        .join("; ")
                }
            ),
        },
    ]
}

fn robot_prose(
    base: &robot_study::RobotBase,
    cells: &[robot_study::RobotCell],
    grid: &robot_study::RobotGrid,
) -> String {
    let mut s = format!(
        "<h3>4. A robot's sensors: noise, latency and motor lag</h3><p>The robot-grade A5 file at {:.0} Hz with its \
         τ = {:.0} ms motor lag; each cell replaces its faults with σ N of white noise on the force (σ/2 N·m on the \
         torque) and both robots' frames n ticks late. Each entry is the smallest ρ_f,∞ (N) of the grid from which \
         the funnel held at every larger ρ_f,∞ too (— : at none), then the estimate's smallest ρ_f,∞ where \
         a·T = p*(n, τ/T). Read a tuning off it: pick your sensor's σ and your loop's latency, then a (k_f, ρ_f,∞) \
         at or above the entry.</p><table><tr><th>n (ticks)</th><th>p*</th><th>σ (N)</th>",
        1.0 / base.dt,
        base.lag_periods * base.dt * 1e3
    );
    for k in &grid.k_f {
        let _ = write!(s, "<th>k_f = {k}</th>");
    }
    s.push_str("</tr>");
    for &n in &grid.latency {
        let limit = cells.iter().find(|c| c.latency == n).map_or(0.0, |c| c.limit);
        for &sigma in &grid.noise {
            let _ = write!(s, "<tr><td>{n}</td><td>{limit:.3}</td><td>{sigma}</td>");
            for &k in &grid.k_f {
                let measured =
                    robot_study::smallest_holding(cells, n, sigma, k).map_or("—".to_string(), |r| format!("{r}"));
                let est = robot_study::rho_min(base.stiffness, k, base.peak_speed, base.dt, limit);
                let _ = write!(s, "<td>{measured} (est. {est:.1})</td>");
            }
            s.push_str("</tr>");
        }
    }
    s.push_str("</table>");
    s
}

fn studies_prose(
    cells: &[studies::RateCell],
    att: &[studies::Attraction],
    est: &[studies::EstimatorCell],
    baseline: f64,
) -> String {
    let mut s = String::from(
        "<h3>1. Control rate</h3><table><tr><th>k_f (m/s)</th><th>ρ_f,∞ (N)</th><th>breaks at (Hz)</th>\
         <th>holds from (Hz)</th><th>estimate a/2 (Hz)</th><th>runs</th></tr>",
    );
    let hz = |v: Option<f64>, none: &str| v.map_or(none.to_string(), |h| format!("{h:.0}"));
    for c in cells {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td><td>{}</td></tr>",
            c.k_f,
            c.rho_f_inf,
            hz(c.breaks_hz, &format!("held at {}", studies::RATE_LO)),
            hz(c.holds_hz, &format!("> {}", studies::RATE_HI)),
            c.estimate_hz,
            c.runs
        );
    }
    s.push_str(
        "</table><h3>2. Region of attraction</h3><table><tr><th>leader</th><th>direction</th><th>starts</th>\
         <th>|φ_l| &lt; π/2 throughout</th><th>reached the goal, |φ_l| &lt; π/2</th><th>and φ_l within 0.05 rad</th>\
         <th>follower funnel held</th><th>contact kept</th></tr>",
    );
    for a in att {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} ({:.0}%)</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            a.law,
            if a.backward { "backward" } else { "forward" },
            a.starts,
            a.bounded,
            a.converged,
            100.0 * a.fraction(),
            a.settled,
            a.funnel_held,
            a.contact_kept
        );
    }
    s.push_str(
        "</table><h3>3. B1 estimator</h3><table><tr><th>ρ_∞ (m)</th><th>k (m/s)</th><th>a·T</th>\
         <th>tail |e_est| (m)</th><th>samples with |e| ≥ ρ</th></tr>",
    );
    for c in est {
        // A diverged run never reached its last quarter: there is no tail error to show.
        let tail = if c.diverged || !c.tail_e_est.is_finite() {
            "diverged".to_string()
        } else {
            format!("{:.5}", c.tail_e_est)
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{tail}</td><td>{}</td></tr>",
            c.rho_inf, c.gain, c.a_t, c.funnel_violations
        );
    }
    let settled = est.iter().filter(|c| !c.diverged && c.tail_e_est < 1.05 * c.rho_inf).count();
    let _ = write!(
        s,
        "</table><p>The linear baseline's tail error: {baseline:.5} m. The estimate settles within ρ_∞ in {settled} of \
         {} cells; Theorem 3.1 bounds κ(p_o − p_df) by ρ, and p_dl − p_df only by ρ + (3/(c_l+1))Δp̄ (3.27), so a \
         cell can keep |e| &lt; ρ and still end above ρ_∞.</p>",
        est.len()
    );
    s
}

/// Study 5's high-rate check: the f32 position update at 20 kHz, per form.
const HIGH_RATE_HZ: f64 = 20_000.0;
const HIGH_RATE_FORMS: [tacit_controllers::manip::one_d::Integration; 3] = [
    tacit_controllers::manip::one_d::Integration::Euler,
    tacit_controllers::manip::one_d::Integration::EulerCompensated,
    tacit_controllers::manip::one_d::Integration::Taylor2,
];

fn mm(x: f64) -> String {
    format!("{} mm", sig(x * 1e3, 4))
}

/// Study 5's claims: the default is the form closest to the continuous law; with it the estimator
/// adds nothing measurable to the loop's sampling; the reference has converged; compensation
/// removes the f32 drift at a high rate.
fn discretisation_claims(cells: &[discretisation::Cell], high: &[f64]) -> Vec<Claim> {
    use tacit_controllers::manip::one_d::Integration;
    let names = discretisation::form_names();
    let default = Integration::default();
    let best = discretisation::best_form(cells);
    let worst: Vec<String> =
        (0..FORMS.len()).map(|k| format!("{} {}", names[k], mm(discretisation::worst_error(cells, k)))).collect();
    let k_default = FORMS.iter().position(|f| *f == default).unwrap_or(0);
    let excess = cells
        .iter()
        .map(|c| c.errors[k_default].map_or(f64::INFINITY, |e| (e.0 - c.floor) / c.floor))
        .fold(0.0, f64::max);
    let smallest = cells.iter().map(|c| c.errors[k_default].map_or(0.0, |e| e.0)).fold(f64::INFINITY, f64::min);
    let reference = cells.iter().map(|c| c.reference_error).fold(0.0, f64::max);
    vec![
        Claim {
            text: format!(
                "the default form (\"{}\") has the smallest worst error of p_df against the continuous law, over B1 \
                 and {} unseen setting{}",
                discretisation::form_names()[k_default],
                cells.len().saturating_sub(1),
                if cells.len() == 2 { "" } else { "s" }
            ),
            holds: best == default,
            measured: format!("worst |p_df − p_df,ref|: {}", worst.join(", ")),
        },
        Claim {
            text: "with the default form the f32 controllers are within 5% of the f64 loop at the same rate: the \
                   estimator's discretisation and f32 add nothing to what sampling the loop costs"
                .into(),
            holds: excess <= 0.05,
            measured: format!("largest excess over the f64 loop: {:.2}%", 100.0 * excess),
        },
        Claim {
            text: "the reference has converged: at 20 kHz it is within a fifth of the default form's smallest \
                   error of its 100 kHz self"
                .into(),
            holds: reference <= 0.2 * smallest,
            measured: format!("{} against {}", mm(reference), mm(smallest)),
        },
        Claim {
            text: format!(
                "at {:.0} kHz the compensated sum removes most of the plain f32 sum's drift of p_df",
                HIGH_RATE_HZ / 1e3
            ),
            holds: high.len() == 3 && high[1] < high[0] / 3.0,
            measured: format!(
                "Euler {}, Euler compensated {}, Taylor2 {}",
                mm(high[0]),
                mm(high.get(1).copied().unwrap_or(f64::NAN)),
                mm(high.get(2).copied().unwrap_or(f64::NAN))
            ),
        },
    ]
}

fn discretisation_prose(cells: &[discretisation::Cell], high: &[f64]) -> String {
    let mut s = format!(
        "<h3>5. The estimator's discretisation</h3><p>B1's follower runs (3.18)–(3.19) once per period. Each \
         discrete form is run through the f32 controllers at 1 kHz and compared with the continuous law: the \
         same closed loop in f64 at {:.0} kHz (its distance from a {:.0} kHz run bounds its own error). Each \
         entry is max |p_df − p_df,ref| over the run; <em>f64 loop</em> is the law in f64 at 1 kHz, what \
         sampling the loop costs with no form or rounding of the estimator's. Forms: <code>euler</code> \
         p_df += Δt ṗ_df; <code>euler-previous</code> ė from the previous sample's ṗ_df; \
         <code>euler-compensated</code> with a compensated sum; <code>taylor2</code> + ½Δt² p̈_df, \
         compensated; <code>exponential</code> the exact zero-order-hold step of the linearised estimator, \
         compensated.</p><table><tr><th>k (m/s)</th><th>ρ_∞ (m)</th><th>f (Hz)</th><th>a·T</th>\
         <th>reference</th><th>f64 loop</th>",
        discretisation::REFERENCE_HZ / 1e3,
        discretisation::CHECK_HZ / 1e3
    );
    for n in discretisation::form_names() {
        let _ = write!(s, "<th>{n}</th>");
    }
    s.push_str("</tr>");
    for c in cells {
        let st = &c.setting;
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td>{}</td>",
            st.gain as f32,
            st.rho_inf as f32,
            st.frequency_hz as f32,
            c.a_t,
            mm(c.reference_error),
            mm(c.floor)
        );
        for e in &c.errors {
            let _ = write!(s, "<td>{}</td>", e.map_or("diverged".to_string(), |e| mm(e.0)));
        }
        s.push_str("</tr>");
    }
    let _ = write!(
        s,
        "</table><p>At {:.0} kHz (B1's setting), the f32 position update: Euler {}, Euler compensated {}, \
         Taylor2 {}.</p>",
        HIGH_RATE_HZ / 1e3,
        mm(high.first().copied().unwrap_or(f64::NAN)),
        mm(high.get(1).copied().unwrap_or(f64::NAN)),
        mm(high.get(2).copied().unwrap_or(f64::NAN))
    );
    s
}
