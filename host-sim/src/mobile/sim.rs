//! The lockstep tick: the simulator owns the clock, as PX4 and ArduPilot SITL do.
//!
//! Each tick it (1) samples each robot's own sensors, (2) sends each controller its sensor frame,
//! (3) waits for each command, (4) holds the commands over the period (zero-order hold) while
//! integrating the plant in f64.

use crate::link::LinkKind;
use crate::link::{LinkError, RobotLink};
use crate::mobile::plant::{wrap, Contact, Derived, Inputs, Integrator, State};
use crate::mobile::scenario::Scenario;
use tacit_controllers::{Command, Configure, Follower, FollowerParams, FollowerSensors, Leader, LeaderSensors};

/// The leader's sensor model: its own pose and its own free-joint encoder. Nothing of the follower's.
pub fn leader_sensors(s: &State, d: &Derived) -> LeaderSensors {
    LeaderSensors { x_m: s.x_l as f32, y_m: s.y_l as f32, theta_rad: wrap(s.theta_l) as f32, phi_l_rad: d.phi_l as f32 }
}

/// The follower's sensor model: the contact's force and torque and its own odometry. Nothing of the
/// leader's: the frame type has no field for it.
pub fn follower_sensors(s: &State, d: &Derived) -> FollowerSensors {
    FollowerSensors {
        force_n: d.force as f32,
        torque_nm: d.torque as f32,
        odom_x_m: s.x_f as f32,
        odom_y_m: s.y_f as f32,
        odom_theta_rad: wrap(s.theta_f) as f32,
    }
}

/// The follower's funnels as the scenario defines them, evaluated in f64 by the simulator.
#[derive(Clone, Copy, Debug)]
pub struct Funnels {
    p: FollowerParams,
}

impl Funnels {
    pub fn new(p: &FollowerParams) -> Self {
        Funnels { p: *p }
    }

    /// (ρ_f, ρ_τ) at `t`.
    pub fn rho(&self, t: f64) -> (f64, f64) {
        let p = &self.p;
        let f = (p.rho_f0_n as f64 - p.rho_f_inf_n as f64) * (-(p.rho_f_decay_per_s as f64) * t).exp()
            + p.rho_f_inf_n as f64;
        let tau = (p.rho_tau0_nm as f64 - p.rho_tau_inf_nm as f64) * (-(p.rho_tau_decay_per_s as f64) * t).exp()
            + p.rho_tau_inf_nm as f64;
        (f, tau)
    }

    /// F_d.
    pub fn force_desired(&self) -> f64 {
        self.p.force_desired_n as f64
    }
}

/// One control tick, as sampled: the true state, what each robot commanded, and the funnels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    pub tick: u64,
    pub t: f64,
    pub state: State,
    pub derived: Derived,
    pub leader: Command,
    pub follower: Command,
    pub rho_f: f64,
    pub rho_tau: f64,
    /// ξ_f = 2(F − F_d − ρ_f/2)/ρ_f from the true force.
    pub xi_f: f64,
    /// ξ_τ = T/ρ_τ from the true torque.
    pub xi_tau: f64,
}

impl Record {
    /// 0 < F − F_d < ρ_f and |T| < ρ_τ (Theorem 2.1).
    pub fn in_funnels(&self, f_d: f64) -> bool {
        let e = self.derived.force - f_d;
        e > 0.0 && e < self.rho_f && self.derived.torque.abs() < self.rho_tau
    }
}

/// A running simulation of Scenario A.
pub struct Simulation {
    contact: Contact,
    integrator: Integrator,
    state: State,
    funnels: Funnels,
    leader: Box<dyn RobotLink<Leader>>,
    follower: Box<dyn RobotLink<Follower>>,
    tick: u64,
    steps: u64,
    rate_hz: f64,
    dt: f64,
    record: Option<Record>,
    fault_counts: [crate::link::faults::Counts; 2],
}

impl Simulation {
    /// A simulation of `sc` over the given link kind, both controllers configured.
    pub fn new(sc: &Scenario, link: LinkKind) -> Result<Simulation, LinkError> {
        Simulation::open(sc, link, &crate::link::qemu::QemuOptions::default())
    }

    /// A simulation of `sc` against the firmware images in QEMU, both configured over their UARTs.
    pub fn new_qemu(sc: &Scenario, opts: &crate::link::qemu::QemuOptions) -> Result<Simulation, LinkError> {
        Simulation::open(sc, LinkKind::Qemu, opts)
    }

    /// On `link`; `qemu` says how to start the images and is read only for [`LinkKind::Qemu`].
    pub fn open(sc: &Scenario, link: LinkKind, opts: &crate::link::qemu::QemuOptions) -> Result<Simulation, LinkError> {
        if link == LinkKind::Qemu {
            // Check both images before booting either, so a missing one fails fast.
            crate::link::qemu::image_path(opts, "leader")?;
            crate::link::qemu::image_path(opts, "follower")?;
        }
        if link == LinkKind::Serial {
            opts.serial.check_followers(1)?;
        }
        let counts = [crate::link::faults::Counts::default(), crate::link::faults::Counts::default()];
        let f = sc.faults.as_ref();
        let rate = sc.sim.control_rate_hz;
        let l = crate::link::make_link(link, Leader::new(), "leader", "leader", f, rate, opts, &counts[0])?;
        let fl = crate::link::make_link(link, Follower::new(), "follower", "follower", f, rate, opts, &counts[1])?;
        let mut sim = Simulation::with_links(sc, l, fl)?;
        sim.fault_counts = counts;
        Ok(sim)
    }

    /// What the faults did so far, leader then follower.
    pub fn fault_counts(&self) -> [crate::link::faults::FaultCounts; 2] {
        [*self.fault_counts[0].borrow(), *self.fault_counts[1].borrow()]
    }

    /// A simulation of `sc` over the given links, both controllers configured.
    pub fn with_links(
        sc: &Scenario,
        mut leader: Box<dyn RobotLink<Leader>>,
        mut follower: Box<dyn RobotLink<Follower>>,
    ) -> Result<Simulation, LinkError> {
        let rate = sc.sim.control_rate_hz as f32;
        leader.configure(&Configure { control_rate_hz: rate, hold_ticks: sc.sim.hold_ticks, params: sc.leader })?;
        follower.configure(&Configure { control_rate_hz: rate, hold_ticks: sc.sim.hold_ticks, params: sc.follower })?;
        let contact = Contact::from(&sc.plant);
        Ok(Simulation {
            contact,
            integrator: Integrator::new(sc.sim.substeps)
                .with_motor_lag(sc.plant.motor_lag_s)
                .with_accel_limits(sc.plant.max_accel_mps2, sc.plant.max_yaw_accel_radps2)
                .with_bar_push(sc.plant.robot_mass_kg, sc.plant.robot_yaw_inertia_kgm2, contact),
            state: State::initial(&sc.initial, &contact),
            funnels: Funnels::new(&sc.follower),
            leader,
            follower,
            tick: 0,
            steps: sc.steps(),
            rate_hz: sc.sim.control_rate_hz,
            dt: 1.0 / sc.sim.control_rate_hz,
            record: None,
            fault_counts: Default::default(),
        })
    }

    /// Ticks in the whole run.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The true state now.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The true contact.
    pub fn contact(&self) -> &Contact {
        &self.contact
    }

    /// The record of the last tick run, if any.
    pub fn last_record(&self) -> Option<&Record> {
        self.record.as_ref()
    }

    /// Runs one tick and returns its record; `None` once the run is over.
    pub fn step(&mut self) -> Result<Option<&Record>, LinkError> {
        if self.tick >= self.steps {
            return Ok(None);
        }
        // Time from the integer tick, so it does not drift over long runs.
        let t = self.tick as f64 / self.rate_hz;
        let d = self.state.derive(&self.contact);
        // Both frames go out before either reply is awaited, so robots on separate processors
        // (QEMU) work in parallel; each still answers exactly the frame it was sent.
        self.leader.send(&leader_sensors(&self.state, &d))?;
        self.follower.send(&follower_sensors(&self.state, &d))?;
        let cl = self.leader.receive()?;
        let cf = self.follower.receive()?;
        let (rho_f, rho_tau) = self.funnels.rho(t);
        let rec = self.record.insert(Record {
            tick: self.tick,
            t,
            state: self.state,
            derived: d,
            leader: cl,
            follower: cf,
            rho_f,
            rho_tau,
            xi_f: 2.0 * (d.force - self.funnels.force_desired() - 0.5 * rho_f) / rho_f,
            xi_tau: d.torque / rho_tau,
        });
        let inputs =
            Inputs { u_l: cl.u_mps as f64, r_l: cl.r_radps as f64, u_f: cf.u_mps as f64, r_f: cf.r_radps as f64 };
        self.integrator.advance(&mut self.state, &inputs, self.dt);
        self.tick += 1;
        Ok(Some(rec))
    }

    /// Runs to the end, handing each record to `sink`.
    pub fn run(&mut self, mut sink: impl FnMut(&Record)) -> Result<(), LinkError> {
        while let Some(r) = self.step()? {
            sink(r);
        }
        Ok(())
    }
}
