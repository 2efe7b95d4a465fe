//! B6's `trace.csv`: its columns, one row's cells, and the streaming writer.

use super::*;

/// The `trace.csv` header of a B6 run.
pub fn team_trace_columns() -> Vec<String> {
    let mut cols = vec!["t".to_string()];
    let mut group = |base: &str| {
        for s in suffixes::<3>() {
            cols.push(format!("{base}{s}"));
        }
    };
    for base in ["p_o", "v_o", "p_dl"] {
        group(base);
    }
    for j in 1..K {
        group(&format!("p_df{j}"));
    }
    group("e_track");
    for j in 1..K {
        group(&format!("e_est{j}"));
    }
    group("rho");
    group("F_l");
    for j in 1..K {
        group(&format!("F_f{j}"));
    }
    group("U_l");
    for j in 1..K {
        group(&format!("U_f{j}"));
    }
    cols.push("status_l".into());
    for j in 1..K {
        cols.push(format!("status_f{j}"));
    }
    cols
}

/// One B6 `trace.csv` row, in [`team_trace_columns`] order, into `out` (cleared first).
pub fn team_trace_cells(r: &TeamArmRecord, out: &mut Vec<Cell>) {
    let pdl = r.p_dl();
    let mut groups = vec![r.pose, r.twist, pdl];
    groups.extend((0..K - 1).map(|j| r.p_df(j)));
    groups.push(r.pose - pdl);
    groups.extend((0..K - 1).map(|j| pdl - r.p_df(j)));
    groups.push(r.rho.unwrap_or_else(|| SVector::repeat(f64::NAN)));
    groups.extend(r.wrench.iter().copied());
    groups.extend(r.cmd.iter().map(|c| c.task_force.map(|v| v as f64)));
    out.clear();
    out.push(Cell::F64(r.t));
    for g in groups {
        out.extend(g.iter().map(|v| Cell::F64(*v)));
    }
    out.extend(r.cmd.iter().map(|c| Cell::Word(c.status().word())));
}

/// Streams a B6 `trace.csv`.
pub struct TeamArmTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: std::io::Write> TeamArmTrace<W> {
    pub fn new(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        let cols = team_trace_columns();
        w.write_record(&cols)?;
        Ok(TeamArmTrace { w, row: Vec::with_capacity(cols.len()) })
    }

    pub fn write(&mut self, r: &TeamArmRecord) -> csv::Result<()> {
        team_trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
