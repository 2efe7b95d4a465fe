//! The figures `tacit run` and `tacit sweep` draw, checked on the data behind them: no legend
//! covers data, no legend entry is blank, and every key is drawn as its series is.

use tacit_sim::output::figure;
use tacit_tests::legend_covers_no_data;

/// Runs `run` while recording every drawn panel, then checks each legend.
fn legends_of(what: &str, run: impl FnOnce()) {
    let ((), drawn) = figure::recording(run);
    assert!(!drawn.is_empty(), "{what}: no panel with a legend was drawn");
    for (panel, layout) in &drawn {
        if let Err(e) = legend_covers_no_data(panel, layout) {
            panic!("{what}, panel {:?}: {e}", panel.title);
        }
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("tacit-figures-{name}-{}", std::process::id()))
}

#[test]
fn the_run_plots_of_scenario_a_keep_their_legends_off_the_data() {
    for name in ["a5-closed-loop-backward-pos-1khz", "a1-follower-manoeuvres-1khz", "a8-closed-loop-tracking"] {
        let sc = tacit_tests::load(name);
        let out = scratch(name);
        let opts = opts(&out);
        legends_of(name, || {
            let r = tacit_sim::run_scenario(&sc, &opts).expect("the run");
            assert!(r.summary.figures_not_drawn.is_none());
        });
        let _ = std::fs::remove_dir_all(out);
    }
}

fn opts(out: &std::path::Path) -> tacit_sim::RunOptions {
    tacit_sim::RunOptions {
        out: Some(out.to_path_buf()),
        trace_every: 1000,
        plots: true,
        ..tacit_sim::RunOptions::in_memory(tacit_sim::LinkKind::InProc)
    }
}

#[test]
fn the_run_plots_of_scenario_b_keep_their_legends_off_the_data() {
    let dir = tacit_sim::default_scenario_dir().join("manipulator");
    for name in ["b1-sinusoid-1d", "b1-sinusoid-1d-baseline"] {
        let sc = tacit_sim::one_d::pair::ManipScenario::load(&dir.join(format!("{name}.toml"))).unwrap();
        let out = scratch(name);
        legends_of(name, || {
            tacit_sim::run_manip_scenario(&sc, &opts(&out)).expect("the run");
        });
        let _ = std::fs::remove_dir_all(out);
    }
    let sc = tacit_sim::arms::PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap();
    let out = scratch("b2");
    legends_of("b2-planar-transport", || {
        tacit_sim::run_arm_scenario(&sc, &opts(&out)).expect("the run");
    });
    let _ = std::fs::remove_dir_all(out);
}

/// `sweep.png` (issue 14): names and units on its axes and in its legend (no raw key, no
/// "1000.0000"), a rate-independent measure by default, and its legend off the data.
#[test]
fn the_sweep_figure_is_labelled_with_names_and_units_and_compares_across_rates() {
    use tacit_sim::commands::sweep::{self, Param, Shard, Spec};
    let path = tacit_tests::scenario_path("a1-follower-manoeuvres");
    let params = vec![
        Param { key: "follower.k_f_mps".into(), values: vec![0.1, 0.55, 1.0] },
        Param { key: "sim.control_rate_hz".into(), values: vec![1000.0, 20000.0] },
    ];
    let spec = Spec::new(&path, params, 1).unwrap();
    let rows = sweep::run(&spec, Shard::ALL, || {});
    let fig = sweep::figure(&spec, &rows, sweep::DEFAULT_METRIC).unwrap();
    let panel = &fig.panels[0];
    assert_eq!(panel.x_label, "k_f (m/s)");
    assert_eq!(panel.y_label, "funnel violations (fraction of ticks)");
    let labels: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["control_rate = 1000 Hz", "control_rate = 20000 Hz"]);
    // A fraction of the ticks: within [0, 1] whatever the rate, and equal to the count over the
    // ticks of the same run.
    let names = spec.metrics().unwrap();
    let col = |n: &str| names.iter().position(|m| *m == n).unwrap();
    for r in &rows {
        let o = r.outcome.as_ref().unwrap();
        let (frac, count) =
            (o.metrics[col("funnel_violation_fraction")], o.metrics[col("funnel_violations_after_first")]);
        // A1 runs 25 s: the count over its ticks (to within one tick of how the last is counted).
        let ticks = 25.0 * r.values[1];
        assert!((0.0..=1.0).contains(&frac), "{frac}");
        assert!((frac * ticks - count).abs() <= frac.max(1e-12) + 1e-9, "{frac} of {ticks} ticks is not {count}");
    }
    for (panel, layout) in panel_layouts(&fig) {
        legend_covers_no_data(panel, &layout).unwrap();
    }
}

fn panel_layouts(fig: &figure::Figure) -> Vec<(&figure::Panel, figure::LegendLayout)> {
    let layouts = figure::legends(fig).unwrap();
    fig.panels.iter().zip(layouts).filter_map(|(p, l)| l.map(|l| (p, l))).collect()
}

/// The check above can fail: a box over a line, a blank entry and a solid key for a dashed bound
/// are each caught.
#[test]
fn the_legend_check_catches_a_covering_box_a_blank_entry_and_a_wrong_key() {
    use figure::{Key, LegendAt, LegendLayout, Panel, Series, Style};
    let panel = Panel::new("p", "t (s)", "y")
        .with(Series::new("y", Style::Line, vec![(0.0, 0.0), (1.0, 1.0)]))
        .with(Series::new("ρ", Style::Bound, vec![(0.0, 1.0), (1.0, 1.0)]));
    let layout = |entries: Vec<(&str, Key)>, rect| LegendLayout {
        entries: entries.into_iter().map(|(l, k)| (l.to_string(), k)).collect(),
        at: LegendAt::UpperLeft,
        rect,
        x_range: (0.0, 1.0),
        y_range: (-0.5, 1.5),
        marker_margin: (0.0, 0.0),
    };
    let good = vec![("y", Key::Line), ("ρ", Key::Dashed)];
    // Lower right, under the diagonal and above nothing: free.
    assert!(legend_covers_no_data(&panel, &layout(good.clone(), (0.7, 0.02, 0.98, 0.2))).is_ok());
    // Across the middle: the diagonal crosses it (between its two points).
    assert!(legend_covers_no_data(&panel, &layout(good, (0.4, 0.4, 0.6, 0.6))).is_err());
    assert!(legend_covers_no_data(&panel, &layout(vec![(" ", Key::Line)], (0.7, 0.02, 0.98, 0.2))).is_err());
    assert!(legend_covers_no_data(&panel, &layout(vec![("ρ", Key::Line)], (0.7, 0.02, 0.98, 0.2))).is_err());
}
