//! The figure as data: [`Style`], [`Series`], [`Shape`], [`Panel`] and [`Figure`].

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line in the next palette colour.
    Line,
    /// A bound or limit: a dashed red line.
    Bound,
    /// A reference: a dashed grey line.
    Reference,
    /// Unconnected markers in the next palette colour.
    Markers,
    /// A thin black segment (the bar between the robots).
    Segment,
}

/// One labelled curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(label: &str, style: Style, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.to_string(), style, points }
    }

    /// The y values.
    pub fn ys(&self) -> impl Iterator<Item = f64> + '_ {
        self.points.iter().map(|p| p.1)
    }

    /// Largest |y|, over points with x ≥ `from`.
    pub fn max_abs_after(&self, from: f64) -> f64 {
        self.points.iter().filter(|p| p.0 >= from).map(|p| p.1.abs()).fold(0.0, f64::max)
    }
}

/// A closed outline drawn to scale (a robot's body, an object), filled lightly.
#[derive(Clone, Debug)]
pub struct Shape {
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
}

/// One chart.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub shapes: Vec<Shape>,
    /// Equal scales on both axes (paths and formations).
    pub equal_aspect: bool,
    pub log_x: bool,
    pub log_y: bool,
    /// Fixed axis limits; otherwise fitted to the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Panel { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Default::default() }
    }

    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The series with this label.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.label == label)
    }
}

/// A figure of one or more panels stacked vertically, with a caption.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem of the PNG and SVG.
    pub slug: String,
    /// The thesis figure it regenerates ("2.6"), if any.
    pub thesis: Option<&'static str>,
    pub caption: String,
    pub panels: Vec<Panel>,
    pub size: (u32, u32),
}

impl Figure {
    pub fn new(slug: &str, thesis: Option<&'static str>, caption: &str, panels: Vec<Panel>) -> Self {
        let h = 420 * panels.len().max(1) as u32;
        Figure { slug: slug.into(), thesis, caption: caption.into(), panels, size: (900, h.min(1300)) }
    }

    /// The caption with its figure number, as printed under the image.
    pub fn title(&self) -> String {
        match self.thesis {
            Some(n) => format!("Figure {n} (thesis). {}", self.caption),
            None => self.caption.clone(),
        }
    }

    /// The first series with this label, in any panel.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.panels.iter().find_map(|p| p.series(label))
    }
}
