//! The columns of `trace.csv`: one row's values as [`Cell`]s (written to the CSV and to
//! `trace.mcap` alike), and each column's unit and meaning, written beside the trace as
//! `trace.columns.json`.

use anyhow::{Context, Result};
use std::path::Path;

/// One value of a trace row, kept in the type it was computed in: the CSV and the MCAP's JSON
/// print it with the same shortest round-trip digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell {
    F64(f64),
    F32(f32),
    /// A status word, `mode << 16 | flags`.
    Word(u32),
}

impl Cell {
    /// The CSV text: shortest round-trip digits, `NaN`/`inf` for non-finite values.
    pub fn csv<'a>(&self, b: &'a mut ryu::Buffer, i: &'a mut itoa::Buffer) -> &'a str {
        match *self {
            Cell::F64(v) => b.format(v),
            Cell::F32(v) => b.format(v),
            Cell::Word(v) => i.format(v),
        }
    }

    /// Appends the JSON text: the CSV's digits, `null` for a non-finite value (JSON has no NaN).
    pub fn json(&self, out: &mut Vec<u8>) {
        let finite = match *self {
            Cell::F64(v) => v.is_finite(),
            Cell::F32(v) => v.is_finite(),
            Cell::Word(_) => true,
        };
        if finite {
            let (mut b, mut i) = (ryu::Buffer::new(), itoa::Buffer::new());
            out.extend_from_slice(self.csv(&mut b, &mut i).as_bytes());
        } else {
            out.extend_from_slice(b"null");
        }
    }
}

/// Writes one row of cells as a CSV record.
pub fn write_row<W: std::io::Write>(w: &mut csv::Writer<W>, row: &[Cell]) -> csv::Result<()> {
    let (mut b, mut i) = (ryu::Buffer::new(), itoa::Buffer::new());
    for c in row {
        w.write_field(c.csv(&mut b, &mut i))?;
    }
    w.write_record(None::<&[u8]>)
}

/// The scenario kinds, each with its own `trace.csv` columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceKind {
    /// Scenario A: two unicycles and the bar.
    Mobile,
    /// B1: two robots, one coordinate.
    Manip1d,
    /// B4/B5: N robots, one coordinate.
    Team,
    /// B2: planar task rows (x, y, rz).
    ArmsPlanar,
    /// B3: spatial task rows (x, y, z, rx, ry, rz).
    ArmsSpatial,
    /// B6: three planar arms, the followers' columns numbered (p_df1_x, F_f2_rz, status_f1).
    ArmsTeam,
}

impl TraceKind {
    /// The name in `trace.columns.json`.
    pub fn name(self) -> &'static str {
        match self {
            TraceKind::Mobile => "mobile",
            TraceKind::Manip1d => "manipulator-1d",
            TraceKind::Team => "manipulator-team",
            TraceKind::ArmsPlanar => "manipulator-planar",
            TraceKind::ArmsSpatial => "manipulator-spatial",
            TraceKind::ArmsTeam => "manipulator-planar-team",
        }
    }
}

/// A column's unit (SI; `1` for a ratio, `bits` for a status word) and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub unit: &'static str,
    pub meaning: String,
}

fn col(unit: &'static str, meaning: impl Into<String>) -> Option<Column> {
    Some(Column { unit, meaning: meaning.into() })
}

/// What a status word holds, for its columns' meaning.
const STATUS: &str = "status word mode << 16 | flags (see status_word)";

/// The unit and meaning of column `name` of a `kind` trace; `None` for a name that kind never writes.
pub fn column(kind: TraceKind, name: &str) -> Option<Column> {
    if name == "t" {
        return col("s", "simulated time of the sample, tick / control rate");
    }
    match kind {
        TraceKind::Mobile => mobile(name),
        TraceKind::Manip1d | TraceKind::Team => one_d(name),
        TraceKind::ArmsPlanar | TraceKind::ArmsSpatial => arms(kind, name),
        TraceKind::ArmsTeam => arms_team(name),
    }
}

fn mobile(name: &str) -> Option<Column> {
    let robot = |r: &str| if r == "l" { "leader" } else { "follower" };
    match name {
        "x_l" | "x_f" | "y_l" | "y_f" => col("m", format!("{}'s {} position, world", robot(&name[2..]), &name[..1])),
        "theta_l" | "theta_f" => {
            col("rad", format!("{}'s heading θ_{}, wrapped to (−π, π]", robot(&name[6..]), &name[6..]))
        }
        "theta" => col("rad", "bar heading θ = atan2(y_l − y_f, x_l − x_f)"),
        "L" => col("m", "inter-robot distance L (bar length under compression)"),
        "phi_l" => col("rad", "φ_l = θ_l − θ, the leader's angle to the bar"),
        "phi_f" => col("rad", "φ_f = θ − θ_f, the follower's angle to the bar"),
        "F" => col("N", "compression force F at the contact (true)"),
        "T" => col("N·m", "torque T at the contact (true)"),
        "u_l" | "u_f" => col("m/s", format!("{}'s forward speed command u", robot(&name[2..]))),
        "r_l" | "r_f" => col("rad/s", format!("{}'s turn rate command r", robot(&name[2..]))),
        "xi_f" => col("1", "ξ_f = 2(F − F_d − ρ_f/2)/ρ_f, the force error in its funnel, inside (−1, 1)"),
        "xi_tau" => col("1", "ξ_τ = T/ρ_τ, the torque error in its funnel, inside (−1, 1)"),
        "rho_f" => col("N", "force funnel width ρ_f(t): F_d < F < F_d + ρ_f"),
        "rho_tau" => col("N·m", "torque funnel half-width ρ_τ(t): |T| < ρ_τ"),
        "status_l" | "status_f" => col("bits", format!("{}'s {STATUS}", robot(&name[7..]))),
        _ => None,
    }
}

/// `name` split into its base and, for the team's per-follower columns, the follower's number.
fn numbered(name: &str) -> (&str, Option<&str>) {
    let base = name.trim_end_matches(|c: char| c.is_ascii_digit());
    if base.len() < name.len() {
        (base, Some(&name[base.len()..]))
    } else {
        (name, None)
    }
}

fn one_d(name: &str) -> Option<Column> {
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

fn arms(kind: TraceKind, name: &str) -> Option<Column> {
    match name {
        "status_l" => return col("bits", format!("the leader's {STATUS}")),
        "status_f" => return col("bits", format!("the follower's {STATUS}")),
        "m_hat" => {
            return col("kg", "the leader's object-mass estimate M̂_o (its configured mass when it does not adapt)")
        }
        _ => {}
    }
    let axes: &[&str] =
        if kind == TraceKind::ArmsPlanar { &["x", "y", "rz"] } else { &["x", "y", "z", "rx", "ry", "rz"] };
    let (base, axis) = name.rsplit_once('_')?;
    if !axes.contains(&axis) {
        return None;
    }
    let rot = axis.starts_with('r');
    let what = if rot {
        if kind == TraceKind::ArmsPlanar {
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
    let c = arms(TraceKind::ArmsPlanar, &format!("{b}_{axis}"))?;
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

/// The modes and flag bits of a status word, for `trace.columns.json`.
fn status_word() -> serde_json::Value {
    use tacit_controllers::{flags, Mode};
    // `OVERRUN` (bit 12, set by timer-driven images only) has never been listed here: left out so
    // that the sidecar stays byte-identical.
    let bits = flags::ALL.iter().filter(|(_, b)| *b != flags::OVERRUN);
    serde_json::json!({
        "layout": "mode << 16 | flags",
        "modes": Mode::ALL.iter().map(|m| ((*m as u8).to_string(), serde_json::Value::from(m.name())))
            .collect::<serde_json::Map<_, _>>(),
        "flags": bits.map(|(n, b)| (b.trailing_zeros().to_string(), serde_json::Value::from(*n)))
            .collect::<serde_json::Map<_, _>>(),
    })
}

/// The sidecar of a `kind` trace with `header`: each column's name, unit and meaning, in header order.
pub fn sidecar(kind: TraceKind, header: &[String]) -> Result<serde_json::Value> {
    let cols = header
        .iter()
        .map(|n| {
            let c = column(kind, n)
                .with_context(|| format!("trace column {n:?} of a {} trace has no unit", kind.name()))?;
            Ok(serde_json::json!({"name": n, "unit": c.unit, "meaning": c.meaning}))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(serde_json::json!({
        "kind": kind.name(),
        "note": "non-finite values are written NaN (trace.csv) and null (trace.mcap)",
        "columns": cols,
        "status_word": status_word(),
    }))
}

/// Writes `dir/trace.columns.json` for a `kind` trace with `header`; returns its path.
pub fn write_sidecar(dir: &Path, kind: TraceKind, header: &[String]) -> Result<std::path::PathBuf> {
    let p = dir.join("trace.columns.json");
    std::fs::write(&p, serde_json::to_string_pretty(&sidecar(kind, header)?)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_are_the_si_units_of_what_the_columns_hold() {
        let unit = |k, n| column(k, n).unwrap().unit;
        assert_eq!(unit(TraceKind::Mobile, "F"), "N");
        assert_eq!(unit(TraceKind::Mobile, "T"), "N·m");
        assert_eq!(unit(TraceKind::Mobile, "r_f"), "rad/s");
        assert_eq!(unit(TraceKind::Mobile, "xi_f"), "1");
        assert_eq!(unit(TraceKind::ArmsPlanar, "p_o_rz"), "rad");
        assert_eq!(unit(TraceKind::ArmsSpatial, "F_l_rx"), "N·m");
        assert_eq!(unit(TraceKind::ArmsSpatial, "v_o_z"), "m/s");
        assert_eq!(unit(TraceKind::Team, "rho3"), "m");
        assert_eq!(unit(TraceKind::Team, "status_f2"), "bits");
        assert_eq!(unit(TraceKind::Team, "m_hat"), "kg");
    }

    #[test]
    fn a_name_a_kind_never_writes_has_no_entry() {
        assert!(column(TraceKind::Mobile, "p_o").is_none());
        assert!(column(TraceKind::ArmsPlanar, "p_o_z").is_none());
        assert!(column(TraceKind::Manip1d, "x_l").is_none());
        assert!(sidecar(TraceKind::Mobile, &["t".into(), "bogus".into()]).is_err());
    }

    #[test]
    fn json_cells_print_the_csv_digits_and_null_for_nan() {
        let mut out = Vec::new();
        for c in [Cell::F64(0.1), Cell::F32(0.1), Cell::Word(65538), Cell::F64(f64::NAN)] {
            c.json(&mut out);
            out.push(b' ');
        }
        assert_eq!(String::from_utf8(out).unwrap(), "0.1 0.1 65538 null ");
    }
}
