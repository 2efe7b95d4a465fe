//! The formation drawn to scale at chosen instants: the unicycles and the bar (Scenario A), the arms and the object (B2, B3).

use super::*;

/// A unicycle drawn to scale: an isosceles triangle `len` long pointing along θ.
fn robot(x: f64, y: f64, th: f64, len: f64, color: usize) -> Shape {
    let (s, c) = th.sin_cos();
    let pt = |a: f64, b: f64| (x + a * c - b * s, y + a * s + b * c);
    Shape { points: vec![pt(0.6 * len, 0.0), pt(-0.4 * len, 0.3 * len), pt(-0.4 * len, -0.3 * len)], color }
}

/// The formation at `frames` instants (still frames), each with the paths so far, on common axes.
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
    let n = rs.len();
    (0..frames)
        .map(|k| {
            let i = if frames <= 1 { n - 1 } else { k * (n - 1) / (frames - 1) };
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
            p.y_range = Some((lo.1 - pad, hi.1 + pad));
            p.equal_aspect = true;
            let mut f = Figure::new(
                &format!("frame-{}-{k}", run.sc.name),
                None,
                &format!("{} at t = {:.1} s", run.sc.name, now.t),
                vec![p],
            );
            f.size = (560, 420);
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
    let n = fs.len();
    (0..frames)
        .filter(|_| n > 0)
        .map(|k| {
            let i = if frames <= 1 { n - 1 } else { k * (n - 1) / (frames - 1) };
            let now = &fs[i];
            let mut p = Panel::new(&format!("t = {:.1} s", now.t), "x (m)", "y (m)").with(Series::new(
                "object path",
                Style::Line,
                fs[..=i].iter().map(|f| (f.object[0], f.object[1])).collect(),
            ));
            p.series.push(Series::new("leader arm", Style::Line, now.arms[0].clone()));
            p.series.push(Series::new("follower arm", Style::Line, now.arms[1].clone()));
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
            p.y_range = Some((lo.1 - 0.5, hi.1 + 0.5));
            p.equal_aspect = true;
            let mut f = Figure::new(
                &format!("frame-{}-{k}", run.name),
                None,
                &format!("{} at t = {:.1} s", run.name, now.t),
                vec![p],
            );
            f.size = (560, 420);
            f
        })
        .collect()
}
