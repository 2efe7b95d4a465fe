//! What Scenario A's figures are drawn from: about 4,000 evenly spaced samples of a run, plus the last.

use crate::mobile::metrics::TrackingReference;
use crate::mobile::sim::Record;
use crate::output::plot::PlotPoint;

/// Keeps about `target` evenly spaced samples of a run, plus the last.
#[derive(Debug)]
pub struct PlotData {
    every: u64,
    f_d: f64,
    reference: Option<TrackingReference>,
    pub points: Vec<PlotPoint>,
}

impl PlotData {
    pub fn new(steps: u64, target: u64, f_d: f64) -> Self {
        PlotData {
            every: (steps / target.max(1)).max(1),
            f_d,
            reference: None,
            points: Vec::with_capacity(target as usize + 2),
        }
    }

    /// Also samples this tracking reference, drawn with the trajectories.
    pub fn with_reference(mut self, reference: Option<TrackingReference>) -> Self {
        self.reference = reference;
        self
    }

    pub fn add(&mut self, r: &Record, last: bool) {
        if r.tick % self.every == 0 || last {
            self.points.push(PlotPoint {
                t: r.t,
                x_l: r.state.x_l,
                y_l: r.state.y_l,
                x_f: r.state.x_f,
                y_f: r.state.y_f,
                phi_l: r.derived.phi_l,
                e_f: r.derived.force - self.f_d,
                rho_f: r.rho_f,
                torque: r.derived.torque,
                rho_tau: r.rho_tau,
                u_l: r.leader.u_mps as f64,
                r_l: r.leader.r_radps as f64,
                u_f: r.follower.u_mps as f64,
                r_f: r.follower.r_radps as f64,
                reference: self.reference.map(|rf| {
                    let (x, y, _) = rf.at(r.tick);
                    (x, y)
                }),
            });
        }
    }
}
