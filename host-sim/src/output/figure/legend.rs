//! Legends: their keys and layout, where a panel's data falls, the free corner a legend goes in, and
//! drawing the legend box.

use super::*;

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

/// The legend's entries: every labelled series once (a blank label is no entry).
pub(super) fn legend_entries(p: &Panel, colors: &[RGBColor]) -> Vec<(String, Key, RGBColor)> {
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
pub(super) fn free_corner(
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
pub(super) fn legend_size(entries: &[(String, Key, RGBColor)]) -> (u32, u32) {
    let font = (crate::output::canvas::FONT, LEGEND_FONT).into_font();
    let text = entries
        .iter()
        .map(|e| font.box_size(&e.0).map(|b| b.0).unwrap_or(8 * e.0.chars().count() as u32))
        .max()
        .unwrap_or(0);
    (LEGEND_PAD * 3 + LEGEND_KEY + text + 4, LEGEND_PAD * 2 + LEGEND_ROW * entries.len() as u32)
}

/// Draws the legend box with its top-left corner at `at` (pixels in `area`).
pub(super) fn draw_legend<DB: DrawingBackend>(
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
