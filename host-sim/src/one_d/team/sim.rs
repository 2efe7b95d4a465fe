//! The N-robot lockstep runner: the N-body closed chain, the clock, and one link per robot.

use super::scenario::FOLLOWER_NAMES;
use super::*;

/// One tick of an N-robot run: the object at the sample, and each robot's wrist force and command,
/// leader first.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TeamRecord {
    pub tick: u64,
    pub t: f64,
    pub p_o: f64,
    pub v_o: f64,
    /// Acceleration held over the period that starts at this sample.
    pub a_o: f64,
    /// Grasp forces at the sample (under the previous command), as the wrists measured them.
    pub forces: Vec<f64>,
    pub commands: Vec<ManipCommand>,
    /// ρ(t) of the followers' estimator (the same on every follower, as `validate` requires), `None`
    /// for the baseline: computed once per tick for the metrics, the trace and the plots.
    pub rho: Option<f64>,
}

impl TeamRecord {
    /// The leader's desired position.
    pub fn p_dl(&self) -> f64 {
        self.commands[0].desired_m as f64
    }
    /// Follower `k`'s estimate p_df,k (k from 0).
    pub fn p_df(&self, k: usize) -> f64 {
        self.commands[k + 1].desired_m as f64
    }
}

/// The N-body closed chain, the clock and the N links.
pub struct TeamSim {
    sc: TeamScenario,
    leader: Box<dyn RobotLink<ManipLeader>>,
    followers: Vec<Box<dyn RobotLink<ManipFollower>>>,
    /// (Σ M_i) + M_o, summed leader first.
    total_mass: f64,
    p: f64,
    v: f64,
    /// What the wrists read at the next sample.
    forces: Vec<f64>,
    u: Vec<f64>,
    tick: u64,
    record: TeamRecord,
    fault_counts: Vec<Counts>,
}

impl TeamSim {
    pub fn new(sc: &TeamScenario, link: LinkKind) -> Result<Self, LinkError> {
        Self::open(sc, link, &crate::link::qemu::QemuOptions::default())
    }

    /// Against the `manip-leader` and `manip-follower` firmware images in QEMU, one per robot.
    pub fn new_qemu(sc: &TeamScenario, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Self::open(sc, LinkKind::Qemu, opts)
    }

    /// On `link`; `qemu` says how to start the images and is read only for [`LinkKind::Qemu`].
    pub fn open(sc: &TeamScenario, link: LinkKind, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        if link == LinkKind::Qemu {
            crate::link::qemu::image_path(opts, "manip-leader")?;
            crate::link::qemu::image_path(opts, "manip-follower")?;
        }
        if link == LinkKind::Serial {
            opts.serial.check_followers(sc.followers.len())?;
        }
        let counts: Vec<Counts> = (0..sc.robots()).map(|_| Counts::default()).collect();
        let (f, rate) = (sc.faults.as_ref(), sc.sim.control_rate_hz);
        let l = crate::link::make_link(link, ManipLeader::new(), "leader", "manip-leader", f, rate, opts, &counts[0])?;
        let mut fl = Vec::with_capacity(sc.followers.len());
        for k in 0..sc.followers.len() {
            // Faults (two-robot scenarios only) reach the first follower.
            let fk = if k == 0 { f } else { None };
            let name = FOLLOWER_NAMES[k.min(MAX_FOLLOWERS - 1)];
            // Followers share the `manip-follower` image; each gets its own log.
            let mut o = opts.clone();
            if k > 0 {
                o.log_name = Some(format!("manip-follower-{}", k + 1));
            }
            fl.push(crate::link::make_link(
                link,
                ManipFollower::new(),
                name,
                "manip-follower",
                fk,
                rate,
                &o,
                &counts[k + 1],
            )?);
        }
        let mut sim = Self::with_links(sc, l, fl)?;
        sim.fault_counts = counts;
        Ok(sim)
    }

    /// What the faults did so far, leader first.
    pub fn fault_counts(&self) -> Vec<FaultCounts> {
        self.fault_counts.iter().map(|c| *c.borrow()).collect()
    }

    pub fn with_links(
        sc: &TeamScenario,
        mut leader: Box<dyn RobotLink<ManipLeader>>,
        mut followers: Vec<Box<dyn RobotLink<ManipFollower>>>,
    ) -> Result<Self, LinkError> {
        if followers.len() != sc.followers.len() {
            return Err(LinkError::Unsupported {
                robot: "follower",
                detail: format!("{} follower links for {} followers", followers.len(), sc.followers.len()),
            });
        }
        let rate = sc.sim.control_rate_hz as f32;
        let hold = sc.sim.hold_ticks;
        leader.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: sc.leader })?;
        for (link, p) in followers.iter_mut().zip(&sc.followers) {
            link.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: *p })?;
        }
        let m = &sc.plant.robot_mass_kg;
        let total_mass = m[1..].iter().fold(m[0], |acc, x| acc + x) + sc.plant.object_mass_kg;
        let n = sc.robots();
        Ok(TeamSim {
            sc: sc.clone(),
            leader,
            followers,
            total_mass,
            p: sc.initial.object_position_m,
            v: sc.initial.object_velocity_mps,
            // Before the first command nothing pushes: the grasps carry only what gravity asks of a
            // passive chain, which is no force between bodies falling together.
            forces: vec![0.0; n],
            u: vec![0.0; n],
            tick: 0,
            record: TeamRecord {
                forces: vec![0.0; n],
                commands: vec![ManipCommand::default(); n],
                ..Default::default()
            },
            fault_counts: Vec::new(),
        })
    }

    pub fn scenario(&self) -> &TeamScenario {
        &self.sc
    }

    pub fn steps(&self) -> u64 {
        self.sc.steps()
    }

    /// The last record (`None` before the first step).
    pub fn last_record(&self) -> Option<&TeamRecord> {
        (self.tick > 0).then_some(&self.record)
    }

    /// Solves the rigid closed chain for the common acceleration and the grasp forces, given the
    /// robots' task-space forces `u` (leader first): (Σ M_i + M_o) a = Σ U_i − (Σ M_i + M_o) g, and
    /// from (3.5) F_i = M_i (a + g) − U_i (the object's (3.8) then holds: M_o(a + g) = −Σ F_i).
    /// Writes the forces into `forces` and returns a.
    pub fn constrained_into(&self, u: &[f64], forces: &mut [f64]) -> f64 {
        let p = &self.sc.plant;
        let a = u[1..].iter().fold(u[0], |acc, x| acc + x) / self.total_mass - p.gravity_mps2;
        for ((f, m), ui) in forces.iter_mut().zip(&p.robot_mass_kg).zip(u) {
            *f = m * (a + p.gravity_mps2) - ui;
        }
        a
    }

    /// One tick; `None` at the end.
    pub fn step(&mut self) -> Result<Option<&TeamRecord>, LinkError> {
        if self.tick >= self.steps() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        let offsets = &self.sc.plant.grasp_offset_m;
        let sensors = |i: usize| tacit_controllers::manip::one_d::ManipSensors {
            position_m: (self.p + offsets[i]) as f32,
            velocity_mps: self.v as f32,
            force_n: self.forces[i] as f32,
        };
        self.leader.send(&sensors(0))?;
        for (k, f) in self.followers.iter_mut().enumerate() {
            f.send(&sensors(k + 1))?;
        }
        let r = &mut self.record;
        r.commands[0] = self.leader.receive()?;
        for (k, f) in self.followers.iter_mut().enumerate() {
            r.commands[k + 1] = f.receive()?;
        }
        for (u, c) in self.u.iter_mut().zip(&r.commands) {
            *u = c.force_n as f64;
        }
        r.tick = self.tick;
        r.t = t;
        r.rho = self.sc.rho(0, t);
        r.p_o = self.p;
        r.v_o = self.v;
        r.forces.copy_from_slice(&self.forces);
        let mut next = std::mem::take(&mut self.forces);
        let a = self.constrained_into(&self.u, &mut next);
        self.forces = next;
        self.record.a_o = a;
        // Zero-order hold: a is constant over the period, so the substeps integrate it exactly.
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        for _ in 0..self.sc.sim.substeps {
            self.p += self.v * h + 0.5 * a * h * h;
            self.v += a * h;
        }
        self.tick += 1;
        Ok(Some(&self.record))
    }
}
