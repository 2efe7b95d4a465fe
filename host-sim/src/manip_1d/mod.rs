//! Scenario B in one coordinate: the N-robot [`team`] (its loader, plant, runner and claims), the
//! two-robot B1 as a team of two ([`pair`]), B1's thesis [`claims`], the [`settled`] window their
//! claims against ρ_∞ are judged over, and the tables both loaders share ([`input`]).

pub mod claims;
pub mod columns;
pub mod input;
pub mod pair;
pub mod settled;
pub mod team;
