//! The units and meanings of B2's, B3's and B6's `trace.csv` columns, for `trace.columns.json`.

use crate::output::columns::{col, numbered, Column, TraceKind, STATUS};

/// B2's trace kind (planar task rows x, y, rz).
pub const PLANAR_TRACE: TraceKind = TraceKind { name: super::PLANAR_KIND, columns: |n| arm(true, n) };
/// B3's trace kind (spatial task rows x, y, z, rx, ry, rz).
pub const SPATIAL_TRACE: TraceKind = TraceKind { name: super::SPATIAL_KIND, columns: |n| arm(false, n) };
/// B6's trace kind: three planar arms, the followers' columns numbered (p_df1_x, F_f2_rz, status_f1).
pub const TEAM_TRACE: TraceKind = TraceKind { name: super::TEAM_KIND, columns: arms_team };

/// The trace kind of a two-arm run with `R` task coordinates.
pub const fn trace_kind<const R: usize>() -> TraceKind {
    if R == 3 {
        PLANAR_TRACE
    } else {
        SPATIAL_TRACE
    }
}

/// The unit and meaning of a B2 (`planar`) or B3 column but `t`.
fn arm(planar: bool, name: &str) -> Option<Column> {
    match name {
        "status_l" => return col("bits", format!("the leader's {STATUS}")),
        "status_f" => return col("bits", format!("the follower's {STATUS}")),
        "m_hat" => {
            return col("kg", "the leader's object-mass estimate M̂_o (its configured mass when it does not adapt)")
        }
        _ => {}
    }
    let axes: &[&str] = if planar { &["x", "y", "rz"] } else { &["x", "y", "z", "rx", "ry", "rz"] };
    let (base, axis) = name.rsplit_once('_')?;
    if !axes.contains(&axis) {
        return None;
    }
    let rot = axis.starts_with('r');
    let what = if rot {
        if planar {
            "yaw".to_string()
        } else {
            format!("rotation-vector {} component", &axis[1..])
        }
    } else {
        axis.to_string()
    };
    let (lin, ang) = match base {
        "p_o" | "p_dl" | "p_df" | "e_track" | "e_est" | "rho" => ("m", "rad"),
        "v_o" => ("m/s", "rad/s"),
        "F_l" | "F_f" | "U_l" | "U_f" => ("N", "N·m"),
        _ => return None,
    };
    let meaning = match base {
        "p_o" => "object pose (true)",
        "v_o" => "object twist (true)",
        "p_dl" => "the leader's desired path p_dl, generated on board",
        "p_df" => "the follower's estimate p_df of the leader's path",
        "e_track" => "tracking error p_o − p_dl",
        "e_est" => "estimation error p_dl − p_df",
        "rho" => "estimator funnel width ρ(t); NaN without the PPC estimator",
        "F_l" => "wrench the leader's wrist measures (world axes)",
        "F_f" => "wrench the follower's wrist measures (world axes)",
        "U_l" => "the leader's commanded task-space wrench",
        _ => "the follower's commanded task-space wrench",
    };
    col(if rot { ang } else { lin }, format!("{meaning}, {what}"))
}

/// B6's columns: B2's, with each follower's numbered (p_df1_x is follower 1's estimate, x).
fn arms_team(name: &str) -> Option<Column> {
    if let Some(k) = name.strip_prefix("status_f") {
        return (!k.is_empty() && k.chars().all(|c| c.is_ascii_digit()))
            .then(|| Column { unit: "bits", meaning: format!("follower {k}'s {STATUS}") });
    }
    if name == "status_l" {
        return col("bits", format!("the leader's {STATUS}"));
    }
    let (base, axis) = name.rsplit_once('_')?;
    let (b, k) = numbered(base);
    let c = arm(true, &format!("{b}_{axis}"))?;
    match k {
        // Only the followers' columns are numbered.
        Some(k) if matches!(b, "p_df" | "e_est" | "F_f" | "U_f") => {
            Some(Column { unit: c.unit, meaning: c.meaning.replace("the follower", &format!("follower {k}")) })
        }
        Some(_) => None,
        None if matches!(b, "p_df" | "e_est" | "F_f" | "U_f") => None,
        None => Some(c),
    }
}
