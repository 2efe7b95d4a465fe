//! Scenario B in one coordinate: the N-robot [`team`] (its loader, plant, runner and claims), the
//! two-robot B1 as a team of two ([`pair`], with its thesis claims), the [`settled`] window their
//! claims against ρ_∞ are judged over, and what both share: the loaders' tables ([`input`]) and the
//! trace's [`columns`].

pub mod columns;
pub mod input;
pub mod pair;
pub mod settled;
pub mod team;
