//! The thesis's own runs (A1–A9, B1 and its baseline, B2, B3), the claims each makes, and the
//! sections that regenerate the thesis's figures.

use super::gallery::{self, ArmRun, ManipRun, MobileRun};
use super::{manip, mobile, read, rows, section, Row, Section};
use crate::output::claim::Claim;
use anyhow::{anyhow, Result};
use rayon::prelude::*;

/// The runs behind the thesis's figures.
enum Job {
    Mobile(Box<MobileRun>),
    Manip(Box<ManipRun>),
    Arm(Box<ArmRun>),
}

pub(super) const MOBILE_FILES: [&str; 7] = [
    "mobile/a1-follower-manoeuvres.toml",
    "mobile/a2-open-loop-forward.toml",
    "mobile/a3-open-loop-backward.toml",
    "mobile/a4-closed-loop-forward-pos.toml",
    "mobile/a5-closed-loop-backward-pos.toml",
    "mobile/a6-closed-loop-forward-neg.toml",
    "mobile/a7-closed-loop-backward-neg.toml",
];
pub(super) const MOBILE_1KHZ: [&str; 2] =
    ["mobile/a1-follower-manoeuvres-1khz.toml", "mobile/a5-closed-loop-backward-pos-1khz.toml"];
pub(super) const TRACKING_FILES: [&str; 2] =
    ["mobile/a8-closed-loop-tracking.toml", "mobile/a9-closed-loop-tracking-backward.toml"];
pub(super) const MANIP_FILES: [&str; 2] =
    ["manipulator/b1-sinusoid-1d.toml", "manipulator/b1-sinusoid-1d-baseline.toml"];
pub(super) const PLANAR_FILE: &str = "manipulator/b2-planar-transport.toml";
pub(super) const SPATIAL_FILE: &str = "manipulator/b3-spatial-transport.toml";

/// Every thesis run, by its scenario's name in the thesis.
pub struct ThesisRuns {
    pub a1: MobileRun,
    pub a2: MobileRun,
    pub a3: MobileRun,
    pub a4: MobileRun,
    pub a5: MobileRun,
    pub a6: MobileRun,
    pub a7: MobileRun,
    pub a1k: MobileRun,
    pub a5k: MobileRun,
    pub a8: MobileRun,
    pub a9: MobileRun,
    pub b1: ManipRun,
    pub b1_base: ManipRun,
    pub b2: ArmRun,
    pub b3: ArmRun,
}

/// Runs every thesis scenario, in parallel; `tick` is called after each run.
pub fn run_all(tick: &(dyn Fn() + Sync)) -> Result<ThesisRuns> {
    let mut names: Vec<&str> =
        MOBILE_FILES.iter().chain(&MOBILE_1KHZ).chain(&TRACKING_FILES).chain(&MANIP_FILES).copied().collect();
    names.extend([PLANAR_FILE, SPATIAL_FILE]);
    let jobs: Vec<Job> = names
        .par_iter()
        .map(|&rel| {
            let job = if rel.starts_with("mobile/") {
                Job::Mobile(Box::new(mobile(rel)?))
            } else if rel == PLANAR_FILE {
                let (t, o) = read(rel)?;
                Job::Arm(Box::new(gallery::run_arm(&crate::dispatch::parse_as::<crate::arms::PlanarScenario>(
                    &t, &o,
                )?)?))
            } else if rel == SPATIAL_FILE {
                let (t, o) = read(rel)?;
                Job::Arm(Box::new(gallery::run_arm(&crate::dispatch::parse_as::<crate::arms::SpatialScenario>(
                    &t, &o,
                )?)?))
            } else {
                Job::Manip(Box::new(manip(rel)?))
            };
            tick();
            Ok(job)
        })
        .collect::<Result<Vec<Job>>>()?;
    let mut mob = Vec::new();
    let mut man = Vec::new();
    let mut arm = Vec::new();
    for j in jobs {
        match j {
            Job::Mobile(m) => mob.push(*m),
            Job::Manip(m) => man.push(*m),
            Job::Arm(a) => arm.push(*a),
        }
    }
    let [a1, a2, a3, a4, a5, a6, a7, a1k, a5k, a8, a9] =
        <[MobileRun; 11]>::try_from(mob).map_err(|_| anyhow!("runs lost"))?;
    let [b1, b1_base] = <[ManipRun; 2]>::try_from(man).map_err(|_| anyhow!("runs lost"))?;
    let [b2, b3] = <[ArmRun; 2]>::try_from(arm).map_err(|_| anyhow!("runs lost"))?;

    Ok(ThesisRuns { a1, a2, a3, a4, a5, a6, a7, a1k, a5k, a8, a9, b1, b1_base, b2, b3 })
}

/// The thesis's claims, appended to `claims`, and the sections of its figures.
pub fn sections(runs: &ThesisRuns, claims: &mut Vec<Row>) -> Vec<Section> {
    let ThesisRuns { a1, a2, a3, a4, a5, a6, a7, a1k, a5k, a8, a9, b1, b1_base, b2, b3 } = runs;
    for (r, figs) in [
        (&a1, "2.6, 2.7, 2.8"),
        (&a2, "2.11, 2.12"),
        (&a3, "2.13, 2.14"),
        (&a4, "2.16, 2.17"),
        (&a5, "2.20, 2.21"),
        (&a6, "2.22"),
        (&a7, "2.23"),
        (&a1k, "—"),
        (&a5k, "frames"),
        (&a8, "tracking"),
        (&a9, "tracking"),
    ] {
        claims.extend(rows(&r.sc.name, figs, crate::mobile::claims::all(&r.sc, &r.metrics)));
    }
    let backward_fixed = a3.metrics.max_abs_phi_l_rad > std::f64::consts::FRAC_PI_2
        && a5.metrics.max_abs_phi_l_rad < std::f64::consts::FRAC_PI_2;
    claims.extend(rows(
        "A3 vs A5",
        "2.21",
        vec![Claim {
            text: "backward, the closed loop keeps φ_l inside (−π/2, π/2) where the open loop leaves it".into(),
            holds: backward_fixed,
            measured: format!(
                "max |φ_l|: open {:.3}, closed {:.3} rad",
                a3.metrics.max_abs_phi_l_rad, a5.metrics.max_abs_phi_l_rad
            ),
        }],
    ));
    claims.extend(rows(&b1.sc.name, "3.3", crate::one_d::pair::claims::manip(&b1.sc, &b1.metrics)));
    let ratio = b1_base.metrics.tail_max_abs_e_est_m / b1.metrics.tail_max_abs_e_est_m.max(1e-12);
    claims.extend(rows(
        "B1 vs baseline",
        "3.4, 3.5",
        vec![Claim {
            text: "the linear baseline keeps an estimation error at least 10× the PPC estimator's".into(),
            holds: ratio >= 10.0,
            measured: format!(
                "last quarter: baseline {:.4} m, PPC {:.5} m ({ratio:.0}×)",
                b1_base.metrics.tail_max_abs_e_est_m, b1.metrics.tail_max_abs_e_est_m
            ),
        }],
    ));
    for a in [&b2, &b3] {
        for c in &a.claims {
            claims.push(Row {
                scenario: a.name.clone(),
                claim: c.text.clone(),
                figure: "frames".into(),
                measured: c.measured.clone(),
                holds: c.holds,
            });
        }
    }

    vec![
        section(
            "Scenario A, the follower (§2.2.3)",
            &format!(
                "{}: the scripted leader makes two 90° turns; the follower runs (2.25)–(2.26) with the thesis's \
                 gains k_f = k_τ = 0.1 at {} Hz.",
                a1.sc.name, a1.sc.sim.control_rate_hz
            ),
            vec![
                gallery::force_error(a1, "2.6"),
                gallery::torque_error(a1, "2.7"),
                gallery::paths(
                    a1,
                    "2.8",
                    "The follower's behaviour: the robots' paths, the bar drawn every few seconds. Meeting the force and \
                     torque goals keeps the contact and aligns the follower with the object.",
                ),
                gallery::inputs(a1, "2.9"),
            ],
        ),
        section(
            "Scenario A, the open-loop leader (§2.3.2)",
            "The leader drives to the origin with (2.55) and never measures φ_l.",
            vec![
                gallery::leader_state(a2, "2.10"),
                gallery::paths(a2, "2.11", "Open-loop forward motion. The leader converges to the origin with zero heading."),
                gallery::phi_l(a2, "2.12", "φ_l may not converge to zero, but it stays bounded: the leader turns gently."),
                gallery::paths(a3, "2.13", "Open-loop backward motion. The leader reaches the origin, but the object's heading is reversed."),
                gallery::phi_l(a3, "2.14", "φ_l is unbounded: it leaves (−π/2, π/2), the jack-knife."),
            ],
        ),
        section(
            "Scenario A, the closed-loop leader (§2.3.5)",
            "The leader measures φ_l and runs Astolfi's law on the chained form (2.59) of the car-like formation.",
            vec![
                gallery::paths(a4, "2.16", "Forward motion for positive initial θ."),
                gallery::state(a4, "2.17"),
                gallery::chained_state(a4, "2.18"),
                gallery::sigma_state(a4, "2.19"),
                gallery::paths(a5, "2.20", "Backward motion for positive initial θ."),
                gallery::phi_l_compare(a3, a5, "2.21"),
                gallery::paths(a6, "2.22", "Forward motion for negative initial θ."),
                gallery::paths(a7, "2.23", "Backward motion for negative initial θ."),
            ],
        ),
        Section {
            title: "The formation, to scale".into(),
            prose: format!(
                "{} (the firmware-realistic 1 kHz set): the leader (blue) reverses to the origin, pushing the bar and \
                 the follower (red) ahead of it. Then {} and {} from above: both arms (joint origins, base squares \
                 0.5 m) and the object between the grasps.",
                a5k.sc.name, b2.name, b3.name
            ),
            figures: gallery::mobile_frames(a5k, 6)
                .into_iter()
                .chain(gallery::arm_frames(b2, 4))
                .chain(gallery::arm_frames(b3, 4))
                .collect(),
            strip: true,
        },
        section(
            "Scenario B, one coordinate (§3.3)",
            "B1: a sinusoidal leader trajectory, equal load shares, D = 1, K = 10. The follower estimates the \
             leader's desired trajectory from its own sensors, with the prescribed-performance estimator (3.18) or \
             the linear baseline.",
            vec![
                gallery::manip_errors(b1, "3.3", "Variation: the prescribed-performance estimator (3.18)–(3.19)."),
                gallery::manip_errors(b1_base, "3.4", "Original: the linear baseline estimator."),
                gallery::manip_superimposed(b1, b1_base, "3.5"),
            ],
        ),
    ]
}
