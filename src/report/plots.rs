//! A small generic figure renderer: x-y series in, `<stem>.png` and
//! `<stem>.svg` out.
//!
//! Data only: a [`Figure`] holds labelled point lists ([`Series`]), axis
//! labels, optional fixed ranges and a few note lines ("E = 12.3 kPa") drawn
//! in a corner box. [`save`] renders it twice (bitmap and vector) with
//! `plotters`, using the embedded DejaVu Sans font (`assets/DejaVuSans.ttf`,
//! rendered by the pure-Rust `ab_glyph`), so nothing depends on system fonts.
//!
//! Conventions:
//! - Non-finite points (NaN, ±inf) are skipped; in a line they leave a gap
//!   instead of joining the neighbours across the missing value.
//! - A range not given is computed from the finite points of all series,
//!   widened by 5 % of its span on each side; a degenerate range (one point,
//!   all values equal) is widened by 5 % of the value (or ±1 around zero).
//! - Colours come from the Okabe-Ito palette (colour-blind safe), in order
//!   unless a series names a palette index.
//! - The legend sits in the upper right corner of the plotting area, the
//!   notes box in the upper left.
//! - Files are written atomically: rendered to `<stem>.tmp.png` /
//!   `<stem>.tmp.svg` in the same directory and renamed onto the final names
//!   only when both renderings succeeded, so a failure leaves no half-written
//!   plot and keeps an older one.

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The embedded font (DejaVu Sans, Bitstream Vera licence; see
/// `assets/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Font family name the renderer asks `plotters` for.
pub(crate) const FAMILY: &str = "sans-serif";

/// Okabe-Ito palette, reordered so that the first colours are the most
/// distinct on white (yellow last: weak contrast on white).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
    RGBColor(0xF0, 0xE4, 0x42), // yellow
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Solid line through the points in order.
    Line,
    /// Dashed line through the points in order.
    Dashed,
    /// A small filled circle at every point, no line.
    Markers,
    /// One big outlined marker per point, e.g. a peak.
    Highlight,
}

/// One labelled set of points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Points `(x, y)` in drawing order; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
    /// Palette index (taken modulo the palette length); `None` takes the
    /// next colour in order.
    pub color: Option<usize>,
}

impl Series {
    /// A series with the next palette colour.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Series {
            label: label.into(),
            points,
            style,
            color: None,
        }
    }

    /// Same series with a fixed palette index.
    pub fn color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// A 2-D figure: axes, series, notes and output size in pixels.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Text lines drawn in a box in the upper left corner of the plot.
    pub notes: Vec<String>,
    /// Fixed x range `(min, max)`; `None` = from the data with a 5 % margin.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(min, max)`; `None` = from the data with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Output width in pixels (PNG; the SVG uses the same user units).
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
}

impl Figure {
    /// An empty 900 x 600 figure.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            notes: Vec::new(),
            x_range: None,
            y_range: None,
            width: 900,
            height: 600,
        }
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Adds a line to the notes box.
    pub fn note(mut self, s: impl Into<String>) -> Self {
        self.notes.push(s.into());
        self
    }

    /// Error with the figure's title as context.
    fn err(&self, what: impl std::fmt::Display) -> Error {
        Error::Other(format!("figure \"{}\": {what}", self.title))
    }
}

/// Writes `<stem>.png` and `<stem>.svg` (the suffixes are appended to
/// `stem`, any dot in it is kept) and returns both paths, PNG first.
///
/// Both are rendered to temporary names in the same directory first and
/// renamed only when both renderings succeeded; on error the temporary
/// files are removed and existing outputs are left as they were (except
/// if the second rename fails after the first succeeded, which leaves a
/// new PNG beside an old SVG).
pub fn save(fig: &Figure, stem: &Path) -> Result<[PathBuf; 2]> {
    register_font().map_err(|e| fig.err(e))?;
    if stem.file_name().is_none() {
        return Err(fig.err(format!("output stem {} has no file name", stem.display())));
    }
    if fig.width < 16 || fig.height < 16 {
        return Err(fig.err(format!(
            "size {} x {} px is too small (at least 16 x 16)",
            fig.width, fig.height
        )));
    }
    let ranges = Ranges::of(fig)?;

    let png = with_suffix(stem, ".png");
    let svg = with_suffix(stem, ".svg");
    let tmp_png = with_suffix(stem, ".tmp.png");
    let tmp_svg = with_suffix(stem, ".tmp.svg");

    let written = write_temps(fig, &ranges, &tmp_png, &tmp_svg).and_then(|()| {
        std::fs::rename(&tmp_png, &png).map_err(|e| Error::io(&png, e))?;
        std::fs::rename(&tmp_svg, &svg).map_err(|e| Error::io(&svg, e))
    });
    if written.is_err() {
        remove_if_present(&tmp_png);
        remove_if_present(&tmp_svg);
    }
    written.map(|()| [png, svg])
}

/// Renders the SVG (in memory, then one write) and the PNG to their
/// temporary names.
fn write_temps(fig: &Figure, r: &Ranges, tmp_png: &Path, tmp_svg: &Path) -> Result<()> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (fig.width, fig.height)).into_drawing_area();
        draw(fig, r, &root).map_err(|e| fig.err(format!("SVG rendering: {e}")))?;
        root.present()
            .map_err(|e| fig.err(format!("SVG rendering: {e}")))?;
    }
    std::fs::write(tmp_svg, text).map_err(|e| Error::io(tmp_svg, e))?;

    // The bitmap backend picks the encoder from the extension (".png") and
    // writes the file on `present`.
    let root = BitMapBackend::new(tmp_png, (fig.width, fig.height)).into_drawing_area();
    draw(fig, r, &root).map_err(|e| fig.err(format!("PNG rendering: {e}")))?;
    root.present()
        .map_err(|e| fig.err(format!("writing {}: {e}", tmp_png.display())))?;
    Ok(())
}

fn remove_if_present(path: &Path) {
    // Best effort: the file may never have been created.
    let _ = std::fs::remove_file(path);
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Registers the embedded font with `plotters` once per process.
pub(crate) fn register_font() -> std::result::Result<(), String> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_BYTES)
            .map_err(|_| "embedded font DejaVuSans.ttf could not be parsed".to_string())
    })
    .clone()
}

/// Axis ranges of a figure.
#[derive(Debug, Clone, Copy)]
struct Ranges {
    x: (f64, f64),
    y: (f64, f64),
}

impl Ranges {
    fn of(fig: &Figure) -> Result<Ranges> {
        let mut lo = (f64::INFINITY, f64::INFINITY);
        let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut any = false;
        for &(x, y) in fig.series.iter().flat_map(|s| s.points.iter()) {
            if x.is_finite() && y.is_finite() {
                any = true;
                lo = (lo.0.min(x), lo.1.min(y));
                hi = (hi.0.max(x), hi.1.max(y));
            }
        }
        if !any {
            return Err(fig.err("no finite point to plot"));
        }
        let x = match fig.x_range {
            Some(r) => checked(fig, "x_range", r)?,
            None => padded(lo.0, hi.0),
        };
        let y = match fig.y_range {
            Some(r) => checked(fig, "y_range", r)?,
            None => padded(lo.1, hi.1),
        };
        if !(x.0.is_finite() && x.1.is_finite() && y.0.is_finite() && y.1.is_finite()) {
            return Err(fig.err("data range overflows f64"));
        }
        Ok(Ranges { x, y })
    }

    fn contains(&self, (x, y): (f64, f64)) -> bool {
        (self.x.0..=self.x.1).contains(&x) && (self.y.0..=self.y.1).contains(&y)
    }
}

fn checked(fig: &Figure, name: &str, (a, b): (f64, f64)) -> Result<(f64, f64)> {
    if a.is_finite() && b.is_finite() && a < b {
        Ok((a, b))
    } else {
        Err(fig.err(format!("{name} = ({a}, {b}) must be finite with min < max")))
    }
}

/// `[lo, hi]` widened by 5 % of the span; a (near-)zero span is widened by
/// 5 % of the magnitude, or by 1 around zero.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    let pad = if span > 1e-12 * scale {
        0.05 * span
    } else if scale > 0.0 {
        0.05 * scale
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

/// A short tick label: plain decimals for magnitudes in [1e-3, 1e5),
/// otherwise `1.5e-6`; at most 6 significant digits, trailing zeros
/// dropped, and rounding noise (below 1e-9 of the axis span) shown as `0`.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let a = v.abs();
    if a == 0.0 || a < 1e-9 * span.abs() {
        return "0".to_string();
    }
    if (1e-3..1e5).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).clamp(0, 9) as usize;
        trim_zeros(format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{e}", trim_zeros(m.to_string()))
    }
}

fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Parts of a polyline inside the axis box (Liang-Barsky per segment):
/// plotters would otherwise clamp outside points onto the frame and draw
/// lines along it. A run leaving the box and coming back is split.
fn clip_polyline(run: &[(f64, f64)], r: &Ranges) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    if run.len() == 1 {
        if r.contains(run[0]) {
            out.push(run.to_vec());
        }
        return out;
    }
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((c, d)) => {
                if cur.last() != Some(&c) && !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
                if cur.is_empty() {
                    cur.push(c);
                }
                cur.push(d);
            }
            None => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// [`clip_polyline`] for a box given by its x and y ranges (shared with
/// the multi-panel renderer).
pub(crate) fn clip_to_box(
    run: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    clip_polyline(run, &Ranges { x, y })
}

/// The part of segment `a`-`b` inside the axis box, endpoints kept exact
/// when they are inside.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: &Ranges) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.x.0),
        (dx, r.x.1 - a.0),
        (-dy, a.1 - r.y.0),
        (dy, r.y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    let c = if t0 == 0.0 { a } else { at(t0) };
    let d = if t1 == 1.0 { b } else { at(t1) };
    Some((c, d))
}

/// Maximal runs of finite points (a non-finite point ends a run).
pub(crate) fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            run.push((x, y));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

const LINE_WIDTH: u32 = 2;
const MARKER_RADIUS: i32 = 4;
const HIGHLIGHT_RADIUS: i32 = 9;

/// Draws the whole figure on one backend. Font sizes are even on purpose
/// (see `draw_notes`).
fn draw<'a, DB: DrawingBackend + 'a>(
    fig: &'a Figure,
    r: &Ranges,
    root: &'a DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (x_span, y_span) = (r.x.1 - r.x.0, r.y.1 - r.y.0);
    let mut chart = ChartBuilder::on(root)
        .caption(&fig.title, (FAMILY, 24))
        .margin(18)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d(r.x.0..r.x.1, r.y.0..r.y.1)?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 18))
        .bold_line_style(RGBColor(0xDD, 0xDD, 0xDD))
        .light_line_style(RGBColor(0xF2, 0xF2, 0xF2))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| tick_label(*v, x_span))
        .y_label_formatter(&|v| tick_label(*v, y_span))
        .draw()?;

    let mut next = 0usize;
    let mut labelled = false;
    for s in &fig.series {
        let color = PALETTE[s.color.unwrap_or_else(|| {
            next += 1;
            next - 1
        }) % PALETTE.len()];
        let runs: Vec<Vec<(f64, f64)>> = match s.style {
            SeriesStyle::Line | SeriesStyle::Dashed => finite_runs(&s.points)
                .iter()
                .flat_map(|run| clip_polyline(run, r))
                .collect(),
            SeriesStyle::Markers | SeriesStyle::Highlight => {
                let inside: Vec<_> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|&p| r.contains(p))
                    .collect();
                if inside.is_empty() {
                    vec![]
                } else {
                    vec![inside]
                }
            }
        };
        let line = color.stroke_width(LINE_WIDTH);
        let mut anno = None;
        for run in runs {
            let a = match s.style {
                SeriesStyle::Line => chart.draw_series(LineSeries::new(run, line))?,
                SeriesStyle::Dashed => {
                    chart.draw_series(DashedLineSeries::new(run, 10, 6, line))?
                }
                SeriesStyle::Markers => chart.draw_series(
                    run.into_iter()
                        .map(|p| Circle::new(p, MARKER_RADIUS, color.filled())),
                )?,
                SeriesStyle::Highlight => chart.draw_series(run.into_iter().map(|p| {
                    EmptyElement::at(p)
                        + Circle::new((0, 0), HIGHLIGHT_RADIUS, color.mix(0.85).filled())
                        + Circle::new((0, 0), HIGHLIGHT_RADIUS, BLACK.stroke_width(2))
                }))?,
            };
            // Only the first run carries the legend entry.
            if anno.is_none() {
                anno = Some(());
                if !s.label.is_empty() {
                    labelled = true;
                    let a = a.label(s.label.as_str());
                    // Legend samples, left end at (x, y), 28 px wide. Each
                    // closure returns one concrete element type: plotters
                    // needs `DB: 'static` for composed/dynamic ones here.
                    match s.style {
                        SeriesStyle::Line => {
                            a.legend(move |(x, y)| PathElement::new([(x, y), (x + 28, y)], line))
                        }
                        SeriesStyle::Dashed => a.legend(move |(x, y)| {
                            DashedPathElement::new([(x, y), (x + 28, y)], 9, 5, line)
                        }),
                        SeriesStyle::Markers => a.legend(move |(x, y)| {
                            Circle::new((x + 14, y), MARKER_RADIUS, color.filled())
                        }),
                        SeriesStyle::Highlight => a.legend(move |(x, y)| {
                            Circle::new((x + 14, y), 7, color.mix(0.85).filled())
                        }),
                    };
                }
            }
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(12)
            .legend_area_size(34)
            .label_font((FAMILY, 16))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(0x99, 0x99, 0x99))
            .draw()?;
    }

    if !fig.notes.is_empty() {
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        draw_notes(root, &fig.notes, (xs.start + 12, ys.start + 12))?;
    }
    Ok(())
}

/// A box with one text line per note, top left corner at `at` (pixels).
fn draw_notes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    notes: &[String],
    at: (i32, i32),
) -> DrawResult<DB> {
    let font: TextStyle = (FAMILY, 16).into_text_style(root);
    let pad = 8;
    let line_h = 22;
    let mut w = 0i32;
    for n in notes {
        let (tw, _) = root.estimate_text_size(n, &font)?;
        w = w.max(tw as i32);
    }
    // plotters' ab_glyph backend puts the baseline about 0.5 em below the
    // anchor: the last line needs cap height plus descender, not a full
    // line. (Even pixel sizes keep its per-glyph rounding consistent, so
    // that a '.' sits on the baseline.)
    let h = line_h * (notes.len() as i32 - 1) + 14;
    let (x0, y0) = at;
    let corner = (x0 + w + 2 * pad, y0 + h + 2 * pad);
    root.draw(&Rectangle::new([at, corner], WHITE.mix(0.9).filled()))?;
    root.draw(&Rectangle::new(
        [at, corner],
        RGBColor(0x99, 0x99, 0x99).stroke_width(1),
    ))?;
    for (i, n) in notes.iter().enumerate() {
        root.draw(&Text::new(
            n.as_str(),
            (x0 + pad, y0 + pad + i as i32 * line_h),
            font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Figure {
        let curve: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let e = i as f64 * 1e-4;
                (e, 12.3e3 * e * (-e / 4e-3).exp() * 1e3)
            })
            .collect();
        let fit: Vec<(f64, f64)> = (0..=20)
            .map(|i| (i as f64 * 1e-4, 12.3e6 * i as f64 * 1e-4))
            .collect();
        let samples: Vec<(f64, f64)> = curve
            .iter()
            .step_by(10)
            .map(|&(x, y)| (x, y * 1.05))
            .collect();
        let peak =
            curve.iter().copied().fold(
                (0.0, f64::NEG_INFINITY),
                |a, p| if p.1 > a.1 { p } else { a },
            );
        Figure::new("Uniaxial compression", "strain ε", "stress σ (Pa)")
            .with(Series::new("wall stress", curve, SeriesStyle::Line))
            .with(Series::new("linear fit", fit, SeriesStyle::Dashed))
            .with(Series::new("samples", samples, SeriesStyle::Markers))
            .with(Series::new("peak σ_c", vec![peak], SeriesStyle::Highlight))
            .note("E = 12.3 MPa")
            .note("σ_c = 18.1 kPa")
    }

    fn ihdr_size(png: &[u8]) -> (u32, u32) {
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        (w, h)
    }

    const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let mut fig = demo();
        fig.width = 700;
        fig.height = 450;
        let [png, svg] = save(&fig, &dir.path().join("compression")).unwrap();
        assert_eq!(png, dir.path().join("compression.png"));
        assert_eq!(svg, dir.path().join("compression.svg"));

        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(bytes[..8], PNG_SIGNATURE);
        assert_eq!(&bytes[12..16], b"IHDR");
        assert_eq!(ihdr_size(&bytes), (700, 450));

        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg"));
        assert!(text.contains("Uniaxial compression"));
        assert!(text.contains("linear fit"));
        assert!(text.contains("E = 12.3 MPa"));
        // Only the two outputs remain, no temporary file.
        assert_eq!(
            dir_entries(dir.path()),
            ["compression.png", "compression.svg"]
        );
    }

    #[test]
    fn skips_non_finite_points() {
        let dir = tempfile::tempdir().unwrap();
        let fig = Figure::new("With gaps", "x", "y").with(Series::new(
            "gappy",
            vec![
                (0.0, 1.0),
                (1.0, f64::NAN),
                (2.0, 3.0),
                (f64::INFINITY, 1.0),
                (3.0, 2.0),
                (4.0, f64::NEG_INFINITY),
            ],
            SeriesStyle::Line,
        ));
        let r = Ranges::of(&fig).unwrap();
        assert!((r.x.0 - -0.15).abs() < 1e-12 && (r.x.1 - 3.15).abs() < 1e-12);
        assert!((r.y.0 - 0.9).abs() < 1e-12 && (r.y.1 - 3.1).abs() < 1e-12);
        save(&fig, &dir.path().join("gaps")).unwrap();
        assert_eq!(
            finite_runs(&fig.series[0].points),
            vec![vec![(0.0, 1.0)], vec![(2.0, 3.0)], vec![(3.0, 2.0)]]
        );
    }

    #[test]
    fn degenerate_ranges_render() {
        let dir = tempfile::tempdir().unwrap();
        let one = Figure::new("One point", "x", "y").with(Series::new(
            "",
            vec![(2.0, 5.0)],
            SeriesStyle::Highlight,
        ));
        save(&one, &dir.path().join("one")).unwrap();
        let zero = Figure::new("Vertical at zero", "x", "y").with(Series::new(
            "v",
            vec![(0.0, 0.0), (0.0, 1.0)],
            SeriesStyle::Markers,
        ));
        let r = Ranges::of(&zero).unwrap();
        assert_eq!(r.x, (-1.0, 1.0));
        save(&zero, &dir.path().join("zero")).unwrap();
    }

    #[test]
    fn empty_figure_is_an_error_naming_the_title() {
        let dir = tempfile::tempdir().unwrap();
        let fig = Figure::new("Nothing to see", "x", "y").with(Series::new(
            "nan",
            vec![(f64::NAN, 1.0)],
            SeriesStyle::Line,
        ));
        let e = save(&fig, &dir.path().join("empty")).unwrap_err();
        assert!(e.to_string().contains("Nothing to see"), "{e}");
        assert!(dir_entries(dir.path()).is_empty());
        let bare = Figure::new("Bare", "x", "y");
        assert!(
            save(&bare, &dir.path().join("bare"))
                .unwrap_err()
                .to_string()
                .contains("Bare")
        );
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(25000.0, 3e4), "25000");
        assert_eq!(tick_label(0.0, 1.0), "0");
        assert_eq!(tick_label(-2.7e-17, 1.0), "0");
        assert_eq!(tick_label(0.30000000000000004, 1.0), "0.3");
        assert_eq!(tick_label(0.002, 0.01), "0.002");
        assert_eq!(tick_label(-1.5, 10.0), "-1.5");
        assert_eq!(tick_label(2.5e-6, 1e-5), "2.5e-6");
        assert_eq!(tick_label(1.2e9, 1e9), "1.2e9");
        assert_eq!(tick_label(123456.0, 1e6), "1.23456e5");
    }

    #[test]
    fn lines_are_clipped_to_fixed_ranges() {
        let r = Ranges {
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        };
        // In, out over the top, back in: two parts, cut on the frame.
        let run = [(0.1, 0.5), (0.5, 0.5), (0.6, 1.5), (0.7, 0.5), (0.9, 0.5)];
        let parts = clip_polyline(&run, &r);
        assert_eq!(parts.len(), 2, "{parts:?}");
        assert_eq!(parts[0][..2], [(0.1, 0.5), (0.5, 0.5)]);
        assert!((parts[0][2].0 - 0.55).abs() < 1e-12 && parts[0][2].1 == 1.0);
        assert!((parts[1][0].0 - 0.65).abs() < 1e-12 && parts[1][0].1 == 1.0);
        assert_eq!(parts[1][1..], [(0.7, 0.5), (0.9, 0.5)]);
        // Entirely outside: nothing; crossing: one cut segment.
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 2.0)], &r).is_empty());
        assert_eq!(
            clip_polyline(&[(-1.0, 0.5), (2.0, 0.5)], &r),
            vec![vec![(0.0, 0.5), (1.0, 0.5)]]
        );
        assert!(clip_polyline(&[(2.0, 2.0)], &r).is_empty());
    }

    #[test]
    fn bad_fixed_range_is_an_error() {
        let mut fig = demo();
        fig.x_range = Some((1.0, 1.0));
        let e = Ranges::of(&fig).unwrap_err().to_string();
        assert!(
            e.contains("x_range") && e.contains("Uniaxial compression"),
            "{e}"
        );
    }

    #[test]
    fn missing_directory_fails_without_leftovers() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("no_such_dir").join("fig");
        assert!(save(&demo(), &stem).is_err());
        assert!(!dir.path().join("no_such_dir").exists());
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn failed_rename_removes_temporaries() {
        // A directory squatting on the final PNG name makes the rename fail
        // after both temporary files were written.
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("fig.png")).unwrap();
        assert!(save(&demo(), &dir.path().join("fig")).is_err());
        assert_eq!(dir_entries(dir.path()), ["fig.png"]);
    }

    #[test]
    fn older_png_replaced_only_on_success() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("fig");
        let png = dir.path().join("fig.png");
        std::fs::write(&png, b"older plot").unwrap();

        let empty = Figure::new("Empty", "x", "y");
        assert!(save(&empty, &stem).is_err());
        assert_eq!(std::fs::read(&png).unwrap(), b"older plot");

        save(&demo(), &stem).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(bytes[..8], PNG_SIGNATURE);
        assert_eq!(ihdr_size(&bytes), (900, 600));
        assert_eq!(dir_entries(dir.path()), ["fig.png", "fig.svg"]);
    }

    /// Writes the demo figure to `$SHSDEM_PLOT_DEMO` (a stem) for a look.
    #[test]
    fn demo_to_env_path() {
        if let Some(stem) = std::env::var_os("SHSDEM_PLOT_DEMO") {
            let stem = Path::new(&stem);
            save(&demo(), stem).unwrap();
            let mut clipped = demo();
            clipped.title = "Fixed ranges (data outside is clipped)".into();
            clipped.x_range = Some((1e-3, 6e-3));
            clipped.y_range = Some((1.2e4, 2e4));
            clipped.notes.clear();
            save(&clipped, &with_suffix(stem, "_clip")).unwrap();
            let mut tiny = demo();
            tiny.title = "Small values".into();
            for s in &mut tiny.series {
                s.points
                    .iter_mut()
                    .for_each(|p| *p = (p.0 * 1e-3, p.1 * 1e6));
            }
            save(&tiny, &with_suffix(stem, "_small")).unwrap();
        }
    }
}
