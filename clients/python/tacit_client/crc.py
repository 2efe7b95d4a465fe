"""CRC-32/ISO-HDLC (zlib, Ethernet, PNG): poly 0x04C11DB7 reflected (0xEDB88320), init and final XOR
0xFFFFFFFF, check value 0xCBF43926 for b"123456789". Written out here; `binascii.crc32` is the same
function and the tests compare the two."""


def _table() -> list[int]:
    t = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        t.append(c)
    return t


_TABLE = _table()


def crc32(data: bytes) -> int:
    c = 0xFFFFFFFF
    for b in data:
        c = _TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def crc32_le(data: bytes) -> bytes:
    """The 4 CRC bytes as a frame carries them: least significant first."""
    return crc32(data).to_bytes(4, "little")
