//! The units and meanings of the one-coordinate runs' `trace.csv` columns (B1 and the N-robot
//! team, each of which names its trace kind with them), for `trace.columns.json`.

use crate::output::columns::{col, numbered, Column, STATUS};

/// The unit and meaning of a one-coordinate column but `t` (the team's per-follower columns numbered).
pub fn column(name: &str) -> Option<Column> {
    let (base, k) = numbered(name);
    let follower = k.map_or("the follower".to_string(), |k| format!("follower {k}"));
    match base {
        "p_o" => col("m", "object position (true)"),
        "v_o" => col("m/s", "object velocity (true)"),
        "p_dl" => col("m", "the leader's desired path p_dl, generated on board"),
        "p_df" => col("m", format!("{follower}'s estimate p_df of the leader's path")),
        "e_track" => col("m", "tracking error p_o − p_dl"),
        "e_est" => col("m", format!("estimation error p_dl − p_df of {follower}")),
        "rho" => col("m", format!("estimator funnel width ρ(t) of {follower}; NaN without the PPC estimator")),
        "m_hat" => col("kg", "the leader's object-mass estimate M̂_o"),
        "F_l" => col("N", "force the leader's sensor measures at its grasp"),
        "F_f" => col("N", format!("force {follower}'s sensor measures at its grasp")),
        "U_l" => col("N", "the leader's commanded force"),
        "U_f" => col("N", format!("{follower}'s commanded force")),
        "status_l" => col("bits", format!("the leader's {STATUS}")),
        "status_f" => col("bits", format!("{follower}'s {STATUS}")),
        _ => None,
    }
}
