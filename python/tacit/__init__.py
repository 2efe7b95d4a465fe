"""The tacit simulator and controllers from Python.

- ``load(source, overrides=...)`` / ``check(source)``: a scenario of any kind ``tacit run`` takes
  (a path, a shipped name, TOML text or a dict), validated; a refusal raises ``ScenarioError``
  with the message ``tacit check`` prints and the offending ``key``. Its parameters are read and
  set by dotted key: ``sc["follower.k_f_mps"] = 0.3``, each set validated at once.
- ``list()``: the shipped scenarios, with their name, kind and description.
- ``run(scenario, link="inproc")``: the run, its trace as NumPy columns (``Run.trace``) and its
  summary.json as a dict (``Run.summary``).
- ``Follower``, ``Leader`` (Scenario A), ``ManipLeader``, ``ManipFollower`` (B1) and the arms
  ``PlanarArmLeader``/``PlanarArmFollower`` (B2), ``SpatialArmLeader``/``SpatialArmFollower`` (B3):
  the controllers themselves, ``configure(...)`` once and ``step(...)`` once per control period.
"""

from __future__ import annotations

import builtins
import json
import os
from typing import Any, Dict, Iterator, List, Mapping, NamedTuple, Optional, Union

import numpy as np

from . import _tacit
from ._tacit import (
    FLAGS,
    MODES,
    Command,
    ConfigError,
    Follower,
    Leader,
    ManipCommand,
    ManipFollower,
    ManipLeader,
    PlanarArmCommand,
    PlanarArmFollower,
    PlanarArmLeader,
    RunError,
    Scenario,
    ScenarioError,
    SpatialArmCommand,
    SpatialArmFollower,
    SpatialArmLeader,
    check,
    load,
)
from ._views import ReadOnly

__all__ = [
    "FLAGS",
    "MODES",
    "Command",
    "ConfigError",
    "Follower",
    "Leader",
    "ManipCommand",
    "ManipFollower",
    "ManipLeader",
    "PlanarArmCommand",
    "PlanarArmFollower",
    "PlanarArmLeader",
    "Run",
    "RunError",
    "Scenario",
    "ScenarioError",
    "SpatialArmCommand",
    "SpatialArmFollower",
    "SpatialArmLeader",
    "ReadOnly",
    "Shipped",
    "Trace",
    "check",
    "list",
    "load",
    "run",
]


class Trace(Mapping[str, np.ndarray]):
    """A run's trace.csv: column name → 1-D float64 array, one row per traced tick."""

    def __init__(self, columns: List[str], arrays: List[np.ndarray], info: Optional[Dict[str, Any]] = None) -> None:
        self._columns = builtins.list(columns)
        self._data: Dict[str, np.ndarray] = dict(zip(self._columns, arrays))
        described = (info or {}).get("columns", [])
        self._units: Dict[str, str] = {c["name"]: c["unit"] for c in described}
        self._meanings: Dict[str, str] = {c["name"]: c["meaning"] for c in described}
        self.info: Dict[str, Any] = info or {}
        """trace.columns.json as a dict (empty if the run wrote none)."""

    @property
    def units(self) -> Dict[str, str]:
        """Each column's unit, from trace.columns.json."""
        return dict(self._units)

    @property
    def meanings(self) -> Dict[str, str]:
        """What each column holds, from trace.columns.json."""
        return dict(self._meanings)

    @property
    def columns(self) -> List[str]:
        """The column names, in the file's order."""
        return builtins.list(self._columns)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; the trace has {', '.join(self._columns)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @property
    def rows(self) -> int:
        """Rows (traced ticks)."""
        return len(self._data[self._columns[0]]) if self._columns else 0

    def to_numpy(self) -> np.ndarray:
        """The trace as one 2-D array, rows × columns (in ``columns`` order)."""
        return np.column_stack([self._data[c] for c in self._columns])

    def integer_columns(self) -> List[str]:
        """The columns that hold integers: the status words (unit ``bits``, ``mode << 16 | flags``)."""
        return [c for c in self._columns if self._units.get(c) == "bits" or c.startswith("status_")]

    def _typed(self, name: str) -> np.ndarray:
        """Column ``name``, as int64 if it holds integers (exact: they are below 2²⁴)."""
        a = self._data[name]
        if name in self.integer_columns():
            return a.astype(np.int64)
        return a

    def to_pandas(self, index: Optional[str] = "t") -> Any:  # a pandas.DataFrame; Any so that pandas stays optional
        """The trace as a pandas DataFrame (needs pandas): indexed by ``index`` (the time ``t``
        unless told; None keeps a RangeIndex), the status words as int64, and ``df.attrs`` holding
        ``units`` and ``meanings`` by column (from trace.columns.json) and the trace's ``kind``."""
        try:
            import pandas as pd  # type: ignore[import-untyped, unused-ignore]
        except ImportError as e:
            raise ImportError("Trace.to_pandas needs pandas: pip install pandas") from e
        df = pd.DataFrame({c: self._typed(c) for c in self._columns})
        if index is not None:
            if index not in self._data:
                raise KeyError(f"no column {index!r} to index by; the trace has {', '.join(self._columns)}")
            df = df.set_index(index)
        df.attrs["units"] = dict(self._units)
        df.attrs["meanings"] = dict(self._meanings)
        df.attrs["kind"] = self.info.get("kind")
        return df

    def to_polars(self) -> Any:  # a polars.DataFrame
        """The trace as a polars DataFrame (needs polars), the status words as int64."""
        try:
            import polars as pl  # type: ignore[import-not-found, unused-ignore]
        except ImportError as e:
            raise ImportError("Trace.to_polars needs polars: pip install polars") from e
        return pl.DataFrame({c: self._typed(c) for c in self._columns})

    def to_arrow(self) -> Any:  # a pyarrow.Table
        """The trace as a pyarrow Table (needs pyarrow), typed as trace.parquet is: float64 columns,
        the status words as uint32, each field's ``unit`` and ``meaning`` as its metadata, the
        trace's ``kind`` as the schema's (``tacit.kind``)."""
        try:
            import pyarrow as pa  # type: ignore[import-not-found, unused-ignore]
        except ImportError as e:
            raise ImportError("Trace.to_arrow needs pyarrow: pip install pyarrow") from e
        ints = set(self.integer_columns())
        fields, arrays = [], []
        for c in self._columns:
            kind = pa.uint32() if c in ints else pa.float64()
            meta = {"unit": self._units.get(c, ""), "meaning": self._meanings.get(c, "")}
            fields.append(pa.field(c, kind, nullable=False, metadata=meta))
            arrays.append(pa.array(self._data[c].astype(np.uint32) if c in ints else self._data[c], type=kind))
        kind_name = self.info.get("kind")
        schema = pa.schema(fields, metadata=None if kind_name is None else {"tacit.kind": str(kind_name)})
        return pa.Table.from_arrays(arrays, schema=schema)

    def __repr__(self) -> str:
        return f"Trace({self.rows} rows × {len(self._columns)} columns: {', '.join(self._columns)})"


class Run:
    """One finished run: its summary (summary.json as a dict), its trace, the files it kept."""

    def __init__(self, summary: Dict[str, Any], trace: Trace, files: List[str]) -> None:
        self.summary = summary
        self.trace = trace
        self.files = files

    @property
    def status(self) -> str:
        """``"ok"``, or ``"failed"`` when a claim did not hold or the run stopped early."""
        return str(self.summary["status"])

    @property
    def failures(self) -> List[str]:
        """Why the run failed; empty if it did not."""
        return builtins.list(self.summary.get("failures", []))

    @property
    def ok(self) -> bool:
        """Whether the status is ``"ok"``."""
        return self.status == "ok"

    def __repr__(self) -> str:
        return f"Run({self.summary.get('scenario')!r}, status={self.status!r}, {self.trace.rows} rows)"


def run(
    scenario: Union[Scenario, str, "os.PathLike[str]"],
    link: str = "inproc",
    *,
    duration_s: Optional[float] = None,
    trace_every: Optional[int] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    plots: bool = False,
    mcap: bool = False,
    trace_format: str = "csv",
) -> Run:
    """Runs a scenario (a loaded ``Scenario``, a path or a shipped name) to the end on ``link``
    (``"inproc"`` or ``"bytes"``), as ``tacit run`` does.

    ``duration_s`` sets ``sim.duration_s`` (an override, recorded as one); ``trace_every`` keeps
    every n-th tick (and the last); by default, as ``tacit run``, at most 1,000 rows per simulated
    second (every ⌈rate / 1000⌉-th tick; ``trace_every=1`` keeps every tick). The folder records
    the run's overrides in summary.json (and with any, the effective scenario as scenario.toml). The run writes into ``out`` (kept, with figures if ``plots`` and trace.mcap if
    ``mcap``) or a temporary folder (removed); its trace.csv, trace.columns.json and summary.json
    are read back. ``trace_format`` is ``tacit run --trace-format``: ``"csv"``, ``"parquet"``
    (trace.parquet instead of trace.csv, read back from it) or ``"both"``. A run whose claims fail returns
    normally with ``status == "failed"``; a run that cannot be carried out raises ``RunError``, a
    file that is refused raises ``ScenarioError``. The GIL is released while it runs.
    """
    text, columns, arrays, info, files = _tacit.run(
        scenario,
        link=link,
        duration_s=duration_s,
        trace_every=trace_every,
        out=None if out is None else os.fspath(out),
        plots=plots,
        mcap=mcap,
        trace_format=trace_format,
    )
    trace = Trace(columns, arrays, None if info is None else json.loads(info))
    return Run(json.loads(text), trace, [os.fspath(f) for f in files])


class Shipped(NamedTuple):
    """A shipped scenario, as ``tacit list`` names it."""

    name: str
    """The name ``load`` and ``tacit run`` take (the file's stem)."""
    kind: str
    description: str
    path: str
    """Its path under ``scenarios/``."""


def list() -> List[Shipped]:  # noqa: A001 (tacit.list, as `tacit list`)
    """The shipped scenarios, one ``Shipped(name, kind, description, path)`` each, in ``tacit list``'s order."""
    return [Shipped(*s) for s in _tacit.list_scenarios()]
