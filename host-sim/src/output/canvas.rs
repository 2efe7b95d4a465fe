//! What every drawing shares, below the figure renderer and the plots: the font (found and
//! registered with plotters once) and axis limits that plotters can always divide into ticks.

use anyhow::{anyhow, bail, Result};
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_DIRS: [&str; 2] = ["/usr/share/fonts", "/usr/local/share/fonts"];
pub const FONT: &str = "sans-serif";

fn find_font(dir: &Path, depth: u32) -> Option<PathBuf> {
    let preferred = dir.join("truetype/dejavu/DejaVuSans.ttf");
    if preferred.is_file() {
        return Some(preferred);
    }
    let mut entries: Vec<_> = std::fs::read_dir(dir).ok()?.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in &entries {
        if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ttf")) {
            return Some(p.clone());
        }
    }
    if depth > 0 {
        for p in entries.iter().filter(|p| p.is_dir()) {
            if let Some(f) = find_font(p, depth - 1) {
                return Some(f);
            }
        }
    }
    None
}

/// Registers a system TrueType font with plotters, once.
pub fn ensure_font() -> Result<()> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let path = FONT_DIRS
            .iter()
            .find_map(|d| find_font(Path::new(d), 3))
            .ok_or_else(|| "no TrueType font found under /usr/share/fonts (install fonts-dejavu-core)".to_string())?;
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        plotters::style::register_font(FONT, FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
            .map_err(|_| format!("{}: not a usable font", path.display()))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// The largest magnitude an axis shows. Past it the plotting library's tick search can spin for ever
/// (it steps from one bound to the other in increments f64 can no longer add), and a figure reaching
/// 10¹⁵ means the run diverged anyway.
pub const AXIS_LIMIT: f64 = 1e15;

/// Axis limits the plotting library can always divide into ticks. A bound that is not finite, or
/// beyond ±[`AXIS_LIMIT`], is refused with an error that says so (not a plot that never returns);
/// a span too small for f64 to step through (zero included) is widened, around its centre, to 10⁻⁹
/// of the magnitude (at least 10⁻⁹). Only the window drawn changes, never the data.
pub fn axis(lo: f64, hi: f64) -> Result<(f64, f64)> {
    axis_within(lo, hi, AXIS_LIMIT)
}

/// [`axis`] for a window drawn around data that passed it (an equal-scale plot widens one axis).
fn window(lo: f64, hi: f64) -> Result<(f64, f64)> {
    axis_within(lo, hi, 10.0 * AXIS_LIMIT)
}

fn axis_within(lo: f64, hi: f64, limit: f64) -> Result<(f64, f64)> {
    if !(lo.is_finite() && hi.is_finite()) {
        bail!("an axis from {lo} to {hi} cannot be drawn (not finite)");
    }
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    let peak = if hi.abs() >= lo.abs() { hi } else { lo };
    if peak.abs() > limit {
        bail!("values reach {peak:e}, beyond the ±{AXIS_LIMIT:e} a figure can show");
    }
    let min_span = (peak.abs() * 1e-9).max(1e-9);
    if hi - lo < min_span {
        let c = 0.5 * (lo + hi);
        return Ok((c - 0.5 * min_span, c + 0.5 * min_span));
    }
    Ok((lo, hi))
}

/// [`axis`] of a pair (for `figure`).
pub(crate) fn axis_pair(r: (f64, f64)) -> Result<(f64, f64)> {
    axis(r.0, r.1)
}

/// [`window`] of a pair (for `figure`).
pub(crate) fn window_pair(r: (f64, f64)) -> Result<(f64, f64)> {
    window(r.0, r.1)
}
