//! PNG plots of a run: trajectories, force/torque errors against their funnels, φ_l, inputs.

mod manip;

pub use manip::*;

use crate::mobile::sim::Record;
use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::output::figure::{self, Panel, Style};

/// One decimated sample for plotting.
#[derive(Clone, Copy, Debug)]
pub struct PlotPoint {
    pub t: f64,
    pub x_l: f64,
    pub y_l: f64,
    pub x_f: f64,
    pub y_f: f64,
    pub phi_l: f64,
    pub e_f: f64,
    pub rho_f: f64,
    pub torque: f64,
    pub rho_tau: f64,
    pub u_l: f64,
    pub r_l: f64,
    pub u_f: f64,
    pub r_f: f64,
    /// A tracking leader's reference rear point (x_d, y_d), if it has one.
    pub reference: Option<(f64, f64)>,
}

/// Keeps about `target` evenly spaced samples of a run, plus the last.
#[derive(Debug)]
pub struct PlotData {
    every: u64,
    f_d: f64,
    reference: Option<crate::output::metrics::TrackingReference>,
    pub points: Vec<PlotPoint>,
}

impl PlotData {
    pub fn new(steps: u64, target: u64, f_d: f64) -> Self {
        PlotData {
            every: (steps / target.max(1)).max(1),
            f_d,
            reference: None,
            points: Vec::with_capacity(target as usize + 2),
        }
    }

    /// Also samples this tracking reference, drawn with the trajectories.
    pub fn with_reference(mut self, reference: Option<crate::output::metrics::TrackingReference>) -> Self {
        self.reference = reference;
        self
    }

    pub fn add(&mut self, r: &Record, last: bool) {
        if r.tick % self.every == 0 || last {
            self.points.push(PlotPoint {
                t: r.t,
                x_l: r.state.x_l,
                y_l: r.state.y_l,
                x_f: r.state.x_f,
                y_f: r.state.y_f,
                phi_l: r.derived.phi_l,
                e_f: r.derived.force - self.f_d,
                rho_f: r.rho_f,
                torque: r.derived.torque,
                rho_tau: r.rho_tau,
                u_l: r.leader.u_mps as f64,
                r_l: r.leader.r_radps as f64,
                u_f: r.follower.u_mps as f64,
                r_f: r.follower.r_radps as f64,
                reference: self.reference.map(|rf| {
                    let (x, y, _) = rf.at(r.tick);
                    (x, y)
                }),
            });
        }
    }
}

const FONT_DIRS: [&str; 2] = ["/usr/share/fonts", "/usr/local/share/fonts"];
pub(crate) const FONT: &str = "sans-serif";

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
pub(crate) fn ensure_font() -> Result<()> {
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

type Series<'a, T = PlotPoint> = (&'a str, Style, Box<dyn Fn(&T) -> f64 + 'a>);

/// Samples that carry a time.
pub trait Timed {
    fn t(&self) -> f64;
}

impl Timed for PlotPoint {
    fn t(&self) -> f64 {
        self.t
    }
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

/// One panel of series against time on `area`, drawn as the report's figures are (round ticks, the
/// legend where it covers no data).
fn time_panel<T: Timed>(
    area: &Area<'_>,
    title: &str,
    y_label: &str,
    points: &[T],
    series: Vec<Series<'_, T>>,
) -> Result<()> {
    let t_end = points.last().map_or(1.0, |p| p.t().max(1e-9));
    let t_start = points.first().map_or(0.0, |p| p.t());
    let mut panel = Panel::new(title, "t (s)", y_label);
    panel.x_range = Some(axis(t_start, t_end)?);
    for (name, style, f) in &series {
        panel.series.push(figure::Series::new(name, *style, points.iter().map(|p| (p.t(), f(p))).collect()));
    }
    figure::draw_panel(area, &panel)?;
    Ok(())
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// [`axis`] of a pair (for `figure`).
pub(crate) fn axis_pair(r: (f64, f64)) -> Result<(f64, f64)> {
    axis(r.0, r.1)
}

/// [`window`] of a pair (for `figure`).
pub(crate) fn window_pair(r: (f64, f64)) -> Result<(f64, f64)> {
    window(r.0, r.1)
}

/// Draws one PNG of `size` pixels into `dir/name` and returns its path; on an error nothing of it
/// is left (the backend would save what it had drawn).
pub(crate) fn png(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<()>,
) -> Result<PathBuf> {
    let path = dir.join(name);
    let drawn = (|| -> Result<()> {
        let root = BitMapBackend::new(&path, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
        Ok(())
    })();
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&path);
        return Err(e).with_context(|| name.to_string());
    }
    Ok(path)
}

/// Writes `trajectories.png`, `funnels.png`, `phi_l.png` and `inputs.png` into `dir`.
pub fn write_plots(dir: &Path, title: &str, points: &[PlotPoint]) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    let mut written = Vec::new();

    written.push(png(dir, "trajectories.png", (900, 700), |root| {
        let mut panel = Panel::new(&format!("{title}: trajectories"), "x (m)", "y (m)");
        panel.equal_aspect = true;
        let n = points.len().max(1);
        for i in (0..n).step_by((n / 12).max(1)) {
            if let Some(p) = points.get(i) {
                panel.series.push(figure::Series::new("", Style::Segment, vec![(p.x_f, p.y_f), (p.x_l, p.y_l)]));
            }
        }
        panel.series.push(figure::Series::new("leader", Style::Line, points.iter().map(|p| (p.x_l, p.y_l)).collect()));
        panel.series.push(figure::Series::new(
            "follower",
            Style::Line,
            points.iter().map(|p| (p.x_f, p.y_f)).collect(),
        ));
        if points.iter().any(|p| p.reference.is_some()) {
            let r = points.iter().filter_map(|p| p.reference).collect();
            panel.series.push(figure::Series::new("reference (rear point)", Style::Reference, r));
        }
        figure::draw_panel(root, &panel)?;
        Ok(())
    })?);

    written.push(png(dir, "funnels.png", (1200, 800), |root| {
        let cells = root.split_evenly((2, 2));
        // Right column: the tail of the run, where the funnels are narrow.
        let tail_from = points.len() / 5;
        let tail = points.get(tail_from..).unwrap_or(points);
        for (i, (pts, label)) in [(points, "whole run"), (tail, "after 20% of the run")].into_iter().enumerate() {
            time_panel(
                &cells[i],
                &format!("force error, {label}"),
                "N",
                pts,
                vec![
                    ("F − F_d", Style::Line, Box::new(|p: &PlotPoint| p.e_f)),
                    ("ρ_f", Style::Bound, Box::new(|p: &PlotPoint| p.rho_f)),
                    ("", Style::Reference, Box::new(|_: &PlotPoint| 0.0)),
                ],
            )?;
            time_panel(
                &cells[2 + i],
                &format!("torque, {label}"),
                "N·m",
                pts,
                vec![
                    ("T", Style::Line, Box::new(|p: &PlotPoint| p.torque)),
                    ("±ρ_τ", Style::Bound, Box::new(|p: &PlotPoint| p.rho_tau)),
                    ("", Style::Bound, Box::new(|p: &PlotPoint| -p.rho_tau)),
                ],
            )?;
        }
        Ok(())
    })?);

    written.push(png(dir, "phi_l.png", (900, 500), |root| {
        let half_pi = std::f64::consts::FRAC_PI_2;
        time_panel(
            root,
            &format!("{title}: leader free-joint angle φ_l"),
            "rad",
            points,
            vec![
                ("φ_l", Style::Line, Box::new(|p: &PlotPoint| p.phi_l)),
                ("±π/2", Style::Bound, Box::new(move |_: &PlotPoint| half_pi)),
                ("", Style::Bound, Box::new(move |_: &PlotPoint| -half_pi)),
            ],
        )
    })?);

    written.push(png(dir, "inputs.png", (900, 700), |root| {
        let (top, bottom) = root.split_vertically(350);
        time_panel(
            &top,
            "forward speeds",
            "m/s",
            points,
            vec![
                ("u_l", Style::Line, Box::new(|p: &PlotPoint| p.u_l)),
                ("u_f", Style::Line, Box::new(|p: &PlotPoint| p.u_f)),
            ],
        )?;
        time_panel(
            &bottom,
            "turn rates",
            "rad/s",
            points,
            vec![
                ("r_l", Style::Line, Box::new(|p: &PlotPoint| p.r_l)),
                ("r_f", Style::Line, Box::new(|p: &PlotPoint| p.r_f)),
            ],
        )?;
        Ok(())
    })?);
    Ok(written)
}
