//! `tacit replay --image <image> <sent.bin> <replies.bin>`: feeds a recorded host byte stream to the
//! robot-side endpoint of one image, in process (the code the firmware and `--link bytes` run), and
//! writes every byte it answers. A second host (clients/python) records what it sent to a firmware
//! image in QEMU and what came back; replaying the first file here must give the second, byte for byte.

use anyhow::{Context, Result};
use clap::ValueEnum;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;
use tacit_controllers::manip::arms::{PlanarFollower, PlanarLeader, SpatialFollower, SpatialLeader};
use tacit_controllers::manip::one_d::{ManipFollower, ManipLeader};
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::MAX_FRAME;
use tacit_controllers::{Controller, Follower, Leader};

/// The controller behind the endpoint, named as the firmware images are (and `spatial-*`, which has
/// no image but the same endpoint).
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Image {
    /// Scenario A follower (`follower` image).
    Follower,
    /// Scenario A leader (`leader` image).
    Leader,
    /// Scenario B, one coordinate, follower (`manip-follower` image).
    ManipFollower,
    /// Scenario B, one coordinate, leader (`manip-leader` image).
    ManipLeader,
    /// Scenario B2, planar arm follower (`arm-follower` image).
    ArmFollower,
    /// Scenario B2, planar arm leader (`arm-leader` image).
    ArmLeader,
    /// Scenario B3, spatial arm follower (`arm6-follower` image).
    SpatialFollower,
    /// Scenario B3, spatial arm leader (`arm6-leader` image).
    SpatialLeader,
}

/// Every reply `ctrl`'s endpoint gives to `input`, fed in one piece.
pub fn replies<C>(ctrl: C, input: &[u8]) -> Vec<u8>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    let mut endpoint = Endpoint::new(ctrl);
    let mut scratch = vec![0u8; MAX_FRAME];
    let mut out = Vec::new();
    let mut rest = input;
    while !rest.is_empty() {
        let (used, reply) = endpoint.feed(rest, &mut scratch);
        if let Some(r) = reply {
            out.extend_from_slice(&scratch[..r.len]);
        }
        rest = rest.get(used..).unwrap_or(&[]);
    }
    out
}

/// The replies of `image`'s endpoint to `input`.
pub fn replay(image: Image, input: &[u8]) -> Vec<u8> {
    match image {
        Image::Follower => replies(Follower::new(), input),
        Image::Leader => replies(Leader::new(), input),
        Image::ManipFollower => replies(ManipFollower::new(), input),
        Image::ManipLeader => replies(ManipLeader::new(), input),
        Image::ArmFollower => replies(PlanarFollower::new(), input),
        Image::ArmLeader => replies(PlanarLeader::new(), input),
        Image::SpatialFollower => replies(SpatialFollower::new(), input),
        Image::SpatialLeader => replies(SpatialLeader::new(), input),
    }
}

/// The largest recorded byte stream `tacit replay` reads (64 MiB): a recorded session is a few
/// hundred kilobytes (every test vector together is under one).
pub const MAX_REPLAY_BYTES: u64 = 64 << 20;

/// Reads `sent`, refusing one larger than [`MAX_REPLAY_BYTES`] (`/dev/zero`, a wrong file) before
/// it fills memory; a file that is not there is bad input.
pub fn read_capped(sent: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let bad = |m: String| anyhow::Error::from(crate::exit::BadInput(m));
    let f = std::fs::File::open(sent).map_err(|e| bad(format!("cannot read {}: {e}", sent.display())))?;
    let mut input = Vec::new();
    f.take(MAX_REPLAY_BYTES + 1).read_to_end(&mut input).with_context(|| format!("cannot read {}", sent.display()))?;
    if input.len() as u64 > MAX_REPLAY_BYTES {
        return Err(bad(format!(
            "{}: larger than {} MiB; a recorded host byte stream is a few hundred kilobytes",
            sent.display(),
            MAX_REPLAY_BYTES >> 20
        )));
    }
    Ok(input)
}

/// `tacit replay`: reads `sent` (within [`MAX_REPLAY_BYTES`]), writes the endpoint's replies to
/// `out`, and says how many bytes.
pub fn run(image: Image, sent: &Path, out: &Path) -> Result<String> {
    let input = read_capped(sent)?;
    let replies = replay(image, &input);
    std::fs::write(out, &replies).with_context(|| format!("cannot write {}", out.display()))?;
    Ok(format!("{}: {} bytes in, {} bytes of replies -> {}", sent.display(), input.len(), replies.len(), out.display()))
}
