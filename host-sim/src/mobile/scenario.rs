//! Scenario files: every parameter of a run, in TOML, with units in the key names.
//!
//! [`Scenario::load`] parses and validates; an invalid file is refused before the run with a
//! [`ScenarioError`] that names the offending key and says why.

use crate::input::{in_range, invalid, num, parse_toml, read_text, ScenarioError, SimSection};
use serde::de::{DeserializeOwned, IgnoredAny, MapAccess, Visitor};
use serde::Deserialize;
use std::path::Path;
use tacit_controllers::{
    ClosedLoopParams, FollowerParams, LeaderParams, OpenLoopParams, ScriptedParams, TrackingParams, Turn,
};

/// `[plant]`: the true contact, unknown to the controllers.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// K_F in F = K_F·(L₀ − L) for L ≤ L₀ (N/m).
    pub force_stiffness_n_per_m: f64,
    /// K_T in T = K_T·sin φ_f (N·m).
    pub torque_stiffness_nm: f64,
    /// L₀: natural inter-robot distance (m).
    pub natural_length_m: f64,
    /// L₀ − L at the contact's maximum compression; past it the run is flagged a contact failure (m).
    pub max_compression_m: f64,
    /// τ of a first-order lag between each robot's commanded and actual wheel speeds (s); absent or
    /// 0: none (the robots move exactly as commanded). Both wheels of both robots get the same τ, so
    /// the lag acts on (u, r) alike (the wheel speeds are linear in them).
    #[serde(default)]
    pub motor_lag_s: f64,
    /// The largest forward acceleration |u̇| the wheels give (m/s²: traction μ·g, or the motors'
    /// torque 2τ_m/(m·R), the smaller); absent or 0: none. The actual u then ramps at most this fast
    /// towards the command (through `motor_lag_s`), on both robots.
    #[serde(default)]
    pub max_accel_mps2: f64,
    /// The largest yaw acceleration |ṙ| (rad/s²); absent or 0: none.
    #[serde(default)]
    pub max_yaw_accel_radps2: f64,
    /// The mass the bar's force accelerates on each robot (kg): with it, the compression F pushes
    /// the leader forward and the follower back through their drives, which yield through
    /// `motor_lag_s` (needed) and slide past `max_accel_mps2`; absent or 0: the bar moves neither
    /// robot (the thesis's kinematic unicycles).
    #[serde(default)]
    pub robot_mass_kg: f64,
    /// The follower's yaw inertia the bar's torque T turns (kg·m²); absent or 0: none.
    #[serde(default)]
    pub robot_yaw_inertia_kgm2: f64,
}

/// `[initial]`: the thesis's initial configuration (x_l, y_l, φ_l, θ, F, T).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    pub x_l_m: f64,
    pub y_l_m: f64,
    pub phi_l_rad: f64,
    pub theta_rad: f64,
    pub force_n: f64,
    pub torque_nm: f64,
}

#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct ScriptedToml {
    speed_mps: f32,
    position_range_m: f32,
    #[serde(default)]
    turns: Vec<Turn>,
    #[serde(default)]
    shaping: tacit_controllers::mobile::shaping::Shaping,
}

/// The laws `[leader] law = "…"` names.
const LAWS: [&str; 4] = ["open-loop", "closed-loop", "scripted", "tracking"];

/// `[leader]` read as the law `P`: every key but `law` goes straight to `P`'s own deserializer, so
/// that toml's error for a mistyped value points at its key. (An internally tagged enum would buffer
/// the table first and lose every position but the table header's.)
struct Law<P>(P);

impl<'de, P: Deserialize<'de>> Deserialize<'de> for Law<P> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct TableVisitor<P>(std::marker::PhantomData<P>);
        impl<'de, P: Deserialize<'de>> Visitor<'de> for TableVisitor<P> {
            type Value = Law<P>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("the [leader] table")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Law<P>, A::Error> {
                P::deserialize(serde::de::value::MapAccessDeserializer::new(WithoutLaw(map))).map(Law)
            }
        }
        d.deserialize_map(TableVisitor(std::marker::PhantomData))
    }
}

/// A table's entries without its `law` key; each value is read by the inner map, with its position.
struct WithoutLaw<A>(A);

impl<'de, A: MapAccess<'de>> MapAccess<'de> for WithoutLaw<A> {
    type Error = A::Error;

    fn next_key_seed<K: serde::de::DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, A::Error> {
        while let Some(key) = self.0.next_key::<String>()? {
            if key == "law" {
                self.0.next_value::<IgnoredAny>()?;
                continue;
            }
            return seed.deserialize(serde::de::value::StringDeserializer::<A::Error>::new(key)).map(Some);
        }
        Ok(None)
    }

    fn next_value_seed<V: serde::de::DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.0.next_value_seed(seed)
    }
}

/// A Scenario A file, with `[leader]` as `L`: first a plain table (to read the law), then the law's
/// parameters.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioToml<L> {
    name: String,
    description: String,
    sim: SimSection,
    plant: PlantSection,
    initial: InitialSection,
    follower: FollowerParams,
    leader: L,
    faults: Option<crate::link::faults::Faults>,
}

/// The leader's parameters of the law that `[leader] law` names, each key's error at its key.
fn parse_leader(text: &str, origin: &str, table: &toml::Table) -> Result<LeaderParams, ScenarioError> {
    fn typed<P: DeserializeOwned + serde::Serialize>(text: &str, origin: &str) -> Result<P, ScenarioError> {
        Ok(parse_toml::<ScenarioToml<Law<P>>>(text, origin)?.leader.0)
    }
    // toml reads a fixed-size array from the first elements of a longer one and drops the rest:
    // refuse an array whose length differs from what the law took, by key.
    fn same_lengths<P: serde::Serialize>(origin: &str, table: &toml::Table, p: &P) -> Result<(), ScenarioError> {
        let Ok(toml::Value::Table(used)) = toml::Value::try_from(p) else { return Ok(()) };
        for (k, v) in table {
            if let (toml::Value::Array(given), Some(toml::Value::Array(took))) = (v, used.get(k)) {
                if given.len() != took.len() {
                    return Err(invalid(
                        origin,
                        &format!("leader.{k}"),
                        format!("has {} values; it takes {}", given.len(), took.len()),
                    ));
                }
            }
        }
        Ok(())
    }
    fn checked<P: DeserializeOwned + serde::Serialize>(
        text: &str,
        origin: &str,
        table: &toml::Table,
    ) -> Result<P, ScenarioError> {
        let p = typed::<P>(text, origin)?;
        same_lengths(origin, table, &p)?;
        Ok(p)
    }
    let law = match table.get("law") {
        Some(toml::Value::String(s)) => s.as_str(),
        Some(v) => {
            return Err(invalid(
                origin,
                "leader.law",
                format!("is a {}; it must be one of {}", v.type_str(), LAWS.join(", ")),
            ))
        }
        None => {
            return Err(invalid(origin, "leader.law", format!("is missing; it must be one of {}", LAWS.join(", "))))
        }
    };
    Ok(match law {
        "open-loop" => LeaderParams::OpenLoop(checked::<OpenLoopParams>(text, origin, table)?),
        "closed-loop" => LeaderParams::ClosedLoop(checked::<ClosedLoopParams>(text, origin, table)?),
        "tracking" => LeaderParams::Tracking(checked::<TrackingParams>(text, origin, table)?),
        "scripted" => {
            let s: ScriptedToml = checked(text, origin, table)?;
            if s.turns.len() > tacit_controllers::mobile::leader::MAX_TURNS {
                return Err(invalid(
                    origin,
                    "leader.turns",
                    format!(
                        "has {} entries; at most {} are supported",
                        s.turns.len(),
                        tacit_controllers::mobile::leader::MAX_TURNS
                    ),
                ));
            }
            let mut turns = [Turn::default(); tacit_controllers::mobile::leader::MAX_TURNS];
            turns[..s.turns.len()].copy_from_slice(&s.turns);
            LeaderParams::Scripted(ScriptedParams {
                speed_mps: s.speed_mps,
                turns,
                turn_count: s.turns.len() as u8,
                position_range_m: s.position_range_m,
                shaping: s.shaping,
            })
        }
        other => {
            return Err(invalid(origin, "leader.law", format!("is `{other}`; it must be one of {}", LAWS.join(", "))))
        }
    })
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: PlantSection,
    pub initial: InitialSection,
    pub follower: FollowerParams,
    pub leader: LeaderParams,
    /// `[faults]`: what the sensors and links do to the clean signals (none if absent).
    pub faults: Option<crate::link::faults::Faults>,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::parse(&read_text(path)?, &path.display().to_string())
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let raw: ScenarioToml<toml::Table> = parse_toml(text, origin)?;
        let leader = parse_leader(text, origin, &raw.leader)?;
        let sc = Scenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant: raw.plant,
            initial: raw.initial,
            follower: raw.follower,
            leader,
            faults: raw.faults,
        };
        sc.validate(origin)?;
        if let Some(f) = &sc.faults {
            f.validate::<tacit_controllers::LeaderSensors, tacit_controllers::FollowerSensors>(
                origin,
                sc.sim.control_rate_hz,
            )?;
            f.validate_times(origin, sc.sim.duration_s)?;
        }
        Ok(sc)
    }

    /// The same scenario at another control rate, validated again.
    pub fn with_control_rate(&self, rate_hz: f64) -> Result<Scenario, ScenarioError> {
        let mut s = self.clone();
        s.sim.control_rate_hz = rate_hz;
        s.validate(&format!("{} at {rate_hz} Hz", self.name))?;
        Ok(s)
    }

    /// Number of control ticks in the run.
    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// The law name as written in the file.
    pub fn leader_law(&self) -> &'static str {
        match self.leader {
            LeaderParams::OpenLoop(_) => "open-loop",
            LeaderParams::ClosedLoop(_) => "closed-loop",
            LeaderParams::Scripted(_) => "scripted",
            LeaderParams::Tracking(_) => "tracking",
        }
    }

    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, reason: String| Err(invalid(origin, key, reason));
        self.sim.validate(origin)?;
        // Physically plausible sizes: two mobile robots and a bar, not a planet. Beyond them the run
        // means nothing and its numbers stop fitting the f32 frames (and the plots).
        let p = &self.plant;
        in_range(origin, "plant.force_stiffness_n_per_m", p.force_stiffness_n_per_m, 1e-3, 1e9, "N/m")?;
        in_range(origin, "plant.torque_stiffness_nm", p.torque_stiffness_nm, 1e-3, 1e9, "N·m")?;
        in_range(origin, "plant.natural_length_m", p.natural_length_m, 1e-3, 100.0, "m")?;
        if !(p.max_compression_m.is_finite() && p.max_compression_m > 0.0) {
            return bad("plant.max_compression_m", format!("is {}; it must be > 0", num(p.max_compression_m)));
        }
        if p.max_compression_m >= p.natural_length_m {
            return bad("plant.max_compression_m", "must be below `plant.natural_length_m`".into());
        }
        if p.motor_lag_s != 0.0 {
            in_range(origin, "plant.motor_lag_s", p.motor_lag_s, 1e-6, 10.0, "s")?;
        }
        if p.max_accel_mps2 != 0.0 {
            in_range(origin, "plant.max_accel_mps2", p.max_accel_mps2, 1e-3, 1e4, "m/s²")?;
        }
        if p.max_yaw_accel_radps2 != 0.0 {
            in_range(origin, "plant.max_yaw_accel_radps2", p.max_yaw_accel_radps2, 1e-3, 1e5, "rad/s²")?;
        }
        for (key, v, unit) in [
            ("plant.robot_mass_kg", p.robot_mass_kg, "kg"),
            ("plant.robot_yaw_inertia_kgm2", p.robot_yaw_inertia_kgm2, "kg·m²"),
        ] {
            if v != 0.0 {
                in_range(origin, key, v, 1e-3, 1e6, unit)?;
                if p.motor_lag_s == 0.0 {
                    return bad(
                        key,
                        "needs `plant.motor_lag_s`: a drive with no lag holds its command against any force, so \
                         the bar could not move the robot"
                            .into(),
                    );
                }
            }
        }
        let i = &self.initial;
        for (key, v) in
            [("initial.phi_l_rad", i.phi_l_rad), ("initial.force_n", i.force_n), ("initial.torque_nm", i.torque_nm)]
        {
            if !v.is_finite() {
                return bad(key, format!("is {v}; it must be finite"));
            }
        }
        // 10 km: where an f32 position still resolves a millimetre.
        in_range(origin, "initial.x_l_m", i.x_l_m, -1e4, 1e4, "m")?;
        in_range(origin, "initial.y_l_m", i.y_l_m, -1e4, 1e4, "m")?;
        in_range(origin, "initial.theta_rad", i.theta_rad, -std::f64::consts::PI, std::f64::consts::PI, "rad")?;
        let f_max = p.force_stiffness_n_per_m * p.max_compression_m;
        if !(i.force_n > 0.0 && i.force_n < f_max) {
            return bad(
                "initial.force_n",
                format!(
                    "is {} N; the contact gives forces in (0, {}) N (compression only, below maximum compression)",
                    num(i.force_n),
                    num(f_max)
                ),
            );
        }
        if i.torque_nm.abs() >= p.torque_stiffness_nm {
            return bad(
                "initial.torque_nm",
                format!(
                    "is {} N·m; |T| = K_T·|sin φ_f| < {} N·m for |φ_f| < π/2",
                    num(i.torque_nm),
                    num(p.torque_stiffness_nm)
                ),
            );
        }
        if i.phi_l_rad.abs() >= std::f64::consts::FRAC_PI_2 {
            return bad("initial.phi_l_rad", "must lie in (−π/2, π/2)".into());
        }

        // Follower: the controller's own checks, then the assumptions that tie it to the initial state.
        let fp = &self.follower;
        fp.validate()
            .map_err(|e| invalid(origin, &format!("follower.{}", e.param), crate::input::refusal_reason(&e)))?;
        let e0 = i.force_n - fp.force_desired_n as f64;
        if !(e0 > 0.0 && e0 < fp.rho_f0_n as f64) {
            return bad(
                "follower.rho_f0_n",
                format!(
                    "Assumption 2.1 violated: need 0 < F(0) − F_d < ρ_f(0), but F(0) − F_d = {} N and ρ_f(0) = {} N",
                    num(e0),
                    fp.rho_f0_n
                ),
            );
        }
        if i.torque_nm.abs() >= fp.rho_tau0_nm as f64 {
            return bad(
                "follower.rho_tau0_nm",
                format!(
                    "Assumption 2.2 violated: need |T(0)| < ρ_τ(0), but |T(0)| = {} N·m and ρ_τ(0) = {} N·m",
                    i.torque_nm.abs(),
                    fp.rho_tau0_nm
                ),
            );
        }
        if fp.torque_max_nm as f64 >= p.torque_stiffness_nm {
            return bad(
                "follower.torque_max_nm",
                format!("(2.22) requires T̄ < |T(±π/2)| = {} N·m", num(p.torque_stiffness_nm)),
            );
        }
        if fp.force_max_n as f64 > f_max + 1e-9 {
            return bad(
                "follower.force_max_n",
                format!("(2.7) requires F̄ ≤ the force at maximum compression, {} N", num(f_max)),
            );
        }

        // Leader: the controller's own checks, then the start it needs.
        self.leader
            .validate()
            .map_err(|e| invalid(origin, &format!("leader.{}", e.param), crate::input::refusal_reason(&e)))?;
        match &self.leader {
            LeaderParams::OpenLoop(lp) => {
                if (lp.k_per_s as f64 * i.x_l_m).abs() <= lp.stop_epsilon_mps as f64 {
                    return bad(
                        "initial.x_l_m",
                        "starts inside the ε stop region |k x_l| ≤ ε: the leader would never move".into(),
                    );
                }
                if (i.theta_rad + i.phi_l_rad).cos().abs() < 1e-3 {
                    return bad(
                        "initial.theta_rad",
                        "gives cos θ_l ≈ 0, where the open-loop law (2.55) is singular".into(),
                    );
                }
            }
            LeaderParams::ClosedLoop(lp) => {
                let z1 = i.x_l_m - lp.bar_length_desired_m as f64 * i.theta_rad.cos();
                if z1.abs() <= lp.stop_bound_m as f64 {
                    return bad(
                        "initial.x_l_m",
                        format!(
                            "gives |z₁(0)| = {:.4} m ≤ b₁: the closed-loop leader would never move (Remark 2.18)",
                            z1.abs()
                        ),
                    );
                }
            }
            LeaderParams::Tracking(lp) => {
                // The reference runs for the whole run; it must stay inside the leader's localisation
                // range (with the leader up to L_d ahead of it), or the leader would fault there.
                // x_d is monotone, so its extremes are the start and the end; |y_d| ≤ |y₀| + |A|.
                let end_x = lp.reference(self.sim.duration_s as f32).z.x as f64;
                let max_x = end_x.abs().max(lp.start_x_m.abs() as f64);
                let max_y = lp.start_y_m.abs() as f64 + lp.amplitude_m.abs() as f64;
                let range = lp.position_range_m as f64;
                let lim = range - lp.bar_length_desired_m as f64;
                if max_x > lim || max_y > lim {
                    return bad(
                        "leader.position_range_m",
                        format!(
                            "is {range} m, but the reference reaches |x| = {max_x:.2} m, |y| = {max_y:.2} m in {} s, \
                             with the leader up to L_d beyond",
                            self.sim.duration_s
                        ),
                    );
                }
            }
            LeaderParams::Scripted(_) => {}
        }
        if matches!(self.leader, LeaderParams::ClosedLoop(_) | LeaderParams::Tracking(_))
            && i.theta_rad.cos().abs() < 1e-3
        {
            return bad("initial.theta_rad", "gives cos θ ≈ 0, where the chained form (2.59) is singular".into());
        }
        Ok(())
    }
}
