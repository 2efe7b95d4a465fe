"""tacit_client: a host for the tacit wire protocol, version 3, written from docs/protocol.md alone.

Modules:

- `cobs`, `crc`, `postcard`: the three encodings a frame is made of (sections 1 and 2).
- `frame`: whole frames, `COBS(postcard(seq, msg) || crc32_le) 0x00`, and a stream splitter that
  classifies rejected frames the way the document's table does.
- `messages`: hand-written types for the mobile follower and mobile leader images, and the reply
  layer (`Command`, `Identity`, `Rejected`, `Refused`) every image shares.
- `schema`: the FNV-1a hash of a schema file, and a generic codec driven by the schema text itself.
- `debugfmt`: the `means` notation of docs/protocol-vectors.txt (Rust's `{:?}`), read and written.
- `vectors`: a reader for docs/protocol-vectors.txt.
- `plant`: a small Scenario A plant (two unicycles, a compliant bar).
- `session`: the lockstep host that drives a firmware image in QEMU.
"""

PROTOCOL_VERSION = 3
