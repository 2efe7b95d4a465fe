//! The formation drawn to scale at chosen instants: the unicycles and the bar (Scenario A), the arms and the object (B2, B3).

use super::*;

/// A unicycle drawn to scale: an isosceles triangle `len` long pointing along θ.
fn robot(x: f64, y: f64, th: f64, len: f64, color: usize) -> Shape {
    let (s, c) = th.sin_cos();
    let pt = |a: f64, b: f64| (x + a * c - b * s, y + a * s + b * c);
    Shape { points: vec![pt(0.6 * len, 0.0), pt(-0.4 * len, 0.3 * len), pt(-0.4 * len, -0.3 * len)], color }
}

/// `n` sample indices spread evenly over how far the scene has moved, `motion[i]` being the motion up
/// to sample i (non-decreasing): evenly spaced instants repeat a formation that stands still, these
/// do not. The first is the start, the last where the motion ended; all are distinct (when `motion`
/// has `n` samples). Without any motion they are evenly spaced in time.
pub fn instants_by_motion(motion: &[f64], n: usize) -> Vec<usize> {
    let len = motion.len();
    if len == 0 || n == 0 {
        return Vec::new();
    }
    let total = motion[len - 1];
    let mut out: Vec<usize> = (0..n)
        .map(|k| {
            let u = if n == 1 { 1.0 } else { k as f64 / (n - 1) as f64 };
            if total > 0.0 {
                motion.partition_point(|&m| m < u * total).min(len - 1)
            } else {
                (u * (len - 1) as f64).round() as usize
            }
        })
        .collect();
    // Distinct and increasing: a jump in the motion (or too few samples) can give one index twice.
    for k in 1..out.len() {
        out[k] = out[k].max(out[k - 1] + 1);
    }
    for k in (0..out.len()).rev() {
        let cap = len.saturating_sub(out.len() - k);
        out[k] = out[k].min(cap);
        if k + 1 < out.len() {
            out[k] = out[k].min(out[k + 1].saturating_sub(1));
        }
    }
    out.dedup();
    out
}

/// The running sum of `step(previous, current)` over `items`, from 0.
fn cumulative<T>(items: &[T], step: impl Fn(&T, &T) -> f64) -> Vec<f64> {
    let mut sum = 0.0;
    let mut out = Vec::with_capacity(items.len());
    out.push(0.0);
    for w in items.windows(2) {
        let d = step(&w[0], &w[1]);
        sum += if d.is_finite() { d } else { 0.0 };
        out.push(sum);
    }
    out.truncate(items.len());
    out
}

/// How far a Scenario A formation moved up to each record: both robots' distances travelled plus
/// their headings' turns (in radians, one per metre: about a bar's length).
pub fn formation_motion(rs: &[Record]) -> Vec<f64> {
    cumulative(rs, |a, b| {
        let (p, q) = (&a.state, &b.state);
        (q.x_l - p.x_l).hypot(q.y_l - p.y_l)
            + (q.x_f - p.x_f).hypot(q.y_f - p.y_f)
            + (q.theta_l - p.theta_l).abs()
            + (q.theta_f - p.theta_f).abs()
    })
}

/// How far a B2/B3 scene moved up to each frame: the object's path plus the mean travel of the arms'
/// joint origins.
pub fn arm_motion(fs: &[ArmFrame]) -> Vec<f64> {
    cumulative(fs, |a, b| {
        let obj = (b.object[0] - a.object[0]).hypot(b.object[1] - a.object[1]);
        let (mut sum, mut n) = (0.0, 0usize);
        for (pa, pb) in a.arms.iter().zip(&b.arms) {
            for (p, q) in pa.iter().zip(pb) {
                sum += (q.0 - p.0).hypot(q.1 - p.1);
                n += 1;
            }
        }
        obj + sum / n.max(1) as f64
    })
}

/// The width of one still frame: two to a row of the report's page, drawn at the size shown.
pub const FRAME_WIDTH: u32 = 540;

/// Room above the drawing for a legend of `entries` lines (the legend sits in the upper right, where
/// the formation often starts): about 20 pixels a line of a frame about 250 pixels tall.
fn legend_room(lo: f64, hi: f64, entries: usize) -> f64 {
    (hi - lo) * 0.09 * entries as f64
}

/// A still frame's size for equal scales on these axes: [`FRAME_WIDTH`] wide, as tall as the
/// axes' shape asks (within 300–620 pixels), so that the drawing fills it.
pub fn frame_size(x: (f64, f64), y: (f64, f64)) -> (u32, u32) {
    let aspect = (y.1 - y.0) / (x.1 - x.0).max(1e-9);
    let h = (aspect * (FRAME_WIDTH - 90) as f64 + 90.0).clamp(300.0, 620.0);
    (FRAME_WIDTH, h.round() as u32)
}

/// The formation at `frames` instants (still frames, chosen by [`instants_by_motion`]), each with
/// the paths so far, on common axes.
pub fn mobile_frames(run: &MobileRun, frames: usize) -> Vec<Figure> {
    let rs = &run.records;
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    for r in rs {
        for (x, y) in [(r.state.x_l, r.state.y_l), (r.state.x_f, r.state.y_f)] {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    let pad = 0.5;
    instants_by_motion(&formation_motion(rs), frames)
        .into_iter()
        .enumerate()
        .map(|(k, i)| {
            let now = &rs[i];
            let so_far = &rs[..=i];
            let mut p = Panel::new(&format!("t = {:.1} s", now.t), "x (m)", "y (m)")
                .with(Series::new("leader", Style::Line, so_far.iter().map(|r| (r.state.x_l, r.state.y_l)).collect()))
                .with(Series::new("follower", Style::Line, so_far.iter().map(|r| (r.state.x_f, r.state.y_f)).collect()))
                .with(Series::new(
                    "bar",
                    Style::Reference,
                    vec![(now.state.x_f, now.state.y_f), (now.state.x_l, now.state.y_l)],
                ));
            p.shapes.push(robot(now.state.x_l, now.state.y_l, now.state.theta_l, 0.35, 0));
            p.shapes.push(robot(now.state.x_f, now.state.y_f, now.state.theta_f, 0.35, 1));
            p.x_range = Some((lo.0 - pad, hi.0 + pad));
            p.y_range = Some((lo.1 - pad, hi.1 + pad + legend_room(lo.1 - pad, hi.1 + pad, 3)));
            p.equal_aspect = true;
            let mut f = Figure::new(
                &format!("frame-{}-{k}", run.sc.name),
                None,
                &format!("{} at t = {:.1} s", run.sc.name, now.t),
                vec![p],
            );
            f.size = frame_size(f.panels[0].x_range.unwrap_or((0.0, 1.0)), f.panels[0].y_range.unwrap_or((0.0, 1.0)));
            f
        })
        .collect()
}

fn circle(c: [f64; 3], color: usize) -> Shape {
    Shape {
        points: (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                (c[0] + c[2] * a.cos(), c[1] + c[2] * a.sin())
            })
            .collect(),
        color,
    }
}

/// The object and both arms from above at `frames` instants, with the object's path so far.
pub fn arm_frames(run: &ArmRun, frames: usize) -> Vec<Figure> {
    let fs = &run.frames;
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    for f in fs {
        for &(x, y) in f.arms.iter().flatten() {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    for o in &run.obstacles {
        lo = (lo.0.min(o[0] - o[2]), lo.1.min(o[1] - o[2]));
        hi = (hi.0.max(o[0] + o[2]), hi.1.max(o[1] + o[2]));
    }
    instants_by_motion(&arm_motion(fs), frames)
        .into_iter()
        .enumerate()
        .map(|(k, i)| {
            let now = &fs[i];
            let mut p = Panel::new(&format!("t = {:.1} s", now.t), "x (m)", "y (m)").with(Series::new(
                "object path",
                Style::Line,
                fs[..=i].iter().map(|f| (f.object[0], f.object[1])).collect(),
            ));
            // Joint frames at one origin (a spatial wrist) are one point: a wide line through two equal
            // points is drawn off the chart.
            let joints = |a: &Vec<(f64, f64)>| {
                let mut a = a.clone();
                a.dedup();
                a
            };
            p.series.push(Series::new("leader arm", Style::Line, joints(&now.arms[0])));
            p.series.push(Series::new("follower arm", Style::Line, joints(&now.arms[1])));
            p.series.push(Series::new(
                "object (grasp to grasp)",
                Style::Bound,
                vec![(now.grasps[0][0], now.grasps[0][1]), (now.grasps[1][0], now.grasps[1][1])],
            ));
            for (r, arm) in now.arms.iter().enumerate() {
                if let Some(&(x, y)) = arm.first() {
                    // The base: a 0.5 m square about the yaw joint, to scale.
                    let h = 0.25;
                    p.shapes.push(Shape {
                        points: vec![(x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h)],
                        color: r + 1,
                    });
                }
            }
            for o in &run.obstacles {
                p.shapes.push(circle(*o, 3));
            }
            p.x_range = Some((lo.0 - 0.5, hi.0 + 0.5));
            p.y_range = Some((lo.1 - 0.5, hi.1 + 0.5 + legend_room(lo.1 - 0.5, hi.1 + 0.5, 4)));
            p.equal_aspect = true;
            let mut f = Figure::new(
                &format!("frame-{}-{k}", run.name),
                None,
                &format!("{} at t = {:.1} s", run.name, now.t),
                vec![p],
            );
            f.size = frame_size(f.panels[0].x_range.unwrap_or((0.0, 1.0)), f.panels[0].y_range.unwrap_or((0.0, 1.0)));
            f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::instants_by_motion;

    #[test]
    fn instants_follow_the_motion_not_the_clock() {
        // Moves over the first 100 samples, then stands still for 900.
        let motion: Vec<f64> = (0..1000).map(|i| (i.min(100)) as f64).collect();
        let at = instants_by_motion(&motion, 6);
        assert_eq!(at, vec![0, 20, 40, 60, 80, 100]);
        // Evenly in time, five of six would show the formation at rest.
        let still: Vec<f64> = vec![0.0; 10];
        assert_eq!(instants_by_motion(&still, 4), vec![0, 3, 6, 9]);
        // One jump: the indices stay distinct and in order.
        let jump = [0.0, 0.0, 10.0, 10.0, 10.0];
        let at = instants_by_motion(&jump, 4);
        assert!(at.windows(2).all(|w| w[0] < w[1]) && at.len() == 4, "{at:?}");
        assert_eq!(instants_by_motion(&jump, 9).len(), 5, "no more instants than samples");
        assert!(instants_by_motion(&[], 3).is_empty());
    }
}
