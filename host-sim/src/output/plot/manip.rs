//! The per-run plots of Scenario B: B1's estimation errors, two B1 files compared, and B2/B3's errors and wrenches.

use super::*;

/// One decimated sample of a one-coordinate manipulator run.
#[derive(Clone, Copy, Debug)]
pub struct ManipPoint {
    pub t: f64,
    pub e_est: f64,
    pub e_track: f64,
    pub rho: f64,
    pub f_l: f64,
    pub f_f: f64,
}

impl Timed for ManipPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// Writes `errors.png` (estimation and tracking errors against ±ρ) and `forces.png` into `dir`.
pub fn write_manip_plots(dir: &Path, title: &str, points: &[ManipPoint]) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    let has_rho = points.iter().any(|p| p.rho.is_finite());
    let mut written = Vec::new();
    written.push(png(dir, "errors.png", (1000, 700), |root| {
        let (top, bottom) = root.split_vertically(350);
        let mut est: Vec<Series<'_, ManipPoint>> =
            vec![("e_est = p_dl − p_df", Style::Line, Box::new(|p: &ManipPoint| p.e_est))];
        if has_rho {
            est.push(("±ρ", Style::Bound, Box::new(|p: &ManipPoint| p.rho)));
            est.push(("", Style::Bound, Box::new(|p: &ManipPoint| -p.rho)));
        }
        time_panel(&top, &format!("{title}: estimation error"), "m", points, est)?;
        time_panel(
            &bottom,
            "tracking error",
            "m",
            points,
            vec![("e_track = p_o − p_dl", Style::Line, Box::new(|p: &ManipPoint| p.e_track))],
        )
    })?);
    written.push(png(dir, "forces.png", (1000, 400), |root| {
        time_panel(
            root,
            &format!("{title}: wrist forces"),
            "N",
            points,
            vec![
                ("F_l", Style::Line, Box::new(|p: &ManipPoint| p.f_l)),
                ("F_f", Style::Line, Box::new(|p: &ManipPoint| p.f_f)),
            ],
        )
    })?);
    Ok(written)
}

/// Superimposes the estimation errors of two one-coordinate runs (the thesis's Figure 3.5).
pub fn write_comparison(path: &Path, a: (&str, &[ManipPoint]), b: (&str, &[ManipPoint])) -> Result<()> {
    ensure_font()?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("comparison.png");
    // Both runs are sampled at the same instants: pair them up.
    #[derive(Clone, Copy)]
    struct Pair {
        t: f64,
        a: f64,
        b: f64,
    }
    impl Timed for Pair {
        fn t(&self) -> f64 {
            self.t
        }
    }
    let pairs: Vec<Pair> = a.1.iter().zip(b.1).map(|(x, y)| Pair { t: x.t, a: x.e_est, b: y.e_est }).collect();
    png(dir, name, (1000, 450), |root| {
        time_panel(
            root,
            "estimation error p_dl − p_df",
            "m",
            &pairs,
            vec![(a.0, Style::Line, Box::new(|p: &Pair| p.a)), (b.0, Style::Line, Box::new(|p: &Pair| p.b))],
        )
    })?;
    Ok(())
}

/// One decimated sample of a B2/B3 run.
#[derive(Clone, Debug)]
pub struct ArmPoint {
    pub t: f64,
    pub e_est: Vec<f64>,
    pub e_track: Vec<f64>,
    pub rho: Vec<f64>,
    /// |force| at each wrist.
    pub f_l: f64,
    pub f_f: f64,
    /// Object and leader-desired positions in x-y, and the grasp points.
    pub p_o: [f64; 2],
    pub p_dl: [f64; 2],
    pub p_df: [f64; 2],
    pub grasps: [[f64; 2]; 2],
}

impl Timed for ArmPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// Writes `errors.png` (per-coordinate estimation error against ±ρ), `tracking.png`, `forces.png`
/// and `path.png` (the x-y paths, the bar at several instants, and the obstacles) into `dir`.
pub fn write_arm_plots(
    dir: &Path,
    title: &str,
    suffixes: &[&str],
    points: &[ArmPoint],
    obstacles: &[[f64; 3]],
) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    let n = suffixes.len();
    let has_rho = points.iter().any(|p| p.rho.iter().any(|v| v.is_finite()));
    let mut written = Vec::new();
    for (file, what) in [
        ("errors.png", "estimation error e_est = p_dl − p_df"),
        ("tracking.png", "tracking error e_track = p_o − p_dl"),
    ] {
        written.push(png(dir, file, (1000, 220 * n as u32), |root| {
            for (k, area) in root.split_evenly((n, 1)).iter().enumerate() {
                let unit = if suffixes[k].starts_with("_r") { "rad" } else { "m" };
                let mut s: Vec<Series<'_, ArmPoint>> = Vec::new();
                if file == "errors.png" {
                    s.push((suffixes[k], Style::Line, Box::new(move |p: &ArmPoint| p.e_est[k])));
                    if has_rho {
                        s.push(("±ρ", Style::Bound, Box::new(move |p: &ArmPoint| p.rho[k])));
                        s.push(("", Style::Bound, Box::new(move |p: &ArmPoint| -p.rho[k])));
                    }
                } else {
                    s.push((suffixes[k], Style::Line, Box::new(move |p: &ArmPoint| p.e_track[k])));
                }
                let caption = if k == 0 { format!("{title}: {what}") } else { String::new() };
                time_panel(area, &caption, unit, points, s)?;
            }
            Ok(())
        })?);
    }
    written.push(png(dir, "forces.png", (1000, 400), |root| {
        time_panel(
            root,
            &format!("{title}: grasp force magnitudes"),
            "N",
            points,
            vec![
                ("|F_l|", Style::Line, Box::new(|p: &ArmPoint| p.f_l)),
                ("|F_f|", Style::Line, Box::new(|p: &ArmPoint| p.f_f)),
            ],
        )
    })?);
    written.push(png(dir, "path.png", (1000, 700), |root| {
        let mut panel = Panel::new(&format!("{title}: paths in the plane (bar drawn every 1 s)"), "x (m)", "y (m)");
        panel.equal_aspect = true;
        for o in obstacles {
            let ring = (0..64).map(|k| {
                let a = k as f64 / 64.0 * std::f64::consts::TAU;
                (o[0] + o[2] * a.cos(), o[1] + o[2] * a.sin())
            });
            panel.shapes.push(figure::Shape { points: ring.collect(), color: 4 });
        }
        let mut next = 0.0;
        for p in points {
            if p.t + 1e-9 >= next {
                let bar = vec![(p.grasps[0][0], p.grasps[0][1]), (p.grasps[1][0], p.grasps[1][1])];
                panel.series.push(figure::Series::new("", Style::Segment, bar));
                next += 1.0;
            }
        }
        let xy = |f: fn(&ArmPoint) -> [f64; 2]| points.iter().map(f).map(|v| (v[0], v[1])).collect();
        panel.series.push(figure::Series::new("p_o (object)", Style::Line, xy(|p| p.p_o)));
        panel.series.push(figure::Series::new("p_dl (leader's desired)", Style::Line, xy(|p| p.p_dl)));
        panel.series.push(figure::Series::new("p_df (follower's estimate)", Style::Line, xy(|p| p.p_df)));
        figure::draw_panel(root, &panel)?;
        Ok(())
    })?);
    Ok(written)
}
