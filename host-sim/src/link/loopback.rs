//! `Loopback`: an in-memory byte stream to the firmware's own endpoint code, and `bytes`, the link
//! that frames every message over it.

use embedded_io::{ErrorType, Read, Write};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::convert::Infallible;
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::MAX_FRAME;
use tacit_controllers::Controller;

use super::framed::Framed;

/// An in-memory byte stream to a robot [`Endpoint`]: every byte written goes through the same
/// decoder, controller and encoder that the firmware runs; the replies queue for reading.
#[derive(Debug)]
pub struct Loopback<C: Controller> {
    endpoint: Endpoint<C>,
    scratch: Box<[u8; MAX_FRAME]>,
    replies: Vec<u8>,
    read_pos: usize,
}

impl<C> Loopback<C>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    pub fn new(ctrl: C) -> Self {
        Loopback {
            endpoint: Endpoint::new(ctrl),
            scratch: Box::new([0; MAX_FRAME]),
            replies: Vec::with_capacity(2 * MAX_FRAME),
            read_pos: 0,
        }
    }

    /// The endpoint inside.
    pub fn endpoint(&self) -> &Endpoint<C> {
        &self.endpoint
    }
}

impl<C: Controller> ErrorType for Loopback<C> {
    type Error = Infallible;
}

impl<C> Write for Loopback<C>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        if self.read_pos == self.replies.len() {
            self.replies.clear();
            self.read_pos = 0;
        }
        let mut rest = buf;
        while !rest.is_empty() {
            let (used, reply) = self.endpoint.feed(rest, &mut self.scratch[..]);
            if let Some(r) = reply {
                self.replies.extend_from_slice(&self.scratch[..r.len]);
            }
            rest = rest.get(used..).unwrap_or(&[]);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl<C: Controller> Read for Loopback<C> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let pending = self.replies.get(self.read_pos..).unwrap_or(&[]);
        let n = buf.len().min(pending.len());
        buf[..n].copy_from_slice(&pending[..n]);
        self.read_pos += n;
        Ok(n)
    }
}

/// `bytes`: every frame encoded and decoded, both ways, through the firmware's endpoint code.
pub type Bytes<C> = Framed<C, Loopback<C>>;

/// A `bytes` link around a fresh controller.
pub fn bytes<C>(ctrl: C, robot: &'static str) -> Bytes<C>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    Framed::new(Loopback::new(ctrl), robot)
}
