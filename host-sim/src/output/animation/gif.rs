//! `animation.gif`: the scene drawn by plotters at 10 frames a second until it came to rest (plus
//! 2 s; [`rest_time`]), sped up to last about 15 s,
//! each frame reduced to one fixed palette and stored as its difference from the one before (the
//! pixels that did not change are transparent), which keeps a run's GIF to a few hundred kB.

use super::{Body, Scene};
use crate::output::canvas::{ensure_font, FONT};
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Pixels of the whole GIF, and of its scene (the funnel plots share the rest).
pub const SIZE: (u32, u32) = (720, 520);
const SCENE_H: u32 = 340;
/// Frames per second of the GIF.
pub const FPS: u32 = 10;
/// The GIF lasts about this long, at most (the run is sped up by a whole factor to fit).
const TARGET_S: f64 = 15.0;
/// How long the last frame stays, in hundredths of a second.
const HOLD_CS: u16 = 200;

/// The whole-number speed-up that fits a run of `duration_s` into about [`TARGET_S`].
pub fn speedup(duration_s: f64) -> u32 {
    (duration_s / TARGET_S).ceil().clamp(1.0, 1000.0) as u32
}

fn css(c: &str) -> RGBColor {
    let h = |i: usize| c.get(i..i + 2).and_then(|s| u8::from_str_radix(s, 16).ok()).unwrap_or(0);
    if c.len() == 7 {
        RGBColor(h(1), h(3), h(5))
    } else {
        RGBColor(0, 0, 0)
    }
}

fn num(v: &f64) -> String {
    let s = format!("{:.1}", v);
    if s == "-0.0" {
        "0".into()
    } else {
        s.trim_end_matches(".0").to_string()
    }
}

/// The palette (at most 256 entries): index 0 is transparent, then a 6×6×6 colour cube, a grey
/// ramp and the scene's own colours; every pixel becomes its nearest entry.
struct Palette {
    rgb: Vec<[u8; 3]>,
    cache: HashMap<[u8; 3], u8>,
}

impl Palette {
    fn new(extra: &[RGBColor]) -> Self {
        let mut rgb = vec![[255, 0, 255]];
        for r in 0..6u8 {
            for g in 0..6u8 {
                for b in 0..6u8 {
                    rgb.push([r * 51, g * 51, b * 51]);
                }
            }
        }
        for k in 0..24u32 {
            let v = (k * 255 / 23) as u8;
            rgb.push([v, v, v]);
        }
        // Each colour and the same lightly filled (a robot's body), as plotters blends it on white.
        let light = |v: u8| (v as f64 * 0.35 + 255.0 * 0.65).round() as u8;
        for c in extra {
            for q in [[c.0, c.1, c.2], [light(c.0), light(c.1), light(c.2)]] {
                if rgb.len() < 256 && !rgb.contains(&q) {
                    rgb.push(q);
                }
            }
        }
        Palette { rgb, cache: HashMap::new() }
    }

    fn index(&mut self, p: [u8; 3]) -> u8 {
        if let Some(&i) = self.cache.get(&p) {
            return i;
        }
        let d = |q: &[u8; 3]| (0..3).map(|k| (p[k] as i32 - q[k] as i32).pow(2)).sum::<i32>();
        let best = (1..self.rgb.len()).min_by_key(|&i| d(&self.rgb[i])).unwrap_or(1) as u8;
        self.cache.insert(p, best);
        best
    }

    /// The palette as the GIF stores it, at most 256 entries.
    fn flat(&self) -> Vec<u8> {
        self.rgb.iter().flatten().copied().collect()
    }
}

/// When the scene came to rest: the first frame by which it had made 99.5% of its motion (the robots'
/// and the lines' points' travel), if it moved at all.
pub fn rest_time(scene: &Scene) -> Option<f64> {
    let step = |a: &super::Frame, b: &super::Frame| -> f64 {
        let poses = a.poses.iter().zip(&b.poses).map(|(p, q)| (q[0] - p[0]).hypot(q[1] - p[1]));
        let lines =
            a.lines.iter().flatten().zip(b.lines.iter().flatten()).map(|(p, q)| (q[0] - p[0]).hypot(q[1] - p[1]));
        poses.chain(lines).filter(|d| d.is_finite()).sum()
    };
    let steps: Vec<f64> = scene.frames.windows(2).map(|w| step(&w[0], &w[1])).collect();
    let total: f64 = steps.iter().sum();
    if total <= 0.0 {
        return None;
    }
    let mut sum = 0.0;
    for (k, d) in steps.iter().enumerate() {
        sum += d;
        if sum >= 0.995 * total {
            return Some(scene.frames[k + 1].t);
        }
    }
    scene.frames.last().map(|f| f.t)
}

/// The frame index at or before `s`.
fn frame_at(scene: &Scene, s: f64) -> usize {
    scene.frames.partition_point(|f| f.t <= s).saturating_sub(1)
}

/// The finite points, without repeats in a row (a zero-length segment has no direction to widen).
fn distinct(pts: impl Iterator<Item = [f64; 2]>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for p in pts.filter(|p| p[0].is_finite() && p[1].is_finite()) {
        if out.last() != Some(&(p[0], p[1])) {
            out.push((p[0], p[1]));
        }
    }
    out
}

/// A wide polyline as separate segments: plotters joins wide segments with mitres, which at a sharp
/// turn (an arm folded back) reach far off the drawing.
fn segments(pts: &[(f64, f64)], style: ShapeStyle) -> Vec<PathElement<(f64, f64)>> {
    pts.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)).collect()
}

/// Draws the scene at frame `i` into an RGB buffer.
fn draw(scene: &Scene, i: usize, end: f64, speed: u32, buf: &mut [u8]) -> Result<()> {
    let root = BitMapBackend::with_buffer(buf, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let (top, bottom) = root.split_vertically(SCENE_H);
    let now = &scene.frames[i];
    let [x0, x1, y0, y1] = scene.bounds();
    // Equal scales: widen one axis to the plot area's shape (about the area less its labels).
    let (pw, ph) = ((SIZE.0 - 60) as f64, (SCENE_H - 70) as f64);
    let k = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (xr, yr) = ((cx - 0.5 * k * pw)..(cx + 0.5 * k * pw), (cy - 0.5 * k * ph)..(cy + 0.5 * k * ph));
    let caption = format!("{}   t = {:.1} s   ({speed}× speed)", scene.name, now.t);
    let mut chart = ChartBuilder::on(&top)
        .caption(caption, (FONT, 17))
        .margin(8)
        .x_label_area_size(22)
        .y_label_area_size(34)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(235, 235, 235))
        .x_label_formatter(&num)
        .y_label_formatter(&num)
        .label_style((FONT, 11))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    let e = |e: plotters::drawing::DrawingAreaErrorKind<_>| anyhow!("{e}");
    for o in &scene.obstacles {
        let ring: Vec<(f64, f64)> = (0..32)
            .map(|q| q as f64 * std::f64::consts::TAU / 32.0)
            .map(|a| (o[0] + o[2] * a.cos(), o[1] + o[2] * a.sin()))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(ring, RGBColor(190, 190, 190).filled()))).map_err(e)?;
    }
    for (j, tr) in scene.trails.iter().enumerate() {
        let pts = distinct(scene.frames[..=i].iter().map(|f| f.trails[j]));
        chart.draw_series(segments(&pts, css(&tr.color).mix(0.6).stroke_width(2))).map_err(e)?;
    }
    for (j, ln) in scene.lines.iter().enumerate() {
        let pts = distinct(now.lines[j].iter().copied());
        chart.draw_series(segments(&pts, css(&ln.color).stroke_width(3))).map_err(e)?;
        if pts.len() > 2 {
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, css(&ln.color).filled()))).map_err(e)?;
        }
    }
    for (j, p) in now.poses.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        let (s, c) = p[2].sin_cos();
        let pt = |a: f64, b: f64| (p[0] + a * c - b * s, p[1] + a * s + b * c);
        let body: Vec<(f64, f64)> = match scene.body {
            Body::Triangle(l) => vec![pt(0.6 * l, 0.0), pt(-0.4 * l, 0.3 * l), pt(-0.4 * l, -0.3 * l)],
            Body::Square(l) => {
                vec![pt(l / 2.0, l / 2.0), pt(-l / 2.0, l / 2.0), pt(-l / 2.0, -l / 2.0), pt(l / 2.0, -l / 2.0)]
            }
        };
        let color = css(&scene.robots[j].color);
        chart.draw_series(std::iter::once(Polygon::new(body.clone(), color.mix(0.35).filled()))).map_err(e)?;
        let mut outline = body.clone();
        outline.push(body[0]);
        chart.draw_series(std::iter::once(PathElement::new(outline, color.stroke_width(2)))).map_err(e)?;
    }
    let cells = bottom.split_evenly((1, scene.plots.len().max(1)));
    let (t0, t1) = (scene.frames[0].t, end.max(scene.frames[0].t + 1e-9));
    let shown = &scene.frames[..scene.frames.partition_point(|f| f.t <= t1)];
    for (j, (cell, plot)) in cells.iter().zip(&scene.plots).enumerate() {
        // On a log scale, |value| under ρ: the funnel's shrinking is a straight line, and the error
        // stays visible when ρ is a thousandth of where it started.
        let sig = |f: &super::Frame| f.signals[j];
        let pos = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
        let hi = shown.iter().flat_map(|f| [sig(f)[0].abs(), sig(f)[1]]).filter_map(pos).fold(0.0, f64::max);
        let lo = shown.iter().filter_map(|f| pos(sig(f)[1])).fold(f64::INFINITY, f64::min);
        let (hi, lo) = if hi > 0.0 && lo.is_finite() { (hi * 1.5, lo / 20.0) } else { (10.0, 0.01) };
        let mut c = ChartBuilder::on(cell)
            .caption(&plot.log_title, (FONT, 13))
            .margin(6)
            .x_label_area_size(20)
            .y_label_area_size(44)
            .build_cartesian_2d(t0..t1, (lo..hi).log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(235, 235, 235))
            .x_labels(6)
            .y_labels(4)
            .x_label_formatter(&num)
            .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .label_style((FONT, 10))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let clip = |v: f64| v.clamp(lo, hi);
        let pts = shown.iter().filter_map(|f| pos(sig(f)[1]).map(|r| (f.t, clip(r))));
        c.draw_series(DashedLineSeries::new(pts, 5, 3, RGBColor(200, 30, 30).stroke_width(2))).map_err(e)?;
        let pts = shown.iter().filter(|f| sig(f)[0].is_finite()).map(|f| (f.t, clip(sig(f)[0].abs())));
        c.draw_series(LineSeries::new(pts, RGBColor(31, 119, 180).stroke_width(1))).map_err(e)?;
        c.draw_series(std::iter::once(PathElement::new(vec![(now.t, lo), (now.t, hi)], BLACK.stroke_width(1))))
            .map_err(e)?;
        if sig(now)[0].is_finite() {
            let v = clip(sig(now)[0].abs());
            c.draw_series(std::iter::once(Circle::new((now.t, v), 4, RGBColor(31, 119, 180).filled()))).map_err(e)?;
        }
    }
    // A legend for the robots, top left.
    for (j, r) in scene.robots.iter().enumerate() {
        let y = 26 + 16 * j as i32;
        root.draw(&Rectangle::new([(60, y), (70, y + 10)], css(&r.color).filled())).map_err(|e| anyhow!("{e}"))?;
        root.draw(&Text::new(r.name.as_str(), (76, y - 1), (FONT, 13).into_font().color(&BLACK)))
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// A frame waiting to be written: its delay grows while the next ones are the same.
struct Pending {
    rect: (u16, u16, u16, u16),
    pixels: Vec<u8>,
    delay: u16,
}

/// Writes the scene's GIF to `path`.
pub fn write(scene: &Scene, path: &Path) -> Result<()> {
    ensure_font()?;
    let (Some(first), Some(last)) = (scene.frames.first(), scene.frames.last()) else {
        anyhow::bail!("the run has no frames to draw");
    };
    let end = rest_time(scene).map_or(last.t, |t| (t + 2.0).min(last.t));
    let speed = speedup(end - first.t);
    let step = speed as f64 / FPS as f64;
    let count = ((end - first.t) / step).floor() as usize + 1;
    let mut extra: Vec<RGBColor> = [BLACK, RGBColor(200, 30, 30), RGBColor(190, 190, 190)].to_vec();
    extra.extend(scene.robots.iter().chain(&scene.lines).chain(&scene.trails).map(|i| css(&i.color)));
    let mut palette = Palette::new(&extra);
    let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut enc = ::gif::Encoder::new(std::io::BufWriter::new(file), SIZE.0 as u16, SIZE.1 as u16, &palette.flat())?;
    enc.set_repeat(::gif::Repeat::Infinite)?;
    let mut rgb = vec![0u8; w * h * 3];
    let mut prev: Option<Vec<u8>> = None;
    let mut pending: Option<Pending> = None;
    let delay = (100 / FPS) as u16;
    let flush = |enc: &mut ::gif::Encoder<_>, p: Pending| -> Result<()> {
        let (left, top, fw, fh) = p.rect;
        let frame = ::gif::Frame {
            delay: p.delay,
            dispose: ::gif::DisposalMethod::Keep,
            transparent: Some(0),
            left,
            top,
            width: fw,
            height: fh,
            buffer: std::borrow::Cow::Owned(p.pixels),
            ..Default::default()
        };
        enc.write_frame(&frame)?;
        Ok(())
    };
    for k in 0..count {
        let i = frame_at(scene, first.t + k as f64 * step);
        draw(scene, i, end, speed, &mut rgb)?;
        let idx: Vec<u8> = rgb.chunks_exact(3).map(|p| palette.index([p[0], p[1], p[2]])).collect();
        // The rectangle of pixels that changed (the whole frame the first time).
        let rect = match &prev {
            None => Some((0, 0, w, h)),
            Some(p) => {
                let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
                for (n, (a, b)) in idx.iter().zip(p).enumerate() {
                    if a != b {
                        let (x, y) = (n % w, n / w);
                        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                    }
                }
                (x1 > x0).then_some((x0, y0, x1 - x0, y1 - y0))
            }
        };
        match rect {
            None => {
                if let Some(p) = pending.as_mut() {
                    p.delay = p.delay.saturating_add(delay);
                }
            }
            Some((x0, y0, fw, fh)) => {
                let mut pixels = Vec::with_capacity(fw * fh);
                for y in y0..y0 + fh {
                    for x in x0..x0 + fw {
                        let n = y * w + x;
                        let same = prev.as_ref().is_some_and(|p| p[n] == idx[n]);
                        pixels.push(if same { 0 } else { idx[n] });
                    }
                }
                if let Some(p) = pending.take() {
                    flush(&mut enc, p)?;
                }
                pending = Some(Pending { rect: (x0 as u16, y0 as u16, fw as u16, fh as u16), pixels, delay });
                prev = Some(idx);
            }
        }
    }
    if let Some(mut p) = pending.take() {
        p.delay = p.delay.saturating_add(HOLD_CS);
        flush(&mut enc, p)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_never_exceeds_256_colours_and_keeps_the_scenes_own() {
        let many: Vec<RGBColor> = (0..40u8).map(|k| RGBColor(k * 6, 255 - k * 5, k * 3 + 1)).collect();
        let mut p = Palette::new(&many);
        assert!(p.rgb.len() <= 256 && p.flat().len() == 3 * p.rgb.len());
        let mut q = Palette::new(&[RGBColor(31, 119, 180)]);
        let i = q.index([31, 119, 180]) as usize;
        assert_eq!(q.rgb[i], [31, 119, 180], "an exact colour maps to itself");
        assert_ne!(p.index([255, 0, 255]), 0, "index 0 is kept for transparency");
    }

    #[test]
    fn repeated_points_are_dropped() {
        let pts = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [f64::NAN, 1.0], [1.0, 0.0], [2.0, 0.0]];
        assert_eq!(distinct(pts.into_iter()), vec![(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
    }

    #[test]
    fn a_long_run_is_sped_up_to_about_15_s() {
        assert_eq!(speedup(10.0), 1);
        assert_eq!(speedup(22.0), 2);
        assert_eq!(speedup(300.0), 20);
        assert_eq!(speedup(0.0), 1);
    }
}
