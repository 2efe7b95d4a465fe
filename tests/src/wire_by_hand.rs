//! The frame format of `docs/protocol.md` written out by hand, independently of the codec's `crc`
//! and `corncobs` crates (the protocol tests check the two agree), and the codec's own encoder.

use serde::Serialize;
use tacit_controllers::protocol::wire::{encode, MAX_FRAME};

/// One message as the codec frames it (COBS, CRC and the delimiter), at sequence number `seq`.
pub fn enc<M: Serialize>(seq: u32, m: &M) -> Vec<u8> {
    let mut b = vec![0u8; MAX_FRAME];
    let n = encode(seq, m, &mut b).expect("encodes");
    b.truncate(n);
    b
}

/// A frame around raw postcard bytes (seq varint first): COBS(body ‖ crc32_le) 0x00.
pub fn frame_of(body: &[u8]) -> Vec<u8> {
    let crc = crc32(body);
    let mut raw = body.to_vec();
    raw.extend(crc.to_le_bytes());
    cobs(&raw)
}

/// CRC-32/ISO-HDLC written out (reflected 0xEDB88320, init and xorout 0xFFFFFFFF), independent of
/// the `crc` crate the codec uses.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}

/// COBS with a trailing 0x00, written out independently of `corncobs`: each block is a code byte n
/// (1..=255) and n − 1 data bytes; a block with n < 255 stands for its bytes and a zero, the last
/// zero dropped; a block of 255 has no zero after it, and the frame ends with it (no empty block).
pub fn cobs(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut block: Vec<u8> = Vec::new();
    let mut ended_full = false;
    for &b in data {
        ended_full = false;
        if b == 0 {
            out.push(block.len() as u8 + 1);
            out.append(&mut block);
        } else {
            block.push(b);
            if block.len() == 254 {
                out.push(0xFF);
                out.append(&mut block);
                ended_full = true;
            }
        }
    }
    if !ended_full || data.is_empty() {
        out.push(block.len() as u8 + 1);
        out.append(&mut block);
    }
    out.push(0);
    out
}
