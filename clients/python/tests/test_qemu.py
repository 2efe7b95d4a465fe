"""The firmware in QEMU, driven by this package, against tacit's own in-process endpoint.

- A lockstep session: the follower image, configured from a1-follower-manoeuvres-1khz.toml, runs
  5000 ticks (5 s at 1 kHz) against this package's Scenario A plant. `tacit replay` is then fed the
  exact bytes this host sent, and its replies must equal, byte for byte, what the firmware answered.
  The follower must keep its funnel (mode Running every tick, no FUNNEL_EXIT flag after the first).
- The vectors: each firmware image is fed its section of docs/protocol-vectors.txt, send by send,
  and must answer exactly the published replies.
- Refusals (protocol 3): the follower image refuses a Configure before and while it runs with a
  `Refused` reply, which this package raises as `ConfigureRefused` with tacit's sentence; the image
  keeps its mode and its running configuration, and `tacit replay` answers the same bytes alike.
  The timer-driven follower refuses a rate above the most it sustains (2000 Hz) with
  `ABOVE_IMAGE_RATE`, in the words `tacit free-run` prints, and takes 2000 Hz.

Skipped, with the reason, when qemu-system-arm, an image or target/release/tacit is missing.
"""

import dataclasses
import socket
import subprocess
import tomllib

import pytest

from conftest import FILE_OF_SECTION, TIMER_IMAGES, VECTORS, need_image, need_qemu, need_tacit
from tacit_client import vectors
from tacit_client.frame import Splitter, decode_frame
from tacit_client.messages import (
    MOBILE_FOLLOWER,
    CommandReply,
    FollowerSensors,
    Hello,
    IdentityReply,
    Mode,
    Sensors,
    Tick,
    decode_from_robot,
    mobile_command,
)
from tacit_client.session import (
    DEFAULT_SCENARIO,
    ConfigureRefused,
    Link,
    Qemu,
    follower_configure,
    funnel_kept,
    run_in_qemu,
    write_outputs,
)

TICKS = 5000


def test_follower_session_matches_tacit_replay(tmp_path):
    qemu = need_qemu()
    image = need_image("follower")
    tacit = need_tacit()
    r = run_in_qemu(image, ticks=TICKS, qemu=qemu, log=tmp_path / "follower.log")
    write_outputs(r, tmp_path)
    assert r.ticks == TICKS
    assert r.configure_reply.status.mode == Mode.Ready
    assert r.skipped_rejections == [] and r.stray == b""
    # Every command answers the sensor frame sent just before its tick.
    assert [c for c in r.commands if not isinstance(c, CommandReply)] == []
    bad = funnel_kept(r)
    assert not bad, f"funnel not kept at {len(bad)} ticks: {bad[:5]}"
    # The plant's own truth: the bar stayed compressed, never past its limit.
    plant = tomllib.loads(DEFAULT_SCENARIO.read_text())["plant"]
    compression = [plant["natural_length_m"] - row["L"] for row in r.trace]
    assert 0.0 < min(compression) and max(compression) < plant["max_compression_m"]

    out = subprocess.run(
        [tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "tacit-replies.bin"],
        check=True, capture_output=True, text=True,
    )
    ours = (tmp_path / "tacit-replies.bin").read_bytes()
    assert len(r.received) > 100 * TICKS // 5
    assert ours == r.received, (
        f"tacit replay differs from the firmware: {len(ours)} vs {len(r.received)} bytes, first difference at "
        f"{next((i for i, (a, b) in enumerate(zip(ours, r.received)) if a != b), min(len(ours), len(r.received)))}"
        f" ({out.stdout.strip()})"
    )
    # And the replayed stream reads, with this package's decoder, as Identity, Ready, then one
    # Command per tick carrying the seq of that tick's sensor frame.
    frames = Splitter().feed(ours)
    replies = [decode_frame(f, lambda rd: decode_from_robot(rd, mobile_command)) for f in frames]
    assert len(replies) == TICKS + 2
    assert isinstance(replies[0][1], IdentityReply)
    assert [seq for seq, _ in replies[2:]] == r.sensor_seqs


SECTIONS = vectors.load(VECTORS)


@pytest.mark.parametrize("section", SECTIONS, ids=[s.name for s in SECTIONS])
def test_firmware_answers_the_vectors(section, tmp_path):
    qemu = need_qemu()
    image = need_image(FILE_OF_SECTION[section.name])
    with Qemu(image, qemu, log=tmp_path / "image.log") as q:
        received = bytearray()
        splitter = Splitter()
        for send in section.sends:
            q.sock.sendall(send.data)
            got = []
            while len(got) < len(send.replies):
                try:
                    chunk = q.sock.recv(4096)
                except socket.timeout:
                    pytest.fail(f"{send.label}: no reply within {q.timeout} s; QEMU: {q.why()}")
                assert chunk, f"{send.label}: the UART closed; QEMU: {q.why()}"
                received += chunk
                got += splitter.feed(chunk)
            assert [g.hex() + "00" for g in got] == [r.hex for r in send.replies], send.label
        # Nothing more: every `reply none` was none.
        q.sock.settimeout(0.3)
        try:
            extra = q.sock.recv(4096)
        except socket.timeout:
            extra = b""
        assert extra == b"", f"unexpected bytes after the last send: {extra.hex()}"
        assert bytes(received) == b"".join(r.data for s in section.sends for r in s.replies)


def test_follower_image_refuses_a_configure_and_keeps_running(tmp_path):
    qemu = need_qemu()
    image = need_image("follower")
    good = follower_configure(tomllib.loads(DEFAULT_SCENARIO.read_text()))
    no_gain = dataclasses.replace(good, params=dataclasses.replace(good.params, k_f_mps=0.0))
    too_fast = dataclasses.replace(good, control_rate_hz=2e6)
    sensors = Sensors(FollowerSensors(40.0, 8.0, 0.0, 0.0, 0.0))
    with Qemu(image, qemu, log=tmp_path / "follower.log") as q:
        link = Link(q.sock, MOBILE_FOLLOWER)
        _, ident = link.request(Hello())
        assert isinstance(ident, IdentityReply) and ident.identity.protocol == 3
        # Before any configuration: refused, the image stays Unconfigured.
        with pytest.raises(ConfigureRefused) as e:
            link.configure(no_gain)
        assert str(e.value) == "`k_f_mps` must be > 0"
        assert (e.value.param, e.value.rule_name, e.value.refusal.mode) == ("k_f_mps", "NOT_POSITIVE", Mode.Unconfigured)
        _, r = link.request(Tick())
        assert isinstance(r, CommandReply) and r.status.mode == Mode.Unconfigured
        # Configured and running ...
        link.configure(good)
        link.write(link.frame(sensors)[1])
        _, before = link.request(Tick())
        assert before.status.mode == Mode.Running, before.debug()
        # ... a refused Configure leaves it running on its configuration.
        with pytest.raises(ConfigureRefused) as e:
            link.configure(too_fast)
        assert str(e.value) == "`control_rate_hz` must lie in [1, 1000000]"
        assert e.value.refusal.mode == Mode.Running
        link.write(link.frame(sensors)[1])
        _, after = link.request(Tick())
        assert after.status.mode == Mode.Running and after.status.flags == 0, after.debug()
        assert link.skipped_rejections == [] and link.drain() == b""
        sent, received = bytes(link.sent), bytes(link.received)
    # tacit's in-process endpoint answers the same bytes with the same bytes.
    tacit = need_tacit()
    (tmp_path / "sent.bin").write_bytes(sent)
    subprocess.run([tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "replay.bin"],
                   check=True, capture_output=True)
    assert (tmp_path / "replay.bin").read_bytes() == received


def test_timer_follower_refuses_a_rate_it_cannot_sustain(tmp_path):
    """Section 3: a timer-driven image refuses a rate above its maximum, 2000 Hz on mps2-an386, with
    ABOVE_IMAGE_RATE. The sentence is the one `tacit free-run --rate-hz 5000` prints for it."""
    qemu = need_qemu()
    image = need_image("follower-timer", TIMER_IMAGES)
    cfg = follower_configure(tomllib.loads(DEFAULT_SCENARIO.read_text()))
    with Qemu(image, qemu, log=tmp_path / "follower-timer.log") as q:
        link = Link(q.sock, MOBILE_FOLLOWER)
        _, ident = link.request(Hello())
        assert isinstance(ident, IdentityReply) and ident.identity.protocol == 3, ident.debug()
        with pytest.raises(ConfigureRefused) as e:
            link.configure(dataclasses.replace(cfg, control_rate_hz=5000.0))
        assert str(e.value) == "`control_rate_hz` must be ≤ 2000 Hz, the most this image sustains"
        rf = e.value.refusal
        assert (rf.param, rf.rule_name, rf.hi, rf.mode) == ("control_rate_hz", "ABOVE_IMAGE_RATE", 2000.0, Mode.Unconfigured)
        _, ready = link.configure(dataclasses.replace(cfg, control_rate_hz=2000.0))
        assert ready.status.mode == Mode.Ready and ready.status.flags == 0, ready.debug()
