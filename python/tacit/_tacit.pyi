"""Type stubs of the native module (python/src); see tacit/__init__.py for the documented API."""

import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Source = Union[str, "os.PathLike[str]", Mapping[str, Any]]
"""A path, a shipped scenario's name, TOML text or a dict of the TOML document."""

FLAGS: Dict[str, int]
"""Every flag bit of a command's status, by name (SENSOR_FAULT, FUNNEL_EXIT_FORCE, …)."""
MODES: Dict[str, int]
"""Every mode by name, with its code (the high half of a trace's status word)."""

class ScenarioError(ValueError):
    """A scenario file was refused: ``str(e)`` is what ``tacit check`` prints."""

    path: str
    key: Optional[str]
    """The offending dotted key (``follower.k_f_mps``), or None when the refusal is not about one key."""
    reason: str
    """The refusal without the path and key."""
    assumption: Optional[str]
    """The thesis assumption violated (``"2.1"``), when the loader names one."""

class ConfigError(ValueError):
    """A controller refused its configuration; ``param`` names the offending key (None for a missing one)."""

    param: Optional[str]

class RunError(RuntimeError):
    """A run could not be carried out (a link error, an output that could not be written)."""

class Scenario:
    """A validated scenario of any kind; its parameters are read and set by dotted key, each set
    validated at once by the scenario's loader (``ScenarioError``, nothing changed)."""

    @property
    def path(self) -> Optional[Path]:
        """The file it was loaded from; None for TOML text or a dict."""
    @property
    def overrides(self) -> List[str]:
        """The overrides set on it, as ``tacit run --set`` takes them (``follower.k_f_mps=0.3``)."""
    def keys(self) -> List[str]:
        """Every dotted key of the effective TOML (array elements of tables by index)."""
    def to_toml(self) -> str:
        """The effective scenario as TOML text (the file's, overrides applied, comments kept)."""
    def __contains__(self, key: str) -> bool: ...
    def __getitem__(self, key: str) -> Any:
        """The value at a dotted key; tables come as read-only mappings, arrays as tuples."""
    def __setitem__(self, key: str, value: Any) -> None:
        """Sets one value, validated at once; raises ``ScenarioError`` (with ``key``) if refused."""
    def set(self, values: Optional[Mapping[str, Any]] = None, **kwargs: Any) -> "Scenario":
        """Sets several values at once (keywords: ``follower__k_f_mps=0.3``); all or nothing."""
    @property
    def kind(self) -> str:
        """``mobile``, ``manipulator-1d``, ``manipulator-1d-team``, ``manipulator-planar``, ``manipulator-spatial`` or ``manipulator-planar-team`` (B6)."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def control_rate_hz(self) -> float: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def hold_ticks(self) -> int: ...
    @property
    def steps(self) -> int: ...
    @property
    def has_faults(self) -> bool: ...
    @property
    def initial_joints(self) -> Mapping[str, Mapping[str, Tuple[float, ...]]]:
        """B2/B3: ``{"leader": {"q": (...), "qd": (...)}, "follower": {...}}``, the arms' initial joints (read-only)."""
    @property
    def follower_params(self) -> Mapping[str, Any]:
        """The ``[follower]`` table as ``Follower.configure`` / ``ManipFollower.configure`` take it (read-only)."""
    @property
    def leader_params(self) -> Mapping[str, Any]:
        """The ``[leader]`` table as ``Leader.configure`` / ``ManipLeader.configure`` take it (read-only)."""

def load(source: _Source, overrides: Optional[Mapping[str, Any]] = None) -> Scenario:
    """Loads and validates a scenario (a path, a shipped name, TOML text or a dict), ``overrides``
    (``{dotted key: value}``) applied first; raises ``ScenarioError``."""

def check(source: _Source, link: str = "inproc", overrides: Optional[Mapping[str, Any]] = None) -> str:
    """``tacit check`` of one scenario: its ``ok`` line, or ``ScenarioError``."""

def list_scenarios() -> List[Tuple[str, str, str, str]]:
    """The shipped scenarios: (name, kind, description, path under ``scenarios/``)."""

def run(
    scenario: Union[Scenario, _Path],
    link: str = "inproc",
    duration_s: Optional[float] = None,
    trace_every: Optional[int] = None,
    out: Optional[str] = None,
    plots: bool = False,
    mcap: bool = False,
    trace_format: str = "csv",
) -> Tuple[str, List[str], List[npt.NDArray[np.float64]], Optional[str], List[Path]]:
    """The run's summary.json text, trace column names, columns, trace.columns.json text and kept files
    (see ``tacit.run``)."""

class Command:
    """A unicycle's command (Scenario A)."""

    @property
    def u_mps(self) -> float: ...
    @property
    def r_radps(self) -> float: ...
    @property
    def mode(self) -> str:
        """``Running``, ``Stopped``, ``Fault``, ``Unconfigured``, ``Ready`` or ``LinkLost``."""
    @property
    def flags(self) -> int: ...
    @property
    def flag_names(self) -> List[str]: ...
    @property
    def funnel_margin(self) -> float: ...
    @property
    def status_word(self) -> int:
        """``mode << 16 | flags``, as the trace's ``status_l`` / ``status_f`` hold it."""

class ManipCommand:
    """A manipulator's command (Scenario B1)."""

    @property
    def force_n(self) -> float: ...
    @property
    def desired_m(self) -> float: ...
    @property
    def object_mass_kg(self) -> float: ...
    @property
    def mode(self) -> str: ...
    @property
    def flags(self) -> int: ...
    @property
    def flag_names(self) -> List[str]: ...
    @property
    def funnel_margin(self) -> float: ...
    @property
    def status_word(self) -> int: ...

class Follower:
    """Scenario A's follower."""

    def __init__(self) -> None: ...
    def configure(self, control_rate_hz: float, params: Dict[str, Any], hold_ticks: int = 20) -> None:
        """Validates and applies the ``[follower]`` keys; raises ``ConfigError``."""
    def step(
        self,
        force_n: float,
        torque_nm: float,
        odom_x_m: float = 0.0,
        odom_y_m: float = 0.0,
        odom_theta_rad: float = 0.0,
    ) -> Command:
        """One control period (inputs rounded to f32)."""
    @property
    def tick(self) -> int: ...
    @property
    def configured(self) -> bool: ...

class Leader:
    """Scenario A's leader (law ``open-loop``, ``closed-loop``, ``scripted`` or ``tracking``)."""

    def __init__(self) -> None: ...
    def configure(self, control_rate_hz: float, params: Dict[str, Any], hold_ticks: int = 20) -> None:
        """Validates and applies the ``[leader]`` keys, with ``law``; raises ``ConfigError``."""
    def step(self, x_m: float, y_m: float, theta_rad: float, phi_l_rad: float) -> Command:
        """One control period (inputs rounded to f32)."""
    @property
    def tick(self) -> int: ...
    @property
    def configured(self) -> bool: ...

class ManipLeader:
    """Scenario B1's leader."""

    def __init__(self) -> None: ...
    def configure(self, control_rate_hz: float, params: Dict[str, Any], hold_ticks: int = 20) -> None: ...
    def step(self, position_m: float, velocity_mps: float, force_n: float) -> ManipCommand: ...
    @property
    def tick(self) -> int: ...
    @property
    def configured(self) -> bool: ...

class ManipFollower:
    """Scenario B1's follower."""

    def __init__(self) -> None: ...
    def configure(self, control_rate_hz: float, params: Dict[str, Any], hold_ticks: int = 20) -> None: ...
    def step(self, position_m: float, velocity_mps: float, force_n: float) -> ManipCommand: ...
    @property
    def tick(self) -> int: ...
    @property
    def configured(self) -> bool: ...

_Floats = Union[List[float], Tuple[float, ...], npt.NDArray[np.float64]]

class _ArmCommand:
    @property
    def torque(self) -> npt.NDArray[np.float64]:
        """τ_i, one per joint."""
    @property
    def task_force(self) -> npt.NDArray[np.float64]:
        """U_i of (3.10), one per task coordinate."""
    @property
    def desired(self) -> npt.NDArray[np.float64]:
        """p_dl, or the follower's estimate p_df."""
    @property
    def mode(self) -> str: ...
    @property
    def flags(self) -> int: ...
    @property
    def flag_names(self) -> List[str]: ...
    @property
    def funnel_margin(self) -> float: ...
    @property
    def status_word(self) -> int: ...

class PlanarArmCommand(_ArmCommand):
    """A B2 arm's command (3 task coordinates, 6 joints)."""

class SpatialArmCommand(_ArmCommand):
    """A B3 arm's command (6 task coordinates, 9 joints)."""

class _Arm:
    def __init__(self) -> None: ...
    def configure(self, control_rate_hz: float, params: Dict[str, Any], hold_ticks: int = 20) -> None: ...
    @property
    def tick(self) -> int: ...
    @property
    def configured(self) -> bool: ...

class PlanarArmLeader(_Arm):
    """Scenario B2's leader arm."""

    def step(self, q: _Floats, qd: _Floats, wrench: _Floats) -> PlanarArmCommand: ...

class PlanarArmFollower(_Arm):
    """Scenario B2's follower arm."""

    def step(self, q: _Floats, qd: _Floats, wrench: _Floats) -> PlanarArmCommand: ...

class SpatialArmLeader(_Arm):
    """Scenario B3's leader arm."""

    def step(self, q: _Floats, qd: _Floats, wrench: _Floats) -> SpatialArmCommand: ...

class SpatialArmFollower(_Arm):
    """Scenario B3's follower arm."""

    def step(self, q: _Floats, qd: _Floats, wrench: _Floats) -> SpatialArmCommand: ...
