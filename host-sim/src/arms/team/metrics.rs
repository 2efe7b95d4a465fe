//! B6's metrics, and the run that measures them tick by tick.

use super::*;

/// One follower's numbers.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamFollowerMetrics {
    /// Samples where some |e_j| ≥ ρ_j, e = κ(p_o − p_df).
    pub funnel_violations: u64,
    pub max_abs_xi: f64,
    /// Over the last quarter: max |p_dl − p_df| per coordinate.
    pub tail_max_abs_e_est: Vec<f64>,
}

/// Metrics of a B6 run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamArmMetrics {
    pub steps: u64,
    pub tail_samples: u64,
    pub kappa: f64,
    /// w_l = 1/κ, the leader's weight in the object's motion (T.4).
    pub leader_weight: f64,
    pub followers: Vec<TeamFollowerMetrics>,
    /// Per coordinate, over the whole run and over the last quarter.
    pub max_abs_e_track: Vec<f64>,
    pub tail_max_abs_e_track: Vec<f64>,
    /// (1 − w_l) ρ_∞ per coordinate (T.8), if the estimator is PPC.
    pub tracking_bound: Option<Vec<f64>>,
    /// The most the two followers' estimates differ (m, rad).
    pub max_follower_disagreement: f64,
    pub max_grasp_force_n: f64,
    pub max_grasp_moment_nm: f64,
    pub max_grasp_constraint_error: f64,
    /// The set load shares c_i and the realised ones ĉ_i = Σ⟨W_i − W_int,i, L⟩ / Σ|L|² (T.9), leader first.
    pub load_shares: Vec<f64>,
    pub realised_load_shares: Vec<f64>,
    /// max_i |ĉ_i − c_i|.
    pub max_load_share_error: f64,
    /// Per robot: max over the run of |W_i − c_i L − W_int,i| (T.10), N and N·m.
    pub max_internal_wrench_error_n: Vec<f64>,
    /// The same over the last quarter.
    pub tail_max_internal_wrench_error_n: Vec<f64>,
    /// The largest |W_int,i|, the set points' size at the object, for scale.
    pub internal_wrench_set_point_n: f64,
    /// The largest |L| over the run, for scale.
    pub max_load_n: f64,
    pub diverged_at_s: Option<f64>,
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
}

/// Runs a B6 scenario to the end, handing each record and the state it was sampled at to `sink`.
pub fn run_team_arms(
    sc: &TeamArmScenario,
    link: LinkKind,
    mut sink: impl FnMut(&TeamArmRecord, &ChainState<6, K>) -> anyhow::Result<()>,
) -> anyhow::Result<TeamArmMetrics> {
    let mut sim = TeamArmSim::new(sc, link)?;
    let steps = sc.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let shares = sc.shares();
    let nf = sc.followers.len();
    let mut m = TeamArmMetrics {
        kappa,
        leader_weight: 1.0 / kappa,
        followers: vec![TeamFollowerMetrics { tail_max_abs_e_est: vec![0.0; 3], ..Default::default() }; nf],
        max_abs_e_track: vec![0.0; 3],
        tail_max_abs_e_track: vec![0.0; 3],
        tracking_bound: sc.tracking_bound().map(|b| b.as_slice().to_vec()),
        load_shares: shares.to_vec(),
        max_internal_wrench_error_n: vec![0.0; K],
        tail_max_internal_wrench_error_n: vec![0.0; K],
        ..Default::default()
    };
    let mut share_num = [0.0f64; K];
    let mut share_den = 0.0f64;
    loop {
        let state = *sim.state();
        let Some(r) = sim.step()? else { break };
        m.steps += 1;
        sink(&r, &state)?;
        let pdl = r.p_dl();
        let e_track = r.pose - pdl;
        let tail = r.tick >= tail_from;
        if tail {
            m.tail_samples += 1;
        }
        for k in 0..3 {
            m.max_abs_e_track[k] = m.max_abs_e_track[k].max(e_track[k].abs());
            if tail {
                m.tail_max_abs_e_track[k] = m.tail_max_abs_e_track[k].max(e_track[k].abs());
            }
        }
        for (j, f) in m.followers.iter_mut().enumerate() {
            if let Some(rho) = r.rho {
                let xi = (r.pose - r.p_df(j)).component_div(&rho) * kappa;
                let worst = xi.abs().max();
                f.max_abs_xi = f.max_abs_xi.max(worst);
                if worst >= 1.0 {
                    f.funnel_violations += 1;
                }
            }
            if tail {
                let e = pdl - r.p_df(j);
                for k in 0..3 {
                    f.tail_max_abs_e_est[k] = f.tail_max_abs_e_est[k].max(e[k].abs());
                }
            }
        }
        for j in 1..nf {
            m.max_follower_disagreement = m.max_follower_disagreement.max((r.p_df(j) - r.p_df(0)).abs().max());
        }
        for w in &r.wrench {
            m.max_grasp_force_n = m.max_grasp_force_n.max(w.rows(0, 2).norm());
            m.max_grasp_moment_nm = m.max_grasp_moment_nm.max(w[2].abs());
        }
        m.max_grasp_constraint_error = m.max_grasp_constraint_error.max(r.grasp_error);
        if r.cmd.iter().any(|c| c.status().mode == Mode::Fault) {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        // The wrenches at this sample were measured at `state` under the last command, with the
        // object accelerating at `accel_read`: Σ W_i = L exactly (3.8).
        let load = sc.object_load(&state, &r.accel_read);
        let (w, w_int) = sc.object_wrenches(&state, &r.wrench);
        m.max_load_n = m.max_load_n.max(load.norm());
        share_den += load.norm_squared();
        for i in 0..K {
            m.internal_wrench_set_point_n = m.internal_wrench_set_point_n.max(w_int[i].norm());
            share_num[i] += (w[i] - w_int[i]).dot(&load);
            let err = (w[i] - load * shares[i] - w_int[i]).norm();
            m.max_internal_wrench_error_n[i] = m.max_internal_wrench_error_n[i].max(err);
            if tail {
                m.tail_max_internal_wrench_error_n[i] = m.tail_max_internal_wrench_error_n[i].max(err);
            }
        }
    }
    m.realised_load_shares = share_num.iter().map(|n| if share_den > 0.0 { n / share_den } else { f64::NAN }).collect();
    m.max_load_share_error = m.realised_load_shares.iter().zip(&shares).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    m.diverged_at_s = sim.diverged_at();
    Ok(m)
}
