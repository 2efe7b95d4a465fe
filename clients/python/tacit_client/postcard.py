"""The subset of postcard 1.x the messages use (docs/protocol.md section 2).

u8 and bool are one byte; u16 and u32 are unsigned LEB128 varints; f32 is 4 bytes little-endian;
Option is 00 or 01 + value; structs and fixed arrays are their elements in order; a bounded list is
a varint length and its elements; an enum is its variant index as a varint, then its fields; a `str`
(protocol 3's `Refusal`, section 3) is a varint length, then that many bytes of UTF-8.
"""

import struct


class DecodeError(ValueError):
    """The bytes do not decode as the expected type."""


_VARINT_MAX_BYTES = {16: 3, 32: 5}


def f32(x: float) -> float:
    """`x` rounded to the nearest binary32 (what goes on the wire), as a Python float."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def f32_bits(x: float) -> int:
    return struct.unpack("<I", struct.pack("<f", x))[0]


class Writer:
    def __init__(self) -> None:
        self.buf = bytearray()

    def u8(self, v: int) -> "Writer":
        if not 0 <= v <= 0xFF:
            raise ValueError(f"u8 out of range: {v}")
        self.buf.append(v)
        return self

    def bool(self, v: bool) -> "Writer":
        self.buf.append(1 if v else 0)
        return self

    def varint(self, v: int, bits: int = 32) -> "Writer":
        if not 0 <= v < (1 << bits):
            raise ValueError(f"u{bits} out of range: {v}")
        while True:
            b = v & 0x7F
            v >>= 7
            if v:
                self.buf.append(b | 0x80)
            else:
                self.buf.append(b)
                return self

    def u16(self, v: int) -> "Writer":
        return self.varint(v, 16)

    def u32(self, v: int) -> "Writer":
        return self.varint(v, 32)

    def f32(self, v: float) -> "Writer":
        # float("nan") packs as the quiet NaN 0x7FC00000, the one the vectors carry.
        self.buf += struct.pack("<f", v)
        return self

    def str(self, v: str) -> "Writer":
        data = v.encode("utf-8")
        self.varint(len(data), 32)
        self.buf += data
        return self

    def option(self, v, put) -> "Writer":
        if v is None:
            self.buf.append(0)
        else:
            self.buf.append(1)
            put(v)
        return self

    def bytes(self) -> bytes:
        return bytes(self.buf)


class Reader:
    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def _take(self, n: int) -> bytes:
        if self.pos + n > len(self.data):
            raise DecodeError(f"needs {n} more bytes at offset {self.pos}, has {len(self.data) - self.pos}")
        b = self.data[self.pos : self.pos + n]
        self.pos += n
        return b

    def u8(self) -> int:
        return self._take(1)[0]

    def bool(self) -> bool:
        b = self.u8()
        if b > 1:
            raise DecodeError(f"bool byte {b:#04x}")
        return b == 1

    def varint(self, bits: int = 32) -> int:
        v = 0
        for i in range(_VARINT_MAX_BYTES[bits]):
            b = self.u8()
            v |= (b & 0x7F) << (7 * i)
            if not b & 0x80:
                if v >= 1 << bits:
                    raise DecodeError(f"varint {v} does not fit u{bits}")
                return v
        raise DecodeError(f"varint longer than {_VARINT_MAX_BYTES[bits]} bytes for u{bits}")

    def u16(self) -> int:
        return self.varint(16)

    def u32(self) -> int:
        return self.varint(32)

    def f32(self) -> float:
        return struct.unpack("<f", self._take(4))[0]

    def str(self) -> str:
        # The length is a varint like a list's; the document gives no width for it, so it is read as
        # a u32 (at most 5 bytes). Invalid UTF-8 does not decode.
        n = self.varint(32)
        data = self._take(n)
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as e:
            raise DecodeError(f"str of {n} bytes is not UTF-8: {e}") from None

    def option(self, get):
        tag = self.u8()
        if tag == 0:
            return None
        if tag == 1:
            return get()
        raise DecodeError(f"Option tag {tag:#04x}")

    def remaining(self) -> int:
        return len(self.data) - self.pos
