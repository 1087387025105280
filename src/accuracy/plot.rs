//! The report's plots (plotters), as SVG and PNG: HDR-FLIP against GPU time
//! on log-log axes with the Pareto front labelled, and relMSE against samples
//! per pixel or frames beside the Monte-Carlo slope (relMSE ∝ 1/N).
use super::report::{curves, label, significant};
use super::{AccuracyError, Point, Report};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const SIZE: (u32, u32) = (1100, 720);
const FONT: &str = "sans-serif";

/// Registers the PNG backend's font once: the Hack font that egui's font crate
/// embeds, so drawing text needs no system font.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        );
    });
}

const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The families in the order they first appear, each with its points.
fn families(points: &[Point]) -> Vec<(String, Vec<&Point>)> {
    let mut out: Vec<(String, Vec<&Point>)> = Vec::new();
    for p in points {
        match out.iter_mut().find(|f| f.0 == p.family) {
            Some(f) => f.1.push(p),
            None => out.push((p.family.clone(), vec![p])),
        }
    }
    out
}

/// Log-axis bounds around the positive finite values, padded.
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    if hi <= lo * 1.01 {
        return (lo / 2.0, hi * 2.0);
    }
    (lo / 1.4, hi * 1.4)
}

fn positive(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

type LogChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::combinators::LogCoord<f64>,
        plotters::coord::combinators::LogCoord<f64>,
    >,
>;

/// A log-log chart with its caption, axes and mesh drawn.
fn log_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    caption: String,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    x_desc: &str,
    y_desc: &str,
) -> Result<LogChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|x| significant(*x, 3))
        .y_label_formatter(&|y| significant(*y, 3))
        .label_style((FONT, 13))
        .draw()?;
    Ok(chart)
}

/// One family's points as a line with dots, in the legend as `name`.
fn draw_curve<'a, DB: DrawingBackend + 'a>(
    chart: &mut LogChart<'a, DB>,
    k: usize,
    name: String,
    mut xy: Vec<(f64, f64)>,
) -> DrawResult<DB> {
    let colour = COLOURS[k % COLOURS.len()];
    xy.retain(|&(x, y)| positive(x, y));
    xy.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3)));
    chart.draw_series(xy.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
    Ok(())
}

fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut LogChart<'a, DB>) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

fn error_vs_time<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &Report) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (x0, x1) = bounds(r.points.iter().map(|p| p.gpu_ms));
    let (y0, y1) = bounds(r.points.iter().map(|p| p.hdr_flip));
    let mut chart = log_chart(
        root,
        format!(
            "HDR-FLIP against GPU time: {}, {}x{}, {}",
            r.scene, r.width, r.height, r.device
        ),
        (x0, x1),
        (y0, y1),
        "GPU time of the image (ms, log)",
        "HDR-FLIP (log)",
    )?;
    for (k, (family, pts)) in families(&r.points).into_iter().enumerate() {
        let xy = pts.iter().map(|p| (p.gpu_ms, p.hdr_flip)).collect();
        draw_curve(&mut chart, k, family, xy)?;
    }
    // The Pareto front: a thick black line through its points, each labelled.
    let mut front: Vec<&Point> = r
        .points
        .iter()
        .filter(|p| p.pareto && positive(p.gpu_ms, p.hdr_flip))
        .collect();
    front.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    let front_xy: Vec<(f64, f64)> = front.iter().map(|p| (p.gpu_ms, p.hdr_flip)).collect();
    chart
        .draw_series(LineSeries::new(front_xy.clone(), BLACK.stroke_width(3)))?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3)));
    chart.draw_series(front.iter().map(|p| {
        EmptyElement::at((p.gpu_ms, p.hdr_flip))
            + Circle::new((0, 0), 6, BLACK.stroke_width(2))
            + Text::new(label(p), (7, -16), (FONT, 12))
    }))?;
    draw_legend(&mut chart)?;
    root.present()
}

fn error_vs_samples<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &Report,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let curves = curves(&r.points);
    let n = |p: &Point| {
        if p.axis == "spp" {
            p.settings.spp as f64
        } else {
            p.settings.frames as f64
        }
    };
    let all: Vec<&Point> = curves.iter().flat_map(|c| c.1.iter().copied()).collect();
    let (x0, x1) = bounds(all.iter().map(|p| n(p)));
    let (y0, y1) = bounds(all.iter().map(|p| p.rel_mse));
    let mut chart = log_chart(
        root,
        format!(
            "relMSE against samples per pixel (reference) or frames (real-time): {}",
            r.scene
        ),
        (x0, x1),
        (y0, y1),
        "spp or frames (log)",
        "relMSE (log)",
    )?;
    for (k, (family, pts)) in curves.iter().enumerate() {
        let xy = pts.iter().map(|p| (n(p), p.rel_mse)).collect();
        draw_curve(&mut chart, k, family.clone(), xy)?;
    }
    // The ideal Monte-Carlo slope through the reference curve's first point.
    let anchor = curves
        .iter()
        .find(|c| c.0 == "reference spp")
        .and_then(|c| c.1.first())
        .or_else(|| all.first());
    if let Some(a) = anchor.filter(|a| positive(n(a), a.rel_mse)) {
        let (nx, e) = (n(a), a.rel_mse);
        let ideal: Vec<(f64, f64)> = (0..=40)
            .map(|i| x0 * (x1 / x0).powf(i as f64 / 40.0))
            .map(|x| (x, e * nx / x))
            .filter(|&(_, y)| y >= y0 && y <= y1)
            .collect();
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(ideal, 8, 6, grey.stroke_width(2)))?
            .label("ideal 1/N")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(2))
            });
    }
    draw_legend(&mut chart)?;
    root.present()
}

#[derive(Clone, Copy)]
enum Kind {
    ErrorVsTime,
    ErrorVsSamples,
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &Report,
    kind: Kind,
) -> DrawResult<DB> {
    match kind {
        Kind::ErrorVsTime => error_vs_time(root, r),
        Kind::ErrorVsSamples => error_vs_samples(root, r),
    }
}

/// Draws both plots into `dir` as SVG and PNG; returns the file names.
pub(super) fn draw_all(r: &Report, dir: &Path) -> Result<Vec<String>, AccuracyError> {
    register_font();
    let mut names = Vec::new();
    for (name, kind) in [
        ("error_vs_time", Kind::ErrorVsTime),
        ("error_vs_samples", Kind::ErrorVsSamples),
    ] {
        let fail = |why: String| AccuracyError::Plot {
            name: name.to_string(),
            why,
        };
        let svg = dir.join(format!("{name}.svg"));
        {
            let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
            draw(&root, r, kind).map_err(|e| fail(e.to_string()))?;
        }
        let mut rgb = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
            draw(&root, r, kind).map_err(|e| fail(e.to_string()))?;
        }
        let png = dir.join(format!("{name}.png"));
        crate::image_io::write_png_srgb8(&png, SIZE.0, SIZE.1, &rgb)?;
        names.push(format!("{name}.svg"));
        names.push(format!("{name}.png"));
    }
    Ok(names)
}
