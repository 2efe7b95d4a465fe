//! The report's sections beyond the thesis: the tracking leader (A8, A9) and its study, and the
//! N-robot team (B4) and the adaptive mass (B5) with their studies, each claim appended to the table.

use super::beyond;
use super::gallery;
use super::thesis::{ThesisRuns, TRACKING_FILES};
use super::{read, rows, section, Row, Section};
use crate::output::claim::{sig, Claim};
use anyhow::{anyhow, Result};
use rayon::prelude::*;

/// Trajectory tracking in Scenario A: A8, A9 and the tracking study.
pub fn tracking(runs: &ThesisRuns, claims: &mut Vec<Row>, tick: &(dyn Fn() + Sync)) -> Result<Section> {
    let ThesisRuns { a8, a9, .. } = runs;
    let mut tracking_figs =
        vec![gallery::tracking_paths(a8), gallery::tracking_paths(a9), gallery::tracking_errors(&[a8, a9])];
    tracking_figs.extend(gallery::mobile_frames(a9, 3));
    // The tracking leader swept over its reference and its start (issue 17), each cell judged.
    let (a8_text, _) = read(TRACKING_FILES[0])?;
    let (a9_text, _) = read(TRACKING_FILES[1])?;
    let tracking = beyond::tracking_study(&[("A8", &a8_text), ("A9", &a9_text)], tick)?;
    for file in ["A8", "A9"] {
        tracking_figs.push(beyond::tracking_figure(&tracking, file));
        let name = if file == "A8" { &a8.sc.name } else { &a9.sc.name };
        claims.extend(rows(
            name,
            "tracking study",
            tracking.iter().filter(|c| c.file == file).map(beyond::TrackingCell::claim).collect(),
        ));
    }
    Ok(section(
        "Beyond the thesis: trajectory tracking in Scenario A",
        "The closed-loop leader follows a path, not only a point: a sinusoid of 0.5 m amplitude and 6 m \
         wavelength, generated on board, tracked with the linear time-varying chained-form law of De Luca, Oriolo and \
         Samson (Feedback control of a nonholonomic car-like robot, in Robot Motion Planning and Control, \
         LNCIS 229, Springer 1998), on the same chained form (2.59) as the point stabiliser. A9 runs it in \
         reverse, where the open loop jack-knifes. The follower is unchanged and keeps its funnels. The study \
         varies the reference's amplitude, wavelength and speed and the start, one at a time, and judges every \
         claim in every cell (rows \"tracking study\"); the user guide (Scenario A) states the ranges.",
        tracking_figs,
    ))
}

/// N robots and the unknown mass (one coordinate): B4, B5 and their studies.
pub fn teams(claims: &mut Vec<Row>, tick: &(dyn Fn() + Sync)) -> Result<Section> {
    let team = |rel: &str| -> Result<crate::one_d::team::TeamScenario> {
        let (t, o) = read(rel)?;
        Ok(crate::dispatch::parse_as::<crate::one_d::team::TeamScenario>(&t, &o)?)
    };
    let b4 = gallery::run_team(&team("manipulator/b4-three-robots-1d.toml")?, "B4")?;
    tick();
    let b5 = team("manipulator/b5-unknown-mass-1d.toml")?;
    let m_o = b5.plant.object_mass_kg;
    let mut variants = Vec::new();
    for (adapt, m_hat) in [(true, 0.7), (true, 1.3), (false, 0.7), (false, 1.3)] {
        let mut sc = b5.clone().with_object_mass((m_hat * m_o) as f32);
        if !adapt {
            sc.leader.mass_adaptation = None;
        }
        let label = format!("M̂_o(0) = {m_hat} M_o, {}", if adapt { "adaptive" } else { "fixed" });
        variants.push((adapt, m_hat, sc, label));
    }
    let b5_runs: Vec<gallery::TeamRun> =
        variants.par_iter().map(|(_, _, sc, label)| gallery::run_team(sc, label)).collect::<Result<_>>()?;
    for _ in &b5_runs {
        tick();
    }
    let b1_bound = 1.1
        * crate::one_d::pair::claims::b1_track_bound(&b5.followers[0])
            .ok_or(anyhow!("B5 must run the PPC estimator"))?;
    let bm = &b4.metrics;
    let b4_bound = b4.sc.track_bound().unwrap_or(0.0);
    let b4_violations: u64 = bm.followers.iter().map(|f| f.funnel_violations).sum();
    let weight_error = bm.followers.iter().map(|f| f.tail_max_abs_e_est_m).fold(0.0, f64::max);
    claims.extend(rows(
        &b4.sc.name,
        "N robots",
        vec![
            Claim {
                text: format!("each of the {} followers keeps |e| < ρ at every sample, e = κ(p_o − p_df), κ = (N + r)/(1 + r c_l) (N.5)", bm.followers.len()),
                holds: b4_violations == 0 && bm.diverged_at_s.is_none(),
                measured: format!("{b4_violations} violations, estimation error ≤ {weight_error:.4} m over the last quarter"),
            },
            Claim {
                text: format!("|p_o − p_dl| settles within (1 − w_l)ρ_∞ = {b4_bound:.4} m (N.8), last quarter"),
                holds: bm.tail_max_abs_e_track_m < b4_bound,
                measured: format!("{:.4} m", bm.tail_max_abs_e_track_m),
            },
            Claim {
                text: "the followers, with no message between them, hold the same estimate (to 10⁻⁶ m)".into(),
                holds: bm.max_follower_disagreement_m < 1e-6,
                measured: format!("{:.1e} m apart at most", bm.max_follower_disagreement_m),
            },
        ],
    ));
    // The studies of issue 17: B4's bodies and estimator over N × c_l, and B5's adaptive mass over
    // M̂_o(0) × c_l, every team claim judged per cell.
    let teams = beyond::TEAM_SIZES
        .iter()
        .flat_map(|&n| beyond::LEADER_SHARES.map(|c| b4.sc.with_equal_followers(n, c)))
        .collect();
    let study = beyond::team_study(teams, tick)?;
    claims.extend(rows(
        &b4.sc.name,
        "N × c_l study",
        study
            .iter()
            .map(|cell| {
                let (sc, m) = (&cell.sc, &cell.metrics);
                let bound = m.track_bound_m.unwrap_or(f64::NAN);
                beyond::team_claim(
                    cell,
                    format!(
                        "N = {}, c_l = {}, equal follower shares (κ = {:.3}): all {} team claims hold, (N.8) among them",
                        sc.robots(),
                        sc.leader.impedance.load_share,
                        m.kappa,
                        cell.judged.len()
                    ),
                    format!(
                        "|p_o − p_dl| ≤ {:.4} m against {bound:.4} m ({:.2}×)",
                        m.tail_max_abs_e_track_m,
                        m.tail_max_abs_e_track_m / bound
                    ),
                )
            })
            .collect(),
    ));
    let b5_teams = beyond::mass_teams(&b5);
    let mass_study = beyond::team_study(b5_teams.iter().map(|(_, _, sc)| sc.clone()).collect(), tick)?;
    claims.extend(rows(
        &b5.name,
        "M̂_o(0) × c_l study",
        b5_teams
            .iter()
            .zip(&mass_study)
            .map(|((ratio, c_l, _), cell)| {
                let m = &cell.metrics;
                let bound = m.track_bound_m.unwrap_or(f64::NAN);
                beyond::team_claim(
                    cell,
                    format!(
                        "M̂_o(0) = {ratio} M_o, c_l = {c_l}: all {} team claims hold, M̂_o within 1% of M_o and (N.8) among them",
                        cell.judged.len()
                    ),
                    format!(
                        "M̂_o ends at {} kg (true {m_o} kg), last quarter within {} kg; |p_o − p_dl| ≤ {} m against {} m",
                        sig(m.mass.final_kg, 4),
                        sig(m.mass.tail_max_abs_error_kg, 2),
                        sig(m.tail_max_abs_e_track_m, 2),
                        sig(bound, 2)
                    ),
                )
            })
            .collect(),
    ));
    for ((adapt, m_hat, _, _), r) in variants.iter().zip(&b5_runs) {
        let m = &r.metrics;
        let c = if *adapt {
            Claim {
                text: format!(
                    "from M̂_o(0) = {m_hat} M_o the adaptive leader settles |p_o − p_dl| within B1's bound {b1_bound:.4} m and M̂_o within 1% of M_o"
                ),
                holds: m.tail_max_abs_e_track_m < b1_bound && m.mass.tail_max_abs_error_kg < 0.01 * m_o,
                measured: format!(
                    "{} m; M̂_o ends at {} kg (true {m_o} kg), within 1% from {}",
                    sig(m.tail_max_abs_e_track_m, 2),
                    sig(m.mass.final_kg, 4),
                    m.mass.within_1pct_from_s.map_or("never".to_string(), |t| format!("t = {} s", sig(t, 3)))
                ),
            }
        } else {
            Claim {
                text: format!("without adaptation, M̂_o = {m_hat} M_o misses that bound (the compensation is needed)"),
                holds: m.tail_max_abs_e_track_m > b1_bound,
                measured: format!("{} m", sig(m.tail_max_abs_e_track_m, 2)),
            }
        };
        claims.extend(rows(&b5.name, "adaptive mass", vec![c]));
    }
    let refs: Vec<&gallery::TeamRun> = b5_runs.iter().collect();
    Ok(section(
        "Beyond the thesis: more than one follower, and an unknown object mass",
        "Scenario B in one coordinate with N robots: (3.16)–(3.18) generalised, each follower with its own \
         estimator and load share, no messages (derivation in docs/n-followers.md). Then B1 lifted vertically \
         with every robot's object mass 30% off: the leader adapts its estimate by a projected gradient law \
         (docs/adaptive-mass.md). The followers cannot observe the mass error (their estimator absorbs it), so \
         only the motion is recovered, not the followers' load split.",
        vec![gallery::team_errors(&b4), gallery::mass_adaptation(&refs, b1_bound)],
    ))
}

/// The shares of B6's load-share sweep (leader, follower 1, follower 2), docs/n-followers.md §7.
pub const B6_SHARE_SWEEP: [[f64; 3]; 5] =
    [[0.25, 0.375, 0.375], [0.4, 0.4, 0.2], [0.55, 0.225, 0.225], [0.7, 0.15, 0.15], [0.2, 0.6, 0.2]];

/// `text` (a B6 file) with its three `load_share` lines set to `c`, leader first.
pub fn b6_with_shares(text: &str, c: [f64; 3]) -> String {
    let mut parts = text.split("\nload_share = ");
    let mut out = parts.next().unwrap_or_default().to_string();
    for (k, p) in parts.enumerate() {
        let rest = p.split_once('\n').map_or("", |r| r.1);
        out += &format!("\nload_share = {}\n{rest}", c.get(k).copied().unwrap_or(0.0));
    }
    out
}

/// The runs [`arm_team`] makes: B6, its horizontal variant, the share sweep and B2 with the adaptive
/// mass.
pub const ARM_TEAM_RUNS: usize = 3 + B6_SHARE_SWEEP.len();

/// Three arms carrying one plate (B6): the shipped file, its horizontal variant and the share sweep,
/// every claim of the B6 kind appended to the table; and B2's arm leader adapting the object mass.
pub fn arm_team(claims: &mut Vec<Row>, tick: &(dyn Fn() + Sync)) -> Result<Section> {
    use crate::arms::{judge_team, run_team_arms, TeamArmScenario};
    let judged = |sc: &TeamArmScenario| -> Result<Vec<Claim>> {
        let m = run_team_arms(sc, crate::LinkKind::InProc, |_, _| Ok(()))?;
        tick();
        Ok(judge_team(sc, &m).iter().map(|c| c.to_claim()).collect())
    };
    let (text, origin) = read("manipulator/b6-three-arms-planar.toml")?;
    let b6 = crate::dispatch::parse_as::<TeamArmScenario>(&text, &origin)?;
    claims.extend(rows(&b6.name, "B6", judged(&b6)?));
    let (h_text, h_origin) = read("manipulator/b6-three-arms-horizontal.toml")?;
    let horizontal = crate::dispatch::parse_as::<TeamArmScenario>(&h_text, &h_origin)?;
    claims.extend(rows(&horizontal.name, "B6", judged(&horizontal)?));
    let sweep: Vec<(String, TeamArmScenario)> = B6_SHARE_SWEEP
        .iter()
        .map(|c| {
            Ok((
                format!("c = {c:?}"),
                crate::dispatch::parse_as::<TeamArmScenario>(&b6_with_shares(&text, *c), &origin)?,
            ))
        })
        .collect::<Result<_>>()?;
    let cells: Vec<(String, Vec<Claim>)> =
        sweep.par_iter().map(|(label, sc)| Ok((label.clone(), judged(sc)?))).collect::<Result<_>>()?;
    for (label, cs) in cells {
        // The grasp bounds belong to the shipped point (the leader's grasp moment grows with c_l).
        let kept = cs.into_iter().filter(|c| !c.text.starts_with("grasp forces")).collect::<Vec<_>>();
        claims.extend(rows(&b6.name, &format!("share sweep, {label}"), kept));
    }
    let (m_text, m_origin) = read("manipulator/b2-unknown-mass-vertical.toml")?;
    let mass = super::gallery::run_arm(&crate::dispatch::parse_as::<crate::arms::PlanarScenario>(&m_text, &m_origin)?)?;
    tick();
    let mass_claims = mass.claims.into_iter();
    claims.extend(rows(&mass.name, "B2, adaptive mass", mass_claims.collect()));
    Ok(section(
        "Beyond the thesis: three arms carrying one plate (B6), and B2 with an unknown mass",
        "B2's robot three times over: one leader and two followers, no messages, one plate on B2's path \
         (docs/n-followers.md §7: κ = (n + r)/(1 + r c_l) in every task coordinate, internal set points that \
         sum to zero over the grasps). In a vertical plane the realised shares of the load, measured from the \
         grasp wrenches, match c_i; in B2's horizontal plane the load is inertia only and its split is the \
         leader's, by (T.11). The sweep varies the shares; every claim is judged per point. Below them, B2 in a \
         vertical plane with both robots told 0.7 of the bar's mass: the arm leader adapts M̂_o by (A.2)–(A.4) in \
         R coordinates (docs/adaptive-mass.md §5); the followers cannot see the error.",
        Vec::new(),
    ))
}
