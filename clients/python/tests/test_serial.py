"""The serial transport (pyserial) on the follower image in QEMU with its UART on a pseudo-terminal
(`-chardev pty`), as a NUCLEO on /dev/ttyACM0 would be: a whole lockstep session whose replies
`tacit replay` answers byte for byte alike; a killed QEMU (the cable pulled) raises `SessionError`
naming the port; a port that does not exist is named.

Skipped, with the reason, when pyserial, qemu-system-arm, the image or target/release/tacit is missing."""

import re
import subprocess
import threading
import time

import pytest

from conftest import need_image, need_qemu, need_tacit
from tacit_client.session import SessionError, funnel_kept, run_on_port, write_outputs

serial = pytest.importorskip("serial", reason="pyserial is not installed (pip install pyserial)")

TICKS = 1000


class PtyBoard:
    """`image` in QEMU, its UART on a pty (QEMU says which on its stdout); killed on exit."""

    def __init__(self, image, qemu):
        self.proc = subprocess.Popen(
            [qemu, "-cpu", "cortex-m4", "-machine", "mps2-an386", "-display", "none", "-monitor", "none",
             "-semihosting-config", "enable=on,target=native", "-chardev", "pty,id=u0", "-serial", "chardev:u0",
             "-kernel", str(image)],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.port = None
        seen = []
        start = time.monotonic()
        while self.port is None and time.monotonic() - start < 20:
            line = self.proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            m = re.search(r"redirected to (/dev/pts/\d+)", line)
            if m:
                self.port = m.group(1)
        if self.port is None:
            self.close()
            pytest.fail(f"QEMU named no pty: {seen}")
        # Keep reading its output (the image's log), so that QEMU never blocks on a full pipe.
        threading.Thread(target=self.proc.stdout.read, daemon=True).start()

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def test_a_session_over_a_qemu_pty_matches_tacit_replay(tmp_path):
    qemu, image, tacit = need_qemu(), need_image("follower"), need_tacit()
    with PtyBoard(image, qemu) as board:
        r = run_on_port(board.port, ticks=TICKS, timeout=5.0)
    write_outputs(r, tmp_path)
    assert r.ticks == TICKS and r.stray == b"" and r.skipped_rejections == []
    assert not funnel_kept(r), funnel_kept(r)[:5]
    subprocess.run([tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "tacit-replies.bin"],
                   check=True, capture_output=True)
    ours = (tmp_path / "tacit-replies.bin").read_bytes()
    assert len(r.received) > 20 * TICKS
    assert ours == r.received, f"tacit replay differs from the firmware over the pty ({len(ours)} vs {len(r.received)} bytes)"


def test_a_board_killed_mid_session_names_the_port():
    qemu, image = need_qemu(), need_image("follower")
    with PtyBoard(image, qemu) as board:
        threading.Timer(1.0, board.close).start()
        with pytest.raises(SessionError, match=re.escape(board.port)):
            run_on_port(board.port, ticks=100_000, timeout=2.0)


def test_a_missing_port_is_named():
    with pytest.raises(SessionError, match="cannot open serial port /dev/tacit-no-such-port"):
        run_on_port("/dev/tacit-no-such-port", ticks=1, timeout=0.5)
