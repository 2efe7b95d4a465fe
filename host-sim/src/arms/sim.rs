//! The B2/B3 lockstep runner: the closed-chain plant, each robot's own sensor frame, its link.

use super::*;

/// One tick of a B2/B3 run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmRecord<const R: usize, const N: usize> {
    pub tick: u64,
    pub t: f64,
    /// Object pose and twist (task rows) at the sample.
    pub pose: SVector<f64, R>,
    pub twist: SVector<f64, R>,
    /// The object's acceleration at the start of the period, under the new command.
    pub accel: SVector<f64, R>,
    /// Grasp wrenches at the sample (under the previous command), as the wrists measured them.
    pub wrench: [SVector<f64, R>; 2],
    /// Where the grasp segment is, in world x-y (for clearance).
    pub grasp_xy: [[f64; 2]; 2],
    /// The largest grasp constraint error at the sample.
    pub grasp_error: f64,
    pub cmd_l: ArmCommand<R, N>,
    pub cmd_f: ArmCommand<R, N>,
    pub rho: Option<SVector<f64, R>>,
    /// Each robot's joints at the sample (for drawing the robots: `trace.mcap`).
    pub q: [SVector<f64, N>; 2],
}

impl<const R: usize, const N: usize> ArmRecord<R, N> {
    pub fn p_dl(&self) -> SVector<f64, R> {
        self.cmd_l.desired.map(|v| v as f64)
    }
    pub fn p_df(&self) -> SVector<f64, R> {
        self.cmd_f.desired.map(|v| v as f64)
    }
}

type LeaderLink<const R: usize, const N: usize> = Box<dyn RobotLink<TransportLeader<R, N>>>;
type FollowerLink<const R: usize, const N: usize> = Box<dyn RobotLink<TransportFollower<R, N>>>;

/// The closed-chain plant, the clock and the two links.
pub struct ArmSim<const R: usize, const N: usize> {
    sc: ArmScenario<R, N>,
    leader: LeaderLink<R, N>,
    follower: FollowerLink<R, N>,
    state: ChainState<N>,
    wrench: [SVector<f64, R>; 2],
    /// The plant's factorisation at `state` (it does not depend on the torques), from the solve that
    /// read the wrists: the next tick's first solve reuses it; and its integrator's stages' work spaces.
    periods: crate::arms::closed_chain::Periods<R, N>,
    tick: u64,
    record: Option<ArmRecord<R, N>>,
    diverged_at: Option<f64>,
    /// What the `[faults]` did, leader then follower.
    fault_counts: [crate::link::faults::Counts; 2],
}

/// The firmware image names for a shape.
pub fn image_names<const R: usize>() -> (&'static str, &'static str) {
    if R == 3 {
        ("arm-leader", "arm-follower")
    } else {
        ("arm6-leader", "arm6-follower")
    }
}

impl<const R: usize, const N: usize> ArmSim<R, N> {
    pub fn new(sc: &ArmScenario<R, N>, link: LinkKind) -> Result<Self, LinkError> {
        Self::open(sc, link, &crate::link::qemu::QemuOptions::default())
    }

    /// Against the arm firmware images in QEMU.
    pub fn new_qemu(sc: &ArmScenario<R, N>, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Self::open(sc, LinkKind::Qemu, opts)
    }

    /// On `link`; `qemu` says how to start the images and is read only for [`LinkKind::Qemu`].
    pub fn open(
        sc: &ArmScenario<R, N>,
        link: LinkKind,
        opts: &crate::link::qemu::QemuOptions,
    ) -> Result<Self, LinkError> {
        let (li, fi) = image_names::<R>();
        if link == LinkKind::Qemu {
            crate::link::qemu::image_path(opts, li)?;
            crate::link::qemu::image_path(opts, fi)?;
        }
        if link == LinkKind::Serial {
            opts.serial.check_followers(1)?;
        }
        let counts = [crate::link::faults::Counts::default(), crate::link::faults::Counts::default()];
        let (f, rate) = (sc.faults.as_ref(), sc.sim.control_rate_hz);
        let l = crate::link::make_link(link, TransportLeader::new(), "leader", li, f, rate, opts, &counts[0])?;
        let fl = crate::link::make_link(link, TransportFollower::new(), "follower", fi, f, rate, opts, &counts[1])?;
        let mut sim = Self::with_links(sc, l, fl)?;
        sim.fault_counts = counts;
        Ok(sim)
    }

    /// What the faults did so far, leader then follower.
    pub fn fault_counts(&self) -> [crate::link::faults::FaultCounts; 2] {
        [*self.fault_counts[0].borrow(), *self.fault_counts[1].borrow()]
    }

    pub fn with_links(
        sc: &ArmScenario<R, N>,
        mut leader: LeaderLink<R, N>,
        mut follower: FollowerLink<R, N>,
    ) -> Result<Self, LinkError> {
        let rate = sc.sim.control_rate_hz as f32;
        leader.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: sc.sim.hold_ticks,
            params: sc.leader.clone(),
        })?;
        follower.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: sc.sim.hold_ticks,
            params: sc.follower.clone(),
        })?;
        // The run starts with the object held at rest: before t = 0 each robot held its share of the
        // object's weight and its internal wrench (3.12) against gravity, τ_i = G_i − J_iᵀ F_d,i,
        // and that is what the wrists read at the first sample.
        let periods = crate::arms::closed_chain::Periods::new(&sc.plant, &sc.initial);
        let wrench = periods
            .at_sample(&sc.plant, &sc.initial, &holding_torques(sc))
            .map(|s| s.wrench)
            .unwrap_or([SVector::zeros(); 2]);
        Ok(ArmSim {
            sc: sc.clone(),
            leader,
            follower,
            state: sc.initial,
            wrench,
            periods,
            tick: 0,
            record: None,
            diverged_at: None,
            fault_counts: Default::default(),
        })
    }

    pub fn steps(&self) -> u64 {
        self.sc.steps()
    }

    pub fn state(&self) -> &ChainState<N> {
        &self.state
    }

    /// Robot `i`'s sensor frame: its own joints and its own wrist, nothing else.
    pub fn sample(state: &ChainState<N>, wrench: &[SVector<f64, R>; 2], i: usize) -> ArmSensors<R, N> {
        ArmSensors {
            q: state.q[i].map(|v| v as f32),
            qd: state.qd[i].map(|v| v as f32),
            wrench: wrench[i].map(|v| v as f32),
        }
    }

    /// When the closed chain blew up (its constrained dynamics had no finite solution), if it did.
    pub fn diverged_at(&self) -> Option<f64> {
        self.diverged_at
    }

    /// One tick; `None` at the end, or after the plant diverged (see [`Self::diverged_at`]).
    pub fn step(&mut self) -> Result<Option<&ArmRecord<R, N>>, LinkError> {
        if self.tick >= self.steps() || self.diverged_at.is_some() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        self.leader.send(&Self::sample(&self.state, &self.wrench, 0))?;
        self.follower.send(&Self::sample(&self.state, &self.wrench, 1))?;
        let cl = self.leader.receive()?;
        let cf = self.follower.receive()?;
        let tau = [cl.torque.map(|v| v as f64), cf.torque.map(|v| v as f64)];
        let plant = &self.sc.plant;
        let start = self.periods.at_sample(plant, &self.state, &tau);
        let accel = start.map(|s| s.xdd).unwrap_or_else(|| SVector::repeat(f64::NAN));
        let lever = |i: usize| self.state.p + plant.lever(i, &self.state);
        let (g0, g1) = (lever(0), lever(1));
        let rec = ArmRecord {
            tick: self.tick,
            t,
            pose: plant.object_pose(&self.state),
            twist: plant.object_twist(&self.state),
            accel,
            wrench: self.wrench,
            grasp_xy: [[g0.x, g0.y], [g1.x, g1.y]],
            grasp_error: self.periods.grasp_error(plant, &self.state),
            cmd_l: cl,
            cmd_f: cf,
            rho: self.sc.rho(t),
            q: self.state.q,
        };
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        // The first substep reuses the solution at the sample, already solved for `accel`; the
        // period ends with what the wrists will read at the next sample: the wrench under the command
        // just held.
        let read = start.and_then(|d| self.periods.advance(plant, &self.state, &tau, (h, self.sc.sim.substeps), &d));
        match read {
            Some((s, d)) if s.q.iter().all(|q| q.iter().all(|v| v.abs() < 1e6)) => {
                self.state = s;
                self.wrench = d.wrench;
            }
            _ => self.diverged_at = Some(t),
        }
        self.tick += 1;
        Ok(Some(self.record.insert(rec)))
    }
}
