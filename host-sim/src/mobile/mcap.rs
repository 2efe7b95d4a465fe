//! Scenario A's `trace.mcap`: the trace's column channels and the Foxglove views of the two robots and the bar.

use crate::mobile::scenario::Scenario;
use crate::mobile::sim::Record;
use crate::output::mcap::foxglove as fx;
use crate::output::mcap::{nanos, yaw, McapLog, FOLLOWER, LEADER, OBJECT};
use anyhow::Result;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::json;
use std::path::{Path, PathBuf};

/// A `/funnels/bounds` message.
#[derive(serde::Serialize)]
struct Bounds {
    t: f64,
    #[serde(rename = "F_lower")]
    f_lower: f64,
    #[serde(rename = "F_upper")]
    f_upper: f64,
    #[serde(rename = "T_lower")]
    t_lower: f64,
    #[serde(rename = "T_upper")]
    t_upper: f64,
}

/// `trace.mcap` of a Scenario A run: the column channels, `/tf` (world → leader, follower, bar),
/// `/leader/pose`, `/follower/pose`, `/scene` (the two robots and the bar) and `/funnels/bounds`
/// (the force and torque bounds the funnels allow).
pub struct MobileMcap {
    log: McapLog,
    tf: u16,
    poses: [u16; 2],
    scene: u16,
    bounds: u16,
    force_desired: f64,
}

impl MobileMcap {
    /// Creates `dir/trace.mcap` for a run of `sc`.
    pub fn create(dir: &Path, files: &mut Vec<PathBuf>, sc: &Scenario) -> Result<MobileMcap> {
        let header: Vec<String> = crate::mobile::trace::TRACE_COLUMNS.iter().map(|s| s.to_string()).collect();
        let mut log = McapLog::create(dir, files, crate::mobile::trace::TRACE, &header)?;
        let tf = log.channel("/tf", &fx::frame_transforms_schema())?;
        let poses = [
            log.channel("/leader/pose", &fx::pose_in_frame_schema())?,
            log.channel("/follower/pose", &fx::pose_in_frame_schema())?,
        ];
        let scene = log.channel("/scene", &fx::scene_update_schema())?;
        let n = |d: &str| json!({"type": ["number", "null"], "description": d});
        let bounds = log.channel(
            "/funnels/bounds",
            &json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "title": "tacit.mobile.FunnelBounds",
                "description": "What the funnels allow at each row: F_d < F < F_d + ρ_f and |T| < ρ_τ",
                "type": "object",
                "properties": {
                    "t": n("simulated time (s)"),
                    "F_lower": n("F_d, the force's lower bound (N)"),
                    "F_upper": n("F_d + ρ_f, the force's upper bound (N)"),
                    "T_lower": n("−ρ_τ, the torque's lower bound (N·m)"),
                    "T_upper": n("ρ_τ, the torque's upper bound (N·m)"),
                },
                "required": ["t", "F_lower", "F_upper", "T_lower", "T_upper"],
            }),
        )?;
        Ok(MobileMcap { log, tf, poses, scene, bounds, force_desired: sc.follower.force_desired_n as f64 })
    }

    /// Writes one sampled tick.
    pub fn write(&mut self, r: &Record) -> Result<()> {
        let ns = nanos(r.t);
        self.log.row_with(ns, |out| crate::mobile::trace::trace_cells(r, out))?;
        let s = &r.state;
        let d = &r.derived;
        let wrap = crate::mobile::plant::wrap;
        let pl = Vector3::new(s.x_l, s.y_l, 0.0);
        let pf = Vector3::new(s.x_f, s.y_f, 0.0);
        let (ql, qf) = (yaw(wrap(s.theta_l)), yaw(wrap(s.theta_f)));
        let mid = (pl + pf) / 2.0;
        let qb = yaw(d.theta);
        let tf = fx::FrameTransforms {
            transforms: vec![
                fx::transform(ns, "world", "leader", &pl, &ql),
                fx::transform(ns, "world", "follower", &pf, &qf),
                fx::transform(ns, "world", "bar", &mid, &qb),
            ],
        };
        self.log.json(self.tf, ns, &tf)?;
        self.log.json(self.poses[0], ns, &fx::pose_in_frame(ns, "world", &pl, &ql))?;
        self.log.json(self.poses[1], ns, &fx::pose_in_frame(ns, "world", &pf, &qf))?;
        let lift = Vector3::new(0.0, 0.0, 0.1);
        let robot = |id: &'static str, p: &Vector3<f64>, q: &UnitQuaternion<f64>, c: [f64; 4]| {
            let top = p + Vector3::new(0.0, 0.0, 0.2);
            fx::entity(
                ns,
                id,
                vec![fx::cube(&(p + lift), q, [0.3, 0.2, 0.2], c)],
                vec![fx::arrow(&top, q, 0.4, c)],
                vec![],
                vec![],
            )
        };
        let bar = fx::entity(
            ns,
            "bar",
            vec![fx::cube(&(mid + Vector3::new(0.0, 0.0, 0.25)), &qb, [d.length, 0.04, 0.04], OBJECT)],
            vec![],
            vec![],
            vec![],
        );
        let scene = fx::scene(vec![robot("leader", &pl, &ql, LEADER), robot("follower", &pf, &qf, FOLLOWER), bar]);
        self.log.json(self.scene, ns, &scene)?;
        // serde_json writes a non-finite f64 as null, as the schema allows.
        let bounds = Bounds {
            t: r.t,
            f_lower: self.force_desired,
            f_upper: self.force_desired + r.rho_f,
            t_lower: -r.rho_tau,
            t_upper: r.rho_tau,
        };
        self.log.json(self.bounds, ns, &bounds)
    }

    /// Completes the file.
    pub fn finish(self) -> Result<()> {
        self.log.finish()
    }
}
