"""Consistent Overhead Byte Stuffing, as docs/protocol.md section 1 defines it.

The encoded frame is a series of blocks, each a code byte n (1..=255) and n - 1 data bytes. A block
with n < 255 stands for its data and one 0x00, except that the zero after the last block is dropped;
a 255-block has no zero after it. The encoder writes no empty 0x01 block after a 255-block that used
the last byte; the decoder accepts that form too.
"""


class CobsError(ValueError):
    """Not valid COBS (a block runs past the end of the frame, or a zero byte inside it)."""


def encode(data: bytes) -> bytes:
    out = bytearray()
    n = len(data)
    i = 0
    while True:
        # One block: up to 254 non-zero bytes, ended by a zero in the data, the 254th byte, or the end.
        start = i
        while i < n and data[i] != 0 and i - start < 254:
            i += 1
        block = data[start:i]
        if i - start == 254:
            out.append(255)
            out += block
            if i == n:
                break  # a 255-block that used the last byte ends the frame: no empty block after it
            continue
        out.append(len(block) + 1)
        out += block
        if i == n:
            break
        i += 1  # the zero this block stands for
    return bytes(out)


def decode(frame: bytes) -> bytes:
    out = bytearray()
    i = 0
    n = len(frame)
    while i < n:
        code = frame[i]
        if code == 0:
            raise CobsError("a zero byte inside an encoded frame")
        end = i + code
        if end > n:
            raise CobsError(f"block at {i} (code {code}) runs past the end of the frame ({n} bytes)")
        block = frame[i + 1 : end]
        if 0 in block:
            raise CobsError("a zero byte inside an encoded frame")
        out += block
        i = end
        if code < 255 and i < n:
            out.append(0)
    return bytes(out)
