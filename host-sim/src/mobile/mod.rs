//! Scenario A: two unicycles carrying a bar through a compliant contact. Its [`scenario`] loader,
//! the kinematic [`plant`] with the contact, the lockstep runner [`sim`], and the thesis's
//! [`claims`] judged on a run.

pub mod animation;
pub mod claims;
pub mod drive;
mod family;
pub use family::ROBUST_CHANNELS;
pub mod mcap;
pub mod metrics;
pub mod plant;
pub mod plot;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod trace;

/// The family's one name: its trace kind and what Python calls it (its files declare no `kind`).
pub const KIND: &str = "mobile";
