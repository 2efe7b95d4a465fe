//! Figures as data: every figure of the report is a [`Figure`] of labelled series, built from a run and
//! then drawn to PNG and SVG by one renderer.
//!
//! Keeping the numbers apart from the drawing lets the tests check a figure where it matters, in the data
//! behind it (a force error inside its funnel, φ_l leaving ±π/2), not in pixels.

use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

mod axes;
mod draw;
mod legend;
mod model;
#[cfg(test)]
mod tests;

pub use axes::*;
pub use draw::*;
pub use legend::*;
pub use model::*;
