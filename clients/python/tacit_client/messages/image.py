"""`Image`: what one firmware image speaks (its task, role and payload types), and the two mobile
images, `MOBILE_FOLLOWER` and `MOBILE_LEADER`."""

from dataclasses import dataclass

from .mobile import LEADER_PARAMS, FollowerParams, FollowerSensors, LeaderSensors, MobileCommand
from .reply import Role, Task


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
