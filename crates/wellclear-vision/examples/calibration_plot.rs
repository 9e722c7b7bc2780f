//! Draws the calibration of the probabilistic camera model against the image
//! pipeline: [`calibrate`] on the defaults (the 1280 × 720, 60° camera, the
//! default scene and detector, seed 1, spans 5/10/20 m, 250 m to 8 km — the
//! table of the `print_default_calibration` test), as one PNG of two panels:
//!
//! * the detection rate per frame against range, measured (points, with the
//!   binomial 1σ of the cell's frames) and the camera model's
//!   [`camera_detection_probability`] for the same spans, with the default
//!   settings (solid) and with the fitted `r₅₀` and `p_max` (dashed);
//! * the RMS angular error per axis against range (log scale), measured
//!   (filled points: the small targets pooled into the fitted σ; hollow: wider
//!   than [`SMALL_TARGET_MAX_PX`]), against the model's default σ (solid),
//!   the fitted σ (dashed) and the centroid's quantisation floor
//!   `1/(F √12)` (dotted).
//!
//! ```sh
//! cargo run --release -p wellclear-vision --example calibration_plot -- OUT_DIR [FRAMES]
//! ```
//!
//! writes `OUT_DIR/camera-calibration.png` (FRAMES per cell, default 20) and
//! prints the table and the fit on stdout.

#![allow(clippy::print_stdout)]

use std::error::Error;
use std::path::PathBuf;

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use wellclear_sense::config::CameraSensor;
use wellclear_sense::sensors::camera_detection_probability;
use wellclear_vision::calibration::SMALL_TARGET_MAX_PX;
use wellclear_vision::{Calibration, ImageCamera, calibrate};

/// The ranges of the calibration, m.
const RANGES_M: [f64; 11] = [
    250.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 4000.0, 5000.0, 6500.0, 8000.0,
];
/// The wingspans, m, and their colours.
const SPANS: [(f64, RGBColor); 3] = [
    (5.0, RGBColor(31, 119, 180)),
    (10.0, RGBColor(214, 39, 40)),
    (20.0, RGBColor(44, 160, 44)),
];
/// The calibration's seed (that of `print_default_calibration`).
const SEED: u64 = 1;
/// Frames per cell without a FRAMES argument.
const DEFAULT_FRAMES: usize = 20;
/// The PNG's size, px.
const SIZE: (u32, u32) = (1600, 700);
/// The file written into OUT_DIR.
const FILE_NAME: &str = "camera-calibration.png";
/// The registered font family.
const FONT: &str = "sans-serif";
/// Right end of the range axes, km.
const MAX_RANGE_KM: f64 = 8.5;

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: calibration_plot OUT_DIR [FRAMES]";
    let out_dir = PathBuf::from(args.next().ok_or(usage)?);
    let frames = match args.next() {
        Some(f) => f
            .parse::<usize>()
            .map_err(|e| format!("FRAMES {f:?}: {e}"))?,
        None => DEFAULT_FRAMES,
    };
    if frames == 0 || args.next().is_some() {
        return Err(usage.into());
    }
    // PNG text needs a font; the embedded DejaVu Sans, as in wellclear-io.
    plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "cannot load the embedded DejaVu Sans font")?;

    let settings = CameraSensor::default();
    let camera = ImageCamera::default();
    let spans: Vec<f64> = SPANS.iter().map(|(b, _)| *b).collect();
    let cal = calibrate(&settings, &camera, &RANGES_M, &spans, frames, SEED)?;
    println!("{cal}");

    std::fs::create_dir_all(&out_dir)?;
    let path = out_dir.join(FILE_NAME);
    let root = BitMapBackend::new(&path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "Camera model vs image pipeline: {} × {} px over {}°, {frames} frames per cell, seed {SEED}",
            camera.width_px, camera.height_px, camera.horizontal_fov_deg
        ),
        (FONT, 26),
    )?;
    let (left, right) = root.split_horizontally(SIZE.0 / 2);
    draw_detection(&left, &cal, &settings)?;
    draw_angular_error(&right, &cal, &settings, &camera)?;
    root.present()?;
    println!("wrote {}", path.display());
    Ok(())
}

/// A legend entry without data: `style` drawn as a 24 px line, dashed or
/// not.
fn legend_line<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    label: String,
    style: ShapeStyle,
    dashed: bool,
) -> Result<(), Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(|e| e.to_string())?
        .label(label)
        .legend(move |(x, y)| {
            if dashed {
                DashedPathElement::new(vec![(x, y), (x + 24, y)], 5, 4, style).into_dyn()
            } else {
                PathElement::new(vec![(x, y), (x + 24, y)], style).into_dyn()
            }
        });
    Ok(())
}

/// Detection rate per frame against range, with the model's curves.
fn draw_detection<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    cal: &Calibration,
    settings: &CameraSensor,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let fitted = cal.apply(settings);
    let mut chart = ChartBuilder::on(area)
        .caption("Detection rate per frame", (FONT, 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        // Room above 1 for the legend, clear of the points.
        .build_cartesian_2d(0.0..MAX_RANGE_KM, 0.0..1.32)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("range (km)")
        .y_desc("frames with the target detected")
        .y_labels(8)
        .y_label_formatter(&|v| {
            if *v <= 1.0 + 1e-9 {
                format!("{v:.1}")
            } else {
                String::new()
            }
        })
        .label_style((FONT, 16))
        .draw()
        .map_err(|e| e.to_string())?;
    for &(b, color) in &SPANS {
        draw_detection_span(&mut chart, cal, settings, &fitted, b, color)?;
    }
    legend_line(
        &mut chart,
        format!(
            "model, defaults: r₅₀ = {:.2} km × span / 10 m, p_max = {:.2}",
            settings.half_detection_range_m * 1e-3,
            settings.max_detection_probability
        ),
        BLACK.stroke_width(2),
        false,
    )?;
    legend_line(
        &mut chart,
        format!(
            "model, fitted: r₅₀ = {:.2} km, p_max = {:.2} (RMS residual {:.2})",
            cal.half_detection_range_m * 1e-3,
            cal.max_detection_probability,
            cal.fit_rms_residual
        ),
        BLACK.stroke_width(2),
        true,
    )?;
    draw_key(&mut chart)
}

/// One span's detection rates: the model's curves with the default
/// (solid) and fitted (dashed) settings, and the measured rates with the
/// binomial 1σ of their cell's frames.
fn draw_detection_span<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    cal: &Calibration,
    settings: &CameraSensor,
    fitted: &CameraSensor,
    b: f64,
    color: RGBColor,
) -> Result<(), Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(
            detection_curve(settings, b),
            color.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(DashedLineSeries::new(
            detection_curve(fitted, b),
            6,
            5,
            color.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    let cells: Vec<_> = cal.cells.iter().filter(|c| c.wingspan_m == b).collect();
    chart
        .draw_series(cells.iter().map(|c| {
            let p = c.detection_rate;
            let sigma = (p * (1.0 - p) / c.frames as f64).sqrt();
            ErrorBar::new_vertical(
                c.range_m * 1e-3,
                (p - sigma).max(0.0),
                p,
                (p + sigma).min(1.0),
                color.stroke_width(1),
                8,
            )
        }))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(
            cells
                .iter()
                .map(|c| Circle::new((c.range_m * 1e-3, c.detection_rate), 5, color.filled())),
        )
        .map_err(|e| e.to_string())?
        .label(format!("{b:.0} m span: measured"))
        .legend(move |(x, y)| Circle::new((x + 12, y), 5, color.filled()));
    Ok(())
}

/// The model's detection probability of span `b` against range, (km,
/// probability), sampled finely enough to draw as a curve.
fn detection_curve(model: &CameraSensor, b: f64) -> Vec<(f64, f64)> {
    (0..=340)
        .map(|k| {
            let r_km = MAX_RANGE_KM * f64::from(k) / 340.0;
            (r_km, camera_detection_probability(model, r_km * 1e3, b))
        })
        .collect()
}

/// The key of a panel, upper right.
fn draw_key<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), Box<dyn Error>> {
    chart
        .configure_series_labels()
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// RMS angular error per axis against range, with the model's σ.
fn draw_angular_error<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    cal: &Calibration,
    settings: &CameraSensor,
    camera: &ImageCamera,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let focal_px = camera.focal_length_px();
    let floor_mrad = camera.boresight_ifov_rad() / 12f64.sqrt() * 1e3;
    let mut chart = ChartBuilder::on(area)
        .caption("Angular error of the detections (RMS per axis)", (FONT, 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..MAX_RANGE_KM, (0.05..30.0).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("range (km)")
        .y_desc("angular error (mrad)")
        .y_label_formatter(&|v| format!("{v}"))
        .label_style((FONT, 16))
        .draw()
        .map_err(|e| e.to_string())?;
    draw_error_levels(&mut chart, cal, settings, floor_mrad)?;
    for &(b, color) in &SPANS {
        draw_error_span(&mut chart, cal, b, color, focal_px)?;
    }
    draw_key(&mut chart)
}

/// The error levels of the model: its default and fitted σ, and the
/// centroid's quantisation floor below which no detector's error falls.
fn draw_error_levels<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    cal: &Calibration,
    settings: &CameraSensor,
    floor_mrad: f64,
) -> Result<(), Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let level = |mrad: f64| vec![(0.0, mrad), (MAX_RANGE_KM, mrad)];
    chart
        .draw_series(LineSeries::new(
            level(settings.sigma_rad * 1e3),
            BLACK.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label(format!(
            "model σ, default: {:.2} mrad",
            settings.sigma_rad * 1e3
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    if let Some(sigma) = cal.sigma_rad {
        chart
            .draw_series(DashedLineSeries::new(
                level(sigma * 1e3),
                6,
                5,
                BLACK.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!(
                "fitted σ (targets ≤ {SMALL_TARGET_MAX_PX:.0} px across): {:.2} mrad",
                sigma * 1e3
            ))
            .legend(|(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + 24, y)], 5, 4, BLACK.stroke_width(2))
            });
    }
    let grey = RGBColor(120, 120, 120);
    chart
        .draw_series(DashedLineSeries::new(
            level(floor_mrad),
            2,
            4,
            grey.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label(format!(
            "centroid quantisation 1/(F √12): {floor_mrad:.2} mrad"
        ))
        .legend(move |(x, y)| {
            DashedPathElement::new(vec![(x, y), (x + 24, y)], 2, 4, grey.stroke_width(2))
        });
    Ok(())
}

/// One span's measured RMS angular errors, filled where the target is
/// small enough to enter the fitted σ, hollow where it is not.
fn draw_error_span<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    cal: &Calibration,
    b: f64,
    color: RGBColor,
    focal_px: f64,
) -> Result<(), Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let points: Vec<(f64, f64, bool)> = cal
        .cells
        .iter()
        .filter(|c| c.wingspan_m == b)
        .filter_map(|c| {
            let rms = c.rms_angular_error_rad?;
            let small = b / c.range_m * focal_px <= SMALL_TARGET_MAX_PX;
            Some((c.range_m * 1e-3, rms * 1e3, small))
        })
        .collect();
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|&(r, e, _)| (r, e)),
            color.mix(0.5).stroke_width(1),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(points.iter().map(|&(r, e, small)| {
            let style = if small {
                color.filled()
            } else {
                color.stroke_width(2)
            };
            Circle::new((r, e), 5, style)
        }))
        .map_err(|e| e.to_string())?
        .label(format!("{b:.0} m span: measured"))
        .legend(move |(x, y)| Circle::new((x + 12, y), 5, color.filled()));
    Ok(())
}
