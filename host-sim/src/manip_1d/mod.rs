//! Scenario B in one coordinate: the N-robot [`team`] (its loader, plant, runner and claims), the
//! two-robot B1 as a team of two ([`pair`]), and B1's thesis [`claims`].

pub mod claims;
pub mod pair;
pub mod team;
