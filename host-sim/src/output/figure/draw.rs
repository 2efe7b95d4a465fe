//! Drawing: the series' colours, a panel's chart, a whole figure to PNG and SVG (or a scratch canvas
//! for its legends), the legend recorder, and decimation.

use super::*;

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];
const BOUND: RGBColor = RGBColor(200, 30, 30);
const REFERENCE: RGBColor = RGBColor(120, 120, 120);

/// The colour of each series, in order: the palette for lines and markers, fixed for the rest.
fn series_colors(p: &Panel) -> Vec<RGBColor> {
    let mut next = 0usize;
    p.series
        .iter()
        .map(|s| match s.style {
            Style::Bound => BOUND,
            Style::Reference => REFERENCE,
            Style::Segment => BLACK,
            Style::Line | Style::Markers => {
                next += 1;
                PALETTE[(next - 1) % PALETTE.len()]
            }
        })
        .collect()
}

type PanelChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Ticked, Ticked>>;

/// The chart of a panel on `area` with its mesh (no series yet).
fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    p: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<PanelChart<'a, DB>>
where
    DB::ErrorType: 'static,
{
    let (lx, ly) = (p.log_x, p.log_y);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (crate::output::canvas::FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(Ticked::new(xr, lx), Ticked::new(yr, ly))?;
    let fx = move |v: &f64| tick_label(if lx { 10f64.powf(*v) } else { *v });
    let fy = move |v: &f64| tick_label(if ly { 10f64.powf(*v) } else { *v });
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((crate::output::canvas::FONT, 13))
        .draw()?;
    Ok(chart)
}

/// Draws one panel on `area`; its legend goes in the first corner of the plot no data crosses,
/// else outside the plot, on its right. Returns where the legend went (`None`: no labelled series).
pub(crate) fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<Option<LegendLayout>>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let colors = series_colors(p);
    let entries = legend_entries(p, &colors);
    let limits = |w: u32| {
        panel_limits(p, w.saturating_sub(90).max(1) as f64, h.saturating_sub(80).max(1) as f64)
            .with_context(|| format!("panel `{}`", p.title))
    };
    let (mut xr, mut yr) = limits(w)?;
    let size = legend_size(&entries);
    // The plot area's size, from a chart built the same way on a scratch canvas.
    let plot_px = {
        let mut scratch = vec![0u8; (w as usize) * (h as usize) * 3];
        let dry = BitMapBackend::with_buffer(&mut scratch, (w.max(1), h.max(1))).into_drawing_area();
        let c = chart_on(&dry, p, xr, yr)?;
        c.plotting_area().dim_in_pixel()
    };
    let frac = |px: u32, of: u32| px as f64 / of.max(1) as f64;
    let marker_margin = (frac(5, plot_px.0), frac(5, plot_px.1));
    let placed = if entries.is_empty() {
        None
    } else {
        let data = data_fractions(p, xr, yr, 0.5 * frac(4, plot_px.0.min(plot_px.1)));
        let rel = (frac(size.0, plot_px.0), frac(size.1, plot_px.1));
        let inset = (frac(8, plot_px.0), frac(8, plot_px.1));
        Some(free_corner(&data, rel, inset, marker_margin))
    };
    let outside = matches!(placed, Some(None));
    let strip = if outside { size.0 + 16 } else { 0 };
    let (chart_area, strip_area) = area.split_horizontally(w.saturating_sub(strip));
    if outside {
        (xr, yr) = limits(w.saturating_sub(strip))?;
    }
    let mut chart = chart_on(&chart_area, p, xr, yr)?;
    let (lx, ly) = (p.log_x, p.log_y);
    let tx = move |v: f64| if lx { v.log10() } else { v };
    let ty = move |v: f64| if ly { v.log10() } else { v };
    for s in &p.shapes {
        let c = PALETTE[s.color % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().map(|q| (tx(q.0), ty(q.1))).collect();
        chart.draw_series(std::iter::once(Polygon::new(pts.clone(), c.mix(0.25).filled())))?;
        let mut outline = pts;
        if let Some(f) = outline.first().copied() {
            outline.push(f);
        }
        chart.draw_series(std::iter::once(PathElement::new(outline, c.stroke_width(1))))?;
    }
    for (s, color) in p.series.iter().zip(&colors) {
        let color = *color;
        let pts = s.points.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).map(|q| (tx(q.0), ty(q.1)));
        match s.style {
            // A short polyline (an arm's joints) as separate segments: plotters joins wide segments with
            // mitres, which at an arm folded back reach off the chart.
            Style::Line if s.points.len() <= 32 => {
                let v: Vec<(f64, f64)> = pts.collect();
                let segments: Vec<_> =
                    v.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], color.stroke_width(2))).collect();
                chart.draw_series(segments)?
            }
            Style::Line => chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?,
            Style::Bound | Style::Reference => {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))?
            }
            Style::Markers => chart.draw_series(pts.map(|q| Circle::new(q, 4, color.filled())))?,
            Style::Segment => chart.draw_series(LineSeries::new(pts, color.stroke_width(1)))?,
        };
    }
    let Some(corner) = placed else { return Ok(None) };
    let plot = chart.plotting_area();
    let (pw, ph) = plot.dim_in_pixel();
    let base = plot.get_base_pixel();
    let cell = area.get_base_pixel();
    let (ox, oy) = (base.0 - cell.0, base.1 - cell.1);
    let (at, rect) = match corner {
        Some((at, rect)) => {
            // rect is in fractions with y up; the top-left pixel of the box:
            let x = ox + (rect.0 * pw as f64).round() as i32;
            let y = oy + ((1.0 - rect.3) * ph as f64).round() as i32;
            draw_legend(area, (x, y), size, &entries)?;
            (at, rect)
        }
        None => {
            draw_legend(&strip_area, (8, oy), size, &entries)?;
            (LegendAt::Outside, (1.0, 1.0, 1.0, 1.0))
        }
    };
    let layout = LegendLayout {
        entries: entries.into_iter().map(|e| (e.0, e.1)).collect(),
        at,
        rect,
        x_range: xr,
        y_range: yr,
        marker_margin,
    };
    RECORDING.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            v.push((p.clone(), layout.clone()));
        }
    });
    Ok(Some(layout))
}

thread_local! {
    static RECORDING: std::cell::RefCell<Option<Vec<(Panel, LegendLayout)>>> = const { std::cell::RefCell::new(None) };
}

/// Runs `draw` (anything that draws panels: a run's plots, a sweep's figure) and returns, with its
/// result, every panel it drew with a legend and where that legend went: what a test checks the
/// figures' legends on, for figures that are drawn straight to a file.
pub fn recording<T>(draw: impl FnOnce() -> T) -> (T, Vec<(Panel, LegendLayout)>) {
    RECORDING.with(|r| *r.borrow_mut() = Some(Vec::new()));
    let out = draw();
    let drawn = RECORDING.with(|r| r.borrow_mut().take()).unwrap_or_default();
    (out, drawn)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<Vec<Option<LegendLayout>>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let cells = root.split_evenly((fig.panels.len().max(1), 1));
    let mut out = Vec::new();
    for (cell, p) in cells.iter().zip(&fig.panels) {
        out.push(draw_panel(cell, p)?);
    }
    root.present()?;
    Ok(out)
}

/// Where each panel's legend goes when `fig` is drawn (drawn on a scratch canvas; nothing written).
pub fn legends(fig: &Figure) -> Result<Vec<Option<LegendLayout>>> {
    crate::output::canvas::ensure_font()?;
    let (w, h) = fig.size;
    let mut scratch = vec![0u8; (w as usize) * (h as usize) * 3];
    draw(BitMapBackend::with_buffer(&mut scratch, (w, h)).into_drawing_area(), fig).with_context(|| fig.slug.clone())
}

/// Draws `fig` to `dir/<slug>.png` and `dir/<slug>.svg`.
pub fn render(fig: &Figure, dir: &Path) -> Result<[PathBuf; 2]> {
    crate::output::canvas::ensure_font()?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let png = dir.join(format!("{}.png", fig.slug));
    let svg = dir.join(format!("{}.svg", fig.slug));
    draw(BitMapBackend::new(&png, fig.size).into_drawing_area(), fig).with_context(|| fig.slug.clone())?;
    draw(SVGBackend::new(&svg, fig.size).into_drawing_area(), fig).with_context(|| fig.slug.clone())?;
    Ok([png, svg])
}

/// Keeps about `n` evenly spaced items of `v`, and the last.
pub fn decimate<T: Clone>(v: &[T], n: usize) -> Vec<T> {
    let every = (v.len() / n.max(1)).max(1);
    let mut out: Vec<T> = v.iter().step_by(every).cloned().collect();
    if !v.is_empty() && (v.len() - 1) % every != 0 {
        out.extend(v.last().cloned());
    }
    out
}
