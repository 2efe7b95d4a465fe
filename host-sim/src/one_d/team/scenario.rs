//! The team scenario file: its tables, their validation, and what the claims derive from it (κ, w_l, the bound).

use super::*;

/// The `kind` every N-robot one-coordinate scenario file declares.
pub const KIND: &str = "manipulator-1d-team";

/// The most followers a team scenario may hold.
pub const MAX_FOLLOWERS: usize = 16;

/// Link names of the followers, in order (the first keeps B1's name).
pub(super) const FOLLOWER_NAMES: [&str; MAX_FOLLOWERS] = [
    "follower",
    "follower 2",
    "follower 3",
    "follower 4",
    "follower 5",
    "follower 6",
    "follower 7",
    "follower 8",
    "follower 9",
    "follower 10",
    "follower 11",
    "follower 12",
    "follower 13",
    "follower 14",
    "follower 15",
    "follower 16",
];

/// `[plant]` of a team scenario: the object, and each robot's task-space inertia and grasp offset,
/// leader first.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TeamPlant {
    pub object_mass_kg: f64,
    /// Gravity along the task axis (m/s²).
    pub gravity_mps2: f64,
    /// M_i of the leader, then of each follower (kg).
    pub robot_mass_kg: Vec<f64>,
    /// l_i = p_i − p_o of the leader, then of each follower (m).
    pub grasp_offset_m: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowerEntry {
    impedance: ImpedanceParams,
    estimator: EstimatorToml,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TeamToml {
    #[allow(dead_code)]
    kind: String,
    name: String,
    description: String,
    sim: SimSection,
    plant: TeamPlant,
    initial: ManipInitial,
    leader: LeaderToml,
    /// `[[follower]]`, one table per follower.
    follower: Vec<FollowerEntry>,
}

/// A validated one-coordinate scenario with one leader and N − 1 followers.
#[derive(Clone, Debug)]
pub struct TeamScenario {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: TeamPlant,
    pub initial: ManipInitial,
    pub leader: ManipLeaderParams,
    /// Each follower's parameters; `team` is filled from the scenario (N, c_l).
    pub followers: Vec<ManipFollowerParams>,
    /// `[faults]`: only a two-robot [`ManipScenario`] carries them (leader, and the first follower).
    pub faults: Option<Faults>,
}

impl TeamScenario {
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&crate::input::read_text(path)?, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let raw: TeamToml = crate::input::parse_toml(text, origin)?;
        let n = raw.follower.len() + 1;
        if raw.follower.is_empty() || raw.follower.len() > MAX_FOLLOWERS {
            return Err(invalid(
                origin,
                "follower",
                format!("has {} entries; a team has 1 to {MAX_FOLLOWERS} followers", raw.follower.len()),
            ));
        }
        let followers_mass = raw.follower[0].impedance.object_mass_kg;
        let team = TeamParams { robots: n as u8, leader_load_share: raw.leader.impedance.load_share };
        let followers = raw
            .follower
            .iter()
            .map(|f| ManipFollowerParams { impedance: f.impedance, estimator: f.estimator.to_params(), team })
            .collect();
        let sc = TeamScenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant: raw.plant,
            initial: raw.initial,
            leader: raw.leader.to_params(followers_mass),
            followers,
            faults: None,
        };
        sc.validate(origin)?;
        Ok(sc)
    }

    /// Everything a team file must satisfy, each refusal naming its key: the plant's per-robot
    /// arrays, every controller's own checks, and the assumptions of `docs/n-followers.md` (N.1)
    /// (shares summing to 1, internal forces to 0, one M_t, D and K) and §4 (identical estimators
    /// and one object mass).
    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        self.sim.validate(origin)?;
        let n = self.robots();
        let p = &self.plant;
        for (k, v) in [("plant.robot_mass_kg", &p.robot_mass_kg), ("plant.grasp_offset_m", &p.grasp_offset_m)] {
            if v.len() != n {
                return Err(invalid(
                    origin,
                    k,
                    format!("has {} entries; the team has {n} robots (leader first)", v.len()),
                ));
            }
        }
        for (i, m) in p.robot_mass_kg.iter().enumerate() {
            if !(m.is_finite() && *m > 0.0) {
                return Err(invalid(origin, &format!("plant.robot_mass_kg[{i}]"), format!("is {m}; it must be > 0")));
            }
        }
        if let Some((i, l)) = p.grasp_offset_m.iter().enumerate().find(|(_, l)| !l.is_finite()) {
            return Err(invalid(origin, &format!("plant.grasp_offset_m[{i}]"), format!("is {l}; it must be finite")));
        }
        if !(p.object_mass_kg.is_finite() && p.object_mass_kg > 0.0) {
            return Err(invalid(origin, "plant.object_mass_kg", format!("is {}; it must be > 0", p.object_mass_kg)));
        }
        if !p.gravity_mps2.is_finite() {
            return Err(invalid(origin, "plant.gravity_mps2", "must be finite".into()));
        }
        crate::one_d::input::plausible_1d(origin, p.gravity_mps2, &p.grasp_offset_m, &self.initial, |k| {
            format!("plant.grasp_offset_m[{k}]")
        })?;
        self.configure_all(origin, |k| format!("follower[{k}]"))?;
        let li = &self.leader.impedance;
        let key = |k: usize, field: &str| format!("follower[{k}].impedance.{field}");
        let mut share = li.load_share as f64;
        let mut internal = li.internal_force_n as f64;
        let f0 = &self.followers[0];
        for (k, f) in self.followers.iter().enumerate() {
            let fi = &f.impedance;
            share += fi.load_share as f64;
            internal += fi.internal_force_n as f64;
            for (field, mine, leaders) in [
                ("target_inertia_kg", fi.target_inertia_kg, li.target_inertia_kg),
                ("damping_per_s", fi.damping_per_s, li.damping_per_s),
                ("stiffness_per_s2", fi.stiffness_per_s2, li.stiffness_per_s2),
                ("object_mass_kg", fi.object_mass_kg, li.object_mass_kg),
                ("gravity_mps2", fi.gravity_mps2, li.gravity_mps2),
            ] {
                if mine != leaders {
                    return Err(invalid(
                        origin,
                        &key(k, field),
                        format!("is {mine}, the leader's is {leaders}: every robot must use the same (docs/n-followers.md (N.1))"),
                    ));
                }
            }
            if f.estimator != f0.estimator {
                return Err(invalid(
                    origin,
                    &format!("follower[{k}].estimator"),
                    "differs from follower[0]'s: the N-robot result assumes identical estimators (docs/n-followers.md §4)"
                        .into(),
                ));
            }
        }
        if let Estimator::Ppc { integration, .. } = f0.estimator {
            if n >= 3 && integration != Integration::Taylor2 {
                return Err(invalid(
                    origin,
                    "follower[0].estimator.integration",
                    format!(
                        "is \"{}\": with N ≥ 3 robots only \"taylor2\" is shown to hold the tracking bound (N.8): the \
                         Euler step's mismatch with the fed-forward p̈_df grows like κ(κ − 1) (docs/n-followers.md §5)",
                        integration_name(integration)
                    ),
                ));
            }
        }
        if (share - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                &key(self.followers.len() - 1, "load_share"),
                format!("the leader's and the followers' load shares must sum to 1 (N.1); they sum to {share}"),
            ));
        }
        if internal.abs() > 1e-6 {
            return Err(invalid(
                origin,
                &key(self.followers.len() - 1, "internal_force_n"),
                format!(
                    "internal forces must sum to 0 (they lie in the null space of G, (3.9)); they sum to {internal}"
                ),
            ));
        }
        Ok(())
    }

    /// Configures a fresh controller per robot, mapping a refusal to `leader.<key>` or `<prefix(k)>.<key>`.
    fn configure_all(&self, origin: &str, prefix: impl Fn(usize) -> String) -> Result<(), ScenarioError> {
        let rate = self.sim.control_rate_hz as f32;
        let hold = self.sim.hold_ticks;
        let mut l = ManipLeader::new();
        tacit_controllers::Controller::configure(
            &mut l,
            &Configure { control_rate_hz: rate, hold_ticks: hold, params: self.leader },
        )
        .map_err(|e| invalid(origin, &leader_key(e.param, &prefix(0)), crate::input::refusal_reason(&e)))?;
        for (k, fp) in self.followers.iter().enumerate() {
            let mut f = ManipFollower::new();
            tacit_controllers::Controller::configure(
                &mut f,
                &Configure { control_rate_hz: rate, hold_ticks: hold, params: *fp },
            )
            .map_err(|e| invalid(origin, &format!("{}.{}", prefix(k), e.param), crate::input::refusal_reason(&e)))?;
        }
        Ok(())
    }

    /// N, the leader included.
    pub fn robots(&self) -> usize {
        self.followers.len() + 1
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// r = M̂_o/M_t as the followers configured it.
    fn ratio(&self) -> f64 {
        let i = &self.followers[0].impedance;
        i.object_mass_kg as f64 / i.target_inertia_kg as f64
    }

    /// κ = (N + r)/(1 + r c_l) (N.5), as the followers compute it.
    pub fn kappa(&self) -> f64 {
        let r = self.ratio();
        error_factor(self.robots() as f32, r as f32, self.leader.impedance.load_share) as f64
    }

    /// w_l = (1 + r c_l)/(N + r) (N.3): the leader's weight in where the object settles.
    pub fn leader_weight(&self) -> f64 {
        let r = self.ratio();
        (1.0 + r * self.leader.impedance.load_share as f64) / (self.robots() as f64 + r)
    }

    /// The ultimate bound of (N.8) on |p_o − p_dl|: (1 − w_l)ρ_∞ (PPC estimators only).
    pub fn track_bound(&self) -> Option<f64> {
        match self.followers[0].estimator {
            Estimator::Ppc { rho_inf_m, .. } => Some((1.0 - self.leader_weight()) * rho_inf_m as f64),
            Estimator::Baseline { .. } => None,
        }
    }

    /// The same team with every robot's object mass set to `m_hat` (the wrong mass they all start
    /// with, the leader's adaptation included).
    pub fn with_object_mass(mut self, m_hat: f32) -> Self {
        self.leader.impedance.object_mass_kg = m_hat;
        if let Some(a) = self.leader.mass_adaptation.as_mut() {
            a.followers_mass_kg = m_hat;
        }
        for f in &mut self.followers {
            f.impedance.object_mass_kg = m_hat;
        }
        self
    }

    /// The same robots with the leader's share `c_l` and the rest split equally among the followers
    /// (their grasps and bodies unchanged).
    pub fn with_leader_share(&self, c_l: f32) -> TeamScenario {
        let mut sc = self.clone();
        sc.leader.impedance.load_share = c_l;
        let c_f = (1.0 - c_l) / sc.followers.len().max(1) as f32;
        let robots = sc.robots() as u8;
        for f in &mut sc.followers {
            f.impedance.load_share = c_f;
            f.team = TeamParams { robots, leader_load_share: c_l };
        }
        sc
    }

    /// This team's leader and its first follower's estimator and impedance, made into a team of
    /// `robots` robots with the leader's share `c_l` and N − 1 equal follower shares, every robot of
    /// the first follower's inertia, grasps spread over [−0.5, 0.25] m (the teams of issue 17).
    pub fn with_equal_followers(&self, robots: usize, c_l: f32) -> TeamScenario {
        let nf = robots.clamp(2, MAX_FOLLOWERS + 1) - 1;
        let mut sc = self.clone();
        sc.leader.impedance.load_share = c_l;
        let c_f = (1.0 - c_l) / nf as f32;
        sc.followers = (0..nf)
            .map(|k| {
                let mut f = self.followers[0];
                f.impedance.load_share = c_f;
                f.impedance.grasp_offset_m = -0.5 + 0.75 * k as f32 / (nf.max(2) - 1) as f32;
                f.team = TeamParams { robots: (nf + 1) as u8, leader_load_share: c_l };
                f
            })
            .collect();
        let m_f = self.plant.robot_mass_kg.get(1).copied().unwrap_or(self.plant.robot_mass_kg[0]);
        sc.plant.robot_mass_kg = std::iter::once(self.plant.robot_mass_kg[0]).chain(vec![m_f; nf]).collect();
        sc.plant.grasp_offset_m = std::iter::once(self.plant.grasp_offset_m[0])
            .chain(sc.followers.iter().map(|f| f.impedance.grasp_offset_m as f64))
            .collect();
        sc.name = format!("{}-n{}-cl{c_l}", self.name, nf + 1);
        sc
    }

    /// ρ(t) of follower `k`'s PPC estimator, or `None` for the baseline.
    pub fn rho(&self, k: usize, t: f64) -> Option<f64> {
        rho_of(&self.followers[k].estimator, t)
    }
}

/// Where a refusal of the leader's parameter `param` points in the scenario file: the adaptation's own
/// keys under `leader.mass_adaptation`, M̂_F at the first follower's object mass, the rest under `leader`.
pub(crate) fn leader_key(param: &str, first_follower: &str) -> String {
    match param {
        "gain" | "min_kg" | "max_kg" => format!("leader.mass_adaptation.{param}"),
        "followers_mass_kg" => format!("{first_follower}.object_mass_kg"),
        _ => format!("leader.{param}"),
    }
}

/// ρ(t) of a PPC estimator in f64, or `None` for the baseline.
pub(crate) fn rho_of(e: &Estimator, t: f64) -> Option<f64> {
    match *e {
        Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, .. } => {
            Some((rho0_m as f64 - rho_inf_m as f64) * (-(decay_per_s as f64) * t).exp() + rho_inf_m as f64)
        }
        Estimator::Baseline { .. } => None,
    }
}

/// The TOML name of an integration form.
pub fn integration_name(i: Integration) -> &'static str {
    match i {
        Integration::Euler => "euler",
        Integration::Taylor2 => "taylor2",
        Integration::EulerPrevious => "euler-previous",
        Integration::EulerCompensated => "euler-compensated",
        Integration::Exponential => "exponential",
    }
}
