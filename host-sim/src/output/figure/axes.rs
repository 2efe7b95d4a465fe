//! Axes: a panel's limits, round ticks and their labels, and the ticked axis plotters draws.

use super::*;

fn limits(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        return (lo / 1.3, hi * 1.3);
    }
    // Beyond the plottable range the limits stay as they are, and `draw_panel` refuses them.
    if lo.abs().max(hi.abs()) > crate::output::canvas::AXIS_LIMIT {
        return (lo, hi);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 + 1e-6 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// The axis limits of a panel in drawing units (log10 on a log axis).
pub(super) fn panel_limits(p: &Panel, w: f64, h: f64) -> Result<((f64, f64), (f64, f64))> {
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    let xs = xs.chain(p.shapes.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    let ys = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1));
    let ys = ys.chain(p.shapes.iter().flat_map(|s| s.points.iter().map(|q| q.1)));
    // Every axis through `plot::axis`: finite, within the plottable range, with a span the tick
    // search can step through.
    let mut x = crate::output::canvas::axis_pair(p.x_range.unwrap_or_else(|| limits(xs, p.log_x)))?;
    let mut y = crate::output::canvas::axis_pair(p.y_range.unwrap_or_else(|| limits(ys, p.log_y)))?;
    if p.equal_aspect {
        // Metres per pixel the same on both axes (the plot area is roughly w × h).
        let scale = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
        let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
        x = (cx - 0.5 * scale * w, cx + 0.5 * scale * w);
        y = (cy - 0.5 * scale * h, cy + 0.5 * scale * h);
    }
    let lg = |r: (f64, f64), log: bool| if log { (r.0.log10(), r.1.log10()) } else { r };
    Ok((crate::output::canvas::window_pair(lg(x, p.log_x))?, crate::output::canvas::window_pair(lg(y, p.log_y))?))
}

/// Round tick positions for an axis over `range` (in plotting space: log10 of the value on a log
/// axis). Linear: multiples of a 1-2-5 step, about six of them, so zero is exactly 0. Log: 1, 2, 5
/// times the powers of ten within the range (only the powers over more than two decades, every few
/// over more than six); a range within one decade falls back to round values in value space.
pub fn ticks(range: (f64, f64), log: bool) -> Vec<f64> {
    let (lo, hi) = (range.0.min(range.1), range.0.max(range.1));
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return Vec::new();
    }
    if log {
        let decades = hi - lo;
        let every = (decades / 6.0).ceil().max(1.0) as i32;
        let within = |mantissas: &[f64]| {
            let mut out = Vec::new();
            for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
                if k.rem_euclid(every) != 0 {
                    continue;
                }
                for m in mantissas {
                    let v = (m * 10f64.powi(k)).log10();
                    if v >= lo - 1e-12 && v <= hi + 1e-12 {
                        out.push(v);
                    }
                }
            }
            out
        };
        let powers = within(&[1.0]);
        if decades > 3.0 && powers.len() >= 3 {
            return powers;
        }
        let out = within(&[1.0, 2.0, 5.0]);
        if out.len() >= 3 {
            return out;
        }
        // Within a decade or so: round values in value space.
        let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
        return ticks((a, b), false).into_iter().filter(|v| *v > 0.0).map(f64::log10).collect();
    }
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let step = mag
        * if norm < 1.5 {
            1.0
        } else if norm < 3.5 {
            2.0
        } else if norm < 7.5 {
            5.0
        } else {
            10.0
        };
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// An f64 axis whose ticks (and grid lines) are [`ticks`], not plotters' own.
pub(super) struct Ticked {
    inner: plotters::coord::types::RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    pub(super) fn new(range: (f64, f64), log: bool) -> Self {
        Ticked { inner: (range.0..range.1).into(), ticks: ticks(range, log) }
    }
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // The bold grid only: no light lines between the round ticks.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// A tick label with no more digits than it needs.
pub(super) fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = if a >= 100.0 { format!("{v:.0}") } else { format!("{v:.3}") };
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    // A tiny negative value rounds to "-0": it is 0.
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}
