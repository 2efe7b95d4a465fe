//! Scenario B: mobile manipulators carrying one rigid object, in one task coordinate ([`one_d`]) or
//! in 3 or 6 ([`arms`]), on the serial-chain dynamics of [`chain`], the grasp maps of [`grasp`], and
//! the leader's on-board paths of [`trajectory`].

pub mod arms;
pub mod chain;
pub mod grasp;
pub mod one_d;
pub mod trajectory;
