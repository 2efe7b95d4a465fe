//! Scenario A's `trace.csv`: its columns (their units and meanings, for `trace.columns.json`) and
//! the writer that streams one row per kept tick.

use crate::mobile::sim::Record;
use crate::output::columns::{col, Cell, Column, TraceKind, STATUS};
use std::io::Write;

/// Scenario A's trace kind.
pub const TRACE: TraceKind = TraceKind { name: crate::mobile::KIND, columns };

/// The exact `trace.csv` header.
pub const TRACE_COLUMNS: [&str; 23] = [
    "t", "x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f", "theta", "L", "phi_l", "phi_f", "F", "T", "u_l", "r_l",
    "u_f", "r_f", "xi_f", "xi_tau", "rho_f", "rho_tau", "status_l", "status_f",
];

/// One `trace.csv` row of `r`, in [`TRACE_COLUMNS`] order, into `out` (cleared first).
pub fn trace_cells(r: &Record, out: &mut Vec<Cell>) {
    let s = &r.state;
    let d = &r.derived;
    let wrap = crate::mobile::plant::wrap;
    out.clear();
    out.extend(
        [r.t, s.x_l, s.y_l, wrap(s.theta_l), s.x_f, s.y_f, wrap(s.theta_f), d.theta, d.length, d.phi_l, d.phi_f]
            .map(Cell::F64),
    );
    out.extend([d.force, d.torque].map(Cell::F64));
    out.extend([r.leader.u_mps, r.leader.r_radps, r.follower.u_mps, r.follower.r_radps].map(Cell::F32));
    out.extend([r.xi_f, r.xi_tau, r.rho_f, r.rho_tau].map(Cell::F64));
    out.extend([r.leader.status.word(), r.follower.status.word()].map(Cell::Word));
}

/// Streams `trace.csv`, one row per control tick.
pub struct TraceWriter<W: Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: Write> TraceWriter<W> {
    pub fn new(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        w.write_record(TRACE_COLUMNS)?;
        Ok(TraceWriter { w, row: Vec::with_capacity(TRACE_COLUMNS.len()) })
    }

    pub fn write(&mut self, r: &Record) -> csv::Result<()> {
        trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// The unit and meaning of each Scenario A column but `t`.
fn columns(name: &str) -> Option<Column> {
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
