//! What crosses the robot boundary, bottom up: an image's [`identity`], the [`status`] word, the
//! [`controller`] trait every law implements, a refused configuration's [`refusal`], the frame codec ([`wire`]), and the robot side of a
//! link ([`endpoint`]), which the firmware runs as it is. `docs/protocol.md` describes every byte.

pub mod controller;
pub mod endpoint;
pub mod identity;
pub mod refusal;
pub mod status;
pub mod wire;
