//! The run in motion: `animation.html`, a self-contained player (scrub, play, pause, speed), and
//! `animation.gif`, the same for a README or a guide page.
//!
//! A run becomes a [`Scene`]: a few fixed facts (names, colours, the drawing's bounds, the funnel
//! plots) and at most [`MAX_FRAMES`] [`Frame`]s, evenly spaced in ticks, plus the last. The player
//! interpolates between frames; it is accurate to the motion within one frame interval.

mod gif;

use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The frames kept of a run, at most (plus its last tick).
pub const MAX_FRAMES: u64 = 2000;
/// The player's file name in a run's output folder.
pub const HTML: &str = "animation.html";
/// The GIF's file name in a run's output folder.
pub const GIF: &str = "animation.gif";

const PLAYER: &str = include_str!("player.html");

/// How the robots are drawn.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub enum Body {
    /// A unicycle: an isosceles triangle this long, pointing along θ.
    Triangle(f64),
    /// A mobile base: a square of this side, turned by θ.
    Square(f64),
}

/// A funnel plot of the player: a signal against its bound over time.
#[derive(Clone, Debug, Serialize)]
pub struct FunnelPlot {
    pub title: String,
    /// The title of the GIF's plot, of |value| and ρ on a log scale.
    pub log_title: String,
    /// The funnel is (0, ρ) (a force error) when true, (−ρ, ρ) otherwise.
    pub one_sided: bool,
}

/// A named, coloured element (robot, line, trail).
#[derive(Clone, Debug, Serialize)]
pub struct Item {
    pub name: String,
    /// CSS colour.
    pub color: String,
}

impl Item {
    pub fn new(name: &str, color: &str) -> Self {
        Item { name: name.into(), color: color.into() }
    }
}

/// One instant of the scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub t: f64,
    /// (x, y, θ) of each robot.
    pub poses: Vec<[f64; 3]>,
    /// Each line's points (the bar; an arm's joints; the object).
    pub lines: Vec<Vec<[f64; 2]>>,
    /// Each trail's point now (its path is the points up to this frame).
    pub trails: Vec<[f64; 2]>,
    /// (value, ρ) of each funnel plot.
    pub signals: Vec<[f64; 2]>,
}

/// Everything the player and the GIF draw.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub description: String,
    pub body: Body,
    pub robots: Vec<Item>,
    pub lines: Vec<Item>,
    pub trails: Vec<Item>,
    pub plots: Vec<FunnelPlot>,
    /// (x, y, r) of circular obstacles.
    pub obstacles: Vec<[f64; 3]>,
    pub frames: Vec<Frame>,
    /// Simulated seconds between frames.
    pub frame_dt_s: f64,
}

pub const LEADER: &str = "#1f77b4";
pub const FOLLOWER: &str = "#d62728";

/// Keeps every n-th of a run's ticks, and the last, as frames.
#[derive(Debug)]
pub struct Recorder {
    every: u64,
    steps: u64,
    pub frames: Vec<Frame>,
}

impl Recorder {
    /// A recorder for a run of `steps` ticks: at most [`MAX_FRAMES`] + 1 frames.
    pub fn new(steps: u64) -> Self {
        Recorder { every: steps.div_ceil(MAX_FRAMES).max(1), steps, frames: Vec::new() }
    }

    /// Whether `tick` is one to keep.
    pub fn wants(&self, tick: u64) -> bool {
        tick % self.every == 0 || tick + 1 == self.steps
    }

    /// Keeps the frame `make` builds, if `tick` is one to keep.
    pub fn offer(&mut self, tick: u64, make: impl FnOnce() -> Frame) {
        if self.wants(tick) {
            self.frames.push(make());
        }
    }

    /// The seconds between kept frames at `rate_hz`.
    pub fn frame_dt_s(&self, rate_hz: f64) -> f64 {
        self.every as f64 / rate_hz
    }
}

/// A B2/B3 sample as a frame: both bases (squares at the yaw joint, turned with it), both arms'
/// joint origins, the object between the grasps, its path, and the estimator's error in x and y
/// against ±ρ (on the scale of κ(p_o − p_df), where the funnel is).
pub fn arm_frame(t: f64, arms: [&[[f64; 3]]; 2], grasps: [[f64; 2]; 2], object: [f64; 2], xi: [[f64; 2]; 2]) -> Frame {
    let poses = arms.map(|a| a.first().copied().unwrap_or([f64::NAN; 3])).to_vec();
    // Joint frames at one origin (a spatial wrist) are one point of the drawing.
    let mut lines: Vec<Vec<[f64; 2]>> = arms
        .iter()
        .map(|a| {
            let mut pts: Vec<[f64; 2]> = a.iter().map(|p| [p[0], p[1]]).collect();
            pts.dedup();
            pts
        })
        .collect();
    lines.push(vec![grasps[0], grasps[1]]);
    Frame { t, poses, lines, trails: vec![object], signals: xi.to_vec() }
}

/// The B2/B3 scene of `frames` (from [`arm_frame`]).
pub fn arm_scene(
    name: &str,
    description: &str,
    obstacles: Vec<[f64; 3]>,
    frames: Vec<Frame>,
    frame_dt_s: f64,
) -> Scene {
    Scene {
        name: name.into(),
        description: description.into(),
        body: Body::Square(0.5),
        robots: vec![Item::new("leader's base", LEADER), Item::new("follower's base", FOLLOWER)],
        lines: vec![
            Item::new("leader arm", LEADER),
            Item::new("follower arm", FOLLOWER),
            Item::new("object", "#222222"),
        ],
        trails: vec![Item::new("object's path", "#2ca02c")],
        plots: vec![
            FunnelPlot {
                title: "κ(p_o − p_df), x (m) in ±ρ".into(),
                log_title: "|κ(p_o − p_df)|, x, under ρ (m, log)".into(),
                one_sided: false,
            },
            FunnelPlot {
                title: "κ(p_o − p_df), y (m) in ±ρ".into(),
                log_title: "|κ(p_o − p_df)|, y, under ρ (m, log)".into(),
                one_sided: false,
            },
        ],
        obstacles,
        frames,
        frame_dt_s,
    }
}

impl Scene {
    /// The least and greatest x and y drawn (robots, lines, trails, obstacles), padded by a body.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        let mut add = |x: f64, y: f64, r: f64| {
            if x.is_finite() && y.is_finite() {
                b = [b[0].min(x - r), b[1].max(x + r), b[2].min(y - r), b[3].max(y + r)];
            }
        };
        for f in &self.frames {
            f.poses.iter().for_each(|p| add(p[0], p[1], 0.0));
            f.lines.iter().flatten().for_each(|p| add(p[0], p[1], 0.0));
            f.trails.iter().for_each(|p| add(p[0], p[1], 0.0));
        }
        self.obstacles.iter().for_each(|o| add(o[0], o[1], o[2]));
        if !b[0].is_finite() {
            return [-1.0, 1.0, -1.0, 1.0];
        }
        let pad = match self.body {
            Body::Triangle(l) | Body::Square(l) => l,
        };
        [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad]
    }

    /// The scene as the player's JSON: the fixed facts, then one array per quantity with a row per
    /// frame (values rounded to 10⁻⁵; a value that is not finite is null).
    pub fn json(&self) -> serde_json::Value {
        let r =
            |v: f64| if v.is_finite() { serde_json::json!((v * 1e5).round() / 1e5) } else { serde_json::Value::Null };
        let rows = |f: &dyn Fn(&Frame) -> Vec<f64>| -> Vec<Vec<serde_json::Value>> {
            self.frames.iter().map(|fr| f(fr).into_iter().map(r).collect()).collect()
        };
        serde_json::json!({
            "name": self.name,
            "description": self.description,
            "body": self.body,
            "robots": self.robots,
            "lines": self.lines,
            "trails": self.trails,
            "plots": self.plots,
            "obstacles": self.obstacles,
            "bounds": self.bounds(),
            "frame_dt_s": self.frame_dt_s,
            "t": self.frames.iter().map(|f| r(f.t)).collect::<Vec<_>>(),
            "poses": rows(&|f| f.poses.iter().flatten().copied().collect()),
            "lines_xy": self.frames.iter().map(|f| f.lines.iter().map(|l| l.iter().flatten().copied().map(r).collect::<Vec<_>>()).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "trails_xy": rows(&|f| f.trails.iter().flatten().copied().collect()),
            "signals": rows(&|f| f.signals.iter().flatten().copied().collect()),
        })
    }

    /// The self-contained player: [`PLAYER`] with the scene's JSON inline.
    pub fn html(&self) -> String {
        // "</" inside a <script> element would end it; "<\/" is the same JSON string.
        let data = self.json().to_string().replace("</", "<\\/");
        let title = self.name.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
        PLAYER.replace("{{TITLE}}", &title).replace("{{DATA}}", &data)
    }
}

/// Writes `dir/animation.html` and `dir/animation.gif`; returns their paths.
pub fn write(scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>> {
    write_as(scene, dir, "animation")
}

/// Writes `dir/<stem>.html` and `dir/<stem>.gif`; returns their paths. A GIF that cannot be drawn
/// (no font for its labels) is a warning on stderr, as the figures are: the player needs no font.
pub fn write_as(scene: &Scene, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let html = dir.join(format!("{stem}.html"));
    std::fs::write(&html, scene.html()).with_context(|| format!("cannot write {}", html.display()))?;
    let gif = dir.join(format!("{stem}.gif"));
    match gif::write(scene, &gif).with_context(|| format!("cannot write {}", gif.display())) {
        Ok(()) => Ok(vec![html, gif]),
        Err(e) => {
            eprintln!("warning: {e:#}");
            let _ = std::fs::remove_file(&gif);
            Ok(vec![html])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(n: u64) -> Scene {
        let mut rec = Recorder::new(n);
        for k in 0..n {
            rec.offer(k, || Frame {
                t: k as f64 * 0.01,
                poses: vec![[k as f64, 0.0, 0.0], [k as f64 - 1.0, 0.0, 0.0]],
                lines: vec![vec![[k as f64 - 1.0, 0.0], [k as f64, 0.0]]],
                trails: vec![[k as f64, 0.0], [k as f64 - 1.0, 0.0]],
                signals: vec![[0.5, 1.0], [f64::NAN, 1.0]],
            });
        }
        let dt = rec.frame_dt_s(100.0);
        Scene {
            name: "t</script>".into(),
            description: String::new(),
            body: Body::Triangle(0.35),
            robots: vec![Item::new("a", LEADER), Item::new("b", FOLLOWER)],
            lines: vec![Item::new("bar", "#000")],
            trails: vec![Item::new("a", LEADER), Item::new("b", FOLLOWER)],
            plots: vec![FunnelPlot { title: "e".into(), log_title: "e".into(), one_sided: true }],
            obstacles: Vec::new(),
            frames: rec.frames,
            frame_dt_s: dt,
        }
    }

    #[test]
    fn frames_are_bounded_and_keep_the_ends() {
        let s = scene(10_007);
        assert!(s.frames.len() as u64 <= MAX_FRAMES + 1, "{}", s.frames.len());
        assert_eq!(s.frames[0].t, 0.0);
        assert_eq!(s.frames.last().map(|f| f.t), Some(100.06));
        // Every interval but the last is the recorder's.
        let dt = s.frame_dt_s;
        for w in s.frames.windows(2) {
            assert!(w[1].t - w[0].t <= dt + 1e-9, "{} -> {}", w[0].t, w[1].t);
        }
        assert_eq!(scene(5).frames.len(), 5);
    }

    #[test]
    fn the_player_embeds_its_data_safely() {
        let s = scene(50);
        let html = s.html();
        assert!(!html.contains("{{DATA}}") && !html.contains("{{TITLE}}"));
        // The name's "</script>" cannot end the data element early.
        assert_eq!(html.matches("</script>").count(), PLAYER.matches("</script>").count());
        let start = html.find("id=\"data\">").unwrap() + "id=\"data\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        let v: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
        assert_eq!(v["name"], "t</script>");
        assert_eq!(v["t"].as_array().unwrap().len(), 50);
        assert_eq!(v["poses"][3][0], 3.0);
        assert!(v["signals"][0][2].is_null(), "NaN is null");
        // No resource from outside the file.
        for bad in ["src=\"http", "href=\"http", "<link", "@import", "fetch("] {
            assert!(!html.contains(bad), "{bad}");
        }
    }

    #[test]
    fn bounds_cover_every_robot() {
        let b = scene(100).bounds();
        assert!(b[0] <= -1.0 && b[1] >= 99.0 && b[2] < 0.0 && b[3] > 0.0, "{b:?}");
    }
}
