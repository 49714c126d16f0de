//! SVG line plots: a figure of the summary against a sweep's values (one series per method),
//! and [`plot_series`] for any named series (the design study's bound against each joint's
//! range).
//!
//! Every series has its own look: series `i` takes colour `i mod 8` of [`COLOURS`] and marker
//! `i mod 7` of [`Marker::ALL`]; as 8 and 7 share no factor, the first 56 series all differ in
//! their (colour, marker) pair, and the first 7 differ in both. The legend shows each series'
//! line and marker.

use plotters::coord::types::RangedCoordf64;
use plotters::element::ComposedElement;
use plotters::prelude::*;

use super::summary::{MethodSummary, Summary};
use super::{ReportError, format_err};

/// The series colours (the first eight of the "tab10" palette, blue first).
pub const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The shape drawn at each point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
    TriangleDown,
    Plus,
}

impl Marker {
    /// Every marker, in the order series take them.
    pub const ALL: [Marker; 7] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::Cross,
        Marker::TriangleDown,
        Marker::Plus,
    ];

    /// The outline of a polygon marker, in pixels about its point (y down); `None` for the
    /// circle.
    fn outline(self) -> Option<Vec<(i32, i32)>> {
        let points: &[(i32, i32)] = match self {
            Marker::Circle => return None,
            Marker::Square => &[(-4, -4), (4, -4), (4, 4), (-4, 4)],
            Marker::Triangle => &[(0, -5), (5, 4), (-5, 4)],
            Marker::Diamond => &[(0, -5), (5, 0), (0, 5), (-5, 0)],
            Marker::Cross => &[
                (-5, -3),
                (-3, -5),
                (0, -2),
                (3, -5),
                (5, -3),
                (2, 0),
                (5, 3),
                (3, 5),
                (0, 2),
                (-3, 5),
                (-5, 3),
                (-2, 0),
            ],
            Marker::TriangleDown => &[(0, 5), (5, -4), (-5, -4)],
            Marker::Plus => &[
                (-1, -5),
                (1, -5),
                (1, -1),
                (5, -1),
                (5, 1),
                (1, 1),
                (1, 5),
                (-1, 5),
                (-1, 1),
                (-5, 1),
                (-5, -1),
                (-1, -1),
            ],
        };
        Some(points.to_vec())
    }

    /// The marker at `at` (a point of the chart), filled with `colour`. Every marker is the
    /// same composite, a circle then a polygon, so that a series' points and its legend have
    /// one type; the part a marker does not use is transparent, and the SVG backend writes
    /// nothing for a transparent shape.
    fn at<C, DB: DrawingBackend>(self, at: C, colour: RGBColor) -> MarkerElement<C, DB> {
        let (circle, polygon) = self.parts(colour);
        EmptyElement::at(at) + circle + polygon
    }

    /// The circle and the polygon of the marker, centred on (0, 0) in pixels.
    fn parts(self, colour: RGBColor) -> (Circle<BackendCoord, i32>, Polygon<BackendCoord>) {
        let (circle, outline) = match self.outline() {
            None => (colour.filled(), Vec::new()),
            Some(points) => (TRANSPARENT.filled(), points),
        };
        let polygon_style = if outline.is_empty() {
            TRANSPARENT.filled()
        } else {
            colour.filled()
        };
        (
            Circle::new((0, 0), 4, circle),
            Polygon::new(outline, polygon_style),
        )
    }
}

/// Pixel coordinates on the drawing area.
type BackendCoord = (i32, i32);

/// A marker as drawn: see [`Marker::at`].
type MarkerElement<C, DB> =
    ComposedElement<C, DB, Circle<BackendCoord, i32>, Polygon<BackendCoord>>;

/// The colour and marker of series `i`.
pub fn series_style(i: usize) -> (RGBColor, Marker) {
    (
        COLOURS[i % COLOURS.len()],
        Marker::ALL[i % Marker::ALL.len()],
    )
}

/// Picks one figure of a method's summary, for a plot.
pub(super) type PickFigure = fn(&MethodSummary) -> Option<f64>;

/// The plots of a sweep: file stem, caption, and the figure plotted.
pub(super) const SWEEP_PLOTS: [(&str, &str, PickFigure); 3] = [
    (
        "truth_position_mm",
        "held-out position error against the truth (mm)",
        |m| m.truth_position_mm.map(|f| f.mean),
    ),
    (
        "test_position_mm",
        "held-out position error against the measured points (mm)",
        |m| m.test_position_mm.map(|f| f.mean),
    ),
    ("last_axis_deg", "last-axis orientation error (deg)", |m| {
        m.last_axis_deg
    }),
];

/// One SVG: a figure against the swept value `key`, a line per method.
pub(super) fn sweep_plot(
    summary: &Summary,
    key: &str,
    caption: &str,
    value: PickFigure,
) -> Result<String, ReportError> {
    let series: Vec<(String, Vec<(f64, f64)>)> = (summary.points[0].methods.iter())
        .enumerate()
        .map(|(mi, m)| {
            (
                m.method.clone(),
                (summary.points.iter())
                    .filter_map(|p| Some((p.value?, value(&p.methods[mi])?)))
                    .collect(),
            )
        })
        .collect();
    plot_series(
        &format!("{}: {caption}", summary.scenario),
        key,
        caption,
        &series,
    )
}

/// The x range of the points, widened when it is a single value, and the top of the y range
/// (10 % above the largest value, or 1 when there is none above 0).
fn plot_ranges(series: &[(String, Vec<(f64, f64)>)]) -> ((f64, f64), f64) {
    let points = || series.iter().flat_map(|s| &s.1);
    let x0 = points().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let x1 = points().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let y1 = points().map(|p| p.1).fold(0.0, f64::max);
    let x = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 - 1.0, x1 + 1.0)
    };
    (x, if y1 > 0.0 { y1 * 1.1 } else { 1.0 })
}

/// An SVG line plot of named series of (x, y) points, as SVG text (empty when there is no
/// point to plot).
pub fn plot_series(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    if series.iter().all(|s| s.1.is_empty()) {
        return Ok(String::new());
    }
    let ((x0, x1), y1) = plot_ranges(series);
    let mut svg = String::new();
    let e = format_err(title);
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|x| e(&x))?;
        draw_series(&mut chart, series, title)?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

/// An SVG plot of named series over categories (`names`, at x = 1, 2, …) on a logarithmic y
/// axis, for figures that span decades (empty when there is no positive point to plot).
pub fn plot_categories_log(
    title: &str,
    x_label: &str,
    y_label: &str,
    names: &[String],
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let name_at = |x: &f64| {
        let k = x.round();
        let i = k as usize;
        match (x - k).abs() < 1e-6 && i >= 1 && i <= names.len() {
            true => names[i - 1].clone(),
            false => String::new(),
        }
    };
    let x_axis = XAxis {
        range: (0.5, names.len() as f64 + 0.5),
        labels: 4 * names.len() + 1,
        format: &name_at,
    };
    plot_log_y(title, (x_label, y_label), &x_axis, series)
}

/// An SVG line plot of named series of (x, y) points on a logarithmic y axis (empty when there
/// is no positive point to plot).
pub fn plot_series_log_y(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let xs = || series.iter().flat_map(|s| &s.1).map(|p| p.0);
    let (Some(x0), Some(x1)) = (xs().reduce(f64::min), xs().reduce(f64::max)) else {
        return Ok(String::new());
    };
    let pad = 0.05 * (x1 - x0).max(1.0);
    let format = |x: &f64| format!("{x}");
    let x_axis = XAxis {
        range: (x0 - pad, x1 + pad),
        labels: 10,
        format: &format,
    };
    plot_log_y(title, (x_label, y_label), &x_axis, series)
}

/// The x axis of a plot on a logarithmic y axis: its range, how many labels, and their text.
struct XAxis<'a> {
    range: (f64, f64),
    labels: usize,
    format: &'a dyn Fn(&f64) -> String,
}

/// The plot of [`plot_categories_log`] and [`plot_series_log_y`].
fn plot_log_y(
    title: &str,
    (x_label, y_label): (&str, &str),
    x_axis: &XAxis,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let ys = || {
        series
            .iter()
            .flat_map(|s| &s.1)
            .map(|p| p.1)
            .filter(|y| *y > 0.0)
    };
    let (Some(lo), Some(hi)) = (ys().reduce(f64::min), ys().reduce(f64::max)) else {
        return Ok(String::new());
    };
    let series: Vec<(String, Vec<(f64, f64)>)> = (series.iter())
        .map(|(n, p)| (n.clone(), p.iter().copied().filter(|p| p.1 > 0.0).collect()))
        .collect();
    let mut svg = String::new();
    let e = format_err(title);
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            // Room above the curves for the legend.
            .build_cartesian_2d(
                x_axis.range.0..x_axis.range.1,
                (lo / 2.0..hi * 8.0).log_scale(),
            )
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_labels(x_axis.labels)
            .x_label_formatter(x_axis.format)
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|x| e(&x))?;
        draw_series(&mut chart, &series, title)?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

/// Draws each series (its line, markers and legend entry) on `chart`; `title` names the plot
/// in errors.
fn draw_series<'a, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<RangedCoordf64, Y>>,
    series: &[(String, Vec<(f64, f64)>)],
    title: &str,
) -> Result<(), ReportError>
where
    Y: Ranged<ValueType = f64>,
{
    let e = format_err(title);
    for (i, (name, pts)) in series.iter().enumerate() {
        let (colour, marker) = series_style(i);
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(name.clone())
            .legend(move |(x, y)| {
                let (circle, polygon) = marker.parts(colour);
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (20, 0)], colour.stroke_width(2))
                    + EmptyElement::at((10, 0))
                    + circle
                    + polygon
            });
        chart
            .draw_series(pts.iter().map(|&p| marker.at(p, colour)))
            .map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(legend_corner(series))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    Ok(())
}

/// The upper corner the curves leave empty: left when some curve rises.
fn legend_corner(series: &[(String, Vec<(f64, f64)>)]) -> SeriesLabelPosition {
    let rising = (series.iter().map(|s| &s.1))
        .filter(|p| p.len() > 1)
        .any(|p| p[p.len() - 1].1 > p[0].1);
    if rising {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    }
}
