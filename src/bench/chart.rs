//! The bench's PNG charts, drawn with plotters into a pixel buffer and encoded by `image`.
//! Text needs a font file, loaded at run time (no system font lookup).

use std::path::Path;
use std::sync::OnceLock;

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

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: usize,
    at: (i32, i32),
    c: RGBColor,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match kind % 3 {
        0 => area.draw(&Circle::new(at, 4, c.filled())),
        1 => area.draw(&TriangleMarker::new(at, 5, c.filled())),
        _ => area.draw(&Cross::new(at, 4, c.stroke_width(2))),
    }
}

/// Log-log chart of curves with points, the legend on the right; `front`, when given, is
/// drawn as a dashed black staircase through rings (the Pareto front). `note` is a line
/// above the legend.
pub fn log_log_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    front: Option<&[(f64, f64)]>,
    note: &str,
) -> Result<()> {
    let clamp = |p: &(f64, f64)| (p.0.max(1e-9), p.1.max(1e-9));
    let all = || series.iter().flat_map(|s| s.points.iter().map(clamp));
    let xs = log_range(all().map(|p| p.0));
    let ys = log_range(all().map(|p| p.1));
    save_png(path, |root| {
        let e = |err| fail(path, err);
        let root = root.titled(title, (FONT, 22)).map_err(e)?;
        let (plot, legend) = root.split_horizontally(SIZE.0 - 330);
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(80)
            .build_cartesian_2d(xs.clone().log_scale(), ys.clone().log_scale())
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
            let points: Vec<(f64, f64)> = s.points.iter().map(clamp).collect();
            chart.draw_series(LineSeries::new(points.clone(), c.stroke_width(2))).map_err(e)?;
            match i % 3 {
                0 => chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, c.filled()))).map(|_| ()),
                1 => chart.draw_series(points.iter().map(|&p| TriangleMarker::new(p, 5, c.filled()))).map(|_| ()),
                _ => chart.draw_series(points.iter().map(|&p| Cross::new(p, 4, c.stroke_width(2)))).map(|_| ()),
            }
            .map_err(e)?;
        }
        if let Some(front) = front {
            let front: Vec<(f64, f64)> = front.iter().map(clamp).collect();
            // The staircase bounding the dominated region: from each point right along its
            // error to the next point's time, then down to it.
            let mut stairs = Vec::new();
            for (k, &p) in front.iter().enumerate() {
                stairs.push(p);
                if let Some(next) = front.get(k + 1) {
                    stairs.push((next.0, p.1));
                }
            }
            chart.draw_series(DashedLineSeries::new(stairs, 6, 4, BLACK.stroke_width(1))).map_err(e)?;
            chart.draw_series(front.iter().map(|&p| Circle::new(p, 8, BLACK.stroke_width(2)))).map_err(e)?;
        }
        // The legend, in its own column.
        let mut y = 24;
        legend.draw(&Text::new(note.to_string(), (4, y - 8), (FONT, 13))).map_err(e)?;
        y += 18;
        for (i, s) in series.iter().enumerate() {
            let c = color(i);
            legend.draw(&PathElement::new(vec![(4, y), (30, y)], c.stroke_width(2))).map_err(e)?;
            draw_marker(&legend, i, (17, y), c).map_err(e)?;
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
