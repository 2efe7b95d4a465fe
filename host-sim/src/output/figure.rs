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

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line in the next palette colour.
    Line,
    /// A bound or limit: a dashed red line.
    Bound,
    /// A reference: a dashed grey line.
    Reference,
    /// Unconnected markers in the next palette colour.
    Markers,
    /// A thin black segment (the bar between the robots).
    Segment,
}

/// One labelled curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(label: &str, style: Style, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.to_string(), style, points }
    }

    /// The y values.
    pub fn ys(&self) -> impl Iterator<Item = f64> + '_ {
        self.points.iter().map(|p| p.1)
    }

    /// Largest |y|, over points with x ≥ `from`.
    pub fn max_abs_after(&self, from: f64) -> f64 {
        self.points.iter().filter(|p| p.0 >= from).map(|p| p.1.abs()).fold(0.0, f64::max)
    }
}

/// A closed outline drawn to scale (a robot's body, an object), filled lightly.
#[derive(Clone, Debug)]
pub struct Shape {
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
}

/// One chart.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub shapes: Vec<Shape>,
    /// Equal scales on both axes (paths and formations).
    pub equal_aspect: bool,
    pub log_x: bool,
    pub log_y: bool,
    /// Fixed axis limits; otherwise fitted to the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Panel { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Default::default() }
    }

    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The series with this label.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.label == label)
    }
}

/// A figure of one or more panels stacked vertically, with a caption.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem of the PNG and SVG.
    pub slug: String,
    /// The thesis figure it regenerates ("2.6"), if any.
    pub thesis: Option<&'static str>,
    pub caption: String,
    pub panels: Vec<Panel>,
    pub size: (u32, u32),
}

impl Figure {
    pub fn new(slug: &str, thesis: Option<&'static str>, caption: &str, panels: Vec<Panel>) -> Self {
        let h = 420 * panels.len().max(1) as u32;
        Figure { slug: slug.into(), thesis, caption: caption.into(), panels, size: (900, h.min(1300)) }
    }

    /// The caption with its figure number, as printed under the image.
    pub fn title(&self) -> String {
        match self.thesis {
            Some(n) => format!("Figure {n} (thesis). {}", self.caption),
            None => self.caption.clone(),
        }
    }

    /// The first series with this label, in any panel.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.panels.iter().find_map(|p| p.series(label))
    }
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];
const BOUND: RGBColor = RGBColor(200, 30, 30);
const REFERENCE: RGBColor = RGBColor(120, 120, 120);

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
fn panel_limits(p: &Panel, w: f64, h: f64) -> Result<((f64, f64), (f64, f64))> {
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
struct Ticked {
    inner: plotters::coord::types::RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(range: (f64, f64), log: bool) -> Self {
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
fn tick_label(v: f64) -> String {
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

/// How a legend entry's key is drawn: as its series is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A solid line.
    Line,
    /// A dashed line (bounds and references).
    Dashed,
    /// A marker.
    Marker,
}

impl Key {
    /// The key of a series drawn in `style`.
    pub fn of(style: Style) -> Key {
        match style {
            Style::Line | Style::Segment => Key::Line,
            Style::Bound | Style::Reference => Key::Dashed,
            Style::Markers => Key::Marker,
        }
    }
}

/// Where a panel's legend went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegendAt {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
    /// Right of the plot, outside the data: no corner was free of it.
    Outside,
}

/// A drawn panel's legend: its entries, where it went, and (inside the plot) the box it covers as
/// fractions of the plot area (x0, y0, x1, y1 with y up), with the plot's limits in drawing units
/// (log10 on a log axis), so that a test can check the box against the data.
#[derive(Clone, Debug)]
pub struct LegendLayout {
    pub entries: Vec<(String, Key)>,
    pub at: LegendAt,
    pub rect: (f64, f64, f64, f64),
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    /// The box's margin around a marker, as fractions of the plot (x, y).
    pub marker_margin: (f64, f64),
}

/// The colour of each series, in order: the palette for lines and markers, fixed for the rest.
fn series_colors(p: &Panel) -> Vec<RGBColor> {
    let mut next = 0usize;
    p.series
        .iter()
        .map(|s| match s.style {
            Style::Bound => BOUND,
            Style::Reference => REFERENCE,
            Style::Segment => BLACK,
            Style::Line | Style::Markers => {
                next += 1;
                PALETTE[(next - 1) % PALETTE.len()]
            }
        })
        .collect()
}

/// The legend's entries: every labelled series once (a blank label is no entry).
fn legend_entries(p: &Panel, colors: &[RGBColor]) -> Vec<(String, Key, RGBColor)> {
    let mut out: Vec<(String, Key, RGBColor)> = Vec::new();
    for (s, c) in p.series.iter().zip(colors) {
        let label = s.label.trim();
        if !label.is_empty() && !out.iter().any(|e| e.0 == label) {
            out.push((label.to_string(), Key::of(s.style), *c));
        }
    }
    out
}

/// Every point a panel draws, as fractions of its plot area (y up), with lines and outlines sampled
/// every `step` so that a segment crossing a box is seen in it. Points outside the plot are left out.
pub fn data_fractions(p: &Panel, x_range: (f64, f64), y_range: (f64, f64), step: f64) -> Vec<(f64, f64)> {
    let (lx, ly) = (p.log_x, p.log_y);
    let fx = |v: f64| ((if lx { v.log10() } else { v }) - x_range.0) / (x_range.1 - x_range.0);
    let fy = |v: f64| ((if ly { v.log10() } else { v }) - y_range.0) / (y_range.1 - y_range.0);
    let mut out = Vec::new();
    let mut add_path = |pts: &[(f64, f64)], connected: bool, closed: bool| {
        let f: Vec<(f64, f64)> =
            pts.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).map(|q| (fx(q.0), fy(q.1))).collect();
        let mut segs: Vec<((f64, f64), (f64, f64))> = Vec::new();
        if connected {
            segs.extend(f.windows(2).map(|w| (w[0], w[1])));
            if closed && f.len() > 2 {
                segs.push((f[f.len() - 1], f[0]));
            }
        }
        for q in &f {
            out.push(*q);
        }
        for (a, b) in segs {
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            // Only the part within the plot matters; a segment longer than the plot is cut to 400 samples.
            let n = ((len / step).ceil() as usize).min(400);
            for k in 1..n {
                let s = k as f64 / n as f64;
                out.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
            }
        }
    };
    for s in &p.series {
        add_path(&s.points, s.style != Style::Markers, false);
    }
    for sh in &p.shapes {
        add_path(&sh.points, true, true);
    }
    out.retain(|q| (0.0..=1.0).contains(&q.0) && (0.0..=1.0).contains(&q.1));
    out
}

/// The first corner (upper right, upper left, lower right, lower left) whose box of `size`
/// fractions of the plot (inset by `inset`) no data point falls in, grown by `margin`.
fn free_corner(
    data: &[(f64, f64)],
    size: (f64, f64),
    inset: (f64, f64),
    margin: (f64, f64),
) -> Option<(LegendAt, (f64, f64, f64, f64))> {
    if size.0 + 2.0 * inset.0 > 1.0 || size.1 + 2.0 * inset.1 > 1.0 {
        return None;
    }
    let (right, left) = (1.0 - inset.0 - size.0, inset.0);
    let (top, bottom) = (1.0 - inset.1 - size.1, inset.1);
    [
        (LegendAt::UpperRight, right, top),
        (LegendAt::UpperLeft, left, top),
        (LegendAt::LowerRight, right, bottom),
        (LegendAt::LowerLeft, left, bottom),
    ]
    .into_iter()
    .map(|(at, x0, y0)| (at, (x0, y0, x0 + size.0, y0 + size.1)))
    .find(|(_, r)| {
        !data
            .iter()
            .any(|q| q.0 >= r.0 - margin.0 && q.0 <= r.2 + margin.0 && q.1 >= r.1 - margin.1 && q.1 <= r.3 + margin.1)
    })
}

const LEGEND_FONT: u32 = 13;
const LEGEND_ROW: u32 = 18;
const LEGEND_PAD: u32 = 6;
const LEGEND_KEY: u32 = 22;

/// The legend box in pixels (width, height) for `entries`.
fn legend_size(entries: &[(String, Key, RGBColor)]) -> (u32, u32) {
    let font = (crate::output::canvas::FONT, LEGEND_FONT).into_font();
    let text = entries
        .iter()
        .map(|e| font.box_size(&e.0).map(|b| b.0).unwrap_or(8 * e.0.chars().count() as u32))
        .max()
        .unwrap_or(0);
    (LEGEND_PAD * 3 + LEGEND_KEY + text + 4, LEGEND_PAD * 2 + LEGEND_ROW * entries.len() as u32)
}

/// Draws the legend box with its top-left corner at `at` (pixels in `area`).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    size: (u32, u32),
    entries: &[(String, Key, RGBColor)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, y0) = at;
    let corner = (x0 + size.0 as i32, y0 + size.1 as i32);
    area.draw(&Rectangle::new([(x0, y0), corner], WHITE.mix(0.9).filled()))?;
    area.draw(&Rectangle::new([(x0, y0), corner], BLACK.stroke_width(1)))?;
    let font =
        TextStyle::from((crate::output::canvas::FONT, LEGEND_FONT).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let kx = x0 + LEGEND_PAD as i32;
    for (i, (label, key, color)) in entries.iter().enumerate() {
        let y = y0 + (LEGEND_PAD + LEGEND_ROW * i as u32 + LEGEND_ROW / 2) as i32;
        let style = color.stroke_width(2);
        match key {
            Key::Line => area.draw(&PathElement::new(vec![(kx, y), (kx + LEGEND_KEY as i32, y)], style))?,
            Key::Dashed => {
                for (a, b) in [(0, 6), (9, 14), (17, 22)] {
                    area.draw(&PathElement::new(vec![(kx + a, y), (kx + b, y)], style))?;
                }
            }
            Key::Marker => area.draw(&Circle::new((kx + LEGEND_KEY as i32 / 2, y), 4, color.filled()))?,
        }
        area.draw(&Text::new(label.as_str(), (kx + (LEGEND_KEY + LEGEND_PAD) as i32, y), font.clone()))?;
    }
    Ok(())
}

type PanelChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Ticked, Ticked>>;

/// The chart of a panel on `area` with its mesh (no series yet).
fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    p: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<PanelChart<'a, DB>>
where
    DB::ErrorType: 'static,
{
    let (lx, ly) = (p.log_x, p.log_y);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (crate::output::canvas::FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(Ticked::new(xr, lx), Ticked::new(yr, ly))?;
    let fx = move |v: &f64| tick_label(if lx { 10f64.powf(*v) } else { *v });
    let fy = move |v: &f64| tick_label(if ly { 10f64.powf(*v) } else { *v });
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((crate::output::canvas::FONT, 13))
        .draw()?;
    Ok(chart)
}

/// Draws one panel on `area`; its legend goes in the first corner of the plot no data crosses,
/// else outside the plot, on its right. Returns where the legend went (`None`: no labelled series).
pub(crate) fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<Option<LegendLayout>>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let colors = series_colors(p);
    let entries = legend_entries(p, &colors);
    let limits = |w: u32| {
        panel_limits(p, w.saturating_sub(90).max(1) as f64, h.saturating_sub(80).max(1) as f64)
            .with_context(|| format!("panel `{}`", p.title))
    };
    let (mut xr, mut yr) = limits(w)?;
    let size = legend_size(&entries);
    // The plot area's size, from a chart built the same way on a scratch canvas.
    let plot_px = {
        let mut scratch = vec![0u8; (w as usize) * (h as usize) * 3];
        let dry = BitMapBackend::with_buffer(&mut scratch, (w.max(1), h.max(1))).into_drawing_area();
        let c = chart_on(&dry, p, xr, yr)?;
        c.plotting_area().dim_in_pixel()
    };
    let frac = |px: u32, of: u32| px as f64 / of.max(1) as f64;
    let marker_margin = (frac(5, plot_px.0), frac(5, plot_px.1));
    let placed = if entries.is_empty() {
        None
    } else {
        let data = data_fractions(p, xr, yr, 0.5 * frac(4, plot_px.0.min(plot_px.1)));
        let rel = (frac(size.0, plot_px.0), frac(size.1, plot_px.1));
        let inset = (frac(8, plot_px.0), frac(8, plot_px.1));
        Some(free_corner(&data, rel, inset, marker_margin))
    };
    let outside = matches!(placed, Some(None));
    let strip = if outside { size.0 + 16 } else { 0 };
    let (chart_area, strip_area) = area.split_horizontally(w.saturating_sub(strip));
    if outside {
        (xr, yr) = limits(w.saturating_sub(strip))?;
    }
    let mut chart = chart_on(&chart_area, p, xr, yr)?;
    let (lx, ly) = (p.log_x, p.log_y);
    let tx = move |v: f64| if lx { v.log10() } else { v };
    let ty = move |v: f64| if ly { v.log10() } else { v };
    for s in &p.shapes {
        let c = PALETTE[s.color % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().map(|q| (tx(q.0), ty(q.1))).collect();
        chart.draw_series(std::iter::once(Polygon::new(pts.clone(), c.mix(0.25).filled())))?;
        let mut outline = pts;
        if let Some(f) = outline.first().copied() {
            outline.push(f);
        }
        chart.draw_series(std::iter::once(PathElement::new(outline, c.stroke_width(1))))?;
    }
    for (s, color) in p.series.iter().zip(&colors) {
        let color = *color;
        let pts = s.points.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).map(|q| (tx(q.0), ty(q.1)));
        match s.style {
            // A short polyline (an arm's joints) as separate segments: plotters joins wide segments with
            // mitres, which at an arm folded back reach off the chart.
            Style::Line if s.points.len() <= 32 => {
                let v: Vec<(f64, f64)> = pts.collect();
                let segments: Vec<_> =
                    v.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], color.stroke_width(2))).collect();
                chart.draw_series(segments)?
            }
            Style::Line => chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?,
            Style::Bound | Style::Reference => {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))?
            }
            Style::Markers => chart.draw_series(pts.map(|q| Circle::new(q, 4, color.filled())))?,
            Style::Segment => chart.draw_series(LineSeries::new(pts, color.stroke_width(1)))?,
        };
    }
    let Some(corner) = placed else { return Ok(None) };
    let plot = chart.plotting_area();
    let (pw, ph) = plot.dim_in_pixel();
    let base = plot.get_base_pixel();
    let cell = area.get_base_pixel();
    let (ox, oy) = (base.0 - cell.0, base.1 - cell.1);
    let (at, rect) = match corner {
        Some((at, rect)) => {
            // rect is in fractions with y up; the top-left pixel of the box:
            let x = ox + (rect.0 * pw as f64).round() as i32;
            let y = oy + ((1.0 - rect.3) * ph as f64).round() as i32;
            draw_legend(area, (x, y), size, &entries)?;
            (at, rect)
        }
        None => {
            draw_legend(&strip_area, (8, oy), size, &entries)?;
            (LegendAt::Outside, (1.0, 1.0, 1.0, 1.0))
        }
    };
    let layout = LegendLayout {
        entries: entries.into_iter().map(|e| (e.0, e.1)).collect(),
        at,
        rect,
        x_range: xr,
        y_range: yr,
        marker_margin,
    };
    RECORDING.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            v.push((p.clone(), layout.clone()));
        }
    });
    Ok(Some(layout))
}

thread_local! {
    static RECORDING: std::cell::RefCell<Option<Vec<(Panel, LegendLayout)>>> = const { std::cell::RefCell::new(None) };
}

/// Runs `draw` (anything that draws panels: a run's plots, a sweep's figure) and returns, with its
/// result, every panel it drew with a legend and where that legend went: what a test checks the
/// figures' legends on, for figures that are drawn straight to a file.
pub fn recording<T>(draw: impl FnOnce() -> T) -> (T, Vec<(Panel, LegendLayout)>) {
    RECORDING.with(|r| *r.borrow_mut() = Some(Vec::new()));
    let out = draw();
    let drawn = RECORDING.with(|r| r.borrow_mut().take()).unwrap_or_default();
    (out, drawn)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<Vec<Option<LegendLayout>>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let cells = root.split_evenly((fig.panels.len().max(1), 1));
    let mut out = Vec::new();
    for (cell, p) in cells.iter().zip(&fig.panels) {
        out.push(draw_panel(cell, p)?);
    }
    root.present()?;
    Ok(out)
}

/// Where each panel's legend goes when `fig` is drawn (drawn on a scratch canvas; nothing written).
pub fn legends(fig: &Figure) -> Result<Vec<Option<LegendLayout>>> {
    crate::output::canvas::ensure_font()?;
    let (w, h) = fig.size;
    let mut scratch = vec![0u8; (w as usize) * (h as usize) * 3];
    draw(BitMapBackend::with_buffer(&mut scratch, (w, h)).into_drawing_area(), fig).with_context(|| fig.slug.clone())
}

/// Draws `fig` to `dir/<slug>.png` and `dir/<slug>.svg`.
pub fn render(fig: &Figure, dir: &Path) -> Result<[PathBuf; 2]> {
    crate::output::canvas::ensure_font()?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let png = dir.join(format!("{}.png", fig.slug));
    let svg = dir.join(format!("{}.svg", fig.slug));
    draw(BitMapBackend::new(&png, fig.size).into_drawing_area(), fig).with_context(|| fig.slug.clone())?;
    draw(SVGBackend::new(&svg, fig.size).into_drawing_area(), fig).with_context(|| fig.slug.clone())?;
    Ok([png, svg])
}

/// Keeps about `n` evenly spaced items of `v`, and the last.
pub fn decimate<T: Clone>(v: &[T], n: usize) -> Vec<T> {
    let every = (v.len() / n.max(1)).max(1);
    let mut out: Vec<T> = v.iter().step_by(every).cloned().collect();
    if !v.is_empty() && (v.len() - 1) % every != 0 {
        out.extend(v.last().cloned());
    }
    out
}

#[cfg(test)]
mod tests {

    #[test]
    fn ticks_are_round_and_zero_is_zero() {
        let t = ticks((-1e-17, 1.0), false);
        assert_eq!(t, vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert!(ticks((-0.37, 0.41), false).contains(&0.0));
        let values = |r: (f64, f64)| {
            ticks((r.0.log10(), r.1.log10()), true).iter().map(|v| tick_label(10f64.powf(*v))).collect::<Vec<_>>()
        };
        assert_eq!(values((1.0, 100.0)), ["1", "2", "5", "10", "20", "50", "100"]);
        assert_eq!(values((0.5, 60.0)), ["0.5", "1", "2", "5", "10", "20", "50"]);
        assert_eq!(values((50.0, 64_000.0)), ["100", "1000", "10000"]);
        // Within a decade: round values, not 251, 398, 631.
        assert_eq!(values((250.0, 700.0)), ["300", "400", "500", "600", "700"]);
        assert_eq!(tick_label(-1e-9), "-1.0e-9");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(-0.0001), "-1.0e-4");
    }

    use super::*;

    #[test]
    fn decimation_keeps_the_ends() {
        let v: Vec<u32> = (0..1001).collect();
        let d = decimate(&v, 100);
        assert_eq!(d.first(), Some(&0));
        assert_eq!(d.last(), Some(&1000));
        assert!(d.len() <= 102, "{}", d.len());
        assert_eq!(decimate(&v[..5], 100), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn equal_aspect_gives_equal_scales() {
        let mut p = Panel::new("", "x", "y").with(Series::new("a", Style::Line, vec![(0.0, 0.0), (10.0, 1.0)]));
        p.equal_aspect = true;
        let ((x0, x1), (y0, y1)) = panel_limits(&p, 800.0, 400.0).unwrap();
        assert!(((x1 - x0) / 800.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 10.0 && y0 <= 0.0 && y1 >= 1.0);
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("tacit-figure-{}", std::process::id()));
        let f = Figure::new(
            "t",
            Some("9.9"),
            "test",
            vec![Panel::new("p", "t (s)", "y").with(Series::new("y", Style::Line, vec![(0.0, 1.0), (1.0, 2.0)]))],
        );
        let [png, svg] = render(&f, &dir).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
        assert_eq!(f.title(), "Figure 9.9 (thesis). test");
        let _ = std::fs::remove_dir_all(dir);
    }
}
