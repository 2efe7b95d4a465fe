//! The figure renderer's tests: ticks, decimation, equal aspect, and a render to PNG and SVG.

#[test]
fn ticks_are_round_and_zero_is_zero() {
    let t = ticks((-1e-17, 1.0), false);
    assert_eq!(t, vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
    assert!(ticks((-0.37, 0.41), false).contains(&0.0));
    let values = |r: (f64, f64)| {
        ticks((r.0.log10(), r.1.log10()), true).iter().map(|v| tick_label(10f64.powf(*v))).collect::<Vec<_>>()
    };
    assert_eq!(values((1.0, 100.0)), ["1", "2", "5", "10", "20", "50", "100"]);
    assert_eq!(values((0.5, 60.0)), ["0.5", "1", "2", "5", "10", "20", "50"]);
    assert_eq!(values((50.0, 64_000.0)), ["100", "1000", "10000"]);
    // Within a decade: round values, not 251, 398, 631.
    assert_eq!(values((250.0, 700.0)), ["300", "400", "500", "600", "700"]);
    assert_eq!(tick_label(-1e-9), "-1.0e-9");
    assert_eq!(tick_label(-0.0), "0");
    assert_eq!(tick_label(-0.0001), "-1.0e-4");
}

use super::*;

#[test]
fn decimation_keeps_the_ends() {
    let v: Vec<u32> = (0..1001).collect();
    let d = decimate(&v, 100);
    assert_eq!(d.first(), Some(&0));
    assert_eq!(d.last(), Some(&1000));
    assert!(d.len() <= 102, "{}", d.len());
    assert_eq!(decimate(&v[..5], 100), vec![0, 1, 2, 3, 4]);
}

#[test]
fn equal_aspect_gives_equal_scales() {
    let mut p = Panel::new("", "x", "y").with(Series::new("a", Style::Line, vec![(0.0, 0.0), (10.0, 1.0)]));
    p.equal_aspect = true;
    let ((x0, x1), (y0, y1)) = panel_limits(&p, 800.0, 400.0).unwrap();
    assert!(((x1 - x0) / 800.0 - (y1 - y0) / 400.0).abs() < 1e-12);
    assert!(x0 <= 0.0 && x1 >= 10.0 && y0 <= 0.0 && y1 >= 1.0);
}

#[test]
fn renders_png_and_svg() {
    let dir = std::env::temp_dir().join(format!("tacit-figure-{}", std::process::id()));
    let f = Figure::new(
        "t",
        Some("9.9"),
        "test",
        vec![Panel::new("p", "t (s)", "y").with(Series::new("y", Style::Line, vec![(0.0, 1.0), (1.0, 2.0)]))],
    );
    let [png, svg] = render(&f, &dir).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert_eq!(f.title(), "Figure 9.9 (thesis). test");
    let _ = std::fs::remove_dir_all(dir);
}
