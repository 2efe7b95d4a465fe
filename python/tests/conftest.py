"""Shared paths and runs for the tacit package's tests."""

from pathlib import Path

import pytest

import tacit

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
A5 = SCENARIOS / "mobile" / "a5-closed-loop-backward-pos-1khz.toml"
B1 = SCENARIOS / "manipulator" / "b1-sinusoid-1d.toml"


@pytest.fixture(scope="session")
def a5_short() -> tacit.Run:
    """A5 at 1 kHz for its first 3 s, every tick traced."""
    return tacit.run(A5, duration_s=3.0)
