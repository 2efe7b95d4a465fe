"""Frames: `COBS(body || crc32_le(body)) 0x00` with `body = postcard(seq: u32, msg)` (section 1), and
the ways a frame is rejected (section 3, `Rejection.error`)."""

from dataclasses import dataclass
from enum import IntEnum

from . import cobs
from .crc import crc32, crc32_le
from .postcard import DecodeError, Reader, Writer

DELIMITER = 0x00
MAX_PAYLOAD = 1024
# 1024 + ceil(1024 / 254) + 1
MAX_FRAME = MAX_PAYLOAD + -(-MAX_PAYLOAD // 254) + 1
CRC_LEN = 4


class FrameErrorKind(IntEnum):
    OVERSIZED = 0
    COBS = 1
    TOO_SHORT = 2
    CRC = 3
    DECODE = 4
    TRAILING_BYTES = 5
    OUT_OF_ORDER = 6

    @property
    def doc_name(self) -> str:
        """The kind's name as the schema files' `FrameError = ...` line spells it."""
        return _KIND_NAMES[self]


_KIND_NAMES = {
    FrameErrorKind.OVERSIZED: "oversized",
    FrameErrorKind.COBS: "COBS",
    FrameErrorKind.TOO_SHORT: "too short",
    FrameErrorKind.CRC: "CRC",
    FrameErrorKind.DECODE: "decode",
    FrameErrorKind.TRAILING_BYTES: "trailing bytes",
    FrameErrorKind.OUT_OF_ORDER: "out of order",
}


class FrameError(ValueError):
    def __init__(self, kind: FrameErrorKind, detail: str, seq: int | None = None) -> None:
        super().__init__(f"{kind.doc_name}: {detail}")
        self.kind = kind
        self.detail = detail
        self.seq = seq


def encode_body(seq: int, msg: bytes) -> bytes:
    return Writer().u32(seq).bytes() + msg


def encode_frame(seq: int, msg: bytes) -> bytes:
    """One frame on the wire, delimiter included."""
    body = encode_body(seq, msg)
    if len(body) + CRC_LEN > MAX_PAYLOAD:
        raise ValueError(f"body of {len(body)} bytes: body + CRC exceeds MAX_PAYLOAD {MAX_PAYLOAD}")
    return cobs.encode(body + crc32_le(body)) + bytes([DELIMITER])


def open_frame(encoded: bytes) -> tuple[int, Reader]:
    """Checks one frame (without its delimiter) down to its sequence number: COBS, length, CRC, seq.
    Returns the seq and a reader positioned at `msg`. Raises FrameError."""
    try:
        raw = cobs.decode(encoded)
    except cobs.CobsError as e:
        raise FrameError(FrameErrorKind.COBS, str(e)) from None
    if len(raw) <= CRC_LEN:
        raise FrameError(FrameErrorKind.TOO_SHORT, f"{len(raw)} bytes, not longer than a CRC")
    body, tail = raw[:-CRC_LEN], raw[-CRC_LEN:]
    said = int.from_bytes(tail, "little")
    got = crc32(body)
    if said != got:
        raise FrameError(FrameErrorKind.CRC, f"frame says {said:#010x}, body gives {got:#010x}")
    r = Reader(body)
    try:
        seq = r.u32()
    except DecodeError as e:
        raise FrameError(FrameErrorKind.DECODE, f"sequence number: {e}") from None
    return seq, r


def decode_frame(encoded: bytes, decode_msg):
    """`(seq, message)` for one frame without its delimiter; `decode_msg(reader)` reads `msg`.
    Raises FrameError (Decode, TrailingBytes with the frame's seq)."""
    seq, r = open_frame(encoded)
    try:
        msg = decode_msg(r)
    except DecodeError as e:
        raise FrameError(FrameErrorKind.DECODE, str(e), seq) from None
    if r.remaining():
        raise FrameError(FrameErrorKind.TRAILING_BYTES, f"{r.remaining()} bytes after the message", seq)
    return seq, msg


@dataclass
class Oversized:
    """More than MAX_FRAME bytes arrived before a delimiter; they were dropped."""

    dropped: int


class Splitter:
    """Cuts a byte stream at its delimiters. `feed` returns, in order, each frame's bytes (without the
    delimiter) and an `Oversized` for each run longer than MAX_FRAME bytes. Empty frames (two
    delimiters in a row) are not frames and are skipped."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.dropped = 0

    def feed(self, data: bytes) -> list:
        out: list = []
        for b in data:
            if b == DELIMITER:
                if self.dropped:
                    out.append(Oversized(self.dropped + len(self.buf)))
                elif self.buf:
                    out.append(bytes(self.buf))
                self.buf.clear()
                self.dropped = 0
                continue
            if self.dropped:
                self.dropped += 1
                continue
            self.buf.append(b)
            if len(self.buf) > MAX_FRAME:
                self.dropped = len(self.buf)
                self.buf.clear()
        return out

    def pending(self) -> int:
        return len(self.buf) + self.dropped
