//! Figures: multi-panel x–y plots and particle colour maps, written as PNG and SVG.
//!
//! This module turns plain data ([`Figure`] → [`Panel`] → [`Series`]) into the kind of
//! figures shown in Nogueira et al. 2016: profile panels comparing SPH-MOOD-MLS
//! ("filled circles") with the base scheme ("empty squares") and a reference solution
//! ("single line") (Figs. 6–8, 10, 12), log–log convergence plots (Fig. 5), scatters of
//! all particles against their radius (× and · markers, Figs. 11, 13), and particle
//! positions coloured by a field (Figs. 9, 10, 12 left columns).
//!
//! Rendering uses `plotters` with its `ab_glyph` text back end. Text is drawn with
//! DejaVu Sans, embedded in the binary through the `dejavu` crate, so figures render
//! identically on a machine with no system fonts at all.
//!
//! Nothing non-finite ever reaches a figure: [`save`] checks every coordinate first
//! and returns [`PlotError::BadValue`] naming the panel, the series and the offending
//! index; [`Series::finite_only`] is the explicit way to drop such points.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The fixed colour palette, as 8-bit sRGB triples; [`Series::color`] indexes it.
///
/// Okabe & Ito's colour-blind-safe set: 0 blue, 1 vermillion, 2 black, 3 bluish green,
/// 4 orange, 5 reddish purple, 6 sky blue, 7 yellow (light on white: use it last).
/// The eight stay distinguishable under protanopia, deuteranopia and tritanopia; pair
/// them with distinct markers (as the paper's filled circles vs empty squares) so
/// figures also read in greyscale.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0x00, 0x72, 0xb2),
    (0xd5, 0x5e, 0x00),
    (0x00, 0x00, 0x00),
    (0x00, 0x9e, 0x73),
    (0xe6, 0x9f, 0x00),
    (0xcc, 0x79, 0xa7),
    (0x56, 0xb4, 0xe9),
    (0xf0, 0xe4, 0x42),
];

/// Smallest width in pixels of every PNG that [`save`] and [`save_png`] write: the
/// figure is drawn at a larger scale (fonts, lines and markers alike) until it is at
/// least this wide, which prints at 8 inches and 300 dpi.
pub const MIN_PNG_WIDTH: u32 = 2400;

/// Smallest allowed [`Figure::panel_width`] and [`Figure::panel_height`], in pixels.
pub const MIN_PANEL_SIZE: u32 = 160;
/// Largest allowed [`Figure::panel_width`] and [`Figure::panel_height`], in pixels.
pub const MAX_PANEL_SIZE: u32 = 4000;
/// Largest allowed total figure width or height, in pixels.
pub const MAX_FIGURE_SIZE: u32 = 16000;
/// Largest allowed [`Panel::ColorMap`] `point_size` (marker radius in pixels).
pub const MAX_POINT_SIZE: u32 = 20;

/// The family name the embedded font is registered under. "sans-serif" is also the
/// generic CSS family, so an SVG viewer without DejaVu Sans falls back sensibly.
const FAMILY: &str = "sans-serif";

/// Marker shape used by [`Style::Markers`] and [`Style::LineMarkers`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A circle; filled or an empty outline according to [`Series::filled`].
    Circle,
    /// An axis-aligned square; filled or an empty outline according to [`Series::filled`].
    Square,
    /// A diagonal cross "×" (paper Figs. 11, 13, structured particles); never filled.
    Cross,
    /// An upward triangle; filled or an empty outline according to [`Series::filled`].
    Triangle,
    /// A small filled dot "·" (paper Figs. 11, 13, random particles), about a third of
    /// the other markers' size.
    Dot,
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid polyline through the points in the given order.
    Line,
    /// One marker per point, no connecting line.
    Markers(Marker),
    /// A solid polyline with a marker at every point.
    LineMarkers(Marker),
    /// A dashed polyline through the points in the given order.
    Dashed,
}

/// One data series of an x–y panel: points `(x[i], y[i])` drawn in one style and colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; a series with an empty label is drawn but left out of the legend.
    pub label: String,
    /// Abscissae, in data units (not log-transformed, even on a logarithmic axis).
    pub x: Vec<f64>,
    /// Ordinates, in data units; must have the same length as `x`.
    pub y: Vec<f64>,
    /// Line, markers, both, or dashed.
    pub style: Style,
    /// Index into [`PALETTE`] (0..=7); `None` takes the series' position in its panel
    /// modulo 8.
    pub color: Option<usize>,
    /// Whether circle, square and triangle markers are filled (`true`) or drawn as empty
    /// outlines (`false`). Ignored for lines, crosses and dots.
    pub filled: bool,
    /// Marker size relative to the default (1.0), in `0.25..=4`: an empty square drawn
    /// larger under smaller filled circles keeps both visible where they coincide.
    pub size: f64,
}

/// An order-slope triangle on an x–y panel (for convergence plots): a right triangle
/// whose hypotenuse has slope `slope` in plotting coordinates (decades per decade on a
/// log–log panel), labelled with `label` beside its horizontal leg. It is placed inside
/// the axes where it covers the fewest data, next to the series `near`.
#[derive(Debug, Clone, PartialEq)]
pub struct SlopeGuide {
    /// Slope of the hypotenuse, Δlog₁₀y / Δlog₁₀x on a log–log panel (e.g. −2 for an
    /// error falling as N⁻²); finite and non-zero.
    pub slope: f64,
    /// Text beside the triangle, e.g. `"order 2"`.
    pub label: String,
    /// Index of the series (in the panel) to draw the triangle beside, or `None` for
    /// anywhere in the plot.
    pub near: Option<usize>,
    /// Colour: index into [`PALETTE`]; `None` for a dark grey.
    pub color: Option<usize>,
}

impl SlopeGuide {
    /// A grey triangle of `slope` labelled `label`, anywhere in the plot.
    pub fn new(slope: f64, label: impl Into<String>) -> Self {
        SlopeGuide {
            slope,
            label: label.into(),
            near: None,
            color: None,
        }
    }

    /// The same triangle drawn beside series `index`, in that series' colour `color`.
    pub fn near(mut self, index: usize, color: Option<usize>) -> Self {
        self.near = Some(index);
        self.color = color;
        self
    }
}

/// Titles, labels and scales of one panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axes {
    /// Panel title drawn above the plot; empty for none.
    pub title: String,
    /// Label under the horizontal axis; empty for none.
    pub x_label: String,
    /// Label left of the vertical axis (rotated); empty for none.
    pub y_label: String,
    /// Logarithmic (base-10) horizontal axis; all x must then be > 0.
    pub log_x: bool,
    /// Logarithmic (base-10) vertical axis; all y must then be > 0.
    pub log_y: bool,
    /// Fixed horizontal range `(lo, hi)` with `lo < hi` (both > 0 on a log axis);
    /// `None` fits the data with a 5 % margin. Data outside the range is clipped.
    pub x_range: Option<(f64, f64)>,
    /// Fixed vertical range, as `x_range`.
    pub y_range: Option<(f64, f64)>,
    /// Labelled horizontal ticks at exactly these data values (e.g. the
    /// resolutions of a convergence plot, which a log axis shorter than a
    /// decade would otherwise label only at 1, 2, 5 × 10ᵏ); values outside the
    /// range, non-finite ones and, on a log axis, non-positive ones are not
    /// drawn. `None`: automatic ticks.
    pub x_ticks: Option<Vec<f64>>,
}

/// One panel (one set of axes) of a [`Figure`].
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// Line and marker series against common axes.
    Xy {
        /// Titles, labels and scales.
        axes: Axes,
        /// Series drawn in order, so later series are on top.
        series: Vec<Series>,
        /// Draw a legend of the labelled series: in a corner of the plot that covers
        /// no data (the first free of upper right, upper left, lower right, lower left),
        /// else outside the plot on its right.
        legend: bool,
        /// Order-slope triangles drawn over the data.
        guides: Vec<SlopeGuide>,
    },
    /// A scatter of particles at `(x[i], y[i])` coloured by `value[i]` through a
    /// viridis colour scale, with a colour bar labelled `value_label` on the right.
    /// The plot keeps an equal aspect ratio (one data unit is as long in x as in y;
    /// on log axes, one decade), so discs look like discs; the shorter range is widened.
    ColorMap {
        /// Titles, labels and scales.
        axes: Axes,
        /// Particle abscissae.
        x: Vec<f64>,
        /// Particle ordinates; same length as `x`.
        y: Vec<f64>,
        /// Value that sets each particle's colour; same length as `x`. The colour scale
        /// spans `min(value)..=max(value)`.
        value: Vec<f64>,
        /// Side of each particle's cell in data units (e.g. √V for a particle of
        /// volume V), same length as `x`, each > 0; every particle is drawn as a filled
        /// disc covering its cell (radius side/√2, at least `point_size`), over an
        /// underlay of discs twice that radius, so the field has no holes where particles
        /// spread, even where the cells are up to half the spacing (Lagrangian volumes
        /// that lag a rarefaction). Empty: discs of radius `point_size`.
        cell: Vec<f64>,
        /// Label of the colour bar.
        value_label: String,
        /// Marker radius in pixels, `0..=MAX_POINT_SIZE`; 0 draws single pixels.
        point_size: u32,
    },
}

/// A figure: panels laid out row by row in a grid, written by [`save`].
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Panels, filled into the grid left to right, then top to bottom.
    pub panels: Vec<Panel>,
    /// Number of grid columns, `1..=panels.len()`; rows follow.
    pub columns: usize,
    /// Width of one grid cell in pixels, `MIN_PANEL_SIZE..=MAX_PANEL_SIZE`.
    pub panel_width: u32,
    /// Height of one grid cell in pixels, `MIN_PANEL_SIZE..=MAX_PANEL_SIZE`.
    pub panel_height: u32,
    /// Title over the whole figure, if any.
    pub title: Option<String>,
}

/// Why a figure could not be written.
#[derive(Debug, Clone, PartialEq)]
pub enum PlotError {
    /// A coordinate that cannot be placed on its axis: not finite, or not positive on a
    /// logarithmic axis. Nothing was written.
    BadValue {
        /// Index of the panel in [`Figure::panels`].
        panel: usize,
        /// Title of that panel.
        panel_title: String,
        /// Label of the series (`"colour map"` for a [`Panel::ColorMap`]).
        series: String,
        /// `"x"`, `"y"` or `"value"`.
        field: &'static str,
        /// Index of the offending point.
        index: usize,
        /// The offending value.
        value: f64,
        /// Why it cannot be drawn.
        reason: &'static str,
    },
    /// A setting outside its allowed range; the message names the field and the range.
    /// Nothing was written.
    InvalidArgument(String),
    /// The embedded font could not be registered with plotters.
    Font(String),
    /// Creating the output directory, drawing or writing the file at `path` failed.
    Output {
        /// The file being written.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::BadValue {
                panel,
                panel_title,
                series,
                field,
                index,
                value,
                reason,
            } => write!(
                f,
                "panel {panel} ({panel_title:?}), series {series:?}: {field}[{index}] = {value} \
                 {reason}; fix the data or drop such points with Series::finite_only"
            ),
            PlotError::InvalidArgument(m) => write!(f, "invalid figure setting: {m}"),
            PlotError::Font(m) => write!(f, "embedded font: {m}"),
            PlotError::Output { path, message } => {
                write!(f, "writing {}: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for PlotError {}

impl Series {
    /// A series with the given label, data and style, automatic colour and filled
    /// markers.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, style: Style) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            style,
            color: None,
            filled: true,
            size: 1.0,
        }
    }

    /// The same series with colour `PALETTE[index]` (checked by [`save`]: `0..=7`).
    pub fn with_color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }

    /// The same series with filled (`true`) or empty (`false`) markers.
    pub fn with_filled(mut self, filled: bool) -> Self {
        self.filled = filled;
        self
    }

    /// The same series with markers `size` times the default size (checked by
    /// [`save`]: `0.25..=4`).
    pub fn with_size(mut self, size: f64) -> Self {
        self.size = size;
        self
    }

    /// A copy keeping only the points that `axes` can show: both coordinates finite,
    /// and positive on a logarithmic axis. Returns the copy and the number of points
    /// dropped. If `x` and `y` differ in length, the unpaired tail is dropped too (and
    /// counted).
    pub fn finite_only(&self, axes: &Axes) -> (Series, usize) {
        let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let (x, y): (Vec<f64>, Vec<f64>) = self
            .x
            .iter()
            .zip(&self.y)
            .filter(|&(&x, &y)| keep(x, axes.log_x) && keep(y, axes.log_y))
            .map(|(&x, &y)| (x, y))
            .unzip();
        let dropped = self.x.len().max(self.y.len()) - x.len();
        (
            Series {
                label: self.label.clone(),
                x,
                y,
                style: self.style,
                color: self.color,
                filled: self.filled,
                size: self.size,
            },
            dropped,
        )
    }
}

impl Axes {
    /// Linear axes with the given title and axis labels and automatic ranges.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Axes {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Axes::default()
        }
    }

    /// The same axes with both scales logarithmic (a log–log plot, as paper Fig. 5).
    pub fn log_log(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }
}

impl Figure {
    /// A figure of `panels` in `columns` columns, 640 × 480-pixel cells, no title.
    pub fn new(panels: Vec<Panel>, columns: usize) -> Self {
        Figure {
            panels,
            columns,
            panel_width: 640,
            panel_height: 480,
            title: None,
        }
    }
}

/// Writes `fig` as `<stem>.png`, `<stem>.svg` and `<stem>.pdf` (the suffix is
/// appended, so a stem `out/fig6.density` gives `out/fig6.density.png`) and returns the
/// three paths, PNG first. Missing parent directories are created.
///
/// The SVG and PDF are vector figures of `panel_width × panel_height` cells (the PDF
/// at 72 dpi, so one pixel is one point; DejaVu Sans embedded as a subset, so it reads
/// the same on a machine without it). The PNG is the same figure drawn at a larger
/// scale, at least [`MIN_PNG_WIDTH`] pixels wide.
///
/// Every setting and data value is checked before anything is drawn: a non-finite
/// coordinate, a non-positive one on a log axis, mismatched lengths or an out-of-range
/// setting returns an error naming the panel, the series and the field, and writes
/// nothing.
pub fn save(fig: &Figure, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    save_impl(fig, stem, true)
}

fn save_impl(fig: &Figure, stem: &Path, vector: bool) -> Result<Vec<PathBuf>, PlotError> {
    validate(fig)?;
    register_embedded_font()?;
    let png = with_suffix(stem, "png");
    let svg = with_suffix(stem, "svg");
    let pdf = with_suffix(stem, "pdf");
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| PlotError::Output {
            path: png.clone(),
            message: format!("cannot create directory {}: {e}", dir.display()),
        })?;
    }
    let output = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| PlotError::Output { path, message }
    };
    {
        let k = png_scale(fig);
        let big = scaled(fig, k);
        let root = BitMapBackend::new(&png, figure_size(&big, k)).into_drawing_area();
        render(&root, &big, k).map_err(output(&png))?;
        root.present().msg().map_err(output(&png))?;
    }
    if !vector {
        return Ok(vec![png]);
    }
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure_size(fig, 1.0)).into_drawing_area();
        render(&root, fig, 1.0).map_err(output(&svg))?;
        root.present().msg().map_err(output(&svg))?;
    }
    std::fs::write(&svg, &text).msg().map_err(output(&svg))?;
    std::fs::write(&pdf, svg_to_pdf(&text).map_err(output(&pdf))?)
        .msg()
        .map_err(output(&pdf))?;
    Ok(vec![png, svg, pdf])
}

/// Converts an SVG written by this module into a one-page vector PDF, resolving its
/// `sans-serif` text to the embedded DejaVu Sans (no system font is consulted).
fn svg_to_pdf(svg: &str) -> Result<Vec<u8>, String> {
    use svg2pdf::usvg;
    let mut db = usvg::fontdb::Database::new();
    db.load_font_data(dejavu::sans::regular().to_vec());
    db.load_font_data(dejavu::sans::bold().to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    let options = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: std::sync::Arc::new(db),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).msg()?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions::default(),
    )
    .map_err(|e| format!("SVG to PDF: {e}"))
}

/// As [`save`], PNG only: for particle maps of 10⁵ points, whose SVG (one element
/// per particle) would run to megabytes.
pub fn save_png(fig: &Figure, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    save_impl(fig, stem, false)
}

/// The factor (≥ 1) by which the PNG is drawn larger than the figure's cells so that
/// it is at least [`MIN_PNG_WIDTH`] pixels wide.
fn png_scale(fig: &Figure) -> f64 {
    let (w, _) = figure_size(fig, 1.0);
    (f64::from(MIN_PNG_WIDTH) / f64::from(w.max(1))).max(1.0)
}

/// `fig` with cells (and colour-map point sizes) `k` times larger; fonts follow
/// through [`base_font`] called with the same `k`.
fn scaled(fig: &Figure, k: f64) -> Figure {
    let up = |v: u32| (f64::from(v) * k).ceil() as u32;
    let mut big = fig.clone();
    big.panel_width = up(fig.panel_width);
    big.panel_height = up(fig.panel_height);
    for p in &mut big.panels {
        if let Panel::ColorMap { point_size, .. } = p {
            *point_size = (f64::from(*point_size) * k).round() as u32;
        }
    }
    big
}

fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Registers DejaVu Sans (regular and bold) under [`FAMILY`] once per process.
fn register_embedded_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "DejaVu Sans regular is not a valid font".to_string())?;
            plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "DejaVu Sans bold is not a valid font".to_string())
        })
        .clone()
        .map_err(PlotError::Font)
}

/// Turns any displayable error into a message.
trait Msg<T> {
    fn msg(self) -> Result<T, String>;
}

impl<T, E: fmt::Display> Msg<T> for Result<T, E> {
    fn msg(self) -> Result<T, String> {
        self.map_err(|e| e.to_string())
    }
}

// ---------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------

fn validate(fig: &Figure) -> Result<(), PlotError> {
    let bad = |m: String| Err(PlotError::InvalidArgument(m));
    if fig.panels.is_empty() {
        return bad("Figure.panels is empty: a figure needs at least one panel".into());
    }
    if fig.columns == 0 || fig.columns > fig.panels.len() {
        return bad(format!(
            "Figure.columns = {} must be in 1..={} (the number of panels)",
            fig.columns,
            fig.panels.len()
        ));
    }
    for (name, v) in [
        ("panel_width", fig.panel_width),
        ("panel_height", fig.panel_height),
    ] {
        if !(MIN_PANEL_SIZE..=MAX_PANEL_SIZE).contains(&v) {
            return bad(format!(
                "Figure.{name} = {v} must be in {MIN_PANEL_SIZE}..={MAX_PANEL_SIZE} pixels"
            ));
        }
    }
    let (w, h) = figure_size(fig, 1.0);
    if w > MAX_FIGURE_SIZE || h > MAX_FIGURE_SIZE {
        return bad(format!(
            "the figure would be {w} x {h} pixels; at most {MAX_FIGURE_SIZE} per side is \
             allowed (reduce Figure.columns, the panel count or the panel size)"
        ));
    }
    for (p, panel) in fig.panels.iter().enumerate() {
        validate_panel(p, panel)?;
    }
    Ok(())
}

fn validate_range(
    p: usize,
    name: &str,
    range: Option<(f64, f64)>,
    log: bool,
) -> Result<(), PlotError> {
    if let Some((lo, hi)) = range {
        let ok = lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0);
        if !ok {
            return Err(PlotError::InvalidArgument(format!(
                "panel {p}: Axes.{name} = ({lo}, {hi}) must be finite with lo < hi{}",
                if log {
                    " and lo > 0 (logarithmic axis)"
                } else {
                    ""
                }
            )));
        }
    }
    Ok(())
}

fn check_values(
    p: usize,
    axes: &Axes,
    series: &str,
    field: &'static str,
    values: &[f64],
    log: bool,
) -> Result<(), PlotError> {
    for (index, &value) in values.iter().enumerate() {
        let reason = if !value.is_finite() {
            "is not finite"
        } else if log && value <= 0.0 {
            "is not positive, which a logarithmic axis cannot show"
        } else {
            continue;
        };
        return Err(PlotError::BadValue {
            panel: p,
            panel_title: axes.title.clone(),
            series: series.to_string(),
            field,
            index,
            value,
            reason,
        });
    }
    Ok(())
}

fn validate_panel(p: usize, panel: &Panel) -> Result<(), PlotError> {
    let axes = match panel {
        Panel::Xy { axes, .. } | Panel::ColorMap { axes, .. } => axes,
    };
    validate_range(p, "x_range", axes.x_range, axes.log_x)?;
    validate_range(p, "y_range", axes.y_range, axes.log_y)?;
    match panel {
        Panel::Xy { series, guides, .. } => {
            for (g, guide) in guides.iter().enumerate() {
                let ok = guide.slope.is_finite()
                    && guide.slope != 0.0
                    && guide.near.is_none_or(|i| i < series.len())
                    && guide.color.is_none_or(|c| c < PALETTE.len());
                if !ok {
                    return Err(PlotError::InvalidArgument(format!(
                        "panel {p} ({:?}), slope guide {g} ({:?}): slope = {} must be finite \
                         and non-zero, near = {:?} a series index below {}, color = {:?} \
                         in 0..={}",
                        axes.title,
                        guide.label,
                        guide.slope,
                        guide.near,
                        series.len(),
                        guide.color,
                        PALETTE.len() - 1
                    )));
                }
            }
            for (s, ser) in series.iter().enumerate() {
                if !(0.25..=4.0).contains(&ser.size) {
                    return Err(PlotError::InvalidArgument(format!(
                        "panel {p} ({:?}), series {s} ({:?}): Series.size = {} must be in \
                         0.25..=4",
                        axes.title, ser.label, ser.size
                    )));
                }
                if ser.x.len() != ser.y.len() {
                    return Err(PlotError::InvalidArgument(format!(
                        "panel {p} ({:?}), series {s} ({:?}): x has {} values but y has {}; \
                         they must have the same length",
                        axes.title,
                        ser.label,
                        ser.x.len(),
                        ser.y.len()
                    )));
                }
                if let Some(c) = ser.color.filter(|&c| c >= PALETTE.len()) {
                    return Err(PlotError::InvalidArgument(format!(
                        "panel {p} ({:?}), series {s} ({:?}): Series.color = {c} must be in \
                         0..={}",
                        axes.title,
                        ser.label,
                        PALETTE.len() - 1
                    )));
                }
                check_values(p, axes, &ser.label, "x", &ser.x, axes.log_x)?;
                check_values(p, axes, &ser.label, "y", &ser.y, axes.log_y)?;
            }
        }
        Panel::ColorMap {
            x,
            y,
            value,
            cell,
            point_size,
            ..
        } => {
            if !cell.is_empty() && cell.len() != x.len() {
                return Err(PlotError::InvalidArgument(format!(
                    "panel {p} ({:?}): colour map has {} cell sizes for {} particles; give \
                     one per particle or none",
                    axes.title,
                    cell.len(),
                    x.len()
                )));
            }
            if let Some(i) = cell.iter().position(|c| !(c.is_finite() && *c > 0.0)) {
                return Err(PlotError::InvalidArgument(format!(
                    "panel {p} ({:?}): cell[{i}] = {} must be finite and > 0",
                    axes.title, cell[i]
                )));
            }
            if x.len() != y.len() || x.len() != value.len() {
                return Err(PlotError::InvalidArgument(format!(
                    "panel {p} ({:?}): colour map x, y and value have {}, {} and {} entries; \
                     they must have the same length",
                    axes.title,
                    x.len(),
                    y.len(),
                    value.len()
                )));
            }
            if *point_size > MAX_POINT_SIZE {
                return Err(PlotError::InvalidArgument(format!(
                    "panel {p} ({:?}): point_size = {point_size} must be in \
                     0..={MAX_POINT_SIZE} pixels",
                    axes.title
                )));
            }
            check_values(p, axes, "colour map", "x", x, axes.log_x)?;
            check_values(p, axes, "colour map", "y", y, axes.log_y)?;
            check_values(p, axes, "colour map", "value", value, false)?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------------------

/// Base font size in pixels for a panel cell: about 1/30 of its shorter side, within
/// 11–32 pixels times the drawing scale `k` (1 for the SVG, [`png_scale`] for the PNG).
fn base_font(fig: &Figure, k: f64) -> f64 {
    (f64::from(fig.panel_width.min(fig.panel_height)) / 30.0).clamp(11.0 * k, 32.0 * k)
}

fn title_height(fig: &Figure, k: f64) -> u32 {
    if fig.title.is_some() {
        (base_font(fig, k) * 1.25 * 2.0).round() as u32
    } else {
        0
    }
}

fn figure_size(fig: &Figure, k: f64) -> (u32, u32) {
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().div_ceil(cols);
    let w = (cols as u64 * u64::from(fig.panel_width)).min(u64::from(u32::MAX)) as u32;
    let h = (rows as u64 * u64::from(fig.panel_height) + u64::from(title_height(fig, k)))
        .min(u64::from(u32::MAX)) as u32;
    (w, h)
}

/// Font sizes and spacings of one panel, all in pixels.
#[derive(Debug, Clone, Copy)]
struct Metrics {
    /// Axis labels.
    label: f64,
    /// Tick labels and legend text.
    tick: f64,
    /// Major tick mark length.
    tick_len: i32,
    /// Width of frame, axis, grid and tick lines; data lines are twice as wide.
    lw: u32,
}

impl Metrics {
    fn new(fs: f64) -> Self {
        Metrics {
            label: fs,
            tick: 0.85 * fs,
            tick_len: (0.35 * fs).round().max(3.0) as i32,
            lw: (fs / 16.0).round().max(1.0) as u32,
        }
    }
}

fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

fn bold_font(size: f64) -> TextStyle<'static> {
    (FAMILY, size, FontStyle::Bold).into_font().color(&BLACK)
}

/// Vertical correction for plotters' `ab_glyph` text placement, which puts the
/// baseline half an em below the layout box's top, so text anchored at its centre
/// sits about a fifth of an em too high. Added to the anchor's y for centred text.
fn center_fix(size: f64) -> i32 {
    (0.2 * size).round() as i32
}

/// Draws `text` with its anchor at `pos` (absolute pixels on `root`), correcting the
/// vertical centring of the font back end.
fn draw_text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle,
    pos: (i32, i32),
    h: HPos,
    v: VPos,
) -> Result<(), String> {
    let fix = match v {
        VPos::Center => center_fix(style.font.get_size()),
        _ => 0,
    };
    let style = style.pos(Pos::new(h, v));
    root.draw(&Text::new(text.to_string(), (pos.0, pos.1 + fix), style))
        .msg()
}

fn text_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle,
) -> Result<i32, String> {
    if text.is_empty() {
        return Ok(0);
    }
    Ok(root.estimate_text_size(text, style).msg()?.0 as i32)
}

/// Draws `fig` (cells already scaled by `k`, see [`scaled`]) onto `root`.
fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    k: f64,
) -> Result<(), String> {
    root.fill(&WHITE).msg()?;
    let fs = base_font(fig, k);
    let grid_area = match &fig.title {
        Some(title) => {
            let th = title_height(fig, k);
            let (top, rest) = root.split_vertically(th);
            let (w, _) = top.dim_in_pixel();
            draw_text(
                root,
                title,
                &bold_font(1.25 * fs),
                ((w / 2) as i32, (th / 2) as i32),
                HPos::Center,
                VPos::Center,
            )?;
            rest
        }
        None => root.clone(),
    };
    let rows = fig.panels.len().div_ceil(fig.columns);
    let cells = grid_area.split_evenly((rows, fig.columns));
    for (p, (panel, cell)) in fig.panels.iter().zip(cells.iter()).enumerate() {
        draw_panel(root, cell, panel, fs).map_err(|e| format!("panel {p}: {e}"))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Axis scales and ticks
// ---------------------------------------------------------------------------------------

/// Maps a data coordinate to the plotting coordinate: `log10(v)` on a log axis.
fn to_axis(v: f64, log: bool) -> f64 {
    if log { v.log10() } else { v }
}

/// The plotting-coordinate range of one axis: the fixed range if given, otherwise the
/// data's extent widened by 5 % of its span on each side (half a decade or 1 unit each
/// side if all values coincide; `0..1`, or one decade on a log axis, if there is no data).
fn axis_range(
    values: impl Iterator<Item = f64>,
    fixed: Option<(f64, f64)>,
    log: bool,
) -> Result<(f64, f64), String> {
    if let Some((lo, hi)) = fixed {
        return Ok((to_axis(lo, log), to_axis(hi, log)));
    }
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        // 0..1 is also one decade, 1..10, on a log axis.
        return Ok((0.0, 1.0));
    }
    let span = hi - lo;
    if !span.is_finite() {
        return Err(format!(
            "the data spans {lo} to {hi}, too wide to place on one axis"
        ));
    }
    if span == 0.0 {
        let pad = if log {
            0.5
        } else if lo == 0.0 {
            1.0
        } else {
            0.05 * lo.abs()
        };
        return Ok((lo - pad, hi + pad));
    }
    Ok((lo - 0.05 * span, hi + 0.05 * span))
}

/// Major ticks (plotting coordinate and label) and minor tick positions of one axis.
#[derive(Debug, Clone, PartialEq)]
struct Ticks {
    major: Vec<(f64, String)>,
    minor: Vec<f64>,
}

impl Ticks {
    fn positions(&self) -> Vec<f64> {
        self.major.iter().map(|t| t.0).collect()
    }

    fn label(&self, v: f64) -> String {
        self.major
            .iter()
            .find(|t| t.0 == v)
            .map(|t| t.1.clone())
            .unwrap_or_default()
    }
}

/// The smallest of 1, 2, 5 × 10^k that is at least `raw` (> 0).
fn nice_step(raw: f64) -> f64 {
    let e = raw.log10().floor();
    let base = 10f64.powf(e);
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * base >= raw * (1.0 - 1e-9) {
            return m * base;
        }
    }
    10.0 * base
}

/// Linear ticks on `[lo, hi]` at multiples of a 1-2-5 step giving at most `max_n`
/// ticks; labels in fixed notation with the step's decimals, or as `m×10ᵏ` when the
/// magnitudes are ≥ 10⁵ or < 10⁻³.
fn linear_ticks(lo: f64, hi: f64, max_n: usize) -> Vec<(f64, String)> {
    let max_n = max_n.max(2);
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return Vec::new();
    }
    let mut step = nice_step(span / max_n as f64);
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    let ks: Vec<i64> = loop {
        let k0 = (lo / step - 1e-9).ceil();
        let k1 = (hi / step + 1e-9).floor();
        if k1 - k0 < max_n as f64 {
            break (k0 as i64..=k1 as i64).collect();
        }
        step = nice_step(step * 1.5);
    };
    let values: Vec<f64> = ks.iter().map(|&k| k as f64 * step).collect();
    let max_abs = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let step_exp = step.log10().floor() as i32;
    let scientific = max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3);
    values
        .iter()
        .zip(&ks)
        .map(|(&v, &k)| {
            let label = if k == 0 {
                "0".to_string()
            } else if scientific {
                let prec = (max_abs.log10().floor() as i32 - step_exp).clamp(0, 8) as usize;
                scientific_label(v, prec)
            } else {
                let dec = (-step_exp).max(0) as usize;
                format!("{v:.dec$}")
            };
            (v, label)
        })
        .collect()
}

/// `d` in Unicode superscript digits, with a superscript minus: `-3` → `⁻³`.
fn superscript(d: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut out = String::new();
    if d < 0 {
        out.push('⁻');
    }
    for c in d.unsigned_abs().to_string().chars() {
        out.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    out
}

/// `10ᵈ` written with superscripts, e.g. `10⁻³`.
fn power_of_ten(d: i32) -> String {
    format!("10{}", superscript(d))
}

/// Label of `m × 10^d` on a log axis: plain decimals when `plain`, else `10⁻⁸` for
/// `m = 1` and `2×10⁻⁸` otherwise.
fn log_label(m: u32, d: i32, plain: bool) -> String {
    if plain {
        let v = f64::from(m) * 10f64.powi(d);
        let dec = (-d).max(0) as usize;
        format!("{v:.dec$}")
    } else if m == 1 {
        power_of_ten(d)
    } else {
        format!("{m}×{}", power_of_ten(d))
    }
}

/// `v` as `mantissa×10ᵉ` with `prec` decimals in the mantissa, e.g. `1.5×10⁻⁵`.
fn scientific_label(v: f64, prec: usize) -> String {
    let s = format!("{v:.prec$e}");
    match s.split_once('e') {
        Some((mantissa, e)) => {
            format!("{mantissa}×{}", power_of_ten(e.parse().unwrap_or(0)))
        }
        None => s,
    }
}

/// Ticks of a base-10 log axis whose plotting range is `[lo, hi]` (in decades).
///
/// Labels sit on whole decades (every k-th decade if more than `max_n` fit), with minor
/// ticks at 2..9 × 10^d; a range shorter than two decades gets labels at 1, 2, 5 (or
/// 1..9) × 10^d instead, and a range too short even for that falls back to linear ticks
/// in data units. Labels read `10⁻⁸` (superscript exponent) unless every labelled
/// decade lies in 10^-2..10^3, where plain decimals are shorter.
fn log_ticks(lo: f64, hi: f64, max_n: usize) -> Ticks {
    let max_n = max_n.max(2);
    let eps = 1e-9;
    let dmin = (lo - eps).ceil() as i32;
    let dmax = (hi + eps).floor() as i32;
    let inside = |u: f64| u >= lo - eps && u <= hi + eps;
    let plain_for = |ds: &mut dyn Iterator<Item = i32>| {
        let mut all = true;
        for d in ds {
            all &= (-2..=3).contains(&d);
        }
        all
    };
    if dmax - dmin >= 1 {
        let decades: Vec<i32> = (dmin..=dmax).collect();
        let mut chosen: Option<(i32, Vec<i32>)> = None;
        for k in [1, 2, 3, 4, 5, 10, 20, 50, 100] {
            let maj: Vec<i32> = decades
                .iter()
                .copied()
                .filter(|d| d.rem_euclid(k) == 0)
                .collect();
            if maj.len() >= 2 && maj.len() <= max_n {
                chosen = Some((k, maj));
                break;
            }
        }
        let (k, maj) = chosen.unwrap_or((1, decades.clone()));
        let plain = plain_for(&mut maj.iter().copied());
        let major = maj
            .iter()
            .map(|&d| (f64::from(d), log_label(1, d, plain)))
            .collect();
        let minor = if k == 1 {
            let d0 = lo.floor() as i32;
            let d1 = hi.ceil() as i32;
            (d0..=d1)
                .flat_map(|d| (2..=9).map(move |m| f64::from(d) + f64::from(m).log10()))
                .filter(|&u| inside(u))
                .collect()
        } else {
            decades
                .iter()
                .filter(|d| d.rem_euclid(k) != 0)
                .map(|&d| f64::from(d))
                .collect()
        };
        return Ticks { major, minor };
    }
    let d0 = lo.floor() as i32 - 1;
    let d1 = hi.ceil() as i32;
    let candidates = |ms: &[u32]| -> Vec<(u32, i32)> {
        (d0..=d1)
            .flat_map(|d| ms.iter().map(move |&m| (m, d)))
            .filter(|&(m, d)| inside(f64::from(d) + f64::from(m).log10()))
            .collect()
    };
    for ms in [&[1u32, 2, 5][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9][..]] {
        let maj = candidates(ms);
        if maj.len() >= 2 && maj.len() <= max_n {
            let plain = plain_for(&mut maj.iter().map(|t| t.1));
            let minor = candidates(&[1, 2, 3, 4, 5, 6, 7, 8, 9])
                .into_iter()
                .filter(|t| !maj.contains(t))
                .map(|(m, d)| f64::from(d) + f64::from(m).log10())
                .collect();
            let major = maj
                .iter()
                .map(|&(m, d)| (f64::from(d) + f64::from(m).log10(), log_label(m, d, plain)))
                .collect();
            return Ticks { major, minor };
        }
    }
    let major = linear_ticks(10f64.powf(lo), 10f64.powf(hi), max_n)
        .into_iter()
        .filter(|t| t.0 > 0.0)
        .map(|(v, s)| (v.log10(), s))
        .collect();
    Ticks {
        major,
        minor: Vec::new(),
    }
}

/// Major ticks at the data values `values` inside the plotting range `range`
/// (log10 of the values on a log axis), labelled in the shortest decimal form;
/// the automatic minor ticks `minor` that do not coincide with one are kept.
fn fixed_ticks(values: &[f64], range: (f64, f64), log: bool, minor: Vec<f64>) -> Ticks {
    let eps = 1e-9 * (range.1 - range.0).abs().max(1e-300);
    let mut major: Vec<(f64, String)> = values
        .iter()
        .filter(|v| v.is_finite() && (!log || **v > 0.0))
        .map(|&v| (if log { v.log10() } else { v }, format!("{v}")))
        .filter(|t| t.0 >= range.0 - eps && t.0 <= range.1 + eps)
        .collect();
    major.sort_by(|a, b| a.0.total_cmp(&b.0));
    major.dedup_by(|a, b| (a.0 - b.0).abs() <= eps);
    let minor = minor
        .into_iter()
        .filter(|u| major.iter().all(|t| (t.0 - u).abs() > eps))
        .collect();
    Ticks { major, minor }
}

/// Ticks for an axis of `pixels` length; `per_label` is the pixel spacing wanted
/// between labels.
fn axis_ticks(range: (f64, f64), log: bool, pixels: i32, per_label: f64) -> Ticks {
    let max_n = ((f64::from(pixels.max(1)) / per_label).floor() as usize).clamp(2, 12);
    if log {
        log_ticks(range.0, range.1, max_n)
    } else {
        Ticks {
            major: linear_ticks(range.0, range.1, max_n),
            minor: Vec::new(),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Geometry helpers
// ---------------------------------------------------------------------------------------

/// Axis-aligned rectangle in plotting coordinates.
#[derive(Debug, Clone, Copy)]
struct Window {
    x: (f64, f64),
    y: (f64, f64),
}

impl Window {
    fn contains(&self, (u, v): (f64, f64)) -> bool {
        u >= self.x.0 && u <= self.x.1 && v >= self.y.0 && v <= self.y.1
    }
}

/// Clips segment `a`–`b` to `w` (Liang–Barsky); `None` if it misses the window.
fn clip_segment(a: (f64, f64), b: (f64, f64), w: &Window) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - w.x.0),
        (dx, w.x.1 - a.0),
        (-dy, a.1 - w.y.0),
        (dy, w.y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                if r > t1 {
                    return None;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return None;
                }
                t1 = t1.min(r);
            }
        }
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((
        if t0 == 0.0 { a } else { at(t0) },
        if t1 == 1.0 { b } else { at(t1) },
    ))
}

/// Splits a polyline into the pieces that lie inside `w`.
fn clip_polyline(points: &[(f64, f64)], w: &Window) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for seg in points.windows(2) {
        match clip_segment(seg[0], seg[1], w) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if cur.len() >= 2 {
                        pieces.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
                if b != seg[1] {
                    pieces.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() >= 2 {
                    pieces.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        pieces.push(cur);
    }
    pieces
}

/// Pixel rectangle `[x0, x1) × [y0, y1)` of a plotting area.
#[derive(Debug, Clone, Copy)]
struct PixelRect {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

impl PixelRect {
    fn width(&self) -> usize {
        (self.x1 - self.x0).max(0) as usize
    }
    fn height(&self) -> usize {
        (self.y1 - self.y0).max(0) as usize
    }
}

/// Indices of `pixels` whose pixel is not drawn again later, in order. A marker of the
/// same shape and colour drawn later at the same pixel covers an earlier one exactly,
/// so dropping the earlier ones leaves the picture unchanged (up to antialiased edges,
/// which are no longer blended twice) but shrinks large scatters, and their SVG, a lot.
fn last_per_pixel(pixels: &[(i32, i32)], rect: PixelRect) -> Vec<usize> {
    // A border of 2 pixels catches points mapped onto the range ends; anything else
    // outside the grid is kept without deduplication.
    let (w, h) = (rect.width() + 4, rect.height() + 4);
    let mut seen = vec![0u64; (w * h).div_ceil(64)];
    let mut keep = Vec::with_capacity(pixels.len().min(w * h));
    for (i, &(px, py)) in pixels.iter().enumerate().rev() {
        let (cx, cy) = (
            i64::from(px) - i64::from(rect.x0) + 2,
            i64::from(py) - i64::from(rect.y0) + 2,
        );
        if cx < 0 || cy < 0 || cx >= w as i64 || cy >= h as i64 {
            keep.push(i);
            continue;
        }
        let bit = cy as usize * w + cx as usize;
        let (word, mask) = (bit / 64, 1u64 << (bit % 64));
        if seen[word] & mask == 0 {
            seen[word] |= mask;
            keep.push(i);
        }
    }
    keep.reverse();
    keep
}

// ---------------------------------------------------------------------------------------
// Drawing
// ---------------------------------------------------------------------------------------

fn palette_color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Colour-scale anchors of matplotlib's "viridis" at t = 0, 1/8, …, 1 (CC0 data).
const VIRIDIS: [(u8, u8, u8); 9] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x28, 0x78),
    (0x3e, 0x49, 0x89),
    (0x31, 0x68, 0x8e),
    (0x26, 0x82, 0x8e),
    (0x1f, 0x9e, 0x89),
    (0x35, 0xb7, 0x79),
    (0x6e, 0xce, 0x58),
    (0xfd, 0xe7, 0x25),
];

/// Viridis colour at `t ∈ [0, 1]` (clamped), interpolated linearly between anchors.
fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Marker radius in pixels for x–y panels.
fn marker_radius(m: &Metrics) -> i32 {
    (0.3 * m.label).round().max(3.0) as i32
}

/// Draws one marker centred at pixel `c` on the absolute-coordinate area `root`.
fn draw_marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    marker: Marker,
    filled: bool,
    color: RGBColor,
    r: i32,
    lw: u32,
    c: (i32, i32),
) -> Result<(), String> {
    let (x, y) = c;
    let stroke = if r >= 4 { 2 * lw } else { lw };
    let shape = if filled {
        color.filled()
    } else {
        color.stroke_width(stroke)
    };
    match marker {
        Marker::Circle => root.draw(&Circle::new(c, r, shape)).msg(),
        Marker::Square => {
            let h = (0.85 * f64::from(r)).round() as i32;
            if filled {
                root.draw(&Rectangle::new([(x - h, y - h), (x + h, y + h)], shape))
                    .msg()
            } else {
                // A closed path rather than a stroked rectangle: plotters' SVG back end
                // drops the stroke width of rectangles.
                let corners = vec![
                    (x - h, y - h),
                    (x + h, y - h),
                    (x + h, y + h),
                    (x - h, y + h),
                    (x - h, y - h),
                ];
                root.draw(&PathElement::new(corners, shape)).msg()
            }
        }
        Marker::Triangle => {
            let (top, left, right) = (
                (x, y - r),
                (x - (0.87 * f64::from(r)).round() as i32, y + r / 2),
                (x + (0.87 * f64::from(r)).round() as i32, y + r / 2),
            );
            if filled {
                root.draw(&Polygon::new(vec![top, left, right], shape))
                    .msg()
            } else {
                root.draw(&PathElement::new(vec![top, left, right, top], shape))
                    .msg()
            }
        }
        Marker::Cross => {
            let h = (0.8 * f64::from(r)).round() as i32;
            let line = color.stroke_width(stroke);
            root.draw(&PathElement::new(
                vec![(x - h, y - h), (x + h, y + h)],
                line,
            ))
            .msg()?;
            root.draw(&PathElement::new(
                vec![(x - h, y + h), (x + h, y - h)],
                line,
            ))
            .msg()
        }
        Marker::Dot => {
            let rd = (f64::from(r) / 3.0).round().max(1.0) as i32;
            root.draw(&Circle::new(c, rd, color.filled())).msg()
        }
    }
}

/// Draws a pixel polyline, solid or dashed, 2 px wide.
fn draw_polyline<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: Vec<(i32, i32)>,
    color: RGBColor,
    dashed: bool,
    m: &Metrics,
) -> Result<(), String> {
    let style = color.stroke_width(2 * m.lw);
    if dashed {
        let dash = (0.55 * m.label).round().max(4.0) as i32;
        let gap = (0.35 * m.label).round().max(3.0) as i32;
        root.draw(&plotters::element::DashedPathElement::new(
            pts, dash, gap, style,
        ))
        .msg()
    } else {
        root.draw(&PathElement::new(pts, style)).msg()
    }
}

/// Splits the panel cell into the title strip (drawn) and the rest.
fn titled_cell<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cell: &DrawingArea<DB, Shift>,
    title: &str,
    m: &Metrics,
) -> Result<DrawingArea<DB, Shift>, String> {
    if title.is_empty() {
        return Ok(cell.clone());
    }
    let h = (1.05 * m.label * 1.8).round() as u32;
    let (top, rest) = cell.split_vertically(h);
    let (x0, y0) = top.get_base_pixel();
    let (w, _) = top.dim_in_pixel();
    draw_text(
        root,
        title,
        &font(1.05 * m.label),
        (x0 + (w / 2) as i32, y0 + (h / 2) as i32),
        HPos::Center,
        VPos::Center,
    )?;
    Ok(rest)
}

/// Placement of a plot inside a cell: margins and label-area sizes in pixels.
#[derive(Debug, Clone, Copy)]
struct Frame {
    top: i32,
    right: i32,
    bottom: i32,
    left: i32,
    x_area: i32,
    y_area: i32,
}

/// The axes of a panel after layout: ranges, ticks and the frame.
struct Layout {
    window: Window,
    xt: Ticks,
    yt: Ticks,
    frame: Frame,
}

/// Chooses margins, label-area sizes and ticks for a plot in `area`. With
/// `equal_aspect`, the shorter range is widened about its centre until one plotting
/// unit spans the same number of pixels on both axes.
#[allow(clippy::too_many_arguments)]
fn layout<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    axes: &Axes,
    mut window: Window,
    m: &Metrics,
    equal_aspect: bool,
    right_extra: i32,
) -> Result<Layout, String> {
    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as i32, ah as i32);
    let tick_style = font(m.tick);
    let line_h = |size: f64| (1.25 * size).round() as i32;
    let gap = (0.3 * m.label).round() as i32;
    let x_area = 2 * m.tick_len
        + line_h(m.tick)
        + if axes.x_label.is_empty() {
            0
        } else {
            line_h(m.label)
        }
        + gap / 2;
    let mut frame = Frame {
        top: (0.6 * m.label).round() as i32,
        right: (1.4 * m.label).round() as i32 + right_extra,
        bottom: gap,
        left: (0.5 * m.label).round() as i32,
        x_area,
        y_area: 0,
    };
    let mut y_label_w = 0;
    let mut xt = Ticks {
        major: vec![],
        minor: vec![],
    };
    let mut yt = xt.clone();
    for pass in 0..4 {
        let plot_h = ah - frame.top - frame.bottom - frame.x_area;
        yt = axis_ticks(window.y, axes.log_y, plot_h, 2.6 * m.label);
        for (_, s) in &yt.major {
            y_label_w = y_label_w.max(text_width(root, s, &tick_style)?);
        }
        frame.y_area = 2 * m.tick_len
            + y_label_w
            + if axes.y_label.is_empty() {
                0
            } else {
                line_h(m.label)
            }
            + gap / 2;
        let plot_w = aw - frame.left - frame.right - frame.y_area;
        let mut longest = 0;
        xt = axis_ticks(window.x, axes.log_x, plot_w, 1.0);
        for (_, s) in &xt.major {
            longest = longest.max(text_width(root, s, &tick_style)?);
        }
        let per_label = f64::from(longest) + 1.5 * m.label;
        xt = axis_ticks(window.x, axes.log_x, plot_w, per_label);
        if let Some(values) = &axes.x_ticks {
            xt = fixed_ticks(values, window.x, axes.log_x, xt.minor);
        }
        if !equal_aspect || plot_w <= 0 || plot_h <= 0 {
            break;
        }
        let sx = f64::from(plot_w) / (window.x.1 - window.x.0);
        let sy = f64::from(plot_h) / (window.y.1 - window.y.0);
        if (sx / sy - 1.0).abs() < 1e-3 || pass == 3 {
            break;
        }
        let s = sx.min(sy);
        let widen = |r: (f64, f64), pixels: i32| {
            let c = 0.5 * (r.0 + r.1);
            let half = 0.5 * f64::from(pixels) / s;
            (c - half, c + half)
        };
        if sx > sy {
            window.x = widen(window.x, plot_w);
        } else {
            window.y = widen(window.y, plot_h);
        }
    }
    if aw - frame.left - frame.right - frame.y_area < 20
        || ah - frame.top - frame.bottom - frame.x_area < 20
    {
        return Err(format!(
            "the panel cell of {aw} x {ah} pixels leaves no room for the plot after its \
             labels; use a larger Figure.panel_width / panel_height"
        ));
    }
    Ok(Layout {
        window,
        xt,
        yt,
        frame,
    })
}

/// A linear plotting-coordinate axis whose grid lines and labels sit exactly at `keys`
/// (our own tick choice); plotters' own numeric axes choose their ticks themselves.
#[derive(Debug, Clone)]
struct TickedAxis {
    range: (f64, f64),
    keys: Vec<f64>,
}

impl Ranged for TickedAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    /// Linear map of `[range.0, range.1]` onto the pixel interval `limit`, rounded as
    /// plotters' `RangedCoordf64` rounds.
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let (lo, hi) = self.range;
        let t = (v - lo) / (hi - lo);
        let len = f64::from(limit.1 - limit.0);
        if !t.is_finite() {
            return limit.0;
        }
        let off = if len >= 0.0 {
            (len * t + 1e-3).floor()
        } else {
            (len * t - 1e-3).ceil()
        };
        limit.0.saturating_add(off.clamp(-1e9, 1e9) as i32)
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.keys.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// The chart of a laid-out panel, for mapping data to pixels; draws nothing.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    lay: &Layout,
) -> Result<ChartContext<'a, DB, Cartesian2d<TickedAxis, TickedAxis>>, String> {
    let f = &lay.frame;
    let w = &lay.window;
    ChartBuilder::on(area)
        .margin_top(f.top)
        .margin_right(f.right)
        .margin_bottom(f.bottom)
        .margin_left(f.left)
        .x_label_area_size(f.x_area)
        .y_label_area_size(f.y_area)
        .build_cartesian_2d(
            TickedAxis {
                range: w.x,
                keys: lay.xt.positions(),
            },
            TickedAxis {
                range: w.y,
                keys: lay.yt.positions(),
            },
        )
        .msg()
}

/// Draws frame, grid, ticks, tick labels and axis labels; returns the chart for data
/// placement.
fn draw_axes<'a, DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &'a DrawingArea<DB, Shift>,
    axes: &Axes,
    lay: &Layout,
    m: &Metrics,
) -> Result<ChartContext<'a, DB, Cartesian2d<TickedAxis, TickedAxis>>, String> {
    let mut chart = build_chart(area, lay)?;
    let w = &lay.window;
    let fx = |v: &f64| lay.xt.label(*v);
    let fy = |v: &f64| lay.yt.label(*v);
    chart
        .configure_mesh()
        .x_desc(axes.x_label.clone())
        .y_desc(axes.y_label.clone())
        .axis_desc_style(font(m.label))
        .label_style(font(m.tick))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .y_label_offset(center_fix(m.tick))
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(m.lw))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(m.lw))
        .set_all_tick_mark_size(m.tick_len)
        .draw()
        .msg()?;
    let minor_len = (m.tick_len * 3 / 5).max(2);
    for &u in &lay.xt.minor {
        let (px, py) = chart.backend_coord(&(u, w.y.0));
        root.draw(&PathElement::new(
            vec![(px, py), (px, py + minor_len)],
            BLACK.stroke_width(m.lw),
        ))
        .msg()?;
    }
    for &v in &lay.yt.minor {
        let (px, py) = chart.backend_coord(&(w.x.0, v));
        root.draw(&PathElement::new(
            vec![(px - minor_len, py), (px, py)],
            BLACK.stroke_width(m.lw),
        ))
        .msg()?;
    }
    Ok(chart)
}

/// Draws a frame `lw` pixels wide just outside `r`, where plotters draws the left and
/// bottom axis lines, so all four sides match and no data pixel is covered.
fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: PixelRect,
    lw: u32,
) -> Result<(), String> {
    let t = lw as i32;
    for [a, b] in [
        [(r.x0 - t, r.y0 - t), (r.x1 + t, r.y0)],
        [(r.x0 - t, r.y1), (r.x1 + t, r.y1 + t)],
        [(r.x0 - t, r.y0), (r.x0, r.y1)],
        [(r.x1, r.y0), (r.x1 + t, r.y1)],
    ] {
        root.draw(&Rectangle::new([a, (b.0 - 1, b.1 - 1)], BLACK.filled()))
            .msg()?;
    }
    Ok(())
}

fn pixel_rect<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
    a: &DrawingArea<DB, CT>,
) -> PixelRect {
    let (xr, yr) = a.get_pixel_range();
    PixelRect {
        x0: xr.start,
        y0: yr.start,
        x1: xr.end,
        y1: yr.end,
    }
}

fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cell: &DrawingArea<DB, Shift>,
    panel: &Panel,
    fs: f64,
) -> Result<(), String> {
    let m = Metrics::new(fs);
    match panel {
        Panel::Xy {
            axes,
            series,
            legend,
            guides,
        } => draw_xy(root, cell, axes, series, *legend, guides, &m),
        Panel::ColorMap {
            axes,
            x,
            y,
            value,
            cell: sides,
            value_label,
            point_size,
        } => draw_color_map(
            root,
            cell,
            axes,
            (x, y, value, sides),
            value_label,
            *point_size,
            &m,
        ),
    }
}

/// One series in plotting coordinates with its resolved colour.
struct Prepared<'s> {
    series: &'s Series,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

impl Prepared<'_> {
    /// (line: Some(dashed), marker)
    fn parts(&self) -> (Option<bool>, Option<Marker>) {
        match self.series.style {
            Style::Line => (Some(false), None),
            Style::Dashed => (Some(true), None),
            Style::Markers(mk) => (None, Some(mk)),
            Style::LineMarkers(mk) => (Some(false), Some(mk)),
        }
    }

    /// Marker radius of this series in pixels.
    fn radius(&self, m: &Metrics) -> i32 {
        ((f64::from(marker_radius(m)) * self.series.size).round() as i32).max(1)
    }
}

/// A series mapped to pixels: its clipped polyline pieces and its markers' centres.
struct Mapped {
    pieces: Vec<Vec<(i32, i32)>>,
    markers: Vec<(i32, i32)>,
}

/// Maps every series onto `chart`'s pixels (no drawing).
fn map_series<DB: DrawingBackend>(
    chart: &ChartContext<DB, Cartesian2d<TickedAxis, TickedAxis>>,
    prepared: &[Prepared],
    w: &Window,
    rect: PixelRect,
) -> Vec<Mapped> {
    prepared
        .iter()
        .map(|p| {
            let (line, marker) = p.parts();
            let mut pieces = Vec::new();
            if line.is_some() {
                for piece in clip_polyline(&p.points, w) {
                    let mut px: Vec<(i32, i32)> =
                        piece.iter().map(|q| chart.backend_coord(q)).collect();
                    px.dedup();
                    pieces.push(px);
                }
            }
            let mut markers = Vec::new();
            if marker.is_some() {
                let px: Vec<(i32, i32)> = p
                    .points
                    .iter()
                    .filter(|q| w.contains(**q))
                    .map(|q| chart.backend_coord(q))
                    .collect();
                markers = last_per_pixel(&px, rect)
                    .into_iter()
                    .map(|i| px[i])
                    .collect();
            }
            Mapped { pieces, markers }
        })
        .collect()
}

/// Pixels covered by the mapped data: line pixels every 3 pixels along each segment,
/// and each marker as its centre plus four points at its radius.
fn occupied_pixels(mapped: &[Mapped], radii: &[i32]) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for (mp, &r) in mapped.iter().zip(radii) {
        for px in &mp.pieces {
            for s in px.windows(2) {
                let n = ((s[1].0 - s[0].0).abs().max((s[1].1 - s[0].1).abs()) / 3).max(1);
                for k in 0..n {
                    out.push((
                        s[0].0 + (s[1].0 - s[0].0) * k / n,
                        s[0].1 + (s[1].1 - s[0].1) * k / n,
                    ));
                }
            }
            out.extend(px.last());
        }
        for &(x, y) in &mp.markers {
            out.extend([(x, y), (x - r, y), (x + r, y), (x, y - r), (x, y + r)]);
        }
    }
    out
}

/// Size in pixels of the legend box of `entries`.
fn legend_size<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entries: &[&Prepared],
    m: &Metrics,
) -> Result<(i32, i32), String> {
    let style = font(m.tick);
    let row = (1.45 * m.tick).round() as i32;
    let pad = (0.4 * m.label).round() as i32;
    let glyph = (2.2 * m.label).round() as i32;
    let mut text_w = 0;
    for e in entries {
        text_w = text_w.max(text_width(root, &e.series.label, &style)?);
    }
    Ok((
        pad + glyph + pad + text_w + pad,
        pad + row * entries.len() as i32 + pad / 2,
    ))
}

/// The legend's top-left corner inside `rect` (box `size`): the first of upper right,
/// upper left, lower right, lower left whose box, widened by `margin` on every side,
/// holds none of the `occupied` pixels; `None` if every corner would cover data.
fn free_corner(
    rect: PixelRect,
    size: (i32, i32),
    inset: i32,
    margin: i32,
    occupied: &[(i32, i32)],
) -> Option<(i32, i32)> {
    let (bw, bh) = size;
    if bw + 2 * inset > rect.x1 - rect.x0 || bh + 2 * inset > rect.y1 - rect.y0 {
        return None;
    }
    let corners = [
        (rect.x1 - inset - bw, rect.y0 + inset),
        (rect.x0 + inset, rect.y0 + inset),
        (rect.x1 - inset - bw, rect.y1 - inset - bh),
        (rect.x0 + inset, rect.y1 - inset - bh),
    ];
    let widened: Vec<(i32, i32)> = corners
        .iter()
        .map(|&(x, y)| (x - margin, y - margin))
        .collect();
    let i = emptiest(&widened, (bw + 2 * margin, bh + 2 * margin), occupied);
    let (x, y) = widened[i];
    let hits = occupied
        .iter()
        .filter(|&&(px, py)| {
            px >= x && px <= x + bw + 2 * margin && py >= y && py <= y + bh + 2 * margin
        })
        .count();
    (hits == 0).then_some(corners[i])
}

#[allow(clippy::too_many_arguments)]
fn draw_xy<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cell: &DrawingArea<DB, Shift>,
    axes: &Axes,
    series: &[Series],
    legend: bool,
    guides: &[SlopeGuide],
    m: &Metrics,
) -> Result<(), String> {
    let area = titled_cell(root, cell, &axes.title, m)?;
    let prepared: Vec<Prepared> = series
        .iter()
        .enumerate()
        .map(|(i, s)| Prepared {
            series: s,
            color: palette_color(s.color.unwrap_or(i)),
            points: s
                .x
                .iter()
                .zip(&s.y)
                .map(|(&x, &y)| (to_axis(x, axes.log_x), to_axis(y, axes.log_y)))
                .collect(),
        })
        .collect();
    let radii: Vec<i32> = prepared.iter().map(|p| p.radius(m)).collect();
    let all = || prepared.iter().flat_map(|p| p.points.iter());
    let window = Window {
        x: axis_range(all().map(|p| p.0), axes.x_range, axes.log_x)?,
        y: axis_range(all().map(|p| p.1), axes.y_range, axes.log_y)?,
    };
    let entries: Vec<&Prepared> = prepared
        .iter()
        .filter(|p| legend && !p.series.label.is_empty())
        .collect();
    let inset = (0.5 * m.label).round() as i32;
    let margin = radii.iter().copied().max().unwrap_or(0) + 2 * m.lw as i32;
    // Legend inside a free corner if there is one, else outside on the right.
    let mut lay = layout(root, &area, axes, window, m, false, 0)?;
    let mut legend_at = None;
    if !entries.is_empty() {
        let size = legend_size(root, &entries, m)?;
        let chart = build_chart(&area, &lay)?;
        let rect = pixel_rect(chart.plotting_area());
        let mapped = map_series(&chart, &prepared, &lay.window, rect);
        legend_at = free_corner(rect, size, inset, margin, &occupied_pixels(&mapped, &radii))
            .map(|c| (c, size));
        if legend_at.is_none() {
            let gap = (0.6 * m.label).round() as i32;
            lay = layout(root, &area, axes, window, m, false, size.0 + gap)?;
            let rect = pixel_rect(build_chart(&area, &lay)?.plotting_area());
            legend_at = Some(((rect.x1 + gap + m.lw as i32, rect.y0), size));
        }
    }
    let chart = draw_axes(root, &area, axes, &lay, m)?;
    let rect = pixel_rect(chart.plotting_area());
    let w = lay.window;
    let mapped = map_series(&chart, &prepared, &w, rect);
    for (p, mp) in prepared.iter().zip(&mapped) {
        let (line, marker) = p.parts();
        if let Some(dashed) = line {
            for px in &mp.pieces {
                if px.len() >= 2 {
                    draw_polyline(root, px.clone(), p.color, dashed, m)?;
                }
            }
        }
        if let Some(mk) = marker {
            for &c in &mp.markers {
                draw_marker(root, mk, p.series.filled, p.color, p.radius(m), m.lw, c)?;
            }
        }
    }
    let mut occupied = occupied_pixels(&mapped, &radii);
    if let Some(((bx, by), (bw, bh))) = legend_at {
        // The legend box counts as occupied for the slope triangles.
        for yy in (by..=by + bh).step_by(4) {
            for xx in (bx..=bx + bw).step_by(4) {
                occupied.push((xx, yy));
            }
        }
    }
    draw_guides(root, &w, rect, guides, &mapped, &mut occupied, m)?;
    draw_frame(root, rect, m.lw)?;
    if let Some((corner, size)) = legend_at {
        draw_legend(root, corner, size, &entries, m)?;
    }
    Ok(())
}

/// An order-slope triangle in pixels: hypotenuse `a`–`b`, right angle at `corner`, and
/// the centre of its label.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Triangle {
    a: (i32, i32),
    b: (i32, i32),
    corner: (i32, i32),
    label: (i32, i32),
}

impl Triangle {
    /// Whether pixel `p` lies inside the triangle (edges included).
    fn contains(&self, p: (i32, i32)) -> bool {
        let cross = |o: (i32, i32), u: (i32, i32), v: (i32, i32)| {
            i64::from(u.0 - o.0) * i64::from(v.1 - o.1)
                - i64::from(u.1 - o.1) * i64::from(v.0 - o.0)
        };
        let d1 = cross(self.a, self.b, p);
        let d2 = cross(self.b, self.corner, p);
        let d3 = cross(self.corner, self.a, p);
        let neg = d1 < 0 || d2 < 0 || d3 < 0;
        let pos = d1 > 0 || d2 > 0 || d3 > 0;
        !(neg && pos)
    }
}

/// Chooses where to draw one slope triangle.
///
/// `anchors` are pixels the hypotenuse's midpoint may follow (a series' points and
/// segment midpoints; later anchors win ties); the hypotenuse sits `gap` pixels below
/// or above its anchor, with pixel slope `s` (screen y per screen x, so a falling curve
/// has `s > 0`) and horizontal leg `leg` pixels long (shortened so the vertical leg
/// stays within 35 % of the plot height). The right angle lies away from the anchor and
/// the label, of pixel size `label`, centres beyond the horizontal leg. Of the
/// placements whose triangle and label lie inside `rect` (with a 2-pixel margin), the
/// one whose triangle and label box cover the fewest `occupied` pixels is returned;
/// `None` if none fits.
fn place_triangle(
    anchors: &[(i32, i32)],
    s: f64,
    leg: i32,
    gap: i32,
    label: (i32, i32),
    rect: PixelRect,
    occupied: &[(i32, i32)],
) -> Option<Triangle> {
    if !s.is_finite() || s == 0.0 {
        return None;
    }
    let max_h = 0.35 * f64::from(rect.y1 - rect.y0);
    let l = f64::from(leg).min(max_h / s.abs()).max(4.0);
    let h = s * l;
    let inside = |p: (i32, i32)| {
        p.0 >= rect.x0 + 2 && p.0 <= rect.x1 - 3 && p.1 >= rect.y0 + 2 && p.1 <= rect.y1 - 3
    };
    let mut best: Option<(usize, Triangle)> = None;
    for &(cx, cy) in anchors {
        for below in [true, false] {
            let off = if below { gap } else { -gap };
            // Shift the hypotenuse so its nearer end clears the anchor by `gap`.
            let shift = f64::from(off) + if below { h.abs() / 2.0 } else { -h.abs() / 2.0 };
            let (mx, my) = (f64::from(cx), f64::from(cy) + shift);
            let a = ((mx - l / 2.0).round() as i32, (my - h / 2.0).round() as i32);
            let b = ((mx + l / 2.0).round() as i32, (my + h / 2.0).round() as i32);
            let (upper, lower) = if a.1 <= b.1 { (a, b) } else { (b, a) };
            let corner = if below {
                (upper.0, lower.1)
            } else {
                (lower.0, upper.1)
            };
            let lx = (a.0 + b.0) / 2;
            let ly = if below {
                corner.1 + gap / 2 + label.1 / 2
            } else {
                corner.1 - gap / 2 - label.1 / 2
            };
            let tri = Triangle {
                a,
                b,
                corner,
                label: (lx, ly),
            };
            let (hw, hh) = (label.0 / 2, label.1 / 2);
            let boxed = [(lx - hw, ly - hh), (lx + hw, ly + hh)];
            if ![a, b, corner, boxed[0], boxed[1]].into_iter().all(inside) {
                continue;
            }
            let hits = occupied
                .iter()
                .filter(|&&p| {
                    tri.contains(p)
                        || (p.0 >= boxed[0].0
                            && p.0 <= boxed[1].0
                            && p.1 >= boxed[0].1
                            && p.1 <= boxed[1].1)
                })
                .count();
            if best.as_ref().is_none_or(|(bh, _)| hits <= *bh) {
                best = Some((hits, tri));
            }
        }
    }
    best.map(|b| b.1)
}

/// Draws the slope triangles of a panel, each where it covers the fewest data.
#[allow(clippy::too_many_arguments)]
fn draw_guides<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    w: &Window,
    rect: PixelRect,
    guides: &[SlopeGuide],
    mapped: &[Mapped],
    occupied: &mut Vec<(i32, i32)>,
    m: &Metrics,
) -> Result<(), String> {
    if guides.is_empty() {
        return Ok(());
    }
    let sx = f64::from(rect.x1 - rect.x0) / (w.x.1 - w.x.0);
    let sy = f64::from(rect.y1 - rect.y0) / (w.y.1 - w.y.0);
    let style = font(m.tick);
    let gap = (0.5 * m.label).round() as i32;
    let leg = ((rect.x1 - rect.x0) as f64 * 0.14).round() as i32;
    for g in guides {
        let anchors: Vec<(i32, i32)> = match g.near {
            Some(i) => {
                let mp = &mapped[i];
                let mut v: Vec<(i32, i32)> = Vec::new();
                let pts: Vec<(i32, i32)> = if mp.pieces.is_empty() {
                    mp.markers.clone()
                } else {
                    mp.pieces.concat()
                };
                for s in pts.windows(2) {
                    v.push(s[0]);
                    v.push(((s[0].0 + s[1].0) / 2, (s[0].1 + s[1].1) / 2));
                }
                v.extend(pts.last());
                v
            }
            None => {
                let mut v = Vec::new();
                for j in 1..8 {
                    for i in 1..8 {
                        v.push((
                            rect.x0 + (rect.x1 - rect.x0) * i / 8,
                            rect.y0 + (rect.y1 - rect.y0) * j / 8,
                        ));
                    }
                }
                v
            }
        };
        let tw = text_width(root, &g.label, &style)?;
        let th = (1.2 * m.tick).round() as i32;
        let s = -g.slope * sy / sx;
        let Some(tri) = place_triangle(&anchors, s, leg, gap, (tw, th), rect, occupied) else {
            continue;
        };
        let color = g.color.map(palette_color).unwrap_or(RGBColor(80, 80, 80));
        root.draw(&PathElement::new(
            vec![tri.a, tri.b, tri.corner, tri.a],
            color.stroke_width(m.lw.max(1) + m.lw / 2),
        ))
        .msg()?;
        draw_text(
            root,
            &g.label,
            &style.color(&color),
            tri.label,
            HPos::Center,
            VPos::Center,
        )?;
        for yy in (tri.a.1.min(tri.b.1)..=tri.a.1.max(tri.b.1)).step_by(3) {
            for xx in (tri.a.0.min(tri.b.0)..=tri.a.0.max(tri.b.0)).step_by(3) {
                if tri.contains((xx, yy)) {
                    occupied.push((xx, yy));
                }
            }
        }
    }
    Ok(())
}

/// Draws the legend box of `entries` with its top-left corner at `(bx, by)`.
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (bx, by): (i32, i32),
    (bw, bh): (i32, i32),
    entries: &[&Prepared],
    m: &Metrics,
) -> Result<(), String> {
    let style = font(m.tick);
    let row = (1.45 * m.tick).round() as i32;
    let pad = (0.4 * m.label).round() as i32;
    let glyph = (2.2 * m.label).round() as i32;
    root.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        WHITE.filled(),
    ))
    .msg()?;
    root.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        RGBColor(120, 120, 120).stroke_width(m.lw),
    ))
    .msg()?;
    for (k, e) in entries.iter().enumerate() {
        let cy = by + pad + row * k as i32 + row / 2;
        let gx0 = bx + pad;
        let gx1 = gx0 + glyph;
        let r = e.radius(m);
        let mid = ((gx0 + gx1) / 2, cy);
        match e.series.style {
            Style::Line => draw_polyline(root, vec![(gx0, cy), (gx1, cy)], e.color, false, m)?,
            Style::Dashed => draw_polyline(root, vec![(gx0, cy), (gx1, cy)], e.color, true, m)?,
            Style::Markers(mk) => draw_marker(root, mk, e.series.filled, e.color, r, m.lw, mid)?,
            Style::LineMarkers(mk) => {
                draw_polyline(root, vec![(gx0, cy), (gx1, cy)], e.color, false, m)?;
                draw_marker(root, mk, e.series.filled, e.color, r, m.lw, mid)?;
            }
        }
        draw_text(
            root,
            &e.series.label,
            &style,
            (gx1 + pad, cy),
            HPos::Left,
            VPos::Center,
        )?;
    }
    Ok(())
}

/// Index of the box (top-left corners `corners`, common size `size`) containing the
/// fewest `occupied` pixels; the first such box on ties.
fn emptiest(corners: &[(i32, i32)], (bw, bh): (i32, i32), occupied: &[(i32, i32)]) -> usize {
    let count = |&(x, y): &(i32, i32)| {
        occupied
            .iter()
            .filter(|&&(px, py)| px >= x && px <= x + bw && py >= y && py <= y + bh)
            .count()
    };
    let counts: Vec<usize> = corners.iter().map(count).collect();
    let best = counts.iter().copied().min().unwrap_or(0);
    counts.iter().position(|&c| c == best).unwrap_or(0)
}

/// Draws a colour-map panel: the points of `(x, y)` coloured by `value` (discs of
/// the cells' size when `sides` is given), with a colour bar at the right.
///
/// The steps: the colour scale, the colour bar's geometry (reserved before the
/// layout), the axes, the coloured points and the frame, the colour bar with its
/// ticks, then the value label beside it.
fn draw_color_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cell: &DrawingArea<DB, Shift>,
    axes: &Axes,
    (x, y, value, sides): (&[f64], &[f64], &[f64], &[f64]),
    value_label: &str,
    point_size: u32,
    m: &Metrics,
) -> Result<(), String> {
    let area = titled_cell(root, cell, &axes.title, m)?;
    let u: Vec<f64> = x.iter().map(|&v| to_axis(v, axes.log_x)).collect();
    let v: Vec<f64> = y.iter().map(|&v| to_axis(v, axes.log_y)).collect();
    let window = Window {
        x: axis_range(u.iter().copied(), axes.x_range, axes.log_x)?,
        y: axis_range(v.iter().copied(), axes.y_range, axes.log_y)?,
    };
    let scale = color_scale(value)?;
    let bar = color_bar_geometry(root, &area, scale, value_label, m)?;
    let lay = layout(root, &area, axes, window, m, true, bar.total)?;
    let chart = draw_axes(root, &area, axes, &lay, m)?;
    let rect = pixel_rect(chart.plotting_area());
    let inside: Vec<usize> = (0..u.len())
        .filter(|&i| lay.window.contains((u[i], v[i])))
        .collect();
    let px: Vec<(i32, i32)> = inside
        .iter()
        .map(|&i| chart.backend_coord(&(u[i], v[i])))
        .collect();
    let points = ColoredPoints {
        inside: &inside,
        px: &px,
        value,
        sides,
    };
    draw_colored_points(root, &points, rect, &lay.window, scale, point_size)?;
    draw_frame(root, rect, m.lw)?;
    let bar_rect = draw_color_bar(root, rect, &bar, scale, m)?;
    draw_value_label(root, bar_rect, &bar, value_label, m)
}

/// The colour scale of a colour map: exactly the value extent (padded only if
/// constant or empty); an error if the span is not finite.
fn color_scale(value: &[f64]) -> Result<(f64, f64), String> {
    let (vmin, vmax) = value
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &q| {
            (a.min(q), b.max(q))
        });
    let (vmin, vmax) = if vmin > vmax {
        (0.0, 1.0)
    } else if vmin == vmax {
        axis_range(std::iter::once(vmin), None, false)?
    } else {
        (vmin, vmax)
    };
    if !(vmax - vmin).is_finite() {
        return Err(format!(
            "colour values span {vmin} to {vmax}, too wide for one scale"
        ));
    }
    Ok((vmin, vmax))
}

/// The colour bar's geometry, reserved at the right of the panel cell.
struct ColorBar {
    /// The bar's ticks over the colour scale.
    ticks: Ticks,
    /// The widest tick label, in pixels.
    label_w: i32,
    /// The gap after the tick labels and after the value label.
    gap: i32,
    /// The width of the bar itself.
    bar_w: i32,
    /// The whole width reserved: the space before the bar, the bar and its text.
    total: i32,
}

/// Colour-bar geometry step: the bar's ticks and widths, reserved at the right
/// of `area`; an error if the cell is too narrow for the map and its bar.
fn color_bar_geometry<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    (vmin, vmax): (f64, f64),
    value_label: &str,
    m: &Metrics,
) -> Result<ColorBar, String> {
    let (ah_w, ah_h) = area.dim_in_pixel();
    let tick_style = font(m.tick);
    let ticks = axis_ticks(
        (vmin, vmax),
        false,
        ah_h as i32 - 4 * m.tick_len,
        2.6 * m.label,
    );
    let mut label_w = 0;
    for (_, s) in &ticks.major {
        label_w = label_w.max(text_width(root, s, &tick_style)?);
    }
    let gap = (0.3 * m.label).round() as i32;
    let bar_w = (1.1 * m.label).round() as i32;
    let bar_text = 2 * m.tick_len
        + label_w
        + gap
        + if value_label.is_empty() {
            0
        } else {
            (1.25 * m.label).round() as i32
        }
        + gap;
    let total = (1.2 * m.label).round() as i32 + bar_w + bar_text;
    if total + 40 >= ah_w as i32 {
        return Err(format!(
            "the panel cell of {ah_w} pixels is too narrow for a colour map with its \
             colour bar; use a larger Figure.panel_width"
        ));
    }
    Ok(ColorBar {
        ticks,
        label_w,
        gap,
        bar_w,
        total,
    })
}

/// The points of a colour map inside the plot window, in drawing order.
struct ColoredPoints<'a> {
    /// Indices (into `value` and `sides`) of the points inside the window.
    inside: &'a [usize],
    /// Pixel positions of the points inside, one per entry of `inside`.
    px: &'a [(i32, i32)],
    /// Values of all points (coloured on the scale).
    value: &'a [f64],
    /// Cell sides in data units of all points, or empty (plain markers).
    sides: &'a [f64],
}

/// Coloured-points step: each point's colour on the scale `(vmin, vmax)`, the
/// last point per pixel only; discs of its cell's size (over an underlay twice
/// as large) when cell sides are given, else pixels or discs of `point_size`.
fn draw_colored_points<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &ColoredPoints,
    rect: PixelRect,
    w: &Window,
    (vmin, vmax): (f64, f64),
    point_size: u32,
) -> Result<(), String> {
    let scale = 1.0 / (vmax - vmin);
    let (inside, px, value, sides) = (points.inside, points.px, points.value, points.sides);
    let r = point_size as i32;
    // Pixels per data unit (equal on both axes after the equal-aspect layout).
    let per_unit = f64::from(rect.x1 - rect.x0) / (w.x.1 - w.x.0);
    let keep = last_per_pixel(px, rect);
    // Where particles spread further apart than their cells say (a rarefied ring, whose
    // Lagrangian volumes lag the spacing), discs of the cells' size leave holes. An
    // underlay of discs twice as large fills them with the nearest particles' colours;
    // the discs of the cells' own size are drawn over it, so the field is unchanged
    // wherever the cells tile the plane (the edge of the cloud grows by one cell radius).
    if !sides.is_empty() {
        for &k in &keep {
            let color = viridis((value[inside[k]] - vmin) * scale);
            let rad = (1.44 * sides[inside[k]] * per_unit)
                .ceil()
                .max(f64::from(r))
                .max(1.0) as i32;
            root.draw(&Circle::new(px[k], rad, color.filled())).msg()?;
        }
    }
    for k in keep {
        let color = viridis((value[inside[k]] - vmin) * scale);
        if let Some(&side) = sides.get(inside[k]) {
            // A filled disc through the corners of the particle's square cell (radius
            // side/√2, rounded up), so cells of any orientation leave no gap.
            let rad = (0.72 * side * per_unit).ceil().max(f64::from(r)).max(1.0) as i32;
            root.draw(&Circle::new(px[k], rad, color.filled())).msg()?;
        } else if r == 0 {
            root.draw(&Pixel::new(px[k], color)).msg()?;
        } else {
            root.draw(&Circle::new(px[k], r, color.filled())).msg()?;
        }
    }
    Ok(())
}

/// Colour-bar step: the bar spans the plot's height (`rect`), one rectangle per
/// pixel row, framed, with its ticks and tick labels; returns the bar's rectangle.
fn draw_color_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: PixelRect,
    geom: &ColorBar,
    (vmin, vmax): (f64, f64),
    m: &Metrics,
) -> Result<PixelRect, String> {
    let scale = 1.0 / (vmax - vmin);
    let tick_style = font(m.tick);
    let bx0 = rect.x1 + (1.2 * m.label).round() as i32;
    let bar = PixelRect {
        x0: bx0,
        y0: rect.y0,
        x1: bx0 + geom.bar_w,
        y1: rect.y1,
    };
    let rows = bar.height().max(1);
    for row in 0..rows {
        let t = 1.0 - (row as f64 + 0.5) / rows as f64;
        let yy = bar.y0 + row as i32;
        root.draw(&Rectangle::new(
            [(bar.x0, yy), (bar.x1 - 1, yy + 1)],
            viridis(t).filled(),
        ))
        .msg()?;
    }
    draw_frame(root, bar, m.lw)?;
    let to_py = |val: f64| {
        let t = (val - vmin) * scale;
        (f64::from(bar.y1 - 1) - t * f64::from(bar.y1 - 1 - bar.y0)).round() as i32
    };
    for (val, s) in &geom.ticks.major {
        if *val < vmin || *val > vmax {
            continue;
        }
        let py = to_py(*val);
        root.draw(&PathElement::new(
            vec![(bar.x1 - 1, py), (bar.x1 - 1 + m.tick_len, py)],
            BLACK.stroke_width(m.lw),
        ))
        .msg()?;
        draw_text(
            root,
            s,
            &tick_style,
            (bar.x1 + 2 * m.tick_len, py),
            HPos::Left,
            VPos::Center,
        )?;
    }
    Ok(bar)
}

/// Value-label step: `value_label` (if any) rotated beside the colour bar
/// `bar`, past its tick labels.
fn draw_value_label<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bar: PixelRect,
    geom: &ColorBar,
    value_label: &str,
    m: &Metrics,
) -> Result<(), String> {
    if value_label.is_empty() {
        return Ok(());
    }
    let lx = bar.x1 + 2 * m.tick_len + geom.label_w + geom.gap + (0.6 * m.label).round() as i32;
    let style = font(m.label).transform(FontTransform::Rotate270);
    root.draw(&Text::new(
        value_label.to_string(),
        (lx, (bar.y0 + bar.y1) / 2),
        style.pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .msg()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp_stem(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sphmood-plot-test-{}", std::process::id()));
        dir.join(name)
    }

    /// Removes a passing test's output (a failing test leaves it for inspection).
    fn clean(files: &[PathBuf]) {
        for f in files {
            let _ = std::fs::remove_file(f);
        }
    }

    #[test]
    fn nice_linear_ticks() {
        let t = linear_ticks(0.0, 1.0, 6);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = linear_ticks(-0.6, 0.6, 7);
        assert_eq!(t.first().map(|t| t.1.as_str()), Some("-0.6"));
        assert!(t.iter().any(|t| t.1 == "0"));
        let t = linear_ticks(1.0e-5, 3.0e-5, 5);
        assert_eq!(t.first().map(|t| t.1.as_str()), Some("1.0×10⁻⁵"));
    }

    #[test]
    fn decade_ticks_are_powers_of_ten() {
        let t = log_ticks(-8.3, -1.7, 8);
        let labels: Vec<&str> = t.major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(
            labels,
            ["10⁻⁸", "10⁻⁷", "10⁻⁶", "10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²"]
        );
        // Minor ticks at 2..9 per decade inside the range.
        assert!(
            t.minor
                .iter()
                .any(|&u| (u - (2f64.log10() - 8.0)).abs() < 1e-12)
        );
        // Many decades: every second (or more) decade labelled.
        let t = log_ticks(-12.0, 0.0, 5);
        assert!(t.major.len() <= 5 && t.major.len() >= 2);
        // Short range: 1-2-5 ticks, plain labels.
        let t = log_ticks(2.0f64.log10(), 60.0f64.log10(), 8);
        let labels: Vec<&str> = t.major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["2", "5", "10", "20", "50"]);
    }

    #[test]
    fn clipping_splits_polyline() {
        let w = Window {
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        };
        let pieces = clip_polyline(&[(0.5, 0.5), (2.0, 0.5), (2.0, 0.7), (0.5, 0.7)], &w);
        assert_eq!(
            pieces,
            vec![vec![(0.5, 0.5), (1.0, 0.5)], vec![(1.0, 0.7), (0.5, 0.7)]]
        );
    }

    #[test]
    fn last_per_pixel_keeps_last() {
        let rect = PixelRect {
            x0: 0,
            y0: 0,
            x1: 10,
            y1: 10,
        };
        let keep = last_per_pixel(&[(1, 1), (2, 2), (1, 1), (3, 3)], rect);
        assert_eq!(keep, vec![1, 2, 3]);
    }

    fn sod_like(n: usize) -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let y = x
            .iter()
            .map(|&x| 0.5625 - 0.4375 * ((x - 0.5) * 40.0).tanh())
            .collect();
        (x, y)
    }

    /// A 2 × 2 figure: line + filled circles + empty squares, a log–log panel with
    /// line-markers and a dashed slope, a cross scatter and a dot scatter.
    fn demo_figure() -> Figure {
        let (x, y) = sod_like(60);
        let exact: Vec<f64> = x
            .iter()
            .map(|&x| if x < 0.5 { 1.0 } else { 0.125 })
            .collect();
        let n = [100.0, 200.0, 400.0, 800.0, 1600.0];
        let profile = Panel::Xy {
            axes: Axes::new("Density", "position x", "density ρ"),
            series: vec![
                Series::new("exact", x.clone(), exact, Style::Line).with_color(2),
                Series::new("MOOD", x.clone(), y.clone(), Style::Markers(Marker::Circle))
                    .with_color(0),
                Series::new("base", x.clone(), y.clone(), Style::Markers(Marker::Square))
                    .with_color(1)
                    .with_filled(false),
            ],
            legend: true,
            guides: vec![],
        };
        let convergence = Panel::Xy {
            axes: Axes::new("Convergence", "particles N", "entropy error").log_log(),
            series: vec![
                Series::new(
                    "base",
                    n.to_vec(),
                    n.iter().map(|n| 0.3 / n).collect(),
                    Style::LineMarkers(Marker::Square),
                )
                .with_filled(false),
                Series::new(
                    "order 2",
                    n.to_vec(),
                    n.iter().map(|n| 1e-2 / (n * n)).collect(),
                    Style::Dashed,
                ),
            ],
            legend: true,
            guides: vec![],
        };
        let crosses = Panel::Xy {
            axes: Axes::new("", "r", "p"),
            series: vec![Series::new(
                "x",
                x.clone(),
                y.clone(),
                Style::Markers(Marker::Cross),
            )],
            legend: false,
            guides: vec![],
        };
        let dots = Panel::Xy {
            axes: Axes::new("Dots", "r", "u"),
            series: vec![Series::new("", x, y, Style::LineMarkers(Marker::Dot))],
            legend: true,
            guides: vec![],
        };
        Figure {
            title: Some("Figure title".into()),
            ..Figure::new(vec![profile, convergence, crosses, dots], 2)
        }
        .with_cells(400, 300)
    }

    impl Figure {
        fn with_cells(mut self, w: u32, h: u32) -> Self {
            self.panel_width = w;
            self.panel_height = h;
            self
        }
    }

    fn count_color(img: &image::RgbImage, (r, g, b): (u8, u8, u8)) -> usize {
        img.pixels().filter(|p| p.0 == [r, g, b]).count()
    }

    #[test]
    fn multi_panel_figure_writes_png_and_svg() {
        let stem = tmp_stem("multi");
        let fig = demo_figure();
        let files = save(&fig, &stem).expect("figure renders");
        assert_eq!(
            files,
            vec![
                with_suffix(&stem, "png"),
                with_suffix(&stem, "svg"),
                with_suffix(&stem, "pdf")
            ]
        );

        let img = image::open(&files[0]).expect("PNG decodes").to_rgb8();
        let k = png_scale(&fig);
        assert_eq!(k, 3.0);
        let (w, h) = figure_size(&scaled(&fig, k), k);
        assert_eq!((img.width(), img.height()), (w, h));
        assert_eq!((w, h), (2400, 1800 + title_height(&scaled(&fig, k), k)));
        // Filled blue circles and red square outlines are drawn in their exact colours.
        assert!(count_color(&img, PALETTE[0]) > 500, "blue markers missing");
        assert!(count_color(&img, PALETTE[1]) > 300, "red markers missing");
        // The title strip holds dark text pixels, and only near its centre.
        let th = title_height(&scaled(&fig, k), k);
        let dark: Vec<u32> = (0..th)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 80))
            .map(|(x, _)| x)
            .collect();
        assert!(
            dark.len() > 50,
            "title text not rendered: {} dark pixels",
            dark.len()
        );
        assert!(dark.iter().all(|&x| x > w / 4 && x < 3 * w / 4));

        let svg = std::fs::read_to_string(&files[1]).expect("SVG written");
        assert!(svg.starts_with("<svg"));
        for text in [
            "position x",
            "density ρ",
            "particles N",
            "Figure title",
            "10⁻⁵",
            "0.5",
        ] {
            assert!(
                svg.contains(&format!(">\n{text}\n</text>")),
                "SVG lacks text {text:?}"
            );
        }
        assert!(svg.contains("font-family=\"sans-serif\""));
        clean(&files);
    }

    #[test]
    fn nan_is_rejected_naming_panel_and_series() {
        let stem = tmp_stem("nan");
        let mut fig = demo_figure();
        if let Panel::Xy { series, .. } = &mut fig.panels[1] {
            series[1].y[3] = f64::NAN;
        }
        let err = save(&fig, &stem).unwrap_err();
        match &err {
            PlotError::BadValue {
                panel,
                series,
                field,
                index,
                ..
            } => {
                assert_eq!(
                    (*panel, series.as_str(), *field, *index),
                    (1, "order 2", "y", 3)
                );
            }
            other => panic!("wrong error {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("Convergence") && msg.contains("order 2") && msg.contains("y[3]"));
        assert!(
            !with_suffix(&stem, "png").exists(),
            "nothing may be written"
        );
    }

    #[test]
    fn non_positive_on_log_axis_is_rejected() {
        let mut fig = demo_figure();
        if let Panel::Xy { series, .. } = &mut fig.panels[1] {
            series[0].x[0] = 0.0;
        }
        let err = save(&fig, &tmp_stem("logzero")).unwrap_err();
        assert!(
            matches!(
                err,
                PlotError::BadValue {
                    panel: 1,
                    field: "x",
                    index: 0,
                    ..
                }
            ),
            "{err:?}"
        );
        // The same data on a linear axis is fine.
        let (mut s, dropped) = Series::new(
            "s",
            vec![0.0, 1.0, f64::INFINITY],
            vec![1.0, 2.0, 3.0],
            Style::Line,
        )
        .finite_only(&Axes::default());
        assert_eq!((s.x.clone(), dropped), (vec![0.0, 1.0], 1));
        s.y.push(4.0);
        let (t, dropped) = s.finite_only(&Axes::new("", "", "").log_log());
        assert_eq!((t.x, t.y, dropped), (vec![1.0], vec![2.0], 2));
    }

    #[test]
    fn bad_settings_are_rejected() {
        let base = demo_figure();
        let mut f = base.clone();
        f.columns = 0;
        assert!(
            matches!(save(&f, &tmp_stem("b1")), Err(PlotError::InvalidArgument(m)) if m.contains("columns"))
        );
        let mut f = base.clone();
        f.panel_width = 10;
        assert!(
            matches!(save(&f, &tmp_stem("b2")), Err(PlotError::InvalidArgument(m)) if m.contains("panel_width"))
        );
        let mut f = base.clone();
        if let Panel::Xy { series, .. } = &mut f.panels[0] {
            series[0].color = Some(8);
        }
        assert!(
            matches!(save(&f, &tmp_stem("b3")), Err(PlotError::InvalidArgument(m)) if m.contains("color"))
        );
        let mut f = base.clone();
        if let Panel::Xy { series, .. } = &mut f.panels[0] {
            series[0].y.pop();
        }
        assert!(
            matches!(save(&f, &tmp_stem("b4")), Err(PlotError::InvalidArgument(m)) if m.contains("same length"))
        );
        let mut f = base;
        if let Panel::Xy { axes, .. } = &mut f.panels[1] {
            axes.x_range = Some((-1.0, 10.0));
        }
        assert!(
            matches!(save(&f, &tmp_stem("b5")), Err(PlotError::InvalidArgument(m)) if m.contains("x_range"))
        );
    }

    /// Particles on a disc of radius 1 at the origin, value = radius.
    fn disc(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut out = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let r = ((i as f64 + 0.5) / n as f64).sqrt();
            let th = golden * i as f64;
            out.0.push(r * th.cos());
            out.1.push(r * th.sin());
            out.2.push(r);
        }
        out
    }

    #[test]
    fn color_map_renders_with_equal_aspect_and_colour_bar() {
        let (x, y, value) = disc(4000);
        // A wide cell: equal aspect must widen x, so the disc stays round.
        let fig = Figure::new(
            vec![Panel::ColorMap {
                axes: Axes::new("Disc", "x", "y"),
                x,
                y,
                value,
                cell: vec![],
                value_label: "radius".into(),
                point_size: 2,
            }],
            1,
        )
        .with_cells(700, 400);
        let files = save(&fig, &tmp_stem("cmap")).expect("colour map renders");
        let img = image::open(&files[0]).expect("PNG decodes").to_rgb8();
        // Pixels of the scatter: strongly coloured (not grey, not white) and left of the bar.
        let is_colour = |p: &image::Rgb<u8>| {
            let [r, g, b] = p.0;
            let (mx, mn) = (r.max(g).max(b), r.min(g).min(b));
            mx - mn > 60
        };
        let bar_x0 = (0..img.width())
            .rev()
            .find(|&x| {
                (0..img.height())
                    .filter(|&y| is_colour(img.get_pixel(x, y)))
                    .count()
                    > 200
            })
            .expect("colour bar present");
        let mut bbox = (u32::MAX, u32::MAX, 0, 0);
        let mut ncol = 0;
        for (x, y, p) in img.enumerate_pixels() {
            if f64::from(x + 40) * 1.0 < f64::from(bar_x0) - 40.0 * png_scale(&fig) && is_colour(p)
            {
                ncol += 1;
                bbox = (bbox.0.min(x), bbox.1.min(y), bbox.2.max(x), bbox.3.max(y));
            }
        }
        assert!(ncol > 20_000, "scatter too sparse: {ncol}");
        let (bw, bh) = (bbox.2 - bbox.0, bbox.3 - bbox.1);
        assert!(bw.abs_diff(bh) <= 3, "disc not round: {bw} x {bh}");
        // Both ends of the viridis scale appear in the colour bar.
        let near = |p: &image::Rgb<u8>, c: (u8, u8, u8)| {
            p.0[0].abs_diff(c.0) < 8 && p.0[1].abs_diff(c.1) < 8 && p.0[2].abs_diff(c.2) < 8
        };
        let column: Vec<&image::Rgb<u8>> = (0..img.height())
            .map(|y| img.get_pixel(bar_x0 - 3, y))
            .collect();
        assert!(column.iter().any(|p| near(p, VIRIDIS[0])));
        assert!(column.iter().any(|p| near(p, VIRIDIS[8])));
        let svg = std::fs::read_to_string(&files[1]).expect("SVG written");
        assert!(svg.contains(">\nradius\n</text>") && svg.contains("<circle"));
        clean(&files);
    }

    #[test]
    fn legend_goes_to_emptiest_corner() {
        let corners = [(90, 0), (0, 0), (90, 90), (0, 90)];
        let occupied = [(95, 5), (5, 5), (95, 95), (96, 96)];
        assert_eq!(emptiest(&corners, (10, 10), &occupied), 3);
        assert_eq!(emptiest(&corners, (10, 10), &[]), 0);
    }

    #[test]
    fn fixed_ticks_label_exactly_the_given_values_inside_the_range() {
        // N = 100 … 800 on a log axis: automatic ticks label 100, 200, 500 only.
        let range = (90f64.log10(), 880f64.log10());
        let auto = log_ticks(range.0, range.1, 8);
        let labels: Vec<&str> = auto.major.iter().map(|t| t.1.as_str()).collect();
        assert!(!labels.contains(&"400"), "{labels:?}");
        let t = fixed_ticks(
            &[800.0, 100.0, 200.0, 400.0, 400.0, 5000.0, 0.0, f64::NAN],
            range,
            true,
            auto.minor.clone(),
        );
        let labels: Vec<&str> = t.major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["100", "200", "400", "800"]);
        assert!((t.major[2].0 - 400f64.log10()).abs() < 1e-15);
        // Minor ticks at a labelled value are dropped, the others kept.
        assert!(t.minor.iter().all(|u| (u - 200f64.log10()).abs() > 1e-9));
        assert!(t.minor.iter().any(|u| (u - 300f64.log10()).abs() < 1e-9));
        // A linear axis takes the values as they are.
        let t = fixed_ticks(&[1.0, 2.5], (0.0, 3.0), false, vec![]);
        assert_eq!(
            t.major,
            vec![(1.0, "1".to_string()), (2.5, "2.5".to_string())]
        );
    }

    #[test]
    fn log_labels_are_superscript_powers_of_ten() {
        assert_eq!(log_label(1, -3, false), "10⁻³");
        assert_eq!(log_label(1, 12, false), "10¹²");
        assert_eq!(log_label(2, 4, false), "2×10⁴");
        assert_eq!(log_label(5, -2, true), "0.05");
        assert_eq!(scientific_label(1.5e-5, 1), "1.5×10⁻⁵");
        assert_eq!(scientific_label(-2.0e6, 0), "-2×10⁶");
        // No tick label of any kind carries an "e" exponent or a middle dot.
        let t = log_ticks(2.9, 4.9, 8);
        for (_, l) in t.major.iter().chain(&linear_ticks(1e-6, 9e-6, 6)) {
            assert!(!l.contains('e') && !l.contains('·'), "{l}");
        }
    }

    #[test]
    fn legend_takes_a_free_corner_or_none() {
        let rect = PixelRect {
            x0: 0,
            y0: 0,
            x1: 200,
            y1: 100,
        };
        // Data along the top edge, right half: upper right is taken, upper left free.
        let top_right: Vec<(i32, i32)> = (100..200).map(|x| (x, 10)).collect();
        assert_eq!(
            free_corner(rect, (60, 30), 5, 4, &top_right),
            Some((5, 5)),
            "upper left"
        );
        // A point just outside the box but within the margin also blocks a corner.
        assert_eq!(
            free_corner(rect, (60, 30), 5, 4, &[(66, 20)]),
            Some((135, 5))
        );
        assert_eq!(
            free_corner(rect, (60, 30), 5, 4, &[(66, 20), (140, 10)]),
            Some((135, 65)),
            "lower right"
        );
        // Data in all four corners: no corner, the legend goes outside.
        let everywhere = [(10, 10), (190, 10), (10, 90), (190, 90)];
        assert_eq!(free_corner(rect, (60, 30), 5, 4, &everywhere), None);
        // A legend larger than the plot never fits inside.
        assert_eq!(free_corner(rect, (300, 30), 5, 4, &[]), None);
    }

    #[test]
    fn slope_triangle_stays_inside_and_off_the_data() {
        let rect = PixelRect {
            x0: 100,
            y0: 50,
            x1: 700,
            y1: 450,
        };
        // A falling line from top left to bottom right (pixel slope 2/3).
        let line: Vec<(i32, i32)> = (0..=60).map(|k| (100 + 10 * k, 50 + 20 * k / 3)).collect();
        for s in [2.0 / 3.0, 2.0, 0.2] {
            let tri = place_triangle(&line, s, 80, 10, (40, 14), rect, &line).expect("fits");
            for p in [tri.a, tri.b, tri.corner, tri.label] {
                assert!(
                    p.0 > rect.x0 && p.0 < rect.x1 && p.1 > rect.y0 && p.1 < rect.y1,
                    "{p:?} outside for slope {s}"
                );
            }
            assert!(
                !line.iter().any(|&p| tri.contains(p)),
                "triangle covers the line for slope {s}: {tri:?}"
            );
            // The hypotenuse has the requested slope (to rounding).
            let got = f64::from(tri.b.1 - tri.a.1) / f64::from(tri.b.0 - tri.a.0);
            assert!((got - s).abs() < 0.05 * s.max(0.3), "slope {got} for {s}");
        }
        // An anchor on the plot's edge still yields a triangle inside the plot.
        let tri = place_triangle(&[(690, 440), (400, 250)], 1.0, 80, 10, (40, 14), rect, &[]);
        let tri = tri.expect("fits");
        assert!(tri.a.0 >= 102 && tri.b.0 <= 697 && tri.corner.1 <= 447);
        // Nowhere to go: a plot smaller than the triangle.
        let tiny = PixelRect {
            x0: 0,
            y0: 0,
            x1: 20,
            y1: 20,
        };
        assert_eq!(
            place_triangle(&[(10, 10)], 1.0, 80, 10, (40, 14), tiny, &[]),
            None
        );
    }

    #[test]
    fn png_is_print_wide_and_pdf_is_written() {
        let stem = tmp_stem("wide");
        let mut fig = demo_figure();
        if let Panel::Xy { guides, .. } = &mut fig.panels[1] {
            guides.push(SlopeGuide::new(-1.0, "order 1").near(0, Some(0)));
        }
        let files = save(&fig, &stem).expect("figure renders");
        assert_eq!(files.len(), 3);
        let img = image::open(&files[0]).expect("PNG decodes").to_rgb8();
        assert!(img.width() >= MIN_PNG_WIDTH, "PNG {} px wide", img.width());
        let k = png_scale(&fig);
        assert_eq!(
            (img.width(), img.height()),
            figure_size(&scaled(&fig, k), k)
        );
        let pdf = std::fs::read(&files[2]).expect("PDF written");
        assert!(pdf.starts_with(b"%PDF-"), "not a PDF");
        assert!(
            pdf.len() > 2000,
            "PDF suspiciously small: {} bytes",
            pdf.len()
        );
        let svg = std::fs::read_to_string(&files[1]).expect("SVG written");
        assert!(svg.contains(">\norder 1\n</text>"), "slope label missing");
        if std::env::var_os("SPHMOOD_KEEP_FIGURES").is_none() {
            clean(&files);
        }
    }

    #[test]
    fn cell_map_has_no_holes_where_particles_spread() {
        // Cells equal to the spacing, and cells half the spacing (volumes that lag the
        // spread of the particles, as in BWP1's rarefied ring).
        cell_map_without_holes(1.0, "cells");
        cell_map_without_holes(0.5, "cells-half");
    }

    fn cell_map_without_holes(cell_over_spacing: f64, name: &str) {
        // Rings of particles whose spacing grows with radius, as in a blast's rarefied
        // ring; each particle's cell is `cell_over_spacing` times its spacing.
        let (mut x, mut y, mut value, mut cell) = (
            vec![0.0],
            vec![0.0],
            vec![0.0],
            vec![0.02 * cell_over_spacing],
        );
        let mut r = 0.02;
        while r < 1.0 {
            let dr = 0.02 + 0.06 * r;
            let n = (std::f64::consts::TAU * r / dr).ceil() as usize;
            for k in 0..n {
                let th = std::f64::consts::TAU * k as f64 / n as f64;
                x.push(r * th.cos());
                y.push(r * th.sin());
                value.push(r);
                cell.push(dr * cell_over_spacing);
            }
            r += dr;
        }
        let fig = Figure::new(
            vec![Panel::ColorMap {
                axes: Axes::new("rings", "x", "y"),
                x,
                y,
                value,
                cell,
                value_label: "r".into(),
                point_size: 0,
            }],
            1,
        )
        .with_cells(500, 400);
        let files = save_png(&fig, &tmp_stem(name)).expect("renders");
        let img = image::open(&files[0]).expect("PNG decodes").to_rgb8();
        // The disc's bounding box: extent of strongly coloured pixels left of the bar.
        let colour = |p: &image::Rgb<u8>| {
            let [r, g, b] = p.0;
            r.max(g).max(b) - r.min(g).min(b) > 40
        };
        let w = img.width();
        let cols: Vec<u32> = (0..w * 3 / 4)
            .filter(|&x| (0..img.height()).any(|y| colour(img.get_pixel(x, y))))
            .collect();
        let (x0, x1) = (cols[0], *cols.last().unwrap());
        let (cx, rad) = ((x0 + x1) / 2, (x1 - x0) / 2);
        let rows: Vec<u32> = (0..img.height())
            .filter(|&y| colour(img.get_pixel(cx, y)))
            .collect();
        let cy = (rows[0] + rows.last().unwrap()) / 2;
        // Every pixel within 90 % of the radius is coloured: no white speckles.
        let mut holes = 0;
        for yy in cy - rad..=cy + rad {
            for xx in cx - rad..=cx + rad {
                let d = (f64::from(xx) - f64::from(cx)).hypot(f64::from(yy) - f64::from(cy));
                if d < 0.9 * f64::from(rad) && !colour(img.get_pixel(xx, yy)) {
                    holes += 1;
                }
            }
        }
        assert!(rad > 300, "{name}: disc too small: radius {rad} px");
        assert_eq!(
            holes, 0,
            "{name}: {holes} uncoloured pixels inside the disc"
        );
        if std::env::var_os("SPHMOOD_KEEP_FIGURES").is_none() {
            clean(&files);
        }
    }

    #[test]
    fn bad_marker_size_and_guide_are_rejected() {
        let mut f = demo_figure();
        if let Panel::Xy { series, .. } = &mut f.panels[0] {
            series[1].size = 0.0;
        }
        assert!(
            matches!(save(&f, &tmp_stem("b6")), Err(PlotError::InvalidArgument(m)) if m.contains("size"))
        );
        let mut f = demo_figure();
        if let Panel::Xy { guides, .. } = &mut f.panels[1] {
            guides.push(SlopeGuide::new(-1.0, "x").near(9, None));
        }
        assert!(
            matches!(save(&f, &tmp_stem("b7")), Err(PlotError::InvalidArgument(m)) if m.contains("slope guide"))
        );
    }

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(0.5), RGBColor(0x26, 0x82, 0x8e));
    }

    #[test]
    #[ignore = "long: run in release"]
    fn color_map_150k_particles_renders() {
        // A blast-sized map (paper resolution) renders to PNG and SVG; its speed is
        // a benchmark's business, not a test's (no wall-time assertion here).
        let (x, y, value) = disc(150_000);
        let fig = Figure::new(
            vec![Panel::ColorMap {
                axes: Axes::new("150k", "x", "y"),
                x,
                y,
                value,
                cell: vec![],
                value_label: "radius".into(),
                point_size: 1,
            }],
            1,
        )
        .with_cells(1200, 1000);
        let files = save(&fig, &tmp_stem("cmap150k")).expect("renders");
        let img = image::open(&files[0]).expect("PNG decodes").to_rgb8();
        assert!(img.width() >= 2400, "PNG {} px wide", img.width());
        assert!(files.iter().all(|f| f.exists()), "{files:?}");
        clean(&files);
    }
}
