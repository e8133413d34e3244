//! carve-plot: carve's figures, headless, as PNG or SVG.
//!
//! A small layer over [plotters](https://docs.rs/plotters) with its pure-Rust
//! `ab_glyph` text renderer and one bundled font (DejaVu Sans, `fonts/README.md`), so a
//! figure renders the same on every machine, without system fonts.
//!
//! - [`Chart`]: one panel with axes (labels carry their units, e.g. `"x (m)"`), a title
//!   and a legend, holding [`Layer`]s: lines and scatter series with names, shaded bands
//!   (confidence intervals), filled polygons, rectangles (confidence rectangles), and
//!   vertical error bars (Figure 10 style). Categorical x ticks via [`Chart::x_ticks`].
//! - [`HeatMap`]: a 2-D grid of values on axes in metres with a colour scale and
//!   overlaid polylines (the groove picture).
//! - [`Figure`]: panels in a grid, saved with [`Figure::save`] as PNG or SVG by the
//!   file's extension.
//!
//! Non-finite values are left out of the drawing and of the automatic axis ranges; a
//! figure with nothing finite to draw still renders (empty axes). Errors are typed
//! ([`PlotError`]) and never panic.
//!
//! ```no_run
//! use carve_plot::{Chart, Figure, Rgb};
//! let chart = Chart::new("R600")
//!     .x_label("y (mm)")
//!     .y_label("x (m)")
//!     .line("test mean", vec![(0.0, 0.0), (10.0, 0.5)], Rgb::BLACK)
//!     .band("95% CI", vec![0.0, 10.0], vec![-0.1, 0.4], vec![0.1, 0.6], Rgb::GREY);
//! Figure::single(chart).save("out.png".as_ref()).unwrap();
//! ```

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::element::{Circle, ErrorBar, PathElement, Polygon, Rectangle, TriangleMarker};
use plotters::prelude::{
    BitMapBackend, ChartBuilder, DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend,
    SeriesLabelPosition,
};
use plotters::style::{Color, FontStyle, IntoFont, RGBColor, ShapeStyle, TextStyle, WHITE};

/// The bundled font, DejaVu Sans (Bitstream Vera licence, `fonts/README.md`).
pub static FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Font family name under which the bundled font is registered.
const FAMILY: &str = "sans-serif";

/// Registers the bundled font with plotters once; false if the font did not parse.
fn font_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        let normal = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_TTF).is_ok();
        let bold = plotters::style::register_font(FAMILY, FontStyle::Bold, FONT_TTF).is_ok();
        normal && bold
    })
}

/// What can go wrong making a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output path's extension is neither `png` nor `svg`.
    #[error("{}: unknown figure format (the file name must end in .png or .svg)", .0.display())]
    Format(PathBuf),
    /// The figure has no panels, or a size of zero.
    #[error("empty figure: {0}")]
    Empty(String),
    /// The bundled font could not be registered.
    #[error("the bundled font DejaVuSans.ttf could not be loaded")]
    Font,
    /// A layer's data are inconsistent (e.g. a band's x, lo and hi differ in length).
    #[error("layer `{layer}`: {message}")]
    Data {
        /// The layer's name.
        layer: String,
        /// What is wrong.
        message: String,
    },
    /// Drawing or writing the file failed.
    #[error("{}: {message}", path.display())]
    Draw {
        /// The output file.
        path: PathBuf,
        /// What plotters reported.
        message: String,
    },
    /// The finished file could not be put in place (the message names the file).
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
}

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Mid grey (confidence bands).
    pub const GREY: Rgb = Rgb(128, 128, 128);
    /// Blue (tab:blue).
    pub const BLUE: Rgb = Rgb(31, 119, 180);
    /// Orange (tab:orange).
    pub const ORANGE: Rgb = Rgb(255, 127, 14);
    /// Green (tab:green).
    pub const GREEN: Rgb = Rgb(44, 160, 44);
    /// Red (tab:red).
    pub const RED: Rgb = Rgb(214, 39, 40);
    /// Purple (tab:purple).
    pub const PURPLE: Rgb = Rgb(148, 103, 189);

    /// A categorical palette (tab10's first six and black), cycling with `i`.
    pub fn palette(i: usize) -> Rgb {
        const P: [Rgb; 7] = [
            Rgb::BLUE,
            Rgb::ORANGE,
            Rgb::GREEN,
            Rgb::RED,
            Rgb::PURPLE,
            Rgb(140, 86, 75),
            Rgb::BLACK,
        ];
        P[i % P.len()]
    }

    fn rgb(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// Marker shape of a scatter series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle.
    Triangle,
    /// Diagonal cross.
    Cross,
}

/// One vertical error bar: a centre value with its lower and upper ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorPoint {
    /// Position along the x axis, in the axis's units.
    pub x: f64,
    /// Centre value (e.g. the mean), in the y axis's units.
    pub y: f64,
    /// Lower end (e.g. mean − CI half-width).
    pub lo: f64,
    /// Upper end (e.g. mean + CI half-width).
    pub hi: f64,
}

/// Something drawn on a [`Chart`]. Coordinates are in the axes' units.
#[derive(Debug, Clone, PartialEq)]
pub enum Layer {
    /// A polyline through `points`.
    Line {
        /// Legend entry (empty: none).
        name: String,
        /// (x, y) vertices.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Stroke width, px.
        width: u32,
        /// Dashed instead of solid.
        dashed: bool,
    },
    /// Markers at `points`.
    Scatter {
        /// Legend entry (empty: none).
        name: String,
        /// (x, y) positions.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Marker size, px.
        size: u32,
        /// Marker shape.
        marker: Marker,
    },
    /// A shaded band between `lo(x)` and `hi(x)` (a confidence band); with `vertical`
    /// the roles swap: `x` holds y values and the band spans `lo(y)`..`hi(y)` in x.
    Band {
        /// Legend entry (empty: none).
        name: String,
        /// Abscissae (or ordinates with `vertical`).
        x: Vec<f64>,
        /// Lower edge at each `x`.
        lo: Vec<f64>,
        /// Upper edge at each `x`.
        hi: Vec<f64>,
        /// Colour (drawn translucent).
        color: Rgb,
        /// Opacity of the fill, 0..1.
        opacity: f64,
        /// Band across the x axis, as a function of y.
        vertical: bool,
    },
    /// A filled translucent polygon.
    Polygon {
        /// Legend entry (empty: none).
        name: String,
        /// Vertices.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Opacity of the fill, 0..1.
        opacity: f64,
    },
    /// An axis-aligned rectangle (a confidence rectangle): outline, optionally filled.
    Rect {
        /// Legend entry (empty: none).
        name: String,
        /// One corner (x, y).
        min: (f64, f64),
        /// The opposite corner (x, y).
        max: (f64, f64),
        /// Colour.
        color: Rgb,
        /// Opacity of the fill (0: outline only).
        fill_opacity: f64,
    },
    /// Vertical error bars with a marker at each centre.
    ErrorBars {
        /// Legend entry (empty: none).
        name: String,
        /// The bars.
        points: Vec<ErrorPoint>,
        /// Colour.
        color: Rgb,
    },
}

impl Layer {
    fn name(&self) -> &str {
        match self {
            Layer::Line { name, .. }
            | Layer::Scatter { name, .. }
            | Layer::Band { name, .. }
            | Layer::Polygon { name, .. }
            | Layer::Rect { name, .. }
            | Layer::ErrorBars { name, .. } => name,
        }
    }

    /// Every (x, y) the layer touches, for the automatic axis ranges.
    fn extent_points(&self) -> Vec<(f64, f64)> {
        match self {
            Layer::Line { points, .. }
            | Layer::Scatter { points, .. }
            | Layer::Polygon { points, .. } => points.clone(),
            Layer::Band {
                x,
                lo,
                hi,
                vertical,
                ..
            } => band_polygon(x, lo, hi, *vertical),
            Layer::Rect { min, max, .. } => vec![*min, *max],
            Layer::ErrorBars { points, .. } => points
                .iter()
                .flat_map(|p| [(p.x, p.lo), (p.x, p.hi), (p.x, p.y)])
                .collect(),
        }
    }

    fn check(&self) -> Result<(), PlotError> {
        if let Layer::Band { x, lo, hi, .. } = self {
            if x.len() != lo.len() || x.len() != hi.len() {
                return Err(PlotError::Data {
                    layer: self.name().to_string(),
                    message: format!(
                        "band has {} abscissae but {} lower and {} upper values",
                        x.len(),
                        lo.len(),
                        hi.len()
                    ),
                });
            }
        }
        Ok(())
    }
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

/// The band's outline: along `lo` forward, back along `hi`; non-finite entries dropped.
fn band_polygon(x: &[f64], lo: &[f64], hi: &[f64], vertical: bool) -> Vec<(f64, f64)> {
    let n = x.len().min(lo.len()).min(hi.len());
    let mut pts: Vec<(f64, f64)> = (0..n).map(|i| (x[i], lo[i])).collect();
    pts.extend((0..n).rev().map(|i| (x[i], hi[i])));
    let mut pts: Vec<(f64, f64)> = pts.into_iter().filter(finite).collect();
    if vertical {
        for p in &mut pts {
            *p = (p.1, p.0);
        }
    }
    pts
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPos {
    /// Top left inside the axes.
    UpperLeft,
    /// Top right inside the axes.
    UpperRight,
    /// Bottom left inside the axes.
    LowerLeft,
    /// Bottom right inside the axes.
    LowerRight,
    /// No legend.
    None,
}

/// One panel: axes, title, legend and layers.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the axes.
    pub title: String,
    /// X axis label, with its unit, e.g. `"y (mm)"`.
    pub x_label: String,
    /// Y axis label, with its unit.
    pub y_label: String,
    /// X range; `None`: from the data, padded by 5 %.
    pub x_range: Option<(f64, f64)>,
    /// Y range; `None`: from the data, padded by 5 %.
    pub y_range: Option<(f64, f64)>,
    /// Named x ticks (categorical axes, e.g. board names at 0, 1, 2); `None`: numeric.
    pub x_ticks: Option<Vec<(f64, String)>>,
    /// Legend position.
    pub legend: LegendPos,
    /// What is drawn, in order (later layers on top).
    pub layers: Vec<Layer>,
}

impl Chart {
    /// An empty chart with a title, legend at the upper left.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            x_range: None,
            y_range: None,
            x_ticks: None,
            legend: LegendPos::UpperLeft,
            layers: Vec::new(),
        }
    }
    /// Sets the x axis label (give the unit, e.g. `"t (s)"`).
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }
    /// Sets the y axis label (give the unit).
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }
    /// Fixes the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    /// Fixes the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Names the x ticks (categorical axis): only these positions get labels.
    pub fn x_ticks(mut self, ticks: Vec<(f64, String)>) -> Self {
        self.x_ticks = Some(ticks);
        self
    }
    /// Sets the legend position.
    pub fn legend(mut self, pos: LegendPos) -> Self {
        self.legend = pos;
        self
    }
    /// Adds any layer.
    pub fn layer(mut self, layer: Layer) -> Self {
        self.layers.push(layer);
        self
    }
    /// Adds a solid 2 px line series.
    pub fn line(self, name: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        self.layer(Layer::Line {
            name: name.into(),
            points,
            color,
            width: 2,
            dashed: false,
        })
    }
    /// Adds a dashed 2 px line series.
    pub fn dashed(self, name: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        self.layer(Layer::Line {
            name: name.into(),
            points,
            color,
            width: 2,
            dashed: true,
        })
    }
    /// Adds a scatter series of 4 px markers.
    pub fn scatter(
        self,
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        color: Rgb,
        marker: Marker,
    ) -> Self {
        self.layer(Layer::Scatter {
            name: name.into(),
            points,
            color,
            size: 4,
            marker,
        })
    }
    /// Adds a shaded band between `lo` and `hi` over `x` (opacity 0.25).
    pub fn band(
        self,
        name: impl Into<String>,
        x: Vec<f64>,
        lo: Vec<f64>,
        hi: Vec<f64>,
        color: Rgb,
    ) -> Self {
        self.layer(Layer::Band {
            name: name.into(),
            x,
            lo,
            hi,
            color,
            opacity: 0.25,
            vertical: false,
        })
    }
    /// Adds a rectangle outline with a light fill (opacity 0.15).
    pub fn rect(
        self,
        name: impl Into<String>,
        min: (f64, f64),
        max: (f64, f64),
        color: Rgb,
    ) -> Self {
        self.layer(Layer::Rect {
            name: name.into(),
            min,
            max,
            color,
            fill_opacity: 0.15,
        })
    }
    /// Adds vertical error bars.
    pub fn error_bars(self, name: impl Into<String>, points: Vec<ErrorPoint>, color: Rgb) -> Self {
        self.layer(Layer::ErrorBars {
            name: name.into(),
            points,
            color,
        })
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts: Vec<(f64, f64)> = self
            .layers
            .iter()
            .flat_map(Layer::extent_points)
            .filter(finite)
            .collect();
        let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        if let Some(t) = &self.x_ticks {
            xs.extend(t.iter().map(|t| t.0).filter(|v| v.is_finite()));
        }
        let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
        (
            self.x_range.map_or_else(|| auto_range(&xs), fix_range),
            self.y_range.map_or_else(|| auto_range(&ys), fix_range),
        )
    }
}

/// A usable range: finite, ordered, not empty.
fn fix_range((lo, hi): (f64, f64)) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if hi - lo > f64::EPSILON * (lo.abs() + hi.abs()) && hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// The data's range padded by 5 % on each side.
fn auto_range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = fix_range((lo, hi));
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Colour scale of a heat map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorScale {
    /// Viridis (dark blue → green → yellow), perceptually uniform.
    Viridis,
    /// Greys (white → black).
    Greys,
}

impl ColorScale {
    /// The colour at `t` in [0, 1] (clamped).
    pub fn at(self, t: f64) -> Rgb {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        match self {
            ColorScale::Greys => {
                let v = (255.0 * (1.0 - t)).round() as u8;
                Rgb(v, v, v)
            }
            ColorScale::Viridis => {
                const STOPS: [(f64, f64, f64); 6] = [
                    (68.0, 1.0, 84.0),
                    (65.0, 68.0, 135.0),
                    (42.0, 120.0, 142.0),
                    (34.0, 168.0, 132.0),
                    (122.0, 209.0, 81.0),
                    (253.0, 231.0, 37.0),
                ];
                let s = t * (STOPS.len() - 1) as f64;
                let i = (s.floor() as usize).min(STOPS.len() - 2);
                let f = s - i as f64;
                let (a, b) = (STOPS[i], STOPS[i + 1]);
                let mix = |p: f64, q: f64| (p + f * (q - p)).round().clamp(0.0, 255.0) as u8;
                Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
            }
        }
    }
}

/// A 2-D grid of values drawn as coloured cells, with a colour bar and polylines on top.
///
/// Cell (i, j) (i along x, j along y) covers
/// [x_min + i dx, x_min + (i+1) dx] × [y_min + j dy, y_min + (j+1) dy] with
/// dx = (x_max − x_min)/nx, dy = (y_max − y_min)/ny; `values[j * nx + i]` is its value.
/// Non-finite cells are left blank.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Title above the map.
    pub title: String,
    /// X axis label with unit (e.g. `"x (m)"`).
    pub x_label: String,
    /// Y axis label with unit (e.g. `"y (m)"`).
    pub y_label: String,
    /// Label of the colour bar with unit (e.g. `"depth (mm)"`).
    pub value_label: String,
    /// Extent of the grid along x, m (or the x axis's unit).
    pub x_extent: (f64, f64),
    /// Extent of the grid along y.
    pub y_extent: (f64, f64),
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Values, row-major in y: `values[j * nx + i]`.
    pub values: Vec<f64>,
    /// Colour scale range; `None`: the finite values' min and max.
    pub value_range: Option<(f64, f64)>,
    /// Colour scale.
    pub scale: ColorScale,
    /// Polylines drawn over the map (e.g. the board's path).
    pub overlays: Vec<Overlay>,
}

/// A polyline drawn over a [`HeatMap`].
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Legend entry (empty: none).
    pub name: String,
    /// Vertices, in the map's axis units.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: Rgb,
}

impl HeatMap {
    /// A heat map of `values` (`nx` × `ny`, row-major in y) over the given extents, in
    /// viridis.
    pub fn new(
        title: impl Into<String>,
        x_extent: (f64, f64),
        y_extent: (f64, f64),
        nx: usize,
        ny: usize,
        values: Vec<f64>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            value_label: String::new(),
            x_extent,
            y_extent,
            nx,
            ny,
            values,
            value_range: None,
            scale: ColorScale::Viridis,
            overlays: Vec::new(),
        }
    }
    /// Sets the axis labels (with units).
    pub fn labels(mut self, x: impl Into<String>, y: impl Into<String>) -> Self {
        self.x_label = x.into();
        self.y_label = y.into();
        self
    }
    /// Sets the colour bar's label (with unit).
    pub fn value_label(mut self, label: impl Into<String>) -> Self {
        self.value_label = label.into();
        self
    }
    /// Fixes the colour scale's range.
    pub fn value_range(mut self, lo: f64, hi: f64) -> Self {
        self.value_range = Some((lo, hi));
        self
    }
    /// Chooses the colour scale.
    pub fn scale(mut self, scale: ColorScale) -> Self {
        self.scale = scale;
        self
    }
    /// Adds a polyline on top of the map.
    pub fn polyline(mut self, name: impl Into<String>, points: Vec<(f64, f64)>, c: Rgb) -> Self {
        self.overlays.push(Overlay {
            name: name.into(),
            points,
            color: c,
        });
        self
    }

    fn check(&self) -> Result<(), PlotError> {
        let n = self.nx.checked_mul(self.ny);
        if self.nx == 0 || self.ny == 0 || n != Some(self.values.len()) {
            return Err(PlotError::Data {
                layer: self.title.clone(),
                message: format!(
                    "heat map of {} x {} cells needs {} values, got {}",
                    self.nx,
                    self.ny,
                    n.map_or("too many".to_string(), |n| n.to_string()),
                    self.values.len()
                ),
            });
        }
        Ok(())
    }

    fn color_range(&self) -> (f64, f64) {
        match self.value_range {
            Some(r) => fix_range(r),
            None => {
                let v: Vec<f64> = self
                    .values
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite())
                    .collect();
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                fix_range((lo, hi))
            }
        }
    }
}

/// A panel of a [`Figure`].
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// Axes with layers.
    Chart(Chart),
    /// A heat map.
    HeatMap(HeatMap),
}

impl From<Chart> for Panel {
    fn from(c: Chart) -> Self {
        Panel::Chart(c)
    }
}

impl From<HeatMap> for Panel {
    fn from(h: HeatMap) -> Self {
        Panel::HeatMap(h)
    }
}

/// Panels laid out in a grid, row by row, with an optional overall title.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Overall title (empty: none).
    pub title: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// Width of one panel, px (SVG: user units).
    pub panel_width: u32,
    /// Height of one panel, px.
    pub panel_height: u32,
}

impl Figure {
    /// One panel, 800 × 600 px.
    pub fn single(panel: impl Into<Panel>) -> Self {
        Self {
            title: String::new(),
            panels: vec![panel.into()],
            columns: 1,
            panel_width: 800,
            panel_height: 600,
        }
    }
    /// Several panels in `columns` columns, each 500 × 450 px.
    pub fn grid(panels: Vec<Panel>, columns: usize) -> Self {
        Self {
            title: String::new(),
            panels,
            columns: columns.max(1),
            panel_width: 500,
            panel_height: 450,
        }
    }
    /// Sets the overall title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }
    /// Sets the size of one panel, px.
    pub fn panel_size(mut self, width: u32, height: u32) -> Self {
        self.panel_width = width;
        self.panel_height = height;
        self
    }

    const TITLE_PX: u32 = 36;

    /// Size of the whole figure, px.
    pub fn size(&self) -> (u32, u32) {
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols.max(1)).max(1);
        let title = if self.title.is_empty() {
            0
        } else {
            Self::TITLE_PX
        };
        (
            self.panel_width.saturating_mul(cols as u32),
            self.panel_height
                .saturating_mul(rows as u32)
                .saturating_add(title),
        )
    }

    /// Writes the figure to `path`: PNG if it ends in `.png`, SVG if `.svg`.
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => self.save_png(path),
            Some("svg") => self.save_svg(path),
            _ => Err(PlotError::Format(path.to_path_buf())),
        }
    }

    /// Writes the figure as PNG, atomically (`carve_io::write_atomic`): an interrupted
    /// or failed write never leaves a partial image under `path`.
    pub fn save_png(&self, path: &Path) -> Result<(), PlotError> {
        self.validate()?;
        let (w, h) = self.size();
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(root, path)?;
        }
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, w, h, image::ColorType::Rgb8)
            .map_err(|e| PlotError::Draw {
                path: path.to_path_buf(),
                message: format!("PNG encoding: {e}"),
            })?;
        Ok(carve_io::write_atomic(path, png)?)
    }

    /// Writes the figure as SVG (text stays text, so labels are searchable), atomically
    /// like [`Figure::save_png`].
    pub fn save_svg(&self, path: &Path) -> Result<(), PlotError> {
        let s = self.to_svg_string().map_err(|e| match e {
            PlotError::Draw { message, .. } => PlotError::Draw {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })?;
        Ok(carve_io::write_atomic(path, s)?)
    }

    /// The figure as an SVG document in a string.
    pub fn to_svg_string(&self) -> Result<String, PlotError> {
        self.validate()?;
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.size()).into_drawing_area();
            self.draw(root, Path::new("<string>"))?;
        }
        Ok(s)
    }

    fn validate(&self) -> Result<(), PlotError> {
        if !font_ready() {
            return Err(PlotError::Font);
        }
        if self.panels.is_empty() {
            return Err(PlotError::Empty("no panels".into()));
        }
        if self.panel_width < 50 || self.panel_height < 50 {
            return Err(PlotError::Empty(format!(
                "panel size {} x {} px is below 50 x 50",
                self.panel_width, self.panel_height
            )));
        }
        let (w, h) = self.size();
        if u64::from(w) * u64::from(h) > 200_000_000 {
            return Err(PlotError::Empty(format!(
                "figure of {w} x {h} px is too big"
            )));
        }
        for p in &self.panels {
            match p {
                Panel::Chart(c) => c.layers.iter().try_for_each(Layer::check)?,
                Panel::HeatMap(h) => h.check()?,
            }
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let err = |e: String| PlotError::Draw {
            path: path.to_path_buf(),
            message: e,
        };
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            let (top, rest) = root.split_vertically(Self::TITLE_PX);
            top.titled(&self.title, (FAMILY, 24).into_font())
                .map_err(|e| err(e.to_string()))?;
            rest
        };
        let cols = self.columns.max(1).min(self.panels.len());
        let rows = self.panels.len().div_ceil(cols);
        let areas = body.split_evenly((rows, cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            match panel {
                Panel::Chart(c) => draw_chart(area, c),
                Panel::HeatMap(h) => draw_heat_map(area, h),
            }
            .map_err(err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    }
}

fn style(c: Rgb, width: u32) -> ShapeStyle {
    c.rgb().stroke_width(width)
}

fn label_font(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

fn draw_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Chart) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = c.ranges();
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let ticks = c.x_ticks.clone();
    let span = x1 - x0;
    let fmt_x = move |v: &f64| match &ticks {
        Some(t) => t
            .iter()
            .find(|(p, _)| (p - v).abs() < 1e-6 * span.max(1e-300))
            .map(|(_, l)| l.clone())
            .unwrap_or_default(),
        None => format_tick(*v, span),
    };
    let y_span = y1 - y0;
    let fmt_y = move |v: &f64| format_tick(*v, y_span);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .label_style(label_font(14))
        .axis_desc_style(label_font(16))
        .x_label_formatter(&fmt_x)
        .y_label_formatter(&fmt_y)
        .light_line_style(Rgb(235, 235, 235).rgb());
    if c.x_ticks.is_some() {
        // Dense numeric ticks so that every category position is one of them; the
        // formatter names the categories and leaves the others blank.
        mesh.disable_x_mesh()
            .x_labels(((x1 - x0) * 20.0).clamp(10.0, 400.0) as usize);
    }
    mesh.draw().map_err(|e| e.to_string())?;

    let mut any_named = false;
    for layer in &c.layers {
        let name = layer.name().to_string();
        let named = !name.is_empty();
        any_named |= named;
        match layer {
            Layer::Line {
                points,
                color,
                width,
                dashed,
                ..
            } => {
                let s = style(*color, *width);
                // Break the line at non-finite points.
                let mut segments: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for p in points {
                    if finite(p) {
                        if let Some(last) = segments.last_mut() {
                            last.push(*p);
                        }
                    } else if segments.last().is_some_and(|s| !s.is_empty()) {
                        segments.push(Vec::new());
                    }
                }
                let mut first = true;
                for seg in segments.into_iter().filter(|s| !s.is_empty()) {
                    let ann = if *dashed {
                        chart
                            .draw_series(plotters::series::DashedLineSeries::new(seg, 8, 5, s))
                            .map_err(|e| e.to_string())?
                    } else {
                        chart
                            .draw_series(std::iter::once(PathElement::new(seg, s)))
                            .map_err(|e| e.to_string())?
                    };
                    if named && first {
                        ann.label(&name)
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], s));
                    }
                    first = false;
                }
            }
            Layer::Scatter {
                points,
                color,
                size,
                marker,
                ..
            } => {
                let s = color.rgb().filled();
                let sz = *size as i32;
                let pts: Vec<(f64, f64)> = points.iter().copied().filter(finite).collect();
                macro_rules! markers {
                    (|$p:ident| $e:expr) => {{
                        let ann = chart
                            .draw_series(pts.iter().map(|&$p| $e))
                            .map_err(|e| e.to_string())?;
                        if named {
                            ann.label(&name).legend(move |(x, y): (i32, i32)| {
                                let $p = (x + 10, y);
                                $e
                            });
                        }
                    }};
                }
                use plotters::element::{Cross, EmptyElement};
                match marker {
                    Marker::Circle => {
                        markers!(|p| EmptyElement::at(p) + Circle::new((0, 0), sz, s))
                    }
                    Marker::Square => {
                        markers!(|p| EmptyElement::at(p) + Rectangle::new([(-sz, -sz), (sz, sz)], s))
                    }
                    Marker::Triangle => {
                        markers!(|p| EmptyElement::at(p) + TriangleMarker::new((0, 0), sz + 1, s))
                    }
                    Marker::Cross => {
                        markers!(|p| EmptyElement::at(p) + Cross::new((0, 0), sz, s.stroke_width(2)))
                    }
                }
            }
            Layer::Band {
                x,
                lo,
                hi,
                color,
                opacity,
                vertical,
                ..
            } => {
                let pts = band_polygon(x, lo, hi, *vertical);
                let fill = color.rgb().mix(opacity.clamp(0.0, 1.0)).filled();
                if pts.len() >= 3 {
                    let ann = chart
                        .draw_series(std::iter::once(Polygon::new(pts, fill)))
                        .map_err(|e| e.to_string())?;
                    if named {
                        ann.label(&name).legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 20, y + 5)], fill)
                        });
                    }
                }
            }
            Layer::Polygon {
                points,
                color,
                opacity,
                ..
            } => {
                let pts: Vec<(f64, f64)> = points.iter().copied().filter(finite).collect();
                let fill = color.rgb().mix(opacity.clamp(0.0, 1.0)).filled();
                if pts.len() >= 3 {
                    let ann = chart
                        .draw_series(std::iter::once(Polygon::new(pts, fill)))
                        .map_err(|e| e.to_string())?;
                    if named {
                        ann.label(&name).legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 20, y + 5)], fill)
                        });
                    }
                }
            }
            Layer::Rect {
                min,
                max,
                color,
                fill_opacity,
                ..
            } => {
                if finite(min) && finite(max) {
                    let line = style(*color, 2);
                    let fill = color.rgb().mix(fill_opacity.clamp(0.0, 1.0)).filled();
                    if *fill_opacity > 0.0 {
                        chart
                            .draw_series(std::iter::once(Rectangle::new([*min, *max], fill)))
                            .map_err(|e| e.to_string())?;
                    }
                    let ann = chart
                        .draw_series(std::iter::once(Rectangle::new([*min, *max], line)))
                        .map_err(|e| e.to_string())?;
                    if named {
                        ann.label(&name).legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 20, y + 5)], line)
                        });
                    }
                }
            }
            Layer::ErrorBars { points, color, .. } => {
                let s = style(*color, 2);
                let pts: Vec<ErrorPoint> = points
                    .iter()
                    .copied()
                    .filter(|p| p.x.is_finite() && p.y.is_finite())
                    .collect();
                let bars: Vec<ErrorPoint> = pts
                    .iter()
                    .copied()
                    .filter(|p| p.lo.is_finite() && p.hi.is_finite())
                    .collect();
                chart
                    .draw_series(
                        bars.iter()
                            .map(|p| ErrorBar::new_vertical(p.x, p.lo, p.y, p.hi, s, 10)),
                    )
                    .map_err(|e| e.to_string())?;
                let fill = color.rgb().filled();
                let ann = chart
                    .draw_series(pts.iter().map(|p| Circle::new((p.x, p.y), 4, fill)))
                    .map_err(|e| e.to_string())?;
                if named {
                    ann.label(&name).legend(move |(x, y)| {
                        PathElement::new(vec![(x + 10, y - 6), (x + 10, y + 6)], s)
                    });
                }
            }
        }
    }
    let pos = match c.legend {
        LegendPos::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        LegendPos::UpperRight => Some(SeriesLabelPosition::UpperRight),
        LegendPos::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        LegendPos::LowerRight => Some(SeriesLabelPosition::LowerRight),
        LegendPos::None => None,
    };
    if let (Some(pos), true) = (pos, any_named) {
        chart
            .configure_series_labels()
            .position(pos)
            .label_font(label_font(13))
            .background_style(WHITE.mix(0.85))
            .border_style(Rgb(160, 160, 160).rgb())
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Tick text: short, without float noise.
fn format_tick(v: f64, span: f64) -> String {
    if v == 0.0 || v.abs() < 1e-9 * span.abs() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    }
}

fn draw_heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &HeatMap,
) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let bar_w = (w / 6).clamp(60, 140);
    let (map_area, bar_area) = area.split_horizontally(w.saturating_sub(bar_w));
    let (x0, x1) = fix_range(h.x_extent);
    let (y0, y1) = fix_range(h.y_extent);
    let (v0, v1) = h.color_range();
    let mut chart = ChartBuilder::on(&map_area)
        .caption(&h.title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let span = (x1 - x0).max(y1 - y0).max(v1 - v0);
    let fmt = move |v: &f64| format_tick(*v, span);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&h.x_label)
        .y_desc(&h.y_label)
        .label_style(label_font(14))
        .axis_desc_style(label_font(16))
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .draw()
        .map_err(|e| e.to_string())?;
    let dx = (x1 - x0) / h.nx as f64;
    let dy = (y1 - y0) / h.ny as f64;
    let scale = h.scale;
    let cells = (0..h.ny).flat_map(|j| (0..h.nx).map(move |i| (i, j)));
    chart
        .draw_series(cells.filter_map(|(i, j)| {
            let v = h.values[j * h.nx + i];
            v.is_finite().then(|| {
                let c = scale.at((v - v0) / (v1 - v0));
                Rectangle::new(
                    [
                        (x0 + i as f64 * dx, y0 + j as f64 * dy),
                        (x0 + (i + 1) as f64 * dx, y0 + (j + 1) as f64 * dy),
                    ],
                    c.rgb().filled(),
                )
            })
        }))
        .map_err(|e| e.to_string())?;
    let mut any_named = false;
    for Overlay {
        name,
        points,
        color,
    } in &h.overlays
    {
        let s = style(*color, 2);
        let pts: Vec<(f64, f64)> = points.iter().copied().filter(finite).collect();
        let ann = chart
            .draw_series(std::iter::once(PathElement::new(pts, s)))
            .map_err(|e| e.to_string())?;
        if !name.is_empty() {
            any_named = true;
            ann.label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], s));
        }
    }
    if any_named {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(label_font(13))
            .background_style(WHITE.mix(0.85))
            .border_style(Rgb(160, 160, 160).rgb())
            .draw()
            .map_err(|e| e.to_string())?;
    }
    // Colour bar: a one-column chart over the value range.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(44)
        .margin_bottom(56)
        .margin_right(8)
        .y_label_area_size(bar_w.saturating_sub(40).max(20))
        .build_cartesian_2d(0.0..1.0, v0..v1)
        .map_err(|e| e.to_string())?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&h.value_label)
        .label_style(label_font(12))
        .axis_desc_style(label_font(14))
        .y_label_formatter(&fmt)
        .draw()
        .map_err(|e| e.to_string())?;
    let n = 64;
    bar.draw_series((0..n).map(|k| {
        let a = v0 + (v1 - v0) * k as f64 / n as f64;
        let b = v0 + (v1 - v0) * (k + 1) as f64 / n as f64;
        let c = scale.at((k as f64 + 0.5) / n as f64);
        Rectangle::new([(0.0, a), (1.0, b)], c.rgb().filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}
