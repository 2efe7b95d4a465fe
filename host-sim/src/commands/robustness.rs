//! `tacit robustness`: how much of each fault a scenario survives.
//!
//! Along each axis it sweeps a fault's intensity over a fixed grid (the other faults clean), runs every
//! point in parallel with a fixed seed, and reports for each claim the largest intensity at which it
//! still holds (with every smaller intensity holding too):
//! - **noise**: white noise on the force sensors (Scenario A: σ N on the follower's force and σ/2 N·m
//!   on its torque, the ratio of a typical six-axis sensor's; B1: σ N on both wrists);
//! - **latency**: both robots' sensor frames delayed by N ticks;
//! - **drops**: each sensor frame of both robots lost with probability p (single-frame drops);
//! - **corruption**: each byte of both robots' sensor frames bit-flipped with probability p, over `bytes`;
//! - **noise with latency**: the noise axis again, with both robots' frames 2 (then 5) ticks late: the
//!   faults a robot has at once.
//!
//! The file's own `[faults]` are replaced by each point's; its `[plant]` (a motor lag, say) stays.

use crate::dispatch::AnyScenario;
use crate::link::faults::{Faults, RobotFaults, SensorFault};
use crate::LinkKind;
use anyhow::Result;
use plotters::prelude::Color;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A swept fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Axis {
    Noise,
    Latency,
    Drops,
    Corruption,
    /// Noise, with both robots' sensor frames this many ticks late.
    NoiseAtLatency(u32),
}

impl Axis {
    pub const ALL: [Axis; 6] =
        [Axis::Noise, Axis::Latency, Axis::Drops, Axis::Corruption, Axis::NoiseAtLatency(2), Axis::NoiseAtLatency(5)];

    pub fn name(self) -> String {
        match self {
            Axis::Noise => "noise σ".into(),
            Axis::Latency => "latency (ticks)".into(),
            Axis::Drops => "drop probability".into(),
            Axis::Corruption => "corruption (per byte)".into(),
            Axis::NoiseAtLatency(n) => format!("noise σ, {n} ticks late"),
        }
    }

    /// Its place in [`Axis::ALL`], for sorting.
    pub fn index(self) -> usize {
        Axis::ALL.iter().position(|&a| a == self).unwrap_or(Axis::ALL.len())
    }

    /// The grid, clean first.
    pub fn grid(self) -> &'static [f64] {
        match self {
            Axis::Noise | Axis::NoiseAtLatency(_) => &[0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0],
            Axis::Latency => &[0.0, 1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 20.0],
            Axis::Drops => &[0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9],
            Axis::Corruption => &[0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1],
        }
    }
}

/// Sensor channels with their noise scales: channel (name, σ multiplier).
type Channels<'a> = &'a [(&'a str, f64)];

/// The noise of σ (in the first channel's units) on each of `channels`, each with its scale:
/// Scenario A's torque channel gets σ/2.
fn noise(channels: Channels, sigma: f64) -> Vec<SensorFault> {
    channels.iter().map(|&(c, scale)| SensorFault { noise_sigma: sigma * scale, ..SensorFault::on(c) }).collect()
}

/// Scenario A's faults at one point of the noise-with-latency axis: white noise of σ N on the
/// follower's force and σ/2 N·m on its torque, both robots' sensor frames `latency` ticks late.
pub fn scenario_a_faults(sigma: f64, latency: u32, seed: u64) -> Faults {
    faults(Axis::NoiseAtLatency(latency), sigma, seed, crate::mobile::ROBUST_CHANNELS)
}

/// Both robots' faults for one grid point; `channels` are (leader, follower) force channels with
/// their noise scales.
fn faults(axis: Axis, v: f64, seed: u64, channels: (Channels, Channels)) -> Faults {
    let robot = |chans: Channels| {
        let mut f = RobotFaults::default();
        match axis {
            Axis::Noise => f.sensor = noise(chans, v),
            Axis::Latency => f.latency_ticks = v as u32,
            Axis::Drops => f.drop_probability = v,
            Axis::Corruption => f.bit_flip_per_byte = v,
            Axis::NoiseAtLatency(n) => {
                f.sensor = noise(chans, v);
                f.latency_ticks = n;
            }
        }
        f
    };
    Faults { seed, leader: robot(channels.0), follower: robot(channels.1) }
}

/// One grid point's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub axis: Axis,
    pub value: f64,
    /// (claim, holds) in the family's order.
    pub claims: Vec<(String, bool)>,
    /// The run stopped with an error (e.g. a link that could not be built); the claims then fail.
    pub error: Option<String>,
}

/// A scenario the study can sweep: a file of a family that names the claims a robustness study
/// follows (Scenario A and B1; see [`crate::family::Family::robust_claims`]).
#[derive(Clone, Debug)]
pub struct Subject(AnyScenario);

impl Subject {
    /// Loads a file of any family (read once, its kind checked first); a family without
    /// robustness claims is refused with a sentence.
    pub fn load(path: &Path) -> Result<Subject> {
        Subject::load_with(path, &[])
    }

    /// [`Subject::load`] with `overrides` applied to the file's TOML first.
    pub fn load_with(path: &Path, overrides: &[crate::overrides::Override]) -> Result<Subject> {
        let (_, any) = crate::dispatch::load_with(path, overrides)?;
        if any.robust_claims().is_empty() {
            return Err(crate::exit::BadInput(format!(
                "{}: `tacit robustness` sweeps Scenario A and B1 files; this one is a {} file",
                path.display(),
                any.kind().describe()
            ))
            .into());
        }
        Ok(Subject(any))
    }

    pub fn name(&self) -> &str {
        self.0.facts().name
    }

    /// The claims this family reports, in order.
    pub fn claim_names(&self) -> Vec<&'static str> {
        self.0.robust_claims()
    }

    /// Runs one grid point.
    pub fn run(&self, axis: Axis, v: f64, seed: u64) -> Point {
        let link = if axis == Axis::Corruption { LinkKind::Bytes } else { LinkKind::InProc };
        let result = self.0.robust_point(faults(axis, v, seed, self.0.robust_channels()), link);
        let names = self.claim_names();
        match result {
            Ok(holds) => {
                Point { axis, value: v, claims: names.iter().map(|n| n.to_string()).zip(holds).collect(), error: None }
            }
            Err(e) => Point {
                axis,
                value: v,
                claims: names.iter().map(|n| (n.to_string(), false)).collect(),
                error: Some(format!("{e:#}")),
            },
        }
    }
}

/// Runs the whole study in parallel; `tick` is called after each point.
pub fn study(subject: &Subject, seed: u64, tick: impl Fn() + Sync) -> Vec<Point> {
    let jobs: Vec<(Axis, f64)> = Axis::ALL.iter().flat_map(|&a| a.grid().iter().map(move |&v| (a, v))).collect();
    let mut points: Vec<Point> = jobs
        .par_iter()
        .map(|&(a, v)| {
            let p = subject.run(a, v, seed);
            tick();
            p
        })
        .collect();
    points.sort_by(|x, y| {
        (x.axis.index(), x.value).partial_cmp(&(y.axis.index(), y.value)).unwrap_or(std::cmp::Ordering::Equal)
    });
    points
}

/// One claim's limit on one axis: the largest grid value up to which it holds at every point (None
/// if it fails even clean), and whether it held over the whole grid.
pub type Limit = (Option<f64>, bool);

/// Per axis, each claim's [`Limit`].
pub fn limits(points: &[Point], claims: &[&str]) -> Vec<(Axis, Vec<Limit>)> {
    Axis::ALL
        .iter()
        .map(|&axis| {
            let row: Vec<&Point> = points.iter().filter(|p| p.axis == axis).collect();
            let per_claim = (0..claims.len())
                .map(|k| {
                    let mut last = None;
                    for p in &row {
                        if p.claims.get(k).is_some_and(|c| c.1) {
                            last = Some(p.value);
                        } else {
                            return (last, false);
                        }
                    }
                    (last, true)
                })
                .collect();
            (axis, per_claim)
        })
        .collect()
}

fn show(axis: Axis, v: f64) -> String {
    match axis {
        Axis::Latency => format!("{v:.0}"),
        Axis::Corruption if v > 0.0 => format!("{v:.0e}"),
        _ => format!("{v}"),
    }
}

/// The markdown table: the largest intensity at which each claim still holds. "fails with no fault":
/// the claim fails at the axis's clean point (for the noise-with-latency axes, latency alone breaks it).
pub fn table(subject: &Subject, points: &[Point]) -> String {
    let claims = subject.claim_names();
    let mut md = format!("| {} | ", subject.name());
    md += &claims.join(" | ");
    md += " |\n|---|";
    md += &"---:|".repeat(claims.len());
    md += "\n";
    for (axis, per) in limits(points, &claims) {
        md += &format!("| {} |", axis.name());
        for (last, all) in per {
            let cell = match (last, all) {
                (_, true) => format!("≥ {} (whole grid)", show(axis, *axis.grid().last().unwrap_or(&0.0))),
                (Some(v), false) => show(axis, v),
                (None, false) => "fails with no fault".to_string(),
            };
            md += &format!(" {cell} |");
        }
        md += "\n";
    }
    md
}

/// Writes `robustness.csv`, `robustness.md` and `robustness.png` into `dir`.
pub fn write(dir: &Path, subject: &Subject, points: &[Point]) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let claims = subject.claim_names();
    let csv_path = dir.join("robustness.csv");
    let mut w = csv::Writer::from_path(&csv_path)?;
    let mut header = vec!["axis".to_string(), "value".to_string()];
    header.extend(claims.iter().map(|c| c.to_string()));
    header.push("error".into());
    w.write_record(&header)?;
    for p in points {
        let mut row = vec![p.axis.name(), p.value.to_string()];
        row.extend(p.claims.iter().map(|c| c.1.to_string()));
        row.push(p.error.clone().unwrap_or_default());
        w.write_record(&row)?;
    }
    w.flush()?;
    let md_path = dir.join("robustness.md");
    std::fs::write(&md_path, table(subject, points))?;
    let png = write_figure(dir, subject.name(), &claims, points)?;
    Ok(vec![csv_path, md_path, png])
}

/// `robustness.png`: per swept fault, which claims hold (blue, "holds") or fail (vermilion, "fails")
/// at each intensity.
pub fn write_figure(dir: &Path, title: &str, claims: &[&str], points: &[Point]) -> Result<PathBuf> {
    crate::output::plot::ensure_font()?;
    crate::output::plot::png(dir, "robustness.png", (1200, 1050), |root| {
        let root =
            root.titled(&format!("{title}: which claims hold under each fault"), (crate::output::plot::FONT, 22))?;
        for (area, axis) in root.split_evenly((3, 2)).iter().zip(Axis::ALL) {
            let row: Vec<&Point> = points.iter().filter(|p| p.axis == axis).collect();
            let n = row.len().max(1);
            let mut chart = plotters::prelude::ChartBuilder::on(area)
                .caption(axis.name(), (crate::output::plot::FONT, 17))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(140)
                .build_cartesian_2d(0f64..n as f64, 0f64..claims.len() as f64)?;
            let labels: Vec<String> = row.iter().map(|p| format!("{}", p.value)).collect();
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(n * 2 + 1)
                .x_label_formatter(&|x| {
                    let i = (*x - 0.5).round();
                    if (x - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
                        labels.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_labels(claims.len() * 2 + 1)
                .y_label_formatter(&|y| {
                    let i = (*y - 0.5).round();
                    if (y - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
                        claims.get(i as usize).map(|c| c.to_string()).unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .label_style((crate::output::plot::FONT, 12))
                .draw()?;
            for (i, p) in row.iter().enumerate() {
                for (k, (_, ok)) in p.claims.iter().enumerate() {
                    // Colour-blind safe (Okabe–Ito blue and vermilion), and a word as the second cue.
                    let (color, word) = if *ok {
                        (plotters::prelude::RGBColor(0, 114, 178), "holds")
                    } else {
                        (plotters::prelude::RGBColor(213, 94, 0), "fails")
                    };
                    chart.draw_series(std::iter::once(plotters::prelude::Rectangle::new(
                        [(i as f64 + 0.04, k as f64 + 0.06), (i as f64 + 0.96, k as f64 + 0.94)],
                        color.filled(),
                    )))?;
                    let style = plotters::prelude::TextStyle::from((crate::output::plot::FONT, 11))
                        .color(&plotters::prelude::WHITE)
                        .pos(plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        ));
                    chart.draw_series(std::iter::once(plotters::prelude::Text::new(
                        word,
                        (i as f64 + 0.5, k as f64 + 0.5),
                        style,
                    )))?;
                }
            }
        }
        Ok(())
    })
}
