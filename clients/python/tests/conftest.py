import os
import shutil
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

REPO = HERE.parents[2]
DOCS = REPO / "docs"
VECTORS = DOCS / "protocol-vectors.txt"
SCHEMAS = DOCS / "protocol-schema"
# $TACIT_FIRMWARE_DIR as tacit itself reads it; $TACIT_BIN for another build of the CLI.
IMAGES = Path(os.environ.get("TACIT_FIRMWARE_DIR") or REPO / "boards/mps2-an386/target/thumbv7em-none-eabihf/release")
# The timer-driven images (`cargo xtask firmware` builds them beside the lockstep ones).
TIMER_IMAGES = REPO / "boards/mps2-an386/target/timer/thumbv7em-none-eabihf/release"
TACIT = Path(os.environ.get("TACIT_BIN") or REPO / "target/release/tacit")

# Which firmware image (file name, and `tacit replay --image` value) speaks which section's protocol.
# protocol.md names images by (task, role) only; these are the names under boards/mps2-an386/src/bin.
IMAGE_OF_SECTION = {
    "mobile-follower": "follower",
    "mobile-leader": "leader",
    "coordinate-follower": "manip-follower",
    "coordinate-leader": "manip-leader",
    "planar-follower": "arm-follower",
    "planar-leader": "arm-leader",
    "spatial-follower": "spatial-follower",
    "spatial-leader": "spatial-leader",
}
# The image files, where their names differ from `tacit replay --image`'s: B3's spatial images.
FILE_OF_SECTION = {**IMAGE_OF_SECTION, "spatial-follower": "arm6-follower", "spatial-leader": "arm6-leader"}


def need_tacit():
    if not TACIT.is_file():
        pytest.skip(f"{TACIT} is missing: build it with `cargo build --release -p tacit-sim`")
    return TACIT


def need_qemu():
    q = shutil.which("qemu-system-arm")
    if q is None:
        pytest.skip("qemu-system-arm is not on PATH (Debian: apt-get install qemu-system-arm)")
    return q


def need_image(name: str, directory: Path | None = None) -> Path:
    p = (directory or IMAGES) / name
    if not p.is_file():
        pytest.skip(f"firmware image {p} is missing: build the images with `cargo xtask firmware`")
    return p
