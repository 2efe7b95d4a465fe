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

/// A kind of trace: its name in `trace.columns.json` (the family's one name, as its files declare
/// it) and the unit and meaning of each column it writes. Each scenario family defines its own.
#[derive(Clone, Copy)]
pub struct TraceKind {
    pub name: &'static str,
    /// The unit and meaning of a column other than `t`; `None` for a name the kind never writes.
    pub columns: fn(&str) -> Option<Column>,
}

impl PartialEq for TraceKind {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl std::fmt::Debug for TraceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TraceKind({})", self.name)
    }
}

impl TraceKind {
    /// The name in `trace.columns.json`.
    pub fn name(self) -> &'static str {
        self.name
    }
}

/// A column's unit (SI; `1` for a ratio, `bits` for a status word) and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub unit: &'static str,
    pub meaning: String,
}

pub fn col(unit: &'static str, meaning: impl Into<String>) -> Option<Column> {
    Some(Column { unit, meaning: meaning.into() })
}

/// What a status word holds, for its columns' meaning.
pub const STATUS: &str = "status word mode << 16 | flags (see status_word)";

/// The unit and meaning of column `name` of a `kind` trace; `None` for a name that kind never writes.
pub fn column(kind: TraceKind, name: &str) -> Option<Column> {
    if name == "t" {
        return col("s", "simulated time of the sample, tick / control rate");
    }
    (kind.columns)(name)
}

/// `name` split into its base and, for the team's per-follower columns, the follower's number.
pub fn numbered(name: &str) -> (&str, Option<&str>) {
    let base = name.trim_end_matches(|c: char| c.is_ascii_digit());
    if base.len() < name.len() {
        (base, Some(&name[base.len()..]))
    } else {
        (name, None)
    }
}

/// The modes and flag bits of a status word, for `trace.columns.json`.
fn status_word() -> serde_json::Value {
    use tacit_controllers::{flags, Mode};
    // Every bit, `OVERRUN` (bit 12, set by the timer-driven images only) included: a `free-run`
    // trace carries it, and a reader must be able to name it.
    let bits = flags::ALL.iter();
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
    fn json_cells_print_the_csv_digits_and_null_for_nan() {
        let mut out = Vec::new();
        for c in [Cell::F64(0.1), Cell::F32(0.1), Cell::Word(65538), Cell::F64(f64::NAN)] {
            c.json(&mut out);
            out.push(b' ');
        }
        assert_eq!(String::from_utf8(out).unwrap(), "0.1 0.1 65538 null ");
    }
}
