//! PNG plots of a run: trajectories, force/torque errors against their funnels, φ_l, inputs.

mod manip;

pub use manip::*;

use anyhow::{Context, Result};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub use crate::output::canvas::{axis, ensure_font, AXIS_LIMIT, FONT};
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
