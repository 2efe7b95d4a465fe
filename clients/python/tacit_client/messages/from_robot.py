"""The `FromRobot` messages (`Command`, `Identity`, `Rejected`, `Refused`): their tags, the reply
classes, and decoding them (what a host reads)."""

from dataclasses import dataclass
from enum import IntEnum

from ..postcard import DecodeError, Reader
from .mobile import MobileCommand
from .reply import Identity, Refusal, Rejection, Status


class FromRobotTag(IntEnum):
    Command = 0
    Identity = 1
    Rejected = 2
    Refused = 3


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
