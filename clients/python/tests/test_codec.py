"""The building blocks against the examples and rules of docs/protocol.md sections 1 and 2."""

import binascii
import random
import struct

import pytest

from tacit_client import cobs
from tacit_client.crc import crc32, crc32_le
from tacit_client.frame import MAX_FRAME, FrameErrorKind, FrameError, Oversized, Splitter, encode_frame, open_frame
from tacit_client.messages import MOBILE_FOLLOWER, Hello
from tacit_client.postcard import DecodeError, Reader, Writer
from tacit_client.schema import fnv1a32


def test_crc_check_value_and_zlib():
    assert crc32(b"123456789") == 0xCBF43926
    rng = random.Random(1)
    for n in range(0, 300, 7):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert crc32(data) == binascii.crc32(data)


def test_worked_example_hello():
    body = b"\x00\x03"
    assert crc32(body) == 0xD8D04345
    assert crc32_le(body) == bytes.fromhex("4543d0d8")
    assert cobs.encode(body + crc32_le(body)) == bytes.fromhex("01060345 43d0d8".replace(" ", ""))
    assert encode_frame(0, Hello().encode(MOBILE_FOLLOWER)).hex() == "0106034543d0d800"


@pytest.mark.parametrize("v,hexs", [(0, "00"), (127, "7f"), (128, "8001"), (0xFFFFFFFF, "ffffffff0f")])
def test_varint_examples(v, hexs):
    assert Writer().u32(v).bytes().hex() == hexs
    assert Reader(bytes.fromhex(hexs)).u32() == v


def test_varint_too_long_or_too_big():
    with pytest.raises(DecodeError):
        Reader(bytes.fromhex("ffffffff1f")).u32()  # 2^32 + ...: does not fit u32
    with pytest.raises(DecodeError):
        Reader(bytes.fromhex("8080808080")).u32()  # runs past 5 bytes
    with pytest.raises(DecodeError):
        Reader(bytes.fromhex("ffff07")).u16()  # 0x1FFFF does not fit u16


def test_f32_example():
    assert Writer().f32(1.0).bytes().hex() == "0000803f"
    assert Writer().f32(float("nan")).bytes().hex() == "0000c07f"


def _cobs_cases():
    rng = random.Random(7)
    yield b""
    yield b"\x00"
    yield b"\x00\x00"
    for n in (1, 253, 254, 255, 256, 507, 508, 509, 1024):
        yield bytes(rng.randrange(1, 256) for _ in range(n))
        yield bytes(rng.randrange(0, 4) for _ in range(n))
        yield bytes(rng.randrange(1, 256) for _ in range(n)) + b"\x00"


@pytest.mark.parametrize("data", list(_cobs_cases()), ids=lambda d: f"{len(d)}")
def test_cobs_round_trip(data):
    enc = cobs.encode(data)
    assert 0 not in enc
    assert cobs.decode(enc) == data
    assert len(enc) <= len(data) + -(-len(data) // 254) + 1


def test_cobs_255_block_at_the_end():
    data = bytes(range(1, 255))  # 254 non-zero bytes: one full block
    enc = cobs.encode(data)
    assert enc == b"\xff" + data  # no empty 0x01 block after it
    assert cobs.decode(enc + b"\x01") == data  # a decoder accepts both forms


@pytest.mark.parametrize("bad", ["05 01", "03 11", "02 00"])
def test_cobs_invalid(bad):
    with pytest.raises(cobs.CobsError):
        cobs.decode(bytes.fromhex(bad))


def test_frame_rejections():
    good = encode_frame(7, b"\x02")[:-1]
    assert open_frame(good)[0] == 7
    flipped = bytearray(good)
    flipped[-1] ^= 0x01
    with pytest.raises(FrameError) as e:
        open_frame(bytes(flipped))
    assert e.value.kind == FrameErrorKind.CRC
    with pytest.raises(FrameError) as e:
        open_frame(bytes.fromhex("04010203"))
    assert e.value.kind == FrameErrorKind.TOO_SHORT


def test_splitter_delimiters_and_oversize():
    s = Splitter()
    assert s.feed(b"\x00\x00") == []  # empty frames are not frames
    out = s.feed(b"\x01" * (MAX_FRAME + 1) + b"\x00" + encode_frame(1, b"\x02"))
    assert isinstance(out[0], Oversized) and out[0].dropped == MAX_FRAME + 1
    assert open_frame(out[1])[0] == 1
    assert MAX_FRAME == 1030


def test_fnv1a_reference_values():
    # The published FNV-1a 32-bit test values.
    assert fnv1a32(b"") == 0x811C9DC5
    assert fnv1a32(b"a") == 0xE40C292C
    assert fnv1a32(b"foobar") == 0xBF9CF968
