"""The payloads of the two mobile images (docs/protocol-schema/mobile-follower.txt,
mobile-leader.txt): their commands, sensor frames and parameters, and the `LeaderParams` union."""

from dataclasses import dataclass

from .kinds import BOOL, F32, U8, Array, Struct, Union, wire
from .reply import Status

# --- the mobile images' payloads ----------------------------------------------------------------


@dataclass
class MobileCommand(Struct):
    """The mobile leader's and follower's `Command`."""

    DEBUG_NAME = "Command"
    u_mps: float = wire(F32)
    r_radps: float = wire(F32)
    status: Status = wire(Status)


@dataclass
class FollowerSensors(Struct):
    force_n: float = wire(F32)
    torque_nm: float = wire(F32)
    odom_x_m: float = wire(F32)
    odom_y_m: float = wire(F32)
    odom_theta_rad: float = wire(F32)


@dataclass
class FollowerParams(Struct):
    force_desired_n: float = wire(F32)
    force_max_n: float = wire(F32)
    torque_max_nm: float = wire(F32)
    rho_f0_n: float = wire(F32)
    rho_f_inf_n: float = wire(F32)
    rho_f_decay_per_s: float = wire(F32)
    rho_tau0_nm: float = wire(F32)
    rho_tau_inf_nm: float = wire(F32)
    rho_tau_decay_per_s: float = wire(F32)
    k_f_mps: float = wire(F32)
    k_tau_radps: float = wire(F32)
    force_range_n: float = wire(F32)
    torque_range_nm: float = wire(F32)
    position_range_m: float = wire(F32)


@dataclass
class LeaderSensors(Struct):
    x_m: float = wire(F32)
    y_m: float = wire(F32)
    theta_rad: float = wire(F32)
    phi_l_rad: float = wire(F32)


@dataclass
class Shaping(Struct):
    """The leader's command shaping: the largest change per second of u and r (0: none)."""

    max_accel_mps2: float = wire(F32)
    max_yaw_accel_radps2: float = wire(F32)


@dataclass
class OpenLoopParams(Struct):
    k_per_s: float = wire(F32)
    eigenvalues_per_s: list = wire(Array(F32, 2))
    stop_epsilon_mps: float = wire(F32)
    position_range_m: float = wire(F32)
    shaping: Shaping = wire(Shaping)


@dataclass
class ClosedLoopParams(Struct):
    k_per_s: float = wire(F32)
    eigenvalues_per_s: list = wire(Array(F32, 3))
    stop_bound_m: float = wire(F32)
    bar_length_desired_m: float = wire(F32)
    bar_length_natural_m: float = wire(F32)
    position_range_m: float = wire(F32)
    shaping: Shaping = wire(Shaping)


@dataclass
class Turn(Struct):
    start_s: float = wire(F32)
    duration_s: float = wire(F32)
    angle_rad: float = wire(F32)


MAX_TURNS = 4


@dataclass
class ScriptedParams(Struct):
    speed_mps: float = wire(F32)
    turns: list = wire(Array(Turn, MAX_TURNS))
    turn_count: int = wire(U8)
    position_range_m: float = wire(F32)
    shaping: Shaping = wire(Shaping)


@dataclass
class TrackingParams(Struct):
    k1_per_s: float = wire(F32)
    eigenvalues_per_m: list = wire(Array(F32, 3))
    speed_x_mps: float = wire(F32)
    reverse: bool = wire(BOOL)
    start_x_m: float = wire(F32)
    start_y_m: float = wire(F32)
    amplitude_m: float = wire(F32)
    wavelength_m: float = wire(F32)
    bar_length_desired_m: float = wire(F32)
    bar_length_natural_m: float = wire(F32)
    position_range_m: float = wire(F32)
    shaping: Shaping = wire(Shaping)


LEADER_PARAMS = Union(
    "LeaderParams",
    (
        (0, "OpenLoop", OpenLoopParams),
        (1, "ClosedLoop", ClosedLoopParams),
        (2, "Scripted", ScriptedParams),
        (3, "Tracking", TrackingParams),
    ),
)
