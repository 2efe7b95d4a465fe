"""The `ToRobot` messages (`Hello`, `Tick`, `Sensors`, `Configure`): their tags, encoding,
`{:?}`, decoding (what a robot reads), and building one from its `{:?}` tree."""

from dataclasses import dataclass
from enum import IntEnum

from ..debugfmt import fmt_f32
from ..postcard import DecodeError, Reader, Writer
from .image import Image
from .kinds import F32, U16, Struct, debug, from_debug, get, put


class ToRobotTag(IntEnum):
    Configure = 0
    Sensors = 1
    Tick = 2
    Hello = 3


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


def to_robot_from_debug(image: Image, v):
    """`Hello`, `Tick`, `Sensors(..)` or `Configure(Configure { .. })` from its `{:?}` tree."""
    from .. import debugfmt as dbg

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
