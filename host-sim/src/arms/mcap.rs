//! B2/B3's `trace.mcap`: the trace's column channels and the Foxglove views of the object, each base and each arm.

use crate::arms::{ArmRecord, ArmScenario};
use crate::output::mcap::foxglove as fx;
use crate::output::mcap::{nanos, yaw, McapLog, FOLLOWER, LEADER, OBJECT};
use anyhow::Result;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

/// `trace.mcap` of a B2/B3 run: the column channels, `/tf` (world → object, each robot's base and
/// hand), `/object/pose`, `/{leader,follower}/{base,hand}` poses and `/scene` (the object, each
/// robot's base and its arm as a line through its joints).
pub struct ArmMcap<const R: usize, const N: usize> {
    log: McapLog,
    chains: [tacit_controllers::manip::chain::Chain<f64, N>; 2],
    tf: u16,
    object: u16,
    poses: [[u16; 2]; 2],
    scene: u16,
    /// The object's length between its grasps, plus a margin, for its cube.
    length: f64,
}

fn rotation(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_matrix(m)
}

impl<const R: usize, const N: usize> ArmMcap<R, N> {
    /// Creates `dir/trace.mcap` for a run of `sc`.
    pub fn create(dir: &Path, files: &mut Vec<PathBuf>, sc: &ArmScenario<R, N>) -> Result<Self> {
        let kind = crate::arms::columns::trace_kind::<R>();
        let mut log = McapLog::create(dir, files, kind, &crate::arms::trace_columns::<R>())?;
        let tf = log.channel("/tf", &fx::frame_transforms_schema())?;
        let object = log.channel("/object/pose", &fx::pose_in_frame_schema())?;
        let mut poses = [[0; 2]; 2];
        for (i, robot) in ["leader", "follower"].iter().enumerate() {
            for (j, part) in ["base", "hand"].iter().enumerate() {
                poses[i][j] = log.channel(&format!("/{robot}/{part}"), &fx::pose_in_frame_schema())?;
            }
        }
        let scene = log.channel("/scene", &fx::scene_update_schema())?;
        let robots = &sc.plant.robots;
        let length = (robots[0].grasp - robots[1].grasp).norm() + 0.2;
        Ok(ArmMcap { log, chains: [robots[0].chain, robots[1].chain], tf, object, poses, scene, length })
    }

    /// Writes one sampled tick.
    pub fn write(&mut self, r: &ArmRecord<R, N>) -> Result<()> {
        let ns = nanos(r.t);
        self.log.row_with(ns, |out| crate::arms::trace_cells(r, out))?;
        let full = crate::arms::closed_chain::expand::<R>(&r.pose);
        let po = Vector3::new(full[0], full[1], full[2]);
        let qo = UnitQuaternion::from_scaled_axis(Vector3::new(full[3], full[4], full[5]));
        let mut transforms = vec![fx::transform(ns, "world", "object", &po, &qo)];
        self.log.json(self.object, ns, &fx::pose_in_frame(ns, "world", &po, &qo))?;
        let mut entities = vec![fx::entity(
            ns,
            "object",
            vec![fx::cube(&po, &qo, [self.length, 0.05, 0.05], OBJECT)],
            vec![],
            vec![],
            vec![],
        )];
        let robots = [
            ("leader", ["leader_base", "leader_hand"], LEADER),
            ("follower", ["follower_base", "follower_hand"], FOLLOWER),
        ];
        for (i, (robot, [base, hand], c)) in robots.into_iter().enumerate() {
            let frames = self.chains[i].frames(&r.q[i]);
            let at = |k: usize| {
                let f = &frames[k.min(N - 1)];
                (Vector3::new(f[(0, 3)], f[(1, 3)], f[(2, 3)]), rotation(&f.fixed_view::<3, 3>(0, 0).into_owned()))
            };
            // The base is the frame after the base's yaw joint (the first three joints: x, y, yaw).
            let (pb, qb) = at(2);
            let (ph, qh) = at(N - 1);
            transforms.push(fx::transform(ns, "world", base, &pb, &qb));
            transforms.push(fx::transform(ns, "world", hand, &ph, &qh));
            self.log.json(self.poses[i][0], ns, &fx::pose_in_frame(ns, "world", &pb, &qb))?;
            self.log.json(self.poses[i][1], ns, &fx::pose_in_frame(ns, "world", &ph, &qh))?;
            let joints: Vec<Vector3<f64>> = (2..N).map(|k| at(k).0).collect();
            let heading = frames[2].fixed_view::<3, 1>(0, 0);
            let base_yaw = yaw(heading[1].atan2(heading[0]));
            entities.push(fx::entity(
                ns,
                robot,
                vec![fx::cube(&(pb - Vector3::new(0.0, 0.0, 0.1)), &base_yaw, [0.5, 0.4, 0.2], c)],
                vec![],
                vec![fx::line_strip(&joints, 0.04, c)],
                vec![fx::sphere(&ph, 0.08, c)],
            ));
        }
        self.log.json(self.tf, ns, &fx::FrameTransforms { transforms })?;
        self.log.json(self.scene, ns, &fx::scene(entities))
    }

    /// Completes the file.
    pub fn finish(self) -> Result<()> {
        self.log.finish()
    }
}
