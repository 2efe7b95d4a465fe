"""docs/protocol-vectors.txt against this package, which was written from docs/protocol.md and the
schema files alone.

- mobile sections: every `send` frame is rebuilt from its `means` text with the hand-written message
  types and must equal the vector's hex; decoding the hex must print the `means` text exactly.
- every section: every `reply` decodes (COBS, CRC, seq, tag; Identity, Rejected and Refused fully;
  Command fully for the mobile images, through the schema file for the others) and agrees with its
  `means`, including the sentence a `Refused` reply's `means` ends with.
- every section: every frame, both directions, re-encoded from its `means` text through the schema
  file alone equals the wire bytes (see SCHEMA_GUESSES for what the files leave out).
- every section: frames the vectors call invalid are rejected by this decoder with the robot's kind,
  and a model of sections 4 and 5 (sequence rule, frame_errors, FRAME_ERROR, which seq a reply
  carries) predicts every reply.
- the FNV-1a hash of every schema file is the `schema` its image reports.
"""

import functools
import math
import re
import subprocess
import warnings

import pytest

from conftest import IMAGE_OF_SECTION, SCHEMAS, VECTORS, need_tacit
from tacit_client import PROTOCOL_VERSION
from tacit_client import debugfmt as dbg
from tacit_client import vectors
from tacit_client.frame import FrameError, FrameErrorKind, Oversized, Splitter, decode_frame, encode_frame, open_frame
from tacit_client.messages import (
    FRAME_ERROR,
    MOBILE_FOLLOWER,
    MOBILE_LEADER,
    CommandReply,
    FLAGS,
    IdentityReply,
    RefusedReply,
    RejectedReply,
    Rule,
    Status,
    Mode,
    decode_from_robot,
    decode_to_robot,
    mobile_command,
    to_robot_from_debug,
)
from tacit_client.postcard import DecodeError, Reader
from tacit_client.schema import Schema, Variant, fnv1a32, _Parser

SECTIONS = vectors.load(VECTORS)
BY_NAME = {s.name: s for s in SECTIONS}
MOBILE = {"mobile-follower": MOBILE_FOLLOWER, "mobile-leader": MOBILE_LEADER}
INVALID = "(not a valid frame)"
MEANS = re.compile(r"seq=(\d+) (.*)")

# What the schema files leave out, and this package had to guess (each guess is checked by the
# vectors: with it, every frame re-encodes to the published bytes). Reported as warnings.
SCHEMA_GUESSES = {
    # Joint::Revolute appears in no schema file (only Joint::Prismatic#1 does); the vectors' means
    # text shows `joint: Revolute`. Guess: a unit variant with tag 0.
    "Joint::Revolute": lambda s: s.enums.setdefault("Joint", {}).setdefault(0, Variant("Revolute", 0, "unit")),
}


def guess_planar_leader_configure(s: Schema, spatial_leader: Schema) -> None:
    """planar-leader.txt has no ToRobot::Configure line at all. Guess: spatial-leader's, with the
    planar dimensions (R = 3 task coordinates for 6, N = 6 joints for 9)."""
    line = next(l for l in spatial_leader.text.split("\n") if l.startswith("ToRobot::Configure#0"))
    line = line.replace("[f32; 6]", "[f32; 3]").replace("[f32; 9]", "[f32; 6]")
    _Parser(line, s.enums).variant()


@functools.cache
def load_schema(name: str) -> Schema:
    """The section's schema file, with SCHEMA_GUESSES filled in where the file leaves them out."""
    s = Schema.load(SCHEMAS / f"{name}.txt")
    if 0 not in s.enums.get("ToRobot", {}):
        warnings.warn(f"{name}.txt: no ToRobot::Configure line; guessed one from spatial-leader.txt")
        guess_planar_leader_configure(s, Schema.load(SCHEMAS / "spatial-leader.txt"))
    for what, apply in SCHEMA_GUESSES.items():
        enum, variant = what.split("::")
        if enum in s.enums and not any(v.name == variant for v in s.enums[enum].values()):
            warnings.warn(f"{name}.txt: guessed {what} (not in the schema file)")
            apply(s)
    return s


def split_means(text: str) -> tuple[int, str, str | None]:
    """(seq, message text, note) of a `means` line. The note is the bracketed text after the message,
    if any: `[kind: reason]` for a `Rejected`, `[sentence]` for a `Refused` (protocol 3). The message
    is the longest prefix that reads as one `{:?}` value; the note may itself hold brackets."""
    m = MEANS.fullmatch(text)
    assert m, f"cannot read means {text!r}"
    seq, rest = int(m.group(1)), m.group(2)
    try:
        dbg.parse(rest)
        return seq, rest, None
    except (ValueError, IndexError):
        pass
    for i in (i for i in range(len(rest)) if rest.startswith(" [", i)):
        head, tail = rest[:i], rest[i + 1 :]
        if not tail.endswith("]"):
            continue
        try:
            dbg.parse(head)
        except (ValueError, IndexError):
            continue
        return seq, head, tail[1:-1]
    raise AssertionError(f"cannot read means {text!r}")


def parse_means(text: str):
    """(seq, message tree, note) of a `means` line (see `split_means`)."""
    seq, msg, note = split_means(text)
    return seq, dbg.parse(msg), note


def rejection_kind(note: str | None) -> str | None:
    """The kind a `Rejected` reply's note names: `[CRC: CRC mismatch ...]` -> `CRC`."""
    return None if note is None else note.split(": ", 1)[0]


def one_frame(block) -> bytes:
    chunks = Splitter().feed(block.data)
    assert len(chunks) == 1 and isinstance(chunks[0], bytes), f"{block.hex[:40]}: {len(chunks)} chunks"
    assert block.data.endswith(b"\x00") and block.data.count(0) == 1
    return chunks[0]


def schema_command(schema: Schema):
    """Reads an image's Command payload through its schema; returns (fields, Status)."""
    cmd = schema.variant("FromRobot", 0)

    def read(r: Reader):
        fields = schema._payload(cmd, r)
        st = fields["status"]
        return fields, Status(Mode[st["mode"][0]], st["flags"], st["funnel_margin"], st["frame_errors"])

    return read


def section_ids(names):
    return pytest.mark.parametrize("section", [BY_NAME[n] for n in names], ids=list(names))


ALL = [s.name for s in SECTIONS]


def test_the_file_has_every_image():
    assert sorted(ALL) == sorted(IMAGE_OF_SECTION)


# --- schema hashes --------------------------------------------------------------------------------


@section_ids(ALL)
def test_schema_hash_is_what_the_image_reports(section):
    raw = (SCHEMAS / f"{section.name}.txt").read_bytes()
    assert raw.endswith(b"\n") and b"\r" not in raw
    schema = Schema.parse(raw.decode())
    assert schema.protocol == PROTOCOL_VERSION, f"{section.name}.txt is for protocol {schema.protocol}"
    # Protocol 3's additions are in every file: the Refused reply, its rule codes, the OVERRUN flag.
    assert schema.variant("FromRobot", 3).name == "Refused"
    assert schema.flags == FLAGS, f"{section.name}.txt flags {schema.flags}"
    idents = []
    for send in section.sends:
        for rep in send.replies:
            _, msg = decode_reply(section.name, rep)
            if isinstance(msg, IdentityReply):
                idents.append(msg.identity)
    assert idents, "no Identity reply in the section"
    for ident in idents:
        assert ident.schema == fnv1a32(raw), f"{section.name}: {ident.schema:#x} != {fnv1a32(raw):#x}"
        assert (ident.task.name.lower(), ident.role.name.lower()) == tuple(section.name.split("-"))
        assert ident.protocol == PROTOCOL_VERSION == 3 and ident.max_payload == 1024


# --- the mobile images, with the hand-written types -----------------------------------------------


@section_ids(MOBILE)
def test_mobile_sends_rebuilt_from_means(section):
    image = MOBILE[section.name]
    built = 0
    for send in section.sends:
        if send.means == INVALID:
            continue
        seq, tree, _ = parse_means(send.means)
        msg = to_robot_from_debug(image, tree)
        assert encode_frame(seq, msg.encode(image)).hex() == send.hex, send.label
        dseq, dmsg = decode_frame(one_frame(send), lambda r: decode_to_robot(r, image))
        assert f"seq={dseq} {dmsg.debug(image)}" == send.means, send.label
        built += 1
    assert built == sum(1 for s in section.sends if s.means != INVALID)
    assert built >= 20


@section_ids(MOBILE)
def test_mobile_replies_print_as_means(section):
    n = 0
    for send in section.sends:
        for rep in send.replies:
            seq, msg = decode_frame(one_frame(rep), lambda r: decode_from_robot(r, mobile_command))
            text = f"seq={seq} {msg.debug()}"
            if isinstance(msg, RejectedReply):
                _, _, note = split_means(rep.means)
                assert rejection_kind(note) == FrameErrorKind(msg.rejection.error).doc_name
                text += f" [{note}]"
            elif isinstance(msg, RefusedReply):
                # Protocol 3: the note is the sentence tacit prints, which this package writes itself.
                text += f" [{msg.describe()}]"
            assert text == rep.means, send.label
            n += 1
    assert n >= 20


# --- every image: replies ---------------------------------------------------------------------------


@section_ids(ALL)
def test_replies_decode_and_agree_with_means(section):
    schema = load_schema(section.name)
    decode_command = mobile_command if section.name in MOBILE else schema_command(schema)
    kinds = {int(t): n for t, n in schema.frame_errors.items()}
    rules = schema.codes["Refusal.rule"]
    assert rules == {r.value: r.name for r in Rule}, f"{section.name}: Refusal.rule codes {rules}"
    refused = 0
    for send in section.sends:
        for rep in send.replies:
            mseq, tree, note = parse_means(rep.means)
            kind = rejection_kind(note)
            seq, msg = decode_frame(one_frame(rep), lambda r: decode_from_robot(r, decode_command))
            assert seq == mseq, send.label
            assert isinstance(tree, dbg.Call) and len(tree.args) == 1
            body = tree.args[0]
            if isinstance(msg, IdentityReply):
                assert tree.name == "Identity"
                assert f"Identity({msg.identity.debug()})" == dbg_text(rep.means)
            elif isinstance(msg, RejectedReply):
                assert tree.name == "Rejected"
                rj = msg.rejection
                assert f"Rejected({rj.debug()})" == dbg_text(rep.means)
                assert kind == FrameErrorKind(rj.error).doc_name == kinds[rj.error], send.label
                # section 3: Rejection.seq only when the CRC checked (kinds 4, 5, 6), last_seq only for 6.
                assert (rj.seq is not None) == (rj.error in (4, 5, 6))
                assert (rj.last_seq is not None) == (rj.error == 6)
                assert seq == (rj.seq if rj.seq is not None else 0)
            elif isinstance(msg, RefusedReply):
                assert tree.name == "Refused"
                rf = msg.refusal
                assert f"Refused({rf.debug()})" == dbg_text(rep.means)
                assert rf.rule in rules, f"{send.label}: rule {rf.rule} is not in the schema file"
                assert note == rf.describe(), f"{send.label}: means says [{note}], this package [{rf.describe()}]"
                assert len(rf.param.encode()) <= 40 and rf.param, send.label
                refused += 1
            else:
                assert isinstance(msg, CommandReply) and tree.name == "Command"
                st = body.get("status")
                assert st.get("mode").name == msg.status.mode.name, send.label
                assert st.get("flags").as_int() == msg.status.flags, send.label
                assert st.get("frame_errors").as_int() == msg.status.frame_errors
                assert dbg.fmt_f32(msg.status.funnel_margin) == st.get("funnel_margin").text
                assert math.isfinite(msg.status.funnel_margin), send.label  # section 3: always finite
                # Protocol 3: a refusal is a Refused reply, and no command sets CONFIG_REJECTED.
                assert not msg.status.flags & FLAGS["CONFIG_REJECTED"], send.label
                if section.name in MOBILE:
                    assert f"Command({msg.command.debug()})" == dbg_text(rep.means)
    assert refused >= 1, f"{section.name}: no Refused reply in the section"


def dbg_text(means: str) -> str:
    """The message part of a `means` line: no `seq=`, no `[note]`."""
    return split_means(means)[1]


# --- every image, every frame, through the schema file alone --------------------------------------


@section_ids(ALL)
def test_every_frame_reencodes_through_the_schema(section):
    schema = load_schema(section.name)
    n = 0
    for send in section.sends:
        blocks = [(send, "ToRobot")] if send.means != INVALID else []
        blocks += [(r, "FromRobot") for r in send.replies]
        for block, root in blocks:
            mseq, tree, _ = parse_means(block.means)
            seq, r = open_frame(one_frame(block))
            assert seq == mseq
            wire = r.data[r.pos :]
            assert schema.encode_message(root, tree) == wire, f"{section.name} {send.label}: {block.means[:80]}"
            # and the generic decoder reads it to the end
            name, _ = schema.decode_message(root, r)
            assert r.remaining() == 0 and name == tree.name
            n += 1
    assert n >= 45


def test_what_the_schema_files_leave_out():
    """The gaps SCHEMA_GUESSES covers, stated as a warning in pytest's summary while they last."""
    missing = []
    for name in ALL:
        s = Schema.load(SCHEMAS / f"{name}.txt")
        if "Joint" in s.enums and 0 not in s.enums["Joint"]:
            missing.append(f"{name}: Joint::Revolute")
        if 0 not in s.enums["ToRobot"]:
            missing.append(f"{name}: ToRobot::Configure")
    if missing:
        warnings.warn("schema files leave out: " + "; ".join(missing))


# --- invalid frames and the session rules -----------------------------------------------------------


def host_decoder(section_name: str):
    """A ToRobot decoder for the section's image: hand-written (mobile) or from the schema."""
    if section_name in MOBILE:
        image = MOBILE[section_name]
        return lambda r: decode_to_robot(r, image)
    schema = load_schema(section_name)

    def read(r):
        name, payload = schema.decode_message("ToRobot", r)
        return (name, payload)

    return read


def msg_name(msg) -> str:
    return msg[0] if isinstance(msg, tuple) else type(msg).__name__


def classify(section_name: str, data: bytes):
    """What this package's decoder makes of bytes a host sent: a list of (seq, message) or
    (None, FrameError/Oversized)."""
    decode = host_decoder(section_name)
    out = []
    for chunk in Splitter().feed(data):
        if isinstance(chunk, Oversized):
            out.append((None, FrameError(FrameErrorKind.OVERSIZED, "oversized")))
            continue
        try:
            out.append(decode_frame(chunk, decode))
        except FrameError as e:
            out.append((None, e))
    return out


def decode_reply(section_name: str, block):
    schema = load_schema(section_name)
    cmd = mobile_command if section_name in MOBILE else schema_command(schema)
    return decode_frame(one_frame(block), lambda r: decode_from_robot(r, cmd))


@section_ids(ALL)
def test_invalid_frames_rejected_with_the_robots_kind(section):
    checked = 0
    for send in section.sends:
        if send.means != INVALID:
            continue
        mine = classify(section.name, send.data)
        robot = [decode_reply(section.name, r)[1].rejection for r in send.replies]
        assert [e.kind for _, e in mine] == [rj.error for rj in robot], send.label
        for (_, e), rj in zip(mine, robot):
            assert e.seq == rj.seq, send.label
        checked += 1
    assert checked >= 7


SERIAL_HALF = 1 << 31


@section_ids(ALL)
def test_session_model_predicts_every_reply(section):
    """Sections 3-5 as a model: the robot's sequence rule, its frame_errors count, FRAME_ERROR on the
    next command, the seq each reply carries, and (protocol 3) what a `Refused` reply keeps: the
    robot's mode, its configuration, and a pending FRAME_ERROR, which stays for the next command."""
    last = None  # the robot's last accepted seq
    errors = 0
    errored = False  # a frame was rejected since the last Command
    configured = False
    stepped_on = None  # the Sensors frame the next tick steps on
    mode = Mode.Unconfigured  # the mode of the last command the robot answered
    refusals = 0
    for send in section.sends:
        replies = [decode_reply(section.name, r) for r in send.replies]
        frames = classify(section.name, send.data)
        what = f"{section.name} {send.label}"

        def reply(kind):
            assert replies, f"{what}: no reply left for the model's {kind}"
            return replies.pop(0)

        for seq, msg in frames:
            if isinstance(msg, FrameError):
                errors += 1
                errored = True
                _, r = reply("Rejected")
                assert isinstance(r, RejectedReply), what
                rj = r.rejection
                assert (rj.error, rj.seq, rj.last_seq, rj.frame_errors) == (msg.kind, msg.seq, None, errors), what
                continue
            name = msg_name(msg)
            session_start = name in ("Hello", "Configure") or last is None
            if not session_start and not 1 <= (seq - last) % (1 << 32) <= SERIAL_HALF - 1:
                errors += 1
                errored = True
                _, r = reply("Rejected")
                assert isinstance(r, RejectedReply), what
                rj = r.rejection
                assert (rj.error, rj.seq, rj.last_seq, rj.frame_errors) == (FrameErrorKind.OUT_OF_ORDER, seq, last, errors), what
                continue
            # Accepted, refused Configures included: both restart the sequence (section 4).
            last = seq
            if name == "Hello":
                rseq, r = reply("Identity")
                assert isinstance(r, IdentityReply) and rseq == seq, what
            elif name == "Configure":
                rseq, r = reply("Configure")
                assert rseq == seq, f"{what}: reply seq {rseq}, the Configure's {seq}"
                if isinstance(r, RefusedReply):
                    rf = r.refusal
                    assert rf.mode == mode, f"{what}: Refused keeps mode {rf.mode.name}, model {mode.name}"
                    assert rf.frame_errors == errors, what
                    refusals += 1  # configured, stepped_on, errored: all unchanged
                else:
                    assert isinstance(r, CommandReply), what
                    st = r.status
                    assert bool(st.flags & FRAME_ERROR) == errored, f"{what}: flags {st.flags:#x}"
                    assert st.frame_errors == errors, what
                    assert st.mode == Mode.Ready and st.flags & ~FRAME_ERROR == 0, what
                    errored = False
                    configured, stepped_on, mode = True, None, st.mode
            elif name == "Sensors":
                stepped_on = seq if configured else stepped_on
            elif name == "Tick":
                rseq, r = reply("Tick")
                assert isinstance(r, CommandReply), what
                st = r.status
                want = stepped_on if (configured and stepped_on is not None) else 0
                assert rseq == want, f"{what}: reply seq {rseq}, model {want}"
                assert bool(st.flags & FRAME_ERROR) == errored, f"{what}: flags {st.flags:#x}"
                assert st.frame_errors == errors, what
                # A lockstep image keeps its period by definition: the host's Tick is the period.
                assert not st.flags & FLAGS["OVERRUN"], what
                errored = False
                mode = st.mode
        assert not replies, f"{what}: {len(replies)} replies the model did not expect"
    assert refusals >= 1


# --- tacit's in-process endpoint against the vectors -------------------------------------------------


@section_ids(ALL)
def test_tacit_replay_gives_the_vectors_replies(section, tmp_path):
    tacit = need_tacit()
    sent = b"".join(s.data for s in section.sends)
    want = b"".join(r.data for s in section.sends for r in s.replies)
    (tmp_path / "sent.bin").write_bytes(sent)
    subprocess.run(
        [tacit, "replay", "--image", IMAGE_OF_SECTION[section.name], tmp_path / "sent.bin", tmp_path / "out.bin"],
        check=True, capture_output=True,
    )
    assert (tmp_path / "out.bin").read_bytes() == want
