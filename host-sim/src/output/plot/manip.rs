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

impl From<&crate::manip_1d::pair::ManipRecord> for ManipPoint {
    fn from(r: &crate::manip_1d::pair::ManipRecord) -> Self {
        ManipPoint {
            t: r.t,
            e_est: r.p_dl() - r.p_df(),
            e_track: r.p_o - r.p_dl(),
            rho: r.rho.unwrap_or(f64::NAN),
            f_l: r.f_l,
            f_f: r.f_f,
        }
    }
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
            vec![("e_est = p_dl − p_df", BLUE, Box::new(|p: &ManipPoint| p.e_est))];
        if has_rho {
            est.push(("±ρ", RED, Box::new(|p: &ManipPoint| p.rho)));
            est.push(("", RED, Box::new(|p: &ManipPoint| -p.rho)));
        }
        time_panel(&top, &format!("{title}: estimation error"), "m", points, est)?;
        time_panel(
            &bottom,
            "tracking error",
            "m",
            points,
            vec![("e_track = p_o − p_dl", BLUE, Box::new(|p: &ManipPoint| p.e_track))],
        )
    })?);
    written.push(png(dir, "forces.png", (1000, 400), |root| {
        time_panel(
            root,
            &format!("{title}: wrist forces"),
            "N",
            points,
            vec![("F_l", BLUE, Box::new(|p: &ManipPoint| p.f_l)), ("F_f", RED, Box::new(|p: &ManipPoint| p.f_f))],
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
            vec![(a.0, BLUE, Box::new(|p: &Pair| p.a)), (b.0, RED, Box::new(|p: &Pair| p.b))],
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

impl<const R: usize, const N: usize> From<&crate::arms::ArmRecord<R, N>> for ArmPoint {
    fn from(r: &crate::arms::ArmRecord<R, N>) -> Self {
        let (dl, df) = (r.p_dl(), r.p_df());
        let rho = r.rho.map_or(vec![f64::NAN; R], |v| v.iter().copied().collect());
        let force = |w: &nalgebra::SVector<f64, R>| if R == 3 { w.rows(0, 2).norm() } else { w.rows(0, 3).norm() };
        ArmPoint {
            t: r.t,
            e_est: (dl - df).iter().copied().collect(),
            e_track: (r.pose - dl).iter().copied().collect(),
            rho,
            f_l: force(&r.wrench[0]),
            f_f: force(&r.wrench[1]),
            p_o: [r.pose[0], r.pose[1]],
            p_dl: [dl[0], dl[1]],
            p_df: [df[0], df[1]],
            grasps: r.grasp_xy,
        }
    }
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
                    s.push((suffixes[k], BLUE, Box::new(move |p: &ArmPoint| p.e_est[k])));
                    if has_rho {
                        s.push(("±ρ", RED, Box::new(move |p: &ArmPoint| p.rho[k])));
                        s.push(("", RED, Box::new(move |p: &ArmPoint| -p.rho[k])));
                    }
                } else {
                    s.push((suffixes[k], BLUE, Box::new(move |p: &ArmPoint| p.e_track[k])));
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
            vec![("|F_l|", BLUE, Box::new(|p: &ArmPoint| p.f_l)), ("|F_f|", RED, Box::new(|p: &ArmPoint| p.f_f))],
        )
    })?);
    written.push(png(dir, "path.png", (1000, 700), |root| {
        let mut xs: Vec<f64> = points.iter().flat_map(|p| [p.grasps[0][0], p.grasps[1][0], p.p_dl[0]]).collect();
        let mut ys: Vec<f64> = points.iter().flat_map(|p| [p.grasps[0][1], p.grasps[1][1], p.p_dl[1]]).collect();
        for o in obstacles {
            xs.extend([o[0] - o[2], o[0] + o[2]]);
            ys.extend([o[1] - o[2], o[1] + o[2]]);
        }
        let (x0, x1) = axis_of(finite_bounds(xs.into_iter()).unwrap_or((-1.0, 1.0)))?;
        let (y0, y1) = axis_of(finite_bounds(ys.into_iter()).unwrap_or((-1.0, 1.0)))?;
        // Equal scales on both axes: pad the narrower range.
        let span = ((x1 - x0) / 1.43).max(y1 - y0).max(0.1) * 1.1;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (px0, px1) = window(cx - span * 0.715, cx + span * 0.715)?;
        let (py0, py1) = window(cy - span / 2.0, cy + span / 2.0)?;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{title}: paths in the plane (bar drawn every 1 s)"), (FONT, 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(px0..px1, py0..py1)?;
        chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").label_style((FONT, 13)).draw()?;
        for o in obstacles {
            let ring = (0..=64).map(|k| {
                let a = k as f64 / 64.0 * std::f64::consts::TAU;
                (o[0] + o[2] * a.cos(), o[1] + o[2] * a.sin())
            });
            chart.draw_series(std::iter::once(Polygon::new(
                ring.collect::<Vec<_>>(),
                RGBColor(200, 200, 200).filled(),
            )))?;
        }
        line(&mut chart, points.iter().map(|p| (p.p_dl[0], p.p_dl[1])), RED, "p_dl (leader's desired)")?;
        line(&mut chart, points.iter().map(|p| (p.p_df[0], p.p_df[1])), GREEN, "p_df (follower's estimate)")?;
        line(&mut chart, points.iter().map(|p| (p.p_o[0], p.p_o[1])), BLUE, "p_o (object)")?;
        let mut next = 0.0;
        for p in points {
            if p.t + 1e-9 >= next {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(p.grasps[0][0], p.grasps[0][1]), (p.grasps[1][0], p.grasps[1][1])],
                    BLACK.stroke_width(3),
                )))?;
                next += 1.0;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .draw()?;
        Ok(())
    })?);
    Ok(written)
}
