//! A self-contained HTML report: text, images, animations, plots and tables in one file with no
//! external references.
//!
//! Based on: STYLE.md §7 (measure what you optimize; reports a person can read) and RFC 2397
//! (`data:` URIs). Images and animations are embedded as base64 `data:` URIs; plots are inline
//! SVG drawn by `plotters`' SVG backend, which writes text as SVG `<text>` elements (the browser
//! picks the font), so no font file is loaded or needed — plotters' `ttf`/`ab_glyph` features
//! stay off, and only its crude built-in text-size estimate lays out the labels.
//!
//! The output is deterministic: the same [`Report`] gives the same bytes (no timestamps, no
//! hash-map order). All text is HTML-escaped; none of it is markup.
//!
//! Limitations: the legend sits in the top-right corner and may cover data; label placement
//! uses an estimate of text width, so long axis labels in a wide font can be cut; colours cycle
//! after 8 series (the marker changes with each cycle).

use std::fmt::Write as _;
use std::ops::Range;

use base64::Engine as _;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// A report: a title, introductory paragraphs and sections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// The page title and top heading.
    pub title: String,
    /// Paragraphs of plain text (escaped, not markup).
    pub intro: Vec<String>,
    /// The sections, in order.
    pub sections: Vec<Section>,
}

/// One section: a heading, paragraphs, then items.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Section {
    /// The section heading.
    pub heading: String,
    /// Paragraphs of plain text before the items.
    pub text: Vec<String>,
    /// Figures, plots and tables, in order.
    pub items: Vec<Item>,
}

/// One figure of a section.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A PNG (e.g. from [`crate::output::encode_png_srgb8`]) with a caption.
    Image {
        /// Caption under the image, also its alt text.
        caption: String,
        /// The PNG file's bytes.
        png: Vec<u8>,
    },
    /// An animation (GIF or APNG from [`crate::output`]) with a caption.
    Animation {
        /// Caption under the animation, also its alt text.
        caption: String,
        /// The file's bytes.
        bytes: Vec<u8>,
        /// Its MIME type: `image/gif`, `image/apng` (or `image/png`); a `video/...` type is
        /// embedded as a looping, muted `<video>`.
        mime: &'static str,
    },
    /// A line plot, drawn as inline SVG.
    Plot(Plot),
    /// A table.
    Table(Table),
}

/// A line plot of one or more series, with markers at the points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plot {
    /// Caption under the plot.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Logarithmic y axis (base 10): points with `y <= 0` are skipped, and lines break there.
    pub log_y: bool,
    /// The series, each in its own colour and named in the legend.
    pub series: Vec<Series>,
}

/// One named series of `(x, y)` points, drawn in the given order. Points with a non-finite
/// coordinate are skipped (the line breaks there).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
}

/// A table with a caption and a header row. Cells that parse as numbers are right-aligned.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Caption above the table.
    pub caption: String,
    /// Header cells.
    pub header: Vec<String>,
    /// Rows of cells (need not have as many cells as the header).
    pub rows: Vec<Vec<String>>,
}

/// Width and height of a plot's SVG in CSS pixels (it scales down to the page width).
pub const PLOT_SIZE: (u32, u32) = (720, 420);

/// Series colours (Okabe & Ito's colour-blind-safe palette, yellow last: it is faint on white).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0xC9, 0xB8, 0x00),
];

const CSS: &str = "body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;\
padding:0 1rem;line-height:1.5;color:#222;background:#fff}\
h1,h2{line-height:1.2}h2{margin-top:2.5rem;border-bottom:1px solid #ddd}\
figure{margin:1.5rem 0}figure img,figure video,figure svg{display:block;max-width:100%;\
height:auto;image-rendering:pixelated}figcaption{font-size:.9rem;color:#555;margin-top:.3rem}\
table{border-collapse:collapse;margin:1.5rem 0;font-size:.9rem}\
caption{text-align:left;color:#555;padding-bottom:.3rem}\
th,td{border:1px solid #ccc;padding:.2rem .6rem}th{background:#f3f3f3}\
td.num{text-align:right;font-variant-numeric:tabular-nums}\
nav ol{padding-left:1.5rem}footer{margin-top:3rem;font-size:.8rem;color:#777}";

/// Renders the report as one HTML5 file: no external references (images and animations as
/// base64 `data:` URIs, plots as inline SVG, CSS inline), a table of contents when there is more
/// than one section, all text escaped. Deterministic: same input, same bytes.
pub fn render_html(report: &Report) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(h, "<title>{}</title>", escape(&report.title));
    let _ = writeln!(h, "<style>{CSS}</style>\n</head>\n<body>");
    let _ = writeln!(h, "<h1>{}</h1>", escape(&report.title));
    paragraphs(&mut h, &report.intro);
    if report.sections.len() > 1 {
        h.push_str("<nav><ol>\n");
        for (i, s) in report.sections.iter().enumerate() {
            let _ = writeln!(
                h,
                "<li><a href=\"#s{}\">{}</a></li>",
                i + 1,
                escape(&s.heading)
            );
        }
        h.push_str("</ol></nav>\n");
    }
    for (i, s) in report.sections.iter().enumerate() {
        let _ = writeln!(
            h,
            "<section id=\"s{}\">\n<h2>{}</h2>",
            i + 1,
            escape(&s.heading)
        );
        paragraphs(&mut h, &s.text);
        for item in &s.items {
            render_item(&mut h, item);
        }
        h.push_str("</section>\n");
    }
    let _ = writeln!(
        h,
        "<footer>Made by mipfit-render {}.</footer>\n</body>\n</html>",
        env!("CARGO_PKG_VERSION")
    );
    h
}

fn paragraphs(h: &mut String, text: &[String]) {
    for p in text {
        let _ = writeln!(h, "<p>{}</p>", escape(p));
    }
}

fn render_item(h: &mut String, item: &Item) {
    match item {
        Item::Image { caption, png } => {
            let _ = writeln!(
                h,
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
                data_uri("image/png", png),
                escape(caption),
                escape(caption)
            );
        }
        Item::Animation {
            caption,
            bytes,
            mime,
        } => {
            let uri = data_uri(mime, bytes);
            if mime.starts_with("video/") {
                let _ = writeln!(
                    h,
                    "<figure><video src=\"{uri}\" autoplay loop muted playsinline \
                     aria-label=\"{}\"></video><figcaption>{}</figcaption></figure>",
                    escape(caption),
                    escape(caption)
                );
            } else {
                let _ = writeln!(
                    h,
                    "<figure><img src=\"{uri}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
                    escape(caption),
                    escape(caption)
                );
            }
        }
        Item::Plot(plot) => {
            let _ = writeln!(
                h,
                "<figure>\n{}\n<figcaption>{}</figcaption></figure>",
                plot_svg(plot),
                escape(&plot.title)
            );
        }
        Item::Table(t) => {
            h.push_str("<table>\n");
            let _ = writeln!(h, "<caption>{}</caption>", escape(&t.caption));
            if !t.header.is_empty() {
                h.push_str("<thead><tr>");
                for c in &t.header {
                    let _ = write!(h, "<th>{}</th>", escape(c));
                }
                h.push_str("</tr></thead>\n");
            }
            h.push_str("<tbody>\n");
            for row in &t.rows {
                h.push_str("<tr>");
                for c in row {
                    if is_number(c) {
                        let _ = write!(h, "<td class=\"num\">{}</td>", escape(c));
                    } else {
                        let _ = write!(h, "<td>{}</td>", escape(c));
                    }
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</tbody></table>\n");
        }
    }
}

/// A cell that reads as a number: `1.5`, `-3`, `2e-4`, `12.5 %`, `inf`.
fn is_number(s: &str) -> bool {
    let t = s.trim().trim_end_matches('%').trim_end();
    !t.is_empty() && t.parse::<f64>().is_ok()
}

/// `data:<mime>;base64,<bytes>`, attribute-safe.
fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!(
        "data:{};base64,{}",
        escape(mime),
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// Escapes text for HTML element content and quoted attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The plot as an SVG document (no XML declaration), [`PLOT_SIZE`] pixels.
///
/// Axis ranges cover the drawable points with a 5 % margin (a factor on a log axis); without
/// drawable points the axes span `[0, 1]` (`[1, 10]` on a log axis). If drawing fails (it does
/// not for finite ranges) the SVG holds a one-line note instead of the chart.
pub fn plot_svg(plot: &Plot) -> String {
    let segments: Vec<Vec<Vec<(f64, f64)>>> = plot
        .series
        .iter()
        .map(|s| drawable_segments(&s.points, plot.log_y))
        .collect();
    let points = || segments.iter().flatten().flatten();
    let x = padded_range(points().map(|p| p.0), false);
    let y = padded_range(points().map(|p| p.1), plot.log_y);
    let mut svg = String::new();
    let result = if plot.log_y {
        let y: LogCoord<f64> = y.log_scale().into();
        draw_chart(&mut svg, plot, &segments, x, y)
    } else {
        let y: RangedCoordf64 = y.into();
        draw_chart(&mut svg, plot, &segments, x, y)
    };
    if let Err(e) = result {
        svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"40\">\
             <text x=\"4\" y=\"24\">plot failed: {}</text></svg>",
            PLOT_SIZE.0,
            escape(&e)
        );
    }
    svg
}

/// The runs of consecutive drawable points of a series: finite, and `y > 0` on a log axis.
fn drawable_segments(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut run = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() && (!log_y || y > 0.0) {
            run.push((x, y));
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out
}

/// The range of `values` widened by 5 % on each side (on a log axis: by 5 % of the decades).
fn padded_range(values: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return if log { 1.0..10.0 } else { 0.0..1.0 };
    }
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let pad = if h > l { 0.05 * (h - l) } else { 0.5 };
        10f64.powf(l - pad)..10f64.powf(h + pad)
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        lo - pad..hi + pad
    }
}

/// An axis tick label with at most 4 significant digits, trailing zeros trimmed: `0.25`,
/// `1200`, `1e-5`, `2.5e6` (plotters' default prints `9.99999999e-5` on a log axis).
fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { v.to_string() };
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{e}")
    }
}

/// Draws the chart into `svg` with x linear over `x` and y over the coordinate `y`.
fn draw_chart<Y>(
    svg: &mut String,
    plot: &Plot,
    segments: &[Vec<Vec<(f64, f64)>>],
    x: Range<f64>,
    y: Y,
) -> Result<(), String>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let root = SVGBackend::with_string(svg, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0))
        .max_light_lines(4)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .draw()
        .map_err(|e| err(&e))?;
    for (i, (series, runs)) in plot.series.iter().zip(segments).enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let line = colour.stroke_width(2);
        for run in runs {
            chart
                .draw_series(LineSeries::new(run.iter().copied(), line))
                .map_err(|e| err(&e))?;
        }
        let marker = i / COLOURS.len() % 3;
        let pts = runs.iter().flatten().copied();
        let anno = match marker {
            0 => chart
                .draw_series(pts.map(|p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| err(&e))?,
            1 => chart
                .draw_series(pts.map(|p| TriangleMarker::new(p, 4, colour.filled())))
                .map_err(|e| err(&e))?,
            _ => chart
                .draw_series(pts.map(|p| Cross::new(p, 4, colour.stroke_width(2))))
                .map_err(|e| err(&e))?,
        };
        anno.label(series.name.as_str()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
        });
    }
    if !plot.series.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0xAA, 0xAA, 0xAA))
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(1.0), "1");
        assert_eq!(tick_label(1200.0), "1200");
        assert_eq!(tick_label(-0.5), "-0.5");
        assert_eq!(tick_label(9.999_999_99e-5), "1e-4");
        assert_eq!(tick_label(2.5e6), "2.5e6");
    }

    #[test]
    fn numbers_are_recognized() {
        assert!(is_number("0.012") && is_number(" -3 ") && is_number("12.5 %"));
        assert!(is_number("2e-4") && is_number("inf"));
        assert!(!is_number("n/a") && !is_number("") && !is_number("%"));
    }
}
