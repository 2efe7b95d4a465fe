"""The messages, written out by hand from docs/protocol.md section 3 and the schema files of the two
mobile images (docs/protocol-schema/mobile-follower.txt, mobile-leader.txt).

A struct is a dataclass whose fields carry their wire type (`wire(F32)`, ...); it encodes as its
fields in declaration order. `repr_debug` writes a value the way the vectors' `means` lines do
(Rust's `{:?}`)."""

from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import ClassVar

from .debugfmt import fmt_f32, fmt_number, fmt_str
from .postcard import DecodeError, Reader, Writer

# --- wire kinds ---------------------------------------------------------------------------------

F32 = "f32"
U8 = "u8"
U16 = "u16"
U32 = "u32"
BOOL = "bool"
STR = "str"


@dataclass(frozen=True)
class Array:
    """`[T; N]` (and `SVector<f32, N>`): N elements, no length."""

    kind: object
    n: int


@dataclass(frozen=True)
class Opt:
    kind: object


@dataclass(frozen=True)
class Union:
    """An enum whose variants are newtypes of distinct structs: `LeaderParams::ClosedLoop#1(ClosedLoopParams {...})`.
    The Python value is the payload struct; its class picks the tag."""

    name: str
    variants: tuple  # ((tag, variant name, struct class), ...)

    def tag_of(self, value) -> tuple[int, str]:
        for tag, name, cls in self.variants:
            if type(value) is cls:
                return tag, name
        raise TypeError(f"{type(value).__name__} is no variant of {self.name}")

    def by_tag(self, tag: int):
        for t, name, cls in self.variants:
            if t == tag:
                return name, cls
        raise DecodeError(f"{self.name}: unknown variant tag {tag}")


def wire(kind):
    return field(metadata={"wire": kind})


def put(w: Writer, kind, v) -> None:
    if kind == F32:
        w.f32(v)
    elif kind == U8:
        w.u8(v)
    elif kind == U16:
        w.u16(v)
    elif kind == U32:
        w.u32(v)
    elif kind == BOOL:
        w.bool(v)
    elif kind == STR:
        w.str(v)
    elif isinstance(kind, Array):
        if len(v) != kind.n:
            raise ValueError(f"array of {len(v)}, expected {kind.n}")
        for x in v:
            put(w, kind.kind, x)
    elif isinstance(kind, Opt):
        w.option(v, lambda x: put(w, kind.kind, x))
    elif isinstance(kind, Union):
        tag, _ = kind.tag_of(v)
        w.u32(tag)
        v.encode_into(w)
    elif isinstance(kind, type) and issubclass(kind, IntEnum):
        w.u32(int(v))
    elif isinstance(kind, type) and issubclass(kind, Struct):
        v.encode_into(w)
    else:
        raise TypeError(f"unknown wire kind {kind!r}")


def get(r: Reader, kind):
    if kind == F32:
        return r.f32()
    if kind == U8:
        return r.u8()
    if kind == U16:
        return r.u16()
    if kind == U32:
        return r.u32()
    if kind == BOOL:
        return r.bool()
    if kind == STR:
        return r.str()
    if isinstance(kind, Array):
        return [get(r, kind.kind) for _ in range(kind.n)]
    if isinstance(kind, Opt):
        return r.option(lambda: get(r, kind.kind))
    if isinstance(kind, Union):
        _, cls = kind.by_tag(r.u32())
        return cls.decode_from(r)
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        tag = r.u32()
        try:
            return kind(tag)
        except ValueError:
            raise DecodeError(f"{kind.__name__}: unknown variant tag {tag}") from None
    if isinstance(kind, type) and issubclass(kind, Struct):
        return kind.decode_from(r)
    raise TypeError(f"unknown wire kind {kind!r}")


def debug(kind, v) -> str:
    """Rust's `{:?}` of a value of this kind (the vectors' notation)."""
    if kind == F32:
        return fmt_f32(v)
    if kind in (U8, U16, U32):
        return str(v)
    if kind == BOOL:
        return "true" if v else "false"
    if kind == STR:
        return fmt_str(v)
    if isinstance(kind, Array):
        return "[" + ", ".join(debug(kind.kind, x) for x in v) + "]"
    if isinstance(kind, Opt):
        return "None" if v is None else f"Some({debug(kind.kind, v)})"
    if isinstance(kind, Union):
        _, name = kind.tag_of(v)
        return f"{name}({v.debug()})"
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        return v.name
    if isinstance(kind, type) and issubclass(kind, Struct):
        return v.debug()
    raise TypeError(f"unknown wire kind {kind!r}")


class Struct:
    """Base of the message structs: fields in declaration order, each with `wire(kind)`."""

    DEBUG_NAME: ClassVar[str | None] = None

    @classmethod
    def layout(cls) -> list[tuple[str, object]]:
        return [(f.name, f.metadata["wire"]) for f in fields(cls)]

    def encode_into(self, w: Writer) -> None:
        for name, kind in self.layout():
            put(w, kind, getattr(self, name))

    def encode(self) -> bytes:
        w = Writer()
        self.encode_into(w)
        return w.bytes()

    @classmethod
    def decode_from(cls, r: Reader):
        return cls(**{name: get(r, kind) for name, kind in cls.layout()})

    def debug(self) -> str:
        name = self.DEBUG_NAME or type(self).__name__
        parts = [f"{n}: {debug(k, getattr(self, n))}" for n, k in self.layout()]
        return f"{name} {{ {', '.join(parts)} }}"


# --- enums and flags (section 3) ----------------------------------------------------------------


class Mode(IntEnum):
    Unconfigured = 0
    Running = 1
    Stopped = 2
    Fault = 3
    Ready = 4
    LinkLost = 5


class Role(IntEnum):
    Leader = 0
    Follower = 1


class Task(IntEnum):
    Mobile = 0
    Coordinate = 1
    Planar = 2
    Spatial = 3


FLAGS = {
    "SENSOR_FAULT": 0x0001,
    "FUNNEL_EXIT_FORCE": 0x0002,
    "FUNNEL_EXIT_TORQUE": 0x0004,
    "SATURATED": 0x0008,
    "SINGULAR": 0x0010,
    "FRAME_ERROR": 0x0020,
    "CONFIG_REJECTED": 0x0040,
    "NOT_CONFIGURED": 0x0080,
    "STALE": 0x0100,
    "LINK_LOST": 0x0200,
    "NON_FINITE": 0x0400,
    "MASS_PROJECTED": 0x0800,
    # Protocol 3: a timer-driven image did not keep its rate this period (section 3's table: treat the
    # command as STALE and count it). Lockstep images, whose period is the host's Tick, never set it.
    "OVERRUN": 0x1000,
}
globals().update(FLAGS)


def flag_names(flags: int) -> list[str]:
    return [n for n, b in FLAGS.items() if flags & b]


# --- the reply layer every image shares -----------------------------------------------------------


@dataclass
class Status(Struct):
    mode: Mode = wire(Mode)
    flags: int = wire(U16)
    funnel_margin: float = wire(F32)
    frame_errors: int = wire(U16)


@dataclass
class Identity(Struct):
    protocol: int = wire(U16)
    role: Role = wire(Role)
    task: Task = wire(Task)
    schema: int = wire(U32)
    max_payload: int = wire(U16)


@dataclass
class Rejection(Struct):
    error: int = wire(U8)
    seq: int | None = wire(Opt(U32))
    last_seq: int | None = wire(Opt(U32))
    frame_errors: int = wire(U16)


class Rule(IntEnum):
    """`Refusal.rule` (protocol 3; docs/protocol.md section 3, and each schema file's
    `Refusal.rule = ...` line)."""

    NOT_FINITE = 0
    NOT_POSITIVE = 1
    NOT_NEGATIVE = 2
    AT_LEAST = 3
    AT_MOST = 4
    ABOVE = 5
    OUT_OF_RANGE = 6
    ABOVE_IMAGE_RATE = 7


# The sentence tacit prints for each rule (section 3's table): p is `param`, o is `other`, lo and hi
# the bounds, numbers as the shortest decimal that reads back as the same f32.
_SENTENCES = {
    Rule.NOT_FINITE: "`{p}` must be a finite number",
    Rule.NOT_POSITIVE: "`{p}` must be > 0",
    Rule.NOT_NEGATIVE: "`{p}` must be < 0 (eigenvalues must lie in the open left half-plane)",
    Rule.AT_LEAST: "`{p}` must be ≥ `{o}`",
    Rule.AT_MOST: "`{p}` must be ≤ `{o}`",
    Rule.ABOVE: "`{p}` must be > `{o}`",
    Rule.OUT_OF_RANGE: "`{p}` must lie in [{lo}, {hi}]",
    Rule.ABOVE_IMAGE_RATE: "`{p}` must be ≤ {hi} Hz, the most this image sustains",
}


@dataclass
class Refusal(Struct):
    """Protocol 3's answer to a refused `Configure`: the key (`param`, as a scenario file spells it),
    the rule it broke, the other key of a comparison (else empty), the rule's bounds (else 0), the
    mode the robot keeps, and the count of rejected frames."""

    param: str = wire(STR)
    rule: int = wire(U8)
    other: str = wire(STR)
    lo: float = wire(F32)
    hi: float = wire(F32)
    mode: Mode = wire(Mode)
    frame_errors: int = wire(U16)

    @property
    def rule_name(self) -> str | None:
        try:
            return Rule(self.rule).name
        except ValueError:
            return None

    def describe(self) -> str:
        """The sentence tacit prints for this refusal ("`k_f_mps` must be > 0"). A rule code this
        package does not know is reported by its number, as section 3 asks."""
        try:
            rule = Rule(self.rule)
        except ValueError:
            return f"`{self.param}` breaks rule {self.rule} (unknown to this host)"
        return _SENTENCES[rule].format(p=self.param, o=self.other, lo=fmt_number(self.lo), hi=fmt_number(self.hi))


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
class OpenLoopParams(Struct):
    k_per_s: float = wire(F32)
    eigenvalues_per_s: list = wire(Array(F32, 2))
    stop_epsilon_mps: float = wire(F32)
    position_range_m: float = wire(F32)


@dataclass
class ClosedLoopParams(Struct):
    k_per_s: float = wire(F32)
    eigenvalues_per_s: list = wire(Array(F32, 3))
    stop_bound_m: float = wire(F32)
    bar_length_desired_m: float = wire(F32)
    bar_length_natural_m: float = wire(F32)
    position_range_m: float = wire(F32)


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


LEADER_PARAMS = Union(
    "LeaderParams",
    (
        (0, "OpenLoop", OpenLoopParams),
        (1, "ClosedLoop", ClosedLoopParams),
        (2, "Scripted", ScriptedParams),
        (3, "Tracking", TrackingParams),
    ),
)


# --- ToRobot and FromRobot ----------------------------------------------------------------------


@dataclass(frozen=True)
class Image:
    """What one firmware image speaks: its identity and its payload types."""

    task: Task
    role: Role
    params: object  # wire kind of Configure.params
    sensors: type  # Struct class
    command: object  # wire kind of the Command payload

    @property
    def name(self) -> str:
        return f"{self.task.name.lower()}-{self.role.name.lower()}"


MOBILE_FOLLOWER = Image(Task.Mobile, Role.Follower, FollowerParams, FollowerSensors, MobileCommand)
MOBILE_LEADER = Image(Task.Mobile, Role.Leader, LEADER_PARAMS, LeaderSensors, MobileCommand)


class ToRobotTag(IntEnum):
    Configure = 0
    Sensors = 1
    Tick = 2
    Hello = 3


class FromRobotTag(IntEnum):
    Command = 0
    Identity = 1
    Rejected = 2
    Refused = 3


@dataclass
class Hello:
    def encode(self, image=None) -> bytes:
        return Writer().u32(ToRobotTag.Hello).bytes()

    def debug(self, image=None) -> str:
        return "Hello"


@dataclass
class Tick:
    def encode(self, image=None) -> bytes:
        return Writer().u32(ToRobotTag.Tick).bytes()

    def debug(self, image=None) -> str:
        return "Tick"


@dataclass
class Sensors:
    frame: Struct

    def encode(self, image=None) -> bytes:
        return Writer().u32(ToRobotTag.Sensors).bytes() + self.frame.encode()

    def debug(self, image=None) -> str:
        return f"Sensors({self.frame.debug()})"


@dataclass
class Configure:
    control_rate_hz: float
    hold_ticks: int
    params: object

    def encode(self, image: Image) -> bytes:
        w = Writer().u32(ToRobotTag.Configure).f32(self.control_rate_hz).u16(self.hold_ticks)
        put(w, image.params, self.params)
        return w.bytes()

    def debug(self, image: Image) -> str:
        inner = (
            f"control_rate_hz: {fmt_f32(self.control_rate_hz)}, hold_ticks: {self.hold_ticks}, "
            f"params: {debug(image.params, self.params)}"
        )
        return f"Configure(Configure {{ {inner} }})"


def decode_to_robot(r: Reader, image: Image):
    """A `ToRobot` message of `image` (what a robot reads)."""
    tag = r.u32()
    if tag == ToRobotTag.Hello:
        return Hello()
    if tag == ToRobotTag.Tick:
        return Tick()
    if tag == ToRobotTag.Sensors:
        return Sensors(image.sensors.decode_from(r))
    if tag == ToRobotTag.Configure:
        rate = r.f32()
        hold = r.u16()
        return Configure(rate, hold, get(r, image.params))
    raise DecodeError(f"ToRobot: unknown tag {tag}")


@dataclass
class CommandReply:
    command: object  # the image's command (MobileCommand, or a generic value for other images)
    status: Status

    def debug(self) -> str:
        c = self.command
        return f"Command({c.debug() if hasattr(c, 'debug') else c})"


@dataclass
class IdentityReply:
    identity: Identity

    def debug(self) -> str:
        return f"Identity({self.identity.debug()})"


@dataclass
class RejectedReply:
    rejection: Rejection

    def debug(self) -> str:
        return f"Rejected({self.rejection.debug()})"


@dataclass
class RefusedReply:
    """`FromRobot::Refused` (protocol 3): the answer to a `Configure` whose parameters were refused."""

    refusal: Refusal

    def debug(self) -> str:
        return f"Refused({self.refusal.debug()})"

    def describe(self) -> str:
        return self.refusal.describe()


def decode_from_robot(r: Reader, decode_command):
    """A `FromRobot` message. `decode_command(reader) -> (command, status)` reads the image's command
    payload (it ends with the Status); `MobileCommand` for the mobile images."""
    tag = r.u32()
    if tag == FromRobotTag.Command:
        command, status = decode_command(r)
        return CommandReply(command, status)
    if tag == FromRobotTag.Identity:
        return IdentityReply(Identity.decode_from(r))
    if tag == FromRobotTag.Rejected:
        return RejectedReply(Rejection.decode_from(r))
    if tag == FromRobotTag.Refused:
        return RefusedReply(Refusal.decode_from(r))
    raise DecodeError(f"FromRobot: unknown tag {tag}")


def mobile_command(r: Reader):
    c = MobileCommand.decode_from(r)
    return c, c.status


# --- building messages from the vectors' `means` text (debugfmt trees) ----------------------------


def from_debug(kind, v):
    """The value of `kind` that the `{:?}` tree `v` shows (the inverse of `debug`)."""
    from . import debugfmt as dbg

    if kind == F32:
        return v.as_float()
    if kind in (U8, U16, U32):
        return v.as_int()
    if kind == BOOL:
        if v.name not in ("true", "false"):
            raise ValueError(f"bool expected, got {v}")
        return v.name == "true"
    if kind == STR:
        if not isinstance(v, dbg.Str):
            raise ValueError(f"string expected, got {v}")
        return v.text
    if isinstance(kind, Array):
        if not isinstance(v, dbg.Seq) or len(v.items) != kind.n:
            raise ValueError(f"[_; {kind.n}] expected, got {v}")
        return [from_debug(kind.kind, x) for x in v.items]
    if isinstance(kind, Opt):
        if isinstance(v, dbg.Ident) and v.name == "None":
            return None
        if isinstance(v, dbg.Call) and v.name == "Some" and len(v.args) == 1:
            return from_debug(kind.kind, v.args[0])
        raise ValueError(f"Option expected, got {v}")
    if isinstance(kind, Union):
        if not isinstance(v, dbg.Call) or len(v.args) != 1:
            raise ValueError(f"{kind.name} variant expected, got {v}")
        for _, name, cls in kind.variants:
            if name == v.name:
                return from_debug(cls, v.args[0])
        raise ValueError(f"{kind.name} has no variant {v.name}")
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        return kind[v.name]
    if isinstance(kind, type) and issubclass(kind, Struct):
        name = kind.DEBUG_NAME or kind.__name__
        if not isinstance(v, dbg.Record) or v.name != name:
            raise ValueError(f"{name} {{ .. }} expected, got {v}")
        layout = kind.layout()
        if [n for n, _ in v.fields] != [n for n, _ in layout]:
            raise ValueError(f"{name}: fields {[n for n, _ in v.fields]}, expected {[n for n, _ in layout]}")
        return kind(**{n: from_debug(k, fv) for (n, k), (_, fv) in zip(layout, v.fields)})
    raise TypeError(f"unknown wire kind {kind!r}")


def to_robot_from_debug(image: Image, v):
    """`Hello`, `Tick`, `Sensors(..)` or `Configure(Configure { .. })` from its `{:?}` tree."""
    from . import debugfmt as dbg

    if isinstance(v, dbg.Ident) and v.name == "Hello":
        return Hello()
    if isinstance(v, dbg.Ident) and v.name == "Tick":
        return Tick()
    if isinstance(v, dbg.Call) and v.name == "Sensors":
        return Sensors(from_debug(image.sensors, v.args[0]))
    if isinstance(v, dbg.Call) and v.name == "Configure":
        rec = v.args[0]
        if not isinstance(rec, dbg.Record) or [n for n, _ in rec.fields] != ["control_rate_hz", "hold_ticks", "params"]:
            raise ValueError(f"Configure {{ control_rate_hz, hold_ticks, params }} expected, got {rec}")
        return Configure(
            from_debug(F32, rec.get("control_rate_hz")),
            from_debug(U16, rec.get("hold_ticks")),
            from_debug(image.params, rec.get("params")),
        )
    raise ValueError(f"not a ToRobot message: {v}")
