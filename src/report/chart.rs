//! Multi-panel figures with linear or logarithmic axes and error bars:
//! what the sweep report's figures need beyond [`super::plots`].
//!
//! A [`Chart`] is a grid of [`Panel`]s; a panel has two [`Axis`] (linear or
//! log10), [`Layer`]s (lines, dashed/dotted lines, markers, markers with
//! vertical error bars) and a legend. [`save_chart`] writes `<stem>.png`
//! and `<stem>.svg` with the embedded font, atomically, like
//! [`super::plots::save`].
//!
//! Conventions (as in `plots`): non-finite points are skipped (a gap in a
//! line), and so are non-positive values on a log axis; ranges not given
//! come from the data with a 5 % margin (of the log span on a log axis);
//! lines are clipped to the axis box; colours are the Okabe-Ito palette.
//! Tick positions are chosen here (1-2-5 steps, decades or 1-2-5 mantissas
//! on log axes), so the same code serves both scales.

use super::plots::{FAMILY, PALETTE, clip_to_box, finite_runs, register_font, tick_label};
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    /// log10; values <= 0 are not drawn.
    Log,
}

/// One axis: label (with units), scale, optional fixed range (data units).
#[derive(Debug, Clone)]
pub struct Axis {
    pub label: String,
    pub scale: Scale,
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis with a data range.
    pub fn linear(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            scale: Scale::Linear,
            range: None,
        }
    }

    /// A log10 axis with a data range.
    pub fn log(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            scale: Scale::Log,
            range: None,
        }
    }

    /// Same axis with a fixed range.
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// How a layer is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    Line,
    Dashed,
    Dotted,
    /// Filled circles.
    Markers,
    /// Open circles (e.g. excluded points).
    Hollow,
    /// Filled circles with vertical bars from `bars` (lo, hi).
    ErrorBars,
}

/// One labelled set of points.
#[derive(Debug, Clone)]
pub struct Layer {
    /// Legend text; empty: not in the legend.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// For [`Mark::ErrorBars`]: (lo, hi) per point (same length as
    /// `points`; a non-finite bound draws no bar).
    pub bars: Vec<(f64, f64)>,
    pub mark: Mark,
    /// Palette index; `None`: the next colour of the panel.
    pub color: Option<usize>,
}

impl Layer {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Layer {
            label: label.into(),
            points,
            bars: Vec::new(),
            mark,
            color: None,
        }
    }

    /// Markers at `(x, mean)` with bars `mean - sd .. mean + sd`.
    pub fn mean_sd(label: impl Into<String>, rows: &[(f64, f64, f64)]) -> Self {
        Layer {
            label: label.into(),
            points: rows.iter().map(|r| (r.0, r.1)).collect(),
            bars: rows.iter().map(|r| (r.1 - r.2, r.1 + r.2)).collect(),
            mark: Mark::ErrorBars,
            color: None,
        }
    }

    /// Same layer with a fixed palette index.
    pub fn color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// One plot of a chart.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub layers: Vec<Layer>,
    pub legend: Legend,
}

impl Panel {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Panel {
            title: title.into(),
            x,
            y,
            layers: Vec::new(),
            legend: Legend::UpperRight,
        }
    }

    pub fn with(mut self, l: Layer) -> Self {
        self.layers.push(l);
        self
    }

    pub fn legend(mut self, at: Legend) -> Self {
        self.legend = at;
        self
    }

    /// Whether any layer has a point that can be drawn on these axes.
    pub fn has_data(&self) -> bool {
        self.layers.iter().any(|l| {
            l.points.iter().any(|&(x, y)| {
                axis_value(self.x.scale, x).is_some() && axis_value(self.y.scale, y).is_some()
            })
        })
    }
}

/// A grid of panels (filled row by row) under a title.
#[derive(Debug, Clone)]
pub struct Chart {
    pub title: String,
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel in pixels.
    pub panel_size: (u32, u32),
}

impl Chart {
    /// One row of `panels` (at most 3 per row), 640 x 480 px each.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>) -> Self {
        let columns = panels.len().clamp(1, 3);
        Chart {
            title: title.into(),
            panels,
            columns,
            panel_size: (640, 480),
        }
    }

    fn err(&self, what: impl std::fmt::Display) -> Error {
        Error::Other(format!("figure \"{}\": {what}", self.title))
    }
}

/// The value on the drawing axis (log10 on a log axis), None when it
/// cannot be drawn.
fn axis_value(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

/// An axis as drawn: range and ticks in drawing units.
#[derive(Debug, Clone)]
struct AxisMap {
    scale: Scale,
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl AxisMap {
    fn of(axis: &Axis, values: impl Iterator<Item = f64>) -> std::result::Result<Self, String> {
        let (lo, hi) = match axis.range {
            Some((a, b)) => {
                let (ta, tb) = (axis_value(axis.scale, a), axis_value(axis.scale, b));
                match (ta, tb) {
                    (Some(ta), Some(tb)) if ta < tb => (ta, tb),
                    _ => return Err(format!("axis \"{}\": bad range ({a}, {b})", axis.label)),
                }
            }
            None => {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for v in values.filter_map(|v| axis_value(axis.scale, v)) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
                if lo > hi {
                    return Err(format!("axis \"{}\": no value to draw", axis.label));
                }
                padded(lo, hi)
            }
        };
        let (ticks, minor) = match axis.scale {
            Scale::Linear => (linear_ticks(lo, hi), Vec::new()),
            Scale::Log => log_ticks(lo, hi),
        };
        Ok(AxisMap {
            scale: axis.scale,
            lo,
            hi,
            ticks,
            minor,
        })
    }

    fn to_draw(&self, v: f64) -> Option<f64> {
        axis_value(self.scale, v)
    }

    fn label(&self, t: f64) -> String {
        match self.scale {
            Scale::Linear => tick_label(t, self.hi - self.lo),
            Scale::Log => {
                let v = 10f64.powf(t);
                // the tick values are 1, 2, 5 x 10^k: round off the powf noise
                let r = format!("{v:.3e}").parse::<f64>().unwrap_or(v);
                tick_label(r, r)
            }
        }
    }
}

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

/// 1-2-5 ticks: the smallest step giving at most 8 ticks in [lo, hi].
fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return vec![lo];
    }
    let mag = 10f64.powf((span / 8.0).log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 8.0)
        .unwrap_or(10.0 * mag);
    let k0 = (lo / step).ceil() as i64;
    let k1 = (hi / step).floor() as i64;
    (k0..=k1).map(|k| k as f64 * step).collect()
}

/// Log ticks (in log10 units): decades if they give 3 or more, otherwise
/// 1-2-5 mantissas, otherwise 1..9; minor ticks at 2..9 x 10^k.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (k0, k1) = (lo.floor() as i64, hi.ceil() as i64);
    let at = |mantissas: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| {
                mantissas
                    .iter()
                    .map(move |m| (m * 10f64.powi(k as i32)).log10())
            })
            .filter(|t| *t >= lo - 1e-12 && *t <= hi + 1e-12)
            .collect()
    };
    let minor = at(&[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    for m in [
        &[1.0][..],
        &[1.0, 2.0, 5.0],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let t = at(m);
        if t.len() >= 3 {
            return (t, if m.len() == 1 { minor } else { Vec::new() });
        }
    }
    // less than a factor 10/9 on the axis: linear ticks of the values
    let t = linear_ticks(10f64.powf(lo), 10f64.powf(hi))
        .into_iter()
        .filter(|v| *v > 0.0)
        .map(f64::log10)
        .collect();
    (t, Vec::new())
}

/// A linear drawing coordinate with the ticks chosen here (plotters'
/// `WithKeyPoints` over f64 has no label formatter).
#[derive(Debug, Clone)]
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl Ticked {
    fn of(m: &AxisMap) -> Self {
        Ticked {
            lo: m.lo,
            hi: m.hi,
            ticks: m.ticks.clone(),
            minor: m.minor.clone(),
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let f = (v - self.lo) / (self.hi - self.lo);
        (limit.0 as f64 + f * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Writes `<stem>.png` and `<stem>.svg`; returns both paths, PNG first.
/// A panel without drawable data is an error naming the chart and panel
/// (callers skip such figures with a reason instead).
pub fn save_chart(chart: &Chart, stem: &Path) -> Result<[PathBuf; 2]> {
    register_font().map_err(|e| chart.err(e))?;
    if chart.panels.is_empty() {
        return Err(chart.err("no panel"));
    }
    let mut maps = Vec::new();
    for p in &chart.panels {
        let xs = p.layers.iter().flat_map(|l| l.points.iter().map(|q| q.0));
        let ys = p.layers.iter().flat_map(|l| {
            l.points
                .iter()
                .map(|q| q.1)
                .chain(l.bars.iter().flat_map(|b| [b.0, b.1]))
        });
        let x =
            AxisMap::of(&p.x, xs).map_err(|e| chart.err(format!("panel \"{}\": {e}", p.title)))?;
        let y =
            AxisMap::of(&p.y, ys).map_err(|e| chart.err(format!("panel \"{}\": {e}", p.title)))?;
        maps.push((x, y));
    }
    let cols = chart.columns.max(1);
    let rows = chart.panels.len().div_ceil(cols);
    let size = (
        chart.panel_size.0 * cols as u32,
        chart.panel_size.1 * rows as u32 + 40,
    );
    let png = with_suffix(stem, ".png");
    let svg = with_suffix(stem, ".svg");
    let tmp_png = with_suffix(stem, ".tmp.png");
    let tmp_svg = with_suffix(stem, ".tmp.svg");
    let written = (|| -> Result<()> {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            draw(chart, &maps, (rows, cols), &root).map_err(|e| chart.err(format!("SVG: {e}")))?;
            root.present().map_err(|e| chart.err(format!("SVG: {e}")))?;
        }
        std::fs::write(&tmp_svg, text).map_err(|e| Error::io(&tmp_svg, e))?;
        let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
        draw(chart, &maps, (rows, cols), &root).map_err(|e| chart.err(format!("PNG: {e}")))?;
        root.present()
            .map_err(|e| chart.err(format!("writing {}: {e}", tmp_png.display())))?;
        drop(root);
        std::fs::rename(&tmp_png, &png).map_err(|e| Error::io(&png, e))?;
        std::fs::rename(&tmp_svg, &svg).map_err(|e| Error::io(&svg, e))
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp_png);
        let _ = std::fs::remove_file(&tmp_svg);
    }
    written.map(|()| [png, svg])
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(
    chart: &Chart,
    maps: &[(AxisMap, AxisMap)],
    grid: (usize, usize),
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let body = root.titled(&chart.title, (FAMILY, 22))?;
    let areas = body.split_evenly(grid);
    for ((panel, (xm, ym)), area) in chart.panels.iter().zip(maps).zip(areas.iter()) {
        draw_panel(panel, xm, ym, area)?;
    }
    Ok(())
}

const LINE_WIDTH: u32 = 2;
const MARKER_RADIUS: i32 = 4;

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    xm: &AxisMap,
    ym: &AxisMap,
    area: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    let mut builder = ChartBuilder::on(area);
    if !p.title.is_empty() {
        builder.caption(&p.title, (FAMILY, 17));
    }
    let mut chart = builder
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(Ticked::of(xm), Ticked::of(ym))?;
    chart
        .configure_mesh()
        .x_desc(p.x.label.as_str())
        .y_desc(p.y.label.as_str())
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .bold_line_style(RGBColor(0xDD, 0xDD, 0xDD))
        .light_line_style(RGBColor(0xF2, 0xF2, 0xF2))
        .x_label_formatter(&|v| xm.label(*v))
        .y_label_formatter(&|v| ym.label(*v))
        .draw()?;
    let (bx, by) = ((xm.lo, xm.hi), (ym.lo, ym.hi));
    let inside = |q: &(f64, f64)| q.0 >= bx.0 && q.0 <= bx.1 && q.1 >= by.0 && q.1 <= by.1;
    let mut next = 0usize;
    let mut labelled = false;
    for l in &p.layers {
        let color = PALETTE[l.color.unwrap_or_else(|| {
            next += 1;
            next - 1
        }) % PALETTE.len()];
        let line = color.stroke_width(LINE_WIDTH);
        let drawn: Vec<(f64, f64)> = l
            .points
            .iter()
            .map(|&(x, y)| match (xm.to_draw(x), ym.to_draw(y)) {
                (Some(a), Some(b)) => (a, b),
                _ => (f64::NAN, f64::NAN),
            })
            .collect();
        let mut first = true;
        match l.mark {
            Mark::Line | Mark::Dashed | Mark::Dotted => {
                for run in finite_runs(&drawn)
                    .iter()
                    .flat_map(|r| clip_to_box(r, bx, by))
                {
                    let a = match l.mark {
                        Mark::Line => chart.draw_series(LineSeries::new(run, line))?,
                        Mark::Dashed => {
                            chart.draw_series(DashedLineSeries::new(run, 10, 6, line))?
                        }
                        _ => chart.draw_series(DashedLineSeries::new(run, 3, 4, line))?,
                    };
                    if first {
                        first = false;
                        labelled |= legend_entry(a, l, color);
                    }
                }
            }
            Mark::Markers | Mark::Hollow | Mark::ErrorBars => {
                if l.mark == Mark::ErrorBars {
                    let bars: Vec<(f64, f64, f64)> = drawn
                        .iter()
                        .zip(&l.bars)
                        .filter(|(q, _)| inside(q))
                        .filter_map(|(q, &(lo, hi))| {
                            let lo = ym.to_draw(lo).unwrap_or(by.0).max(by.0);
                            let hi = ym.to_draw(hi)?.min(by.1);
                            (hi > lo).then_some((q.0, lo, hi))
                        })
                        .collect();
                    // a bar and its caps (caps 1 % of the x span each side)
                    let cap = 0.01 * (bx.1 - bx.0);
                    chart.draw_series(bars.into_iter().flat_map(|(x, lo, hi)| {
                        [
                            PathElement::new(vec![(x, lo), (x, hi)], line),
                            PathElement::new(vec![(x - cap, lo), (x + cap, lo)], line),
                            PathElement::new(vec![(x - cap, hi), (x + cap, hi)], line),
                        ]
                    }))?;
                }
                let pts: Vec<(f64, f64)> = drawn.iter().copied().filter(|q| inside(q)).collect();
                if !pts.is_empty() {
                    let a = if l.mark == Mark::Hollow {
                        chart
                            .draw_series(pts.into_iter().map(|q| {
                                Circle::new(q, MARKER_RADIUS + 1, color.stroke_width(2))
                            }))?
                    } else {
                        chart.draw_series(
                            pts.into_iter()
                                .map(|q| Circle::new(q, MARKER_RADIUS, color.filled())),
                        )?
                    };
                    labelled |= legend_entry(a, l, color);
                }
            }
        }
    }
    if labelled {
        let pos = match p.legend {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
        };
        chart
            .configure_series_labels()
            .position(pos)
            .margin(10)
            .legend_area_size(34)
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(0x99, 0x99, 0x99))
            .draw()?;
    }
    Ok(())
}

/// The legend entry of a layer (none for an empty label); whether one was
/// added.
fn legend_entry<DB: DrawingBackend>(
    a: &mut plotters::chart::SeriesAnno<'_, DB>,
    l: &Layer,
    color: RGBColor,
) -> bool {
    if l.label.is_empty() {
        return false;
    }
    let line = color.stroke_width(LINE_WIDTH);
    let a = a.label(l.label.as_str());
    // each closure returns one concrete element type (see plots.rs)
    match l.mark {
        Mark::Line => {
            a.legend(move |(x, y)| PathElement::new([(x, y), (x + 28, y)], line));
        }
        Mark::Dashed => {
            a.legend(move |(x, y)| DashedPathElement::new([(x, y), (x + 28, y)], 9, 5, line));
        }
        Mark::Dotted => {
            a.legend(move |(x, y)| DashedPathElement::new([(x, y), (x + 28, y)], 3, 4, line));
        }
        Mark::Hollow => {
            a.legend(move |(x, y)| {
                Circle::new((x + 14, y), MARKER_RADIUS + 1, color.stroke_width(2))
            });
        }
        Mark::Markers | Mark::ErrorBars => {
            a.legend(move |(x, y)| Circle::new((x + 14, y), MARKER_RADIUS, color.filled()));
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_pick_decades_or_mantissas() {
        let (t, minor) = log_ticks(-3.2, 0.1);
        assert_eq!(t.len(), 4, "{t:?}"); // 1e-3 .. 1
        assert!(!minor.is_empty());
        let (t, _) = log_ticks(0.5f64.log10(), 2.0f64.log10());
        let v: Vec<f64> = t.iter().map(|t| 10f64.powf(*t)).collect();
        assert!(v.len() >= 3, "{v:?}");
        assert!(
            (v[0] - 0.5).abs() < 1e-9 && (v[v.len() - 1] - 2.0).abs() < 1e-9,
            "{v:?}"
        );
        // a narrow range falls back to linear ticks
        let (t, _) = log_ticks(1.0f64.log10(), 1.05f64.log10());
        assert!(t.len() >= 3, "{t:?}");
    }

    #[test]
    fn linear_ticks_are_round() {
        assert_eq!(
            linear_ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert!(linear_ticks(-0.03, 0.52).len() <= 8);
    }

    #[test]
    fn writes_png_and_svg_with_log_axes_and_bars() {
        let dir = tempfile::tempdir().unwrap();
        let p = Panel::new("log-log", Axis::log("nu (-)"), Axis::log("E/E_b (-)"))
            .with(Layer::mean_sd(
                "mean ± sd",
                &[(0.5, 1e-4, 2e-5), (1.0, 2e-3, 1e-4), (1.8, 3e-2, 1e-2)],
            ))
            .with(Layer::new(
                "fit",
                vec![(0.4, 5e-5), (2.0, 5e-2)],
                Mark::Dashed,
            ))
            .with(Layer::new("skipped", vec![(-1.0, 1.0)], Mark::Hollow));
        let q = Panel::new("linear", Axis::linear("x (m)"), Axis::linear("y (Pa)")).with(
            Layer::new("line", vec![(0.0, 0.0), (1.0, 1.0)], Mark::Dotted),
        );
        let c = Chart::new("Two panels", vec![p, q]);
        let [png, svg] = save_chart(&c, &dir.path().join("t")).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("mean ± sd") && text.contains("Two panels"));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_panel_without_drawable_data_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = Panel::new("empty", Axis::log("x"), Axis::linear("y")).with(Layer::new(
            "neg",
            vec![(-1.0, 1.0)],
            Mark::Markers,
        ));
        assert!(!p.has_data());
        let e = save_chart(&Chart::new("Nothing", vec![p]), &dir.path().join("n")).unwrap_err();
        assert!(e.to_string().contains("Nothing"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
