"""The messages, written out by hand from docs/protocol.md section 3 and the schema files of the two
mobile images (docs/protocol-schema/mobile-follower.txt, mobile-leader.txt).

A struct is a dataclass whose fields carry their wire type (`wire(F32)`, ...); it encodes as its
fields in declaration order. `repr_debug` writes a value the way the vectors' `means` lines do
(Rust's `{:?}`).

This package re-exports every name; its modules hold them by concept:

- `kinds`: the wire kinds, the `Struct` base, and the generic encode, decode, `{:?}` and `from_debug`.
- `reply`: the enums and flags of section 3, and the reply layer every image shares (`Status`,
  `Identity`, `Rejection`, `Refusal` and its `Rule`).
- `mobile`: the mobile images' payloads and `LEADER_PARAMS`.
- `image`: `Image` and the two mobile images.
- `to_robot`: `Hello`, `Tick`, `Sensors`, `Configure`, their decoding and `to_robot_from_debug`.
- `from_robot`: the replies and `decode_from_robot`, `mobile_command`."""

from ..debugfmt import fmt_f32, fmt_number, fmt_str
from ..postcard import DecodeError, Reader, Writer
from .from_robot import (
    CommandReply,
    FromRobotTag,
    IdentityReply,
    RefusedReply,
    RejectedReply,
    decode_from_robot,
    mobile_command,
)
from .image import MOBILE_FOLLOWER, MOBILE_LEADER, Image
from .kinds import BOOL, F32, STR, U8, U16, U32, Array, Opt, Struct, Union, debug, from_debug, get, put, wire
from .mobile import (
    LEADER_PARAMS,
    MAX_TURNS,
    ClosedLoopParams,
    FollowerParams,
    FollowerSensors,
    LeaderSensors,
    MobileCommand,
    OpenLoopParams,
    ScriptedParams,
    Shaping,
    TrackingParams,
    Turn,
)
from .reply import (
    _SENTENCES,
    CONFIG_REJECTED,
    FLAGS,
    FRAME_ERROR,
    FUNNEL_EXIT_FORCE,
    FUNNEL_EXIT_TORQUE,
    LINK_LOST,
    MASS_PROJECTED,
    NON_FINITE,
    NOT_CONFIGURED,
    OVERRUN,
    SATURATED,
    SENSOR_FAULT,
    SINGULAR,
    STALE,
    Identity,
    Mode,
    Refusal,
    Rejection,
    Role,
    Rule,
    Status,
    Task,
    flag_names,
)
from .to_robot import Configure, Hello, Sensors, Tick, ToRobotTag, decode_to_robot, to_robot_from_debug
