//! Scenario A as an animation: both unicycles, the bar, their paths and the follower's two funnels.

use crate::mobile::scenario::Scenario;
use crate::mobile::sim::Record;
use crate::output::animation::{Body, Frame, FunnelPlot, Item, Scene, FOLLOWER, LEADER};

/// A Scenario A record as a frame: both unicycles, the bar between them, their paths, and the
/// follower's two funnels.
pub fn mobile_frame(r: &Record, force_desired_n: f64) -> Frame {
    let s = &r.state;
    Frame {
        t: r.t,
        poses: vec![[s.x_l, s.y_l, s.theta_l], [s.x_f, s.y_f, s.theta_f]],
        lines: vec![vec![[s.x_f, s.y_f], [s.x_l, s.y_l]]],
        trails: vec![[s.x_l, s.y_l], [s.x_f, s.y_f]],
        signals: vec![[r.derived.force - force_desired_n, r.rho_f], [r.derived.torque, r.rho_tau]],
    }
}

/// The Scenario A scene of `frames` (from [`mobile_frame`]).
pub fn mobile_scene(sc: &Scenario, frames: Vec<Frame>, frame_dt_s: f64) -> Scene {
    Scene {
        name: sc.name.clone(),
        description: sc.description.clone(),
        body: Body::Triangle(0.35),
        robots: vec![Item::new("leader", LEADER), Item::new("follower", FOLLOWER)],
        lines: vec![Item::new("bar", "#222222")],
        trails: vec![Item::new("leader's path", LEADER), Item::new("follower's path", FOLLOWER)],
        plots: vec![
            FunnelPlot {
                title: "F − F_d (N) in (0, ρ_f)".into(),
                log_title: "F − F_d under ρ_f (N, log scale)".into(),
                one_sided: true,
            },
            FunnelPlot {
                title: "T (N·m) in ±ρ_τ".into(),
                log_title: "|T| under ρ_τ (N·m, log scale)".into(),
                one_sided: false,
            },
        ],
        obstacles: Vec::new(),
        frames,
        frame_dt_s,
    }
}
