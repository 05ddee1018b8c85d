//! The bench's PNG charts, drawn with plotters into a pixel buffer and encoded by `image`.
//! Text needs a font file, loaded at run time (no system font lookup).

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

/// The chart font, from Debian's `fonts-dejavu-core`.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
pub const FONT_PACKAGE: &str = "fonts-dejavu-core";
const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (1100, 720);

static FONT_LOADED: OnceLock<std::result::Result<(), String>> = OnceLock::new();

/// Loads and registers the chart font once (the bytes are leaked: plotters keeps them for
/// the process's life). A missing font is an error naming the package to install.
pub fn load_font() -> Result<()> {
    let loaded = FONT_LOADED.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH).map_err(|e| {
            format!("{FONT_PATH}: cannot read the chart font ({e}); install it with `apt-get install {FONT_PACKAGE}`")
        })?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .map_err(|_| format!("{FONT_PATH}: not a usable TrueType font; reinstall {FONT_PACKAGE}"))
    });
    loaded.clone().map_err(Error::Input)
}

/// One curve: a name and its points in the order they are joined.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

fn fail(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: cannot draw the chart: {e}", path.display()))
}

/// Draws into a white RGB buffer and saves it as PNG.
fn save_png(path: &Path, draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>) -> Result<()> {
    load_font()?;
    let (w, h) = SIZE;
    let mut buffer = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(path, e))?;
        draw(&root)?;
        root.present().map_err(|e| fail(path, e))?;
    }
    let img = image::RgbImage::from_raw(w, h, buffer).ok_or_else(|| fail(path, "buffer size"))?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| Error::Input(format!("{}: cannot write the chart: {e}", path.display())))
}

/// A log range around the finite positive values, padded by a little on each side.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return 0.1..10.0;
    }
    if hi / lo < 1.5 {
        (lo / 1.5)..(hi * 1.5)
    } else {
        (lo / 1.25)..(hi * 1.25)
    }
}

fn color(i: usize) -> RGBColor {
    // Tableau-like palette, then Palette99 for more curves.
    const COLORS: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if let Some(&(r, g, b)) = COLORS.get(i) {
        RGBColor(r, g, b)
    } else {
        let c = Palette99::pick(i).to_rgba();
        RGBColor(c.0, c.1, c.2)
    }
}

/// The labelled values of a log axis: 1, 2, 5 (or fewer per decade on a wide range) times
/// the powers of ten within it. (plotters' own start at the first power of ten, which
/// leaves the part of the axis below it unlabelled.)
pub fn log_ticks(range: &std::ops::Range<f64>) -> Vec<f64> {
    let (lo, hi) = (range.start, range.end);
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let decades = (hi / lo).log10();
    let mantissas: &[f64] = if decades <= 1.2 {
        &[1.0, 1.5, 2.0, 3.0, 5.0, 7.0]
    } else if decades <= 3.0 {
        &[1.0, 2.0, 5.0]
    } else if decades <= 6.0 {
        &[1.0, 3.0]
    } else {
        &[1.0]
    };
    let mut ticks = Vec::new();
    for k in lo.log10().floor() as i32..=hi.log10().ceil() as i32 {
        for m in mantissas {
            let v = m * 10f64.powi(k);
            if v >= lo && v <= hi {
                ticks.push(v);
            }
        }
    }
    ticks
}

/// A log axis over `range`, labelled at [`log_ticks`].
fn log_axis(range: &std::ops::Range<f64>) -> WithKeyPoints<LogCoord<f64>> {
    let coord: LogCoord<f64> = range.clone().log_scale().into();
    coord.with_key_points(log_ticks(range))
}

/// A tick label with three significant digits and no trailing zeros (0.05, 12.5, 3000).
pub fn tick(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The number of distinct marker shapes before they repeat.
pub const MARKERS: usize = 6;

/// Runs `$draw` on marker `$kind` (modulo [`MARKERS`]) at `$at`, built in pixels around
/// it: filled circle, triangle, square, diamond, then a cross and a ring. (A macro: each
/// shape is its own type, and plotters' boxed elements need a `'static` backend.)
macro_rules! with_marker {
    ($kind:expr, $at:expr, $c:expr, |$el:ident| $draw:expr) => {{
        let (at, c) = ($at, $c);
        match $kind % MARKERS {
            0 => {
                let $el = EmptyElement::at(at) + Circle::new((0, 0), 4, c.filled());
                $draw
            }
            1 => {
                let $el = EmptyElement::at(at) + TriangleMarker::new((0, 0), 5, c.filled());
                $draw
            }
            2 => {
                let $el = EmptyElement::at(at) + Rectangle::new([(-4, -4), (4, 4)], c.filled());
                $draw
            }
            3 => {
                let $el = EmptyElement::at(at) + Polygon::new(vec![(0, -6), (5, 0), (0, 6), (-5, 0)], c.filled());
                $draw
            }
            4 => {
                let $el = EmptyElement::at(at) + Cross::new((0, 0), 4, c.stroke_width(2));
                $draw
            }
            _ => {
                let $el = EmptyElement::at(at) + Circle::new((0, 0), 5, c.stroke_width(2));
                $draw
            }
        }
    }};
}

/// Whether a point can be drawn on log-log axes: both coordinates finite and positive.
pub fn drawable(p: (f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// The points within the axis ranges (a point outside would be drawn past the plot area).
fn inside(points: &[(f64, f64)], xs: &std::ops::Range<f64>, ys: &std::ops::Range<f64>) -> Vec<(f64, f64)> {
    points.iter().copied().filter(|p| drawable(*p) && xs.contains(&p.0) && ys.contains(&p.1)).collect()
}

/// Log-log chart of curves with points, the legend on the right; `front`, when given, is
/// drawn as a dashed black staircase through rings (the Pareto front). `note` is a line
/// above the legend. Points that cannot be drawn on log axes are left out.
pub fn log_log_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    front: Option<&[(f64, f64)]>,
    note: &str,
) -> Result<()> {
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let xs = log_range(all().filter(|p| drawable(*p)).map(|p| p.0));
    let ys = log_range(all().filter(|p| drawable(*p)).map(|p| p.1));
    save_png(path, |root| {
        let e = |err| fail(path, err);
        let root = root.titled(title, (FONT, 22)).map_err(e)?;
        let (plot, legend) = root.split_horizontally(SIZE.0 - 330);
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(80)
            .build_cartesian_2d(log_axis(&xs), log_axis(&ys))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(e)?;
        for (i, s) in series.iter().enumerate() {
            let c = color(i);
            let points = inside(&s.points, &xs, &ys);
            chart.draw_series(LineSeries::new(points.clone(), c.stroke_width(2))).map_err(e)?;
            for &p in &points {
                with_marker!(i % 3, p, c, |m| chart.draw_series([m]).map(|_| ())).map_err(e)?;
            }
        }
        if let Some(front) = front {
            draw_front(&mut chart, &inside(front, &xs, &ys)).map_err(e)?;
        }
        // The legend, in its own column.
        let mut y = 24;
        legend.draw(&Text::new(note.to_string(), (4, y - 8), (FONT, 13))).map_err(e)?;
        y += 18;
        for (i, s) in series.iter().enumerate() {
            let c = color(i);
            legend.draw(&PathElement::new(vec![(4, y), (30, y)], c.stroke_width(2))).map_err(e)?;
            with_marker!(i % 3, (17, y), c, |m| legend.draw(&m)).map_err(e)?;
            legend.draw(&Text::new(s.name.clone(), (38, y - 7), (FONT, 13))).map_err(e)?;
            y += 20;
        }
        if front.is_some() {
            legend.draw(&Circle::new((17, y), 8, BLACK.stroke_width(2))).map_err(e)?;
            legend.draw(&Text::new("Pareto front".to_string(), (38, y - 7), (FONT, 13))).map_err(e)?;
        }
        Ok(())
    })
}

type LogChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<WithKeyPoints<LogCoord<f64>>, WithKeyPoints<LogCoord<f64>>>>;

/// The Pareto front: the staircase bounding the dominated region (from each point right
/// along its error to the next point's time, then down to it), dashed black through rings.
fn draw_front(
    chart: &mut LogChart<'_, '_>,
    front: &[(f64, f64)],
) -> std::result::Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let mut stairs = Vec::new();
    for (k, &p) in front.iter().enumerate() {
        stairs.push(p);
        if let Some(next) = front.get(k + 1) {
            stairs.push((next.0, p.1));
        }
    }
    chart.draw_series(DashedLineSeries::new(stairs, 6, 4, BLACK.stroke_width(1)))?;
    chart.draw_series(front.iter().map(|&p| Circle::new(p, 8, BLACK.stroke_width(2))))?;
    Ok(())
}

/// How a curve's segments are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// A point of a [`Curve`]: its position and its marker (an index into [`Legend::markers`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    pub x: f64,
    pub y: f64,
    pub marker: usize,
}

/// One curve of a grouped chart: its colour (an index into [`Legend::colours`]), its
/// dash, and its points in the order they are joined.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub colour: usize,
    pub dash: Dash,
    pub points: Vec<Mark>,
}

/// The legend of a grouped chart: a block per visual channel, so that many curves need
/// few entries (a colour per family, a dash per variant, a marker per parameter value),
/// then the notes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Legend {
    pub colours: Vec<String>,
    pub dashes: Vec<(Dash, String)>,
    pub markers: Vec<String>,
    pub notes: Vec<String>,
}

/// The colour of legend entry `i` of a grouped chart.
pub fn colour(i: usize) -> RGBColor {
    color(i)
}

/// Log-log chart of grouped curves (see [`Legend`]), the Pareto front as in
/// [`log_log_chart`]. Only points that can be drawn on log axes are drawn (the caller
/// counts what it dropped into a note); the axes cover every drawn point, so nothing is
/// drawn past the plot area.
pub fn grouped_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    legend: &Legend,
    front: Option<&[(f64, f64)]>,
) -> Result<()> {
    let all = || curves.iter().flat_map(|c| c.points.iter().map(|m| (m.x, m.y))).filter(|p| drawable(*p));
    let xs = log_range(all().map(|p| p.0));
    let ys = log_range(all().map(|p| p.1));
    save_png(path, |root| {
        let e = |err| fail(path, err);
        let root = root.titled(title, (FONT, 20)).map_err(e)?;
        let (plot, side) = root.split_horizontally(SIZE.0 - 330);
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(80)
            .build_cartesian_2d(log_axis(&xs), log_axis(&ys))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(e)?;
        for curve in curves {
            let c = color(curve.colour);
            let marks: Vec<Mark> = curve
                .points
                .iter()
                .copied()
                .filter(|m| drawable((m.x, m.y)) && xs.contains(&m.x) && ys.contains(&m.y))
                .collect();
            let line: Vec<(f64, f64)> = marks.iter().map(|m| (m.x, m.y)).collect();
            let style = c.stroke_width(2);
            match curve.dash {
                Dash::Solid => chart.draw_series(LineSeries::new(line, style)).map(|_| ()),
                Dash::Dashed => chart.draw_series(DashedLineSeries::new(line, 9, 5, style)).map(|_| ()),
                Dash::Dotted => chart.draw_series(DashedLineSeries::new(line, 2, 4, style)).map(|_| ()),
            }
            .map_err(e)?;
            for m in &marks {
                with_marker!(m.marker, (m.x, m.y), c, |el| chart.draw_series([el]).map(|_| ())).map_err(e)?;
            }
        }
        if let Some(front) = front {
            draw_front(&mut chart, &inside(front, &xs, &ys)).map_err(e)?;
        }
        // The legend column: colours, dashes, markers, the front, then the notes.
        let grey = RGBColor(90, 90, 90);
        let mut y = 20;
        let heading = |y: &mut i32, text: &str| -> Result<()> {
            side.draw(&Text::new(text.to_string(), (4, *y - 8), (FONT, 14).into_font().style(FontStyle::Bold)))
                .map_err(e)?;
            *y += 20;
            Ok(())
        };
        let entry = |y: &mut i32, text: &str| -> Result<()> {
            side.draw(&Text::new(text.to_string(), (40, *y - 7), (FONT, 13))).map_err(e)?;
            *y += 19;
            Ok(())
        };
        heading(&mut y, "colour: method")?;
        for (i, name) in legend.colours.iter().enumerate() {
            side.draw(&Rectangle::new([(6, y - 5), (32, y + 5)], color(i).filled())).map_err(e)?;
            entry(&mut y, name)?;
        }
        if !legend.dashes.is_empty() {
            y += 6;
            heading(&mut y, "line: form factor")?;
            for (dash, name) in &legend.dashes {
                let seg = vec![(4, y), (34, y)];
                let style = grey.stroke_width(2);
                match dash {
                    Dash::Solid => side.draw(&PathElement::new(seg, style)),
                    Dash::Dashed => side.draw_series_dashed(seg, 9, 5, style),
                    Dash::Dotted => side.draw_series_dashed(seg, 2, 4, style),
                }
                .map_err(e)?;
                entry(&mut y, name)?;
            }
        }
        if !legend.markers.is_empty() {
            y += 6;
            heading(&mut y, "marker: spp")?;
            for (i, name) in legend.markers.iter().enumerate() {
                with_marker!(i, (19, y), grey, |m| side.draw(&m)).map_err(e)?;
                entry(&mut y, name)?;
            }
        }
        if front.is_some() {
            y += 6;
            side.draw(&Circle::new((19, y), 8, BLACK.stroke_width(2))).map_err(e)?;
            entry(&mut y, "Pareto front (ours)")?;
        }
        y += 10;
        for note in &legend.notes {
            for line in wrap(note, 44) {
                side.draw(&Text::new(line, (4, y - 7), (FONT, 12))).map_err(e)?;
                y += 16;
            }
            y += 4;
        }
        Ok(())
    })
}

/// A dashed segment in the legend's pixel coordinates.
trait DashedSegment {
    type Error: std::error::Error + Send + Sync;
    fn draw_series_dashed(
        &self,
        seg: Vec<(i32, i32)>,
        size: i32,
        spacing: i32,
        style: ShapeStyle,
    ) -> std::result::Result<(), DrawingAreaErrorKind<Self::Error>>;
}

impl<DB: DrawingBackend> DashedSegment for DrawingArea<DB, Shift> {
    type Error = DB::ErrorType;
    fn draw_series_dashed(
        &self,
        seg: Vec<(i32, i32)>,
        size: i32,
        spacing: i32,
        style: ShapeStyle,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        for element in DashedLineSeries::new(seg, size, spacing, style) {
            self.draw(&element)?;
        }
        Ok(())
    }
}

/// `text` broken at spaces into lines of at most `width` characters (a longer word stays whole).
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Bars of named values (linear y from 0).
pub fn bar_chart(path: &Path, title: &str, y_label: &str, bars: &[(String, f64)]) -> Result<()> {
    let top = bars.iter().map(|b| b.1).filter(|v| v.is_finite()).fold(0.0f64, f64::max).max(1e-9) * 1.2;
    let n = bars.len().max(1);
    save_png(path, |root| {
        let e = |err| fail(path, err);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n as f64, 0.0..top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc(y_label)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(e)?;
        for (i, (name, value)) in bars.iter().enumerate() {
            let x = i as f64;
            let c = color(i);
            chart.draw_series([Rectangle::new([(x + 0.15, 0.0), (x + 0.85, *value)], c.filled())]).map_err(e)?;
            // Name and value above the bar (text below the axis would be clipped).
            let (name_y, value_y) = (*value + top * 0.075, *value + top * 0.04);
            chart.draw_series([Text::new(name.clone(), (x + 0.15, name_y), (FONT, 15))]).map_err(e)?;
            chart.draw_series([Text::new(format!("{value:.3}"), (x + 0.15, value_y), (FONT, 15))]).map_err(e)?;
        }
        Ok(())
    })
}
