"""What the trace read-back tests share: the checkout and the `tacit` binary they run
($TACIT_BIN, else target/release/tacit, or under $CARGO_TARGET_DIR)."""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def tacit_bin() -> Path:
    if os.environ.get("TACIT_BIN"):
        return Path(os.environ["TACIT_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "tacit"
