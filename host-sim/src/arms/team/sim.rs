//! B6's lockstep runner: one tick's record, and the closed chain of three with the clock and the
//! three links.

use super::*;

/// One tick of a B6 run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeamArmRecord {
    pub tick: u64,
    pub t: f64,
    pub pose: SVector<f64, 3>,
    pub twist: SVector<f64, 3>,
    /// Grasp wrenches at the sample (under the previous command), as the wrists measured them.
    pub wrench: [SVector<f64, 3>; K],
    /// The object's acceleration under the previous command at the sample: the one the wrenches
    /// were measured with (Σ_i W_i = M_o ẍ + b_o exactly).
    pub accel_read: SVector<f64, 3>,
    pub grasp_error: f64,
    /// Leader, then the followers.
    pub cmd: [ArmCommand<3, 6>; K],
    pub rho: Option<SVector<f64, 3>>,
}

impl TeamArmRecord {
    pub fn p_dl(&self) -> SVector<f64, 3> {
        self.cmd[0].desired.map(|v| v as f64)
    }
    /// Follower k's (0-based) estimate.
    pub fn p_df(&self, k: usize) -> SVector<f64, 3> {
        self.cmd[k + 1].desired.map(|v| v as f64)
    }
}

/// The closed chain of three, the clock and the three links.
pub struct TeamArmSim {
    sc: TeamArmScenario,
    leader: Box<dyn RobotLink<TransportLeader<3, 6>>>,
    followers: Vec<Box<dyn RobotLink<TransportFollower<3, 6>>>>,
    state: ChainState<6, K>,
    wrench: [SVector<f64, 3>; K],
    accel_read: SVector<f64, 3>,
    periods: crate::arms::closed_chain::Periods<3, 6, K>,
    tick: u64,
    diverged_at: Option<f64>,
}

/// The joint torques that hold the initial state at rest with each grasp at its set point:
/// τ_i = G_i − J_iᵀ F_set,i (world axes; the load is zero at rest without gravity along the plane).
pub fn team_holding_torques(sc: &TeamArmScenario) -> [SVector<f64, 6>; K] {
    let s = &sc.initial;
    let c = s.rot[(0, 0)];
    let sn = s.rot[(1, 0)];
    let rot = Matrix3::new(c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0);
    let load = sc.object_load(s, &SVector::zeros());
    std::array::from_fn(|i| {
        let ch = &sc.plant.robots[i].chain;
        let j = crate::arms::closed_chain::task_jacobian::<3, 6>(&ch.jacobian(&s.q[i]));
        let joi = crate::arms::closed_chain::object_jacobian::<3>(&sc.plant.lever(i, s));
        let share = sc.arm(i).impedance.load_share as f64;
        let f_d = rot * sc.arm(i).impedance.internal_wrench.map(|v| v as f64)
            - joi.try_inverse().unwrap_or_else(SMatrix::zeros).transpose() * (load * share);
        ch.gravity_torque(&s.q[i]) - j.transpose() * f_d
    })
}

impl TeamArmSim {
    /// On `link` (in-process or bytes; B6 has no firmware image).
    pub fn new(sc: &TeamArmScenario, link: LinkKind) -> Result<Self, LinkError> {
        if matches!(link, LinkKind::Qemu | LinkKind::Serial) {
            return Err(LinkError::Unsupported {
                robot: "leader",
                detail: "B6 (three arms) has no firmware image run: use --link inproc or --link bytes".into(),
            });
        }
        let opts = crate::link::qemu::QemuOptions::default();
        let rate = sc.sim.control_rate_hz;
        let counts = crate::link::faults::Counts::default();
        let mut leader =
            crate::link::make_link(link, TransportLeader::new(), "leader", "arm-leader", None, rate, &opts, &counts)?;
        let hold = sc.sim.hold_ticks;
        leader.configure(&Configure { control_rate_hz: rate as f32, hold_ticks: hold, params: sc.leader.clone() })?;
        let mut followers = Vec::new();
        for p in &sc.followers {
            let mut f = crate::link::make_link(
                link,
                TransportFollower::new(),
                "follower",
                "arm-follower",
                None,
                rate,
                &opts,
                &counts,
            )?;
            f.configure(&Configure { control_rate_hz: rate as f32, hold_ticks: hold, params: p.clone() })?;
            followers.push(f);
        }
        let periods = crate::arms::closed_chain::Periods::new(&sc.plant, &sc.initial);
        let read = periods.at_sample(&sc.plant, &sc.initial, &team_holding_torques(sc));
        let (wrench, accel_read) = read.map_or(([SVector::zeros(); K], SVector::zeros()), |s| (s.wrench, s.xdd));
        Ok(TeamArmSim {
            sc: sc.clone(),
            leader,
            followers,
            state: sc.initial,
            wrench,
            accel_read,
            periods,
            tick: 0,
            diverged_at: None,
        })
    }

    pub fn state(&self) -> &ChainState<6, K> {
        &self.state
    }

    pub fn diverged_at(&self) -> Option<f64> {
        self.diverged_at
    }

    fn sample(&self, i: usize) -> ArmSensors<3, 6> {
        ArmSensors {
            q: self.state.q[i].map(|v| v as f32),
            qd: self.state.qd[i].map(|v| v as f32),
            wrench: self.wrench[i].map(|v| v as f32),
        }
    }

    /// One tick; `None` at the end or after the plant diverged.
    pub fn step(&mut self) -> Result<Option<TeamArmRecord>, LinkError> {
        if self.tick >= self.sc.steps() || self.diverged_at.is_some() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        self.leader.send(&self.sample(0))?;
        for k in 0..self.followers.len() {
            let s = self.sample(k + 1);
            self.followers[k].send(&s)?;
        }
        let mut cmd = [self.leader.receive()?; K];
        for (k, f) in self.followers.iter_mut().enumerate() {
            cmd[k + 1] = f.receive()?;
        }
        let tau: [SVector<f64, 6>; K] = std::array::from_fn(|i| cmd[i].torque.map(|v| v as f64));
        let plant = &self.sc.plant;
        let grasp_error = self.periods.grasp_error(plant, &self.state);
        let rec = TeamArmRecord {
            tick: self.tick,
            t,
            pose: plant.object_pose(&self.state),
            twist: plant.object_twist(&self.state),
            wrench: self.wrench,
            accel_read: self.accel_read,
            grasp_error,
            cmd,
            rho: self.sc.rho(t),
        };
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        let start = self.periods.at_sample(plant, &self.state, &tau);
        let read = start.and_then(|d| self.periods.advance(plant, &self.state, &tau, (h, self.sc.sim.substeps), &d));
        match read {
            Some((s, d)) if s.q.iter().all(|q| q.iter().all(|v| v.abs() < 1e6)) => {
                self.state = s;
                self.wrench = d.wrench;
                self.accel_read = d.xdd;
            }
            _ => self.diverged_at = Some(t),
        }
        self.tick += 1;
        Ok(Some(rec))
    }
}
