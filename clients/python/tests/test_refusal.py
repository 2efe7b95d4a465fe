"""Protocol 3's answer to a refused `Configure`: `FromRobot::Refused(Refusal { .. })`
(docs/protocol.md section 3), as this package reads it, prints it and raises it.

- postcard's `str` (a varint length, then UTF-8), which only `Refusal` uses.
- The sentence of every rule, from section 3's table; an unknown rule is reported by its code.
- A session's `configure` raises `ConfigureRefused`, carrying the key and the rule and printing the
  sentence, when the robot answers `Refused` (the robot here is the vectors' published bytes).
- Against tacit itself (skipped without target/release/tacit): Configures that break each rule are
  fed to `tacit replay`; every answer is a `Refused` whose sentence, as this package writes it, is the
  one `tacit check` prints for the same values in a scenario file.
"""

import math
import re
import socket
import subprocess
import tomllib

import pytest

from conftest import VECTORS, need_tacit
from tacit_client import vectors
from tacit_client.frame import Splitter, decode_frame, encode_frame
from tacit_client.messages import (
    MOBILE_FOLLOWER,
    Configure,
    FollowerParams,
    Mode,
    Refusal,
    RefusedReply,
    Rule,
    decode_from_robot,
    mobile_command,
)
from tacit_client.postcard import DecodeError, Reader, Writer
from tacit_client.session import DEFAULT_SCENARIO, ConfigureRefused, Link, SessionError, follower_configure


def refusal(param="k_f_mps", rule=Rule.NOT_POSITIVE, other="", lo=0.0, hi=0.0):
    return Refusal(param, int(rule), other, lo, hi, Mode.Unconfigured, 0)


# --- postcard str -----------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["", "k_f_mps", "impedance.target_inertia_ratio", "ρ_f0", "x" * 200])
def test_str_round_trip(text):
    data = Writer().str(text).bytes()
    n = len(text.encode())
    assert data == Writer().u32(n).bytes() + text.encode()
    r = Reader(data)
    assert r.str() == text and r.remaining() == 0


def test_str_too_short_or_not_utf8():
    with pytest.raises(DecodeError):
        Reader(bytes([5]) + b"abc").str()
    with pytest.raises(DecodeError):
        Reader(bytes([2, 0xC3, 0x28])).str()


def test_refusal_wire_layout():
    """Refusal { param: str, rule: u8, other: str, lo: f32, hi: f32, mode: Mode, frame_errors: u16 }."""
    rf = Refusal("control_rate_hz", 7, "", 1.0, 2000.0, Mode.Running, 300)
    want = (
        bytes([15]) + b"control_rate_hz" + bytes([7, 0]) + bytes.fromhex("0000803f") + bytes.fromhex("0000fa44")
        + bytes([1]) + bytes.fromhex("ac02")
    )
    assert rf.encode() == want
    assert Refusal.decode_from(Reader(want)) == rf


# --- the sentences (section 3's table) ---------------------------------------------------------------


@pytest.mark.parametrize(
    "rf,sentence",
    [
        (refusal("k_f_mps", Rule.NOT_FINITE), "`k_f_mps` must be a finite number"),
        (refusal("k_f_mps", Rule.NOT_POSITIVE), "`k_f_mps` must be > 0"),
        (
            refusal("eigenvalues_per_s", Rule.NOT_NEGATIVE),
            "`eigenvalues_per_s` must be < 0 (eigenvalues must lie in the open left half-plane)",
        ),
        (refusal("rho_f0_n", Rule.AT_LEAST, "rho_f_inf_n"), "`rho_f0_n` must be ≥ `rho_f_inf_n`"),
        (refusal("rho_tau0_nm", Rule.AT_MOST, "torque_max_nm"), "`rho_tau0_nm` must be ≤ `torque_max_nm`"),
        (refusal("force_max_n", Rule.ABOVE, "force_desired_n"), "`force_max_n` must be > `force_desired_n`"),
        (refusal("load_share", Rule.OUT_OF_RANGE, lo=0.0, hi=1.0), "`load_share` must lie in [0, 1]"),
        (refusal("gain", Rule.OUT_OF_RANGE, lo=0.5, hi=1e-6), "`gain` must lie in [0.5, 1e-6]"),
        (
            refusal("control_rate_hz", Rule.ABOVE_IMAGE_RATE, lo=1.0, hi=2000.0),
            "`control_rate_hz` must be ≤ 2000 Hz, the most this image sustains",
        ),
    ],
    ids=lambda v: v.rule_name if isinstance(v, Refusal) else None,
)
def test_sentence_of_every_rule(rf, sentence):
    assert rf.describe() == sentence
    assert str(ConfigureRefused(rf, 1)) == sentence


def test_every_rule_has_a_sentence():
    for rule in Rule:
        text = refusal("p", rule, "o", 1.0, 2.0).describe()
        assert text.startswith("`p` must ") and "rule" not in text


def test_an_unknown_rule_is_reported_by_its_code():
    rf = refusal("p", 0)
    rf.rule = 200
    assert rf.rule_name is None
    assert "200" in rf.describe() and "`p`" in rf.describe()


# --- a session's configure raises the refusal ------------------------------------------------------


def vector_exchange(section_name: str, label: str):
    section = next(s for s in vectors.load(VECTORS) if s.name == section_name)
    return next(s for s in section.sends if s.label == label)


def test_configure_raises_configure_refused():
    """The robot is the vectors' bytes: it answers the section's refused Configure (seq 1) with its
    published Refused reply; the host must send exactly the published Configure."""
    send = vector_exchange("mobile-follower", "configure-refused")
    host, robot = socket.socketpair()
    with host, robot:
        host.settimeout(2.0)
        robot.sendall(send.replies[0].data)
        link = Link(host, MOBILE_FOLLOWER)
        link.seq = 1
        tree_params = FollowerParams(**{
            n: float(v) for n, v in re.findall(r"(\w+): ([-\d.e]+)", send.means.split("params: ", 1)[1])
        })
        with pytest.raises(ConfigureRefused) as caught:
            link.configure(Configure(1000.0, 3, tree_params))
        assert bytes(link.sent).hex() == send.hex
    e = caught.value
    assert str(e) == "`k_f_mps` must be > 0"
    assert (e.param, e.rule, e.rule_name, e.seq) == ("k_f_mps", 1, "NOT_POSITIVE", 1)
    assert e.refusal.mode == Mode.Unconfigured and e.refusal.frame_errors == 0
    assert isinstance(e, SessionError)


# --- against tacit: tacit replay's Refused replies, tacit check's sentences --------------------------


def scenario_with(table: str, key: str, value: float) -> str:
    """The shipped a1 scenario's text with one key of one table set to `value`."""
    out, current = [], None
    for line in DEFAULT_SCENARIO.read_text().split("\n"):
        m = re.match(r"^\[(\w+)\]", line)
        if m:
            current = m.group(1)
        if current == table and re.match(rf"^{key}\s*=", line):
            line = f"{key} = {'nan' if math.isnan(value) else repr(value)}"
        out.append(line)
    return "\n".join(out)


# Follower parameters that break one rule each (a1's values otherwise), and the rule the robot names.
BREAKS = [
    ("k_f_mps", math.nan, Rule.NOT_FINITE),
    ("k_f_mps", 0.0, Rule.NOT_POSITIVE),
    ("force_range_n", -1.0, Rule.NOT_POSITIVE),
    ("rho_f_inf_n", 60.0, Rule.AT_LEAST),
    ("rho_tau0_nm", 40.0, Rule.AT_MOST),
    ("force_max_n", 5.0, Rule.ABOVE),
    ("k_f_mps", 1e38, Rule.OUT_OF_RANGE),
    ("k_tau_radps", 1e38, Rule.OUT_OF_RANGE),
]


@pytest.mark.parametrize("key,value,rule", BREAKS, ids=[f"{k}={v}" for k, v, _ in BREAKS])
def test_refusals_agree_with_tacit(key, value, rule, tmp_path):
    tacit = need_tacit()
    text = scenario_with("follower", key, value)
    cfg = follower_configure(tomllib.loads(text))
    sent = encode_frame(0, cfg.encode(MOBILE_FOLLOWER))
    (tmp_path / "sent.bin").write_bytes(sent)
    subprocess.run([tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "out.bin"],
                   check=True, capture_output=True)
    frames = Splitter().feed((tmp_path / "out.bin").read_bytes())
    assert len(frames) == 1
    seq, reply = decode_frame(frames[0], lambda r: decode_from_robot(r, mobile_command))
    assert seq == 0 and isinstance(reply, RefusedReply), reply.debug()
    rf = reply.refusal
    assert (rf.rule_name, rf.mode, rf.frame_errors) == (rule.name, Mode.Unconfigured, 0), rf.debug()
    # tacit check says it of the file's key, `follower.<param>`; the rest of the sentence is the robot's.
    (tmp_path / "s.toml").write_text(text)
    out = subprocess.run([tacit, "check", tmp_path / "s.toml"], capture_output=True, text=True)
    assert out.returncode == 2, out
    said = out.stdout.strip().split("\n")[0] or out.stderr.strip().split("\n")[0]
    said = said.split(": ", 1)[1].replace("`follower.", "`", 1)
    assert rf.describe() == said, f"robot: {rf.debug()}"


@pytest.mark.parametrize("rate", [0.5, 2e6, math.inf])
def test_a_rate_out_of_range_is_refused_with_its_bounds(rate, tmp_path):
    """Section 3: every controller accepts 1 Hz to 1 MHz; the lockstep follower refuses the rest with
    OUT_OF_RANGE and the bounds (NOT_FINITE for a non-finite rate)."""
    tacit = need_tacit()
    cfg = follower_configure(tomllib.loads(DEFAULT_SCENARIO.read_text()))
    cfg.control_rate_hz = rate
    (tmp_path / "sent.bin").write_bytes(encode_frame(7, cfg.encode(MOBILE_FOLLOWER)))
    subprocess.run([tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "out.bin"],
                   check=True, capture_output=True)
    (frame,) = Splitter().feed((tmp_path / "out.bin").read_bytes())
    seq, reply = decode_frame(frame, lambda r: decode_from_robot(r, mobile_command))
    assert seq == 7 and isinstance(reply, RefusedReply), reply.debug()
    rf = reply.refusal
    assert rf.param == "control_rate_hz", rf.debug()
    if math.isfinite(rate):
        assert (rf.rule_name, rf.lo, rf.hi) == ("OUT_OF_RANGE", 1.0, 1e6), rf.debug()
        assert rf.describe() == "`control_rate_hz` must lie in [1, 1000000]"
    else:
        assert rf.rule_name == "NOT_FINITE", rf.debug()


def test_refused_keeps_the_mode_and_a_pending_frame_error(tmp_path):
    """Section 3: a refused Configure leaves the robot's mode (that of the last command it answered:
    Unconfigured, Ready, Running, Fault, LinkLost) and its configuration; a FRAME_ERROR pending
    before it is reported on the next command, not lost with the refusal."""
    from tacit_client.messages import FollowerSensors, Hello, Sensors, Tick

    tacit = need_tacit()
    good = follower_configure(tomllib.loads(DEFAULT_SCENARIO.read_text()))
    good.hold_ticks = 0
    bad = Configure(good.control_rate_hz, 0, FollowerParams(**{**good.params.__dict__, "k_f_mps": 0.0}))

    def sensors(force):
        return Sensors(FollowerSensors(force, 8.0, 0.0, 0.0, 0.0))

    script = [bad, good, bad, sensors(40.0), Tick(), bad, sensors(math.nan), Tick(), bad, Tick(), bad,
              Hello(), bad, "garbage", bad, Tick()]
    sent, seq = bytearray(), 0
    for m in script:
        sent += b"\x05\x01\x00" if m == "garbage" else encode_frame(seq, m.encode(MOBILE_FOLLOWER))
        seq += 1
    (tmp_path / "sent.bin").write_bytes(sent)
    subprocess.run([tacit, "replay", "--image", "follower", tmp_path / "sent.bin", tmp_path / "out.bin"],
                   check=True, capture_output=True)
    replies = [decode_frame(f, lambda r: decode_from_robot(r, mobile_command))[1]
               for f in Splitter().feed((tmp_path / "out.bin").read_bytes())]
    kept = [r.refusal.mode.name for r in replies if isinstance(r, RefusedReply)]
    assert kept == ["Unconfigured", "Ready", "Running", "Fault", "LinkLost", "LinkLost", "LinkLost"]
    # The garbage (a COBS error) before the last refusal: its Refused counts it, the next Tick flags it.
    last_refusal, last = replies[-2], replies[-1]
    assert isinstance(last_refusal, RefusedReply) and last_refusal.refusal.frame_errors == 1
    assert last.status.flags & 0x0020 and last.status.frame_errors == 1, last.debug()


def f32(x: float) -> float:
    from tacit_client.postcard import f32 as round_f32

    return round_f32(x)


# The coordinate follower, from docs/protocol.md section 3's table of rules: (edits of the vectors'
# accepted Configure, the Refusal expected: param, rule, other, lo, hi, and its sentence).
COORDINATE_FOLLOWER = [
    ({"damping_per_s": "NaN"}, ("damping_per_s", Rule.NOT_FINITE, "", None, None), "`damping_per_s` must be a finite number"),
    ({"rho0_m": "0.001"}, ("rho0_m", Rule.AT_LEAST, "rho_inf_m", None, None), "`rho0_m` must be ≥ `rho_inf_m`"),
    ({"load_share": "1.5"}, ("load_share", Rule.OUT_OF_RANGE, "", 0.0, 1.0), "`load_share` must lie in [0, 1]"),
    # M_t in [0.1, 1000]·object_mass_kg, the bounds computed (in f32) from M_o = 0.3.
    (
        {"object_mass_kg": "0.3", "target_inertia_kg": "0.0001"},
        ("target_inertia_kg", Rule.OUT_OF_RANGE, "", f32(f32(0.1) * f32(0.3)), f32(1000.0 * f32(0.3))),
        "`target_inertia_kg` must lie in [0.030000001, 300]",
    ),
    ({"gain_mps": "2000000.0"}, ("gain_mps", Rule.OUT_OF_RANGE, "", None, 1e6), "`gain_mps` must lie in [0, 1000000]"),
    ({"robots": "1"}, ("robots", Rule.OUT_OF_RANGE, "", 2.0, 64.0), "`robots` must lie in [2, 64]"),
    # N = 2: c_l = 1 − c_f exactly, [1 − c_f, 1 − c_f] with c_f = load_share = 0.5.
    ({"leader_load_share": "0.3"}, ("leader_load_share", Rule.OUT_OF_RANGE, "", 0.5, 0.5), "`leader_load_share` must lie in [0.5, 0.5]"),
]


@pytest.mark.parametrize("edits,want,sentence", COORDINATE_FOLLOWER, ids=[w[0] for _, w, _ in COORDINATE_FOLLOWER])
def test_coordinate_follower_refusals_follow_the_table(edits, want, sentence, tmp_path):
    """Configures built through the schema file alone (the vectors' accepted Configure, one rule
    broken) fed to `tacit replay --image manip-follower`: each answer is the Refused section 3's
    table says, and prints as the sentence its rule's row gives."""
    from test_vectors import load_schema, parse_means

    tacit = need_tacit()
    template = vector_exchange("coordinate-follower", "configure").means
    text = template
    for key, value in edits.items():
        text, n = re.subn(rf"\b{key}: [^,}}]+", f"{key}: {value}", text, count=1)
        assert n == 1, key
    _, tree, _ = parse_means(text)
    schema = load_schema("coordinate-follower")
    (tmp_path / "sent.bin").write_bytes(encode_frame(0, schema.encode_message("ToRobot", tree)))
    subprocess.run([tacit, "replay", "--image", "manip-follower", tmp_path / "sent.bin", tmp_path / "out.bin"],
                   check=True, capture_output=True)
    (frame,) = Splitter().feed((tmp_path / "out.bin").read_bytes())
    _, reply = decode_frame(frame, lambda r: decode_from_robot(r, None))
    assert isinstance(reply, RefusedReply), reply
    rf = reply.refusal
    param, rule, other, lo, hi = want
    assert (rf.param, rf.rule_name, rf.other) == (param, rule.name, other), rf.debug()
    assert lo is None or rf.lo == lo, rf.debug()
    assert hi is None or rf.hi == hi, rf.debug()
    assert rf.describe() == sentence
