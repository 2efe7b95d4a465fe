"""The enums and flags of docs/protocol.md section 3 (`Mode`, `Role`, `Task`, the status flags)
and the reply layer every image shares: `Status`, `Identity`, `Rejection`, and protocol 3's
`Refusal` with its `Rule` and the sentence tacit prints for it."""

from dataclasses import dataclass
from enum import IntEnum

from ..debugfmt import fmt_number
from .kinds import F32, STR, U8, U16, U32, Opt, Struct, wire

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
