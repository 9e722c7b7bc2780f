//! The plots of a Monte Carlo run: separation CDFs and risk ratios.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use wellclear_core::Named;
use wellclear_core::volume::Standard;
use wellclear_mc::McSummary;
use wellclear_mc::stats::ConfigurationSummary;

use crate::output::OutputError;
use crate::plot::{Figure, ensure_font, write_figure};

/// Empirical CDFs of the minimum normalized separation (unmitigated and each
/// configuration) and the risk ratios with their 95 % intervals, each as SVG
/// and PNG. `separations[k]` holds run `k`'s minima (run 0 = unmitigated).
pub fn write_mc_plots(
    dir: &Path,
    summary: &McSummary,
    labels: &[String],
    separations: &[Vec<f64>],
) -> Result<Vec<PathBuf>, OutputError> {
    ensure_font()?;
    let cdf = SeparationCdf {
        labels,
        separations,
    };
    let mut written = Vec::from(write_figure(dir, "separation_cdf", &cdf)?);
    written.extend(write_figure(dir, "risk_ratios", &RiskRatios(summary))?);
    Ok(written)
}

/// The empirical CDFs of [`write_mc_plots`].
struct SeparationCdf<'a> {
    labels: &'a [String],
    separations: &'a [Vec<f64>],
}

impl Figure for SeparationCdf<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        draw_cdf(root, self.labels, self.separations)
    }
}

/// The risk-ratio plot of [`write_mc_plots`].
struct RiskRatios<'a>(&'a McSummary);

impl Figure for RiskRatios<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        draw_ratios(root, self.0)
    }
}

const COLORS: [RGBColor; 4] = [
    RGBColor(90, 90, 90),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

fn draw_cdf<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    labels: &[String],
    separations: &[Vec<f64>],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let x_max = 3.0;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Minimum normalized separation: empirical CDF",
            ("sans-serif", 26),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_max, 0.0..1.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("min normalized separation √(ΔᵀDΔ) (1 = safety ellipsoid)")
        .y_desc("fraction of encounters ≤ x")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(e)?;
    for (k, (label, values)) in labels.iter().zip(separations).enumerate() {
        let mut sorted: Vec<f64> = values.iter().map(|v| v.min(x_max)).collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len().max(1) as f64;
        let points: Vec<(f64, f64)> = sorted
            .iter()
            .enumerate()
            .map(|(i, v)| (*v, (i + 1) as f64 / n))
            .collect();
        let color = COLORS[k % COLORS.len()];
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(e)?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .draw_series(LineSeries::new([(1.0, 0.0), (1.0, 1.0)], BLACK.mix(0.4)))
        .map_err(e)?;
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// The accepted non-cooperative risk-ratio target of a standard's event:
/// NMAC ≤ 0.3, loss of well clear ≤ 0.5.
fn risk_ratio_target(standard: Standard) -> f64 {
    match standard {
        Standard::Nmac => 0.3,
        _ => 0.5,
    }
}

/// The top of the risk-ratio axis: 1, or the highest interval's end.
fn ratio_axis_top(summary: &McSummary) -> f64 {
    summary
        .configurations
        .iter()
        .flat_map(|k| k.by_standard.values().iter().filter_map(|r| r.ci95))
        .fold(1.0f64, |top, [_, hi]| top.max(hi))
}

/// A configuration's error bars `(x, ratio, low, high)`, one per standard
/// with a ratio, at the standard's index shifted by `offset`.
fn ratio_points(k: &ConfigurationSummary, offset: f64) -> Vec<(f64, f64, f64, f64)> {
    k.by_standard
        .iter()
        .filter_map(|(standard, r)| {
            let ratio = r.ratio?;
            let [lo, hi] = r.ci95.unwrap_or([ratio, ratio]);
            Some((standard.index() as f64 + offset, ratio, lo, hi))
        })
        .collect()
}

fn draw_ratios<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    summary: &McSummary,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let top = ratio_axis_top(summary);
    // One group of error bars per standard, at x = its index.
    let groups = Standard::ALL.len();
    let n_configs = summary.configurations.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Risk ratios (mitigated / unmitigated) with 95 % bootstrap intervals",
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..groups as f64 - 0.5, 0.0..top * 1.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups)
        .x_label_formatter(&|x: &f64| {
            let i = x.round();
            match Standard::ALL.get(i as usize) {
                Some(standard) if (x - i).abs() < 1e-6 && i >= 0.0 => standard.event().to_owned(),
                _ => String::new(),
            }
        })
        .y_desc("risk ratio")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(e)?;
    for (c, k) in summary.configurations.iter().enumerate() {
        let color = COLORS[(c + 1) % COLORS.len()];
        let offset = (c as f64 - (n_configs - 1.0) / 2.0) * 0.2;
        let points = ratio_points(k, offset);
        chart
            .draw_series(points.iter().map(|(x, y, lo, hi)| {
                ErrorBar::new_vertical(*x, *lo, *y, *hi, color.stroke_width(2), 12)
            }))
            .map_err(e)?
            .label(k.shape.to_string())
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        chart
            .draw_series(
                points
                    .iter()
                    .map(|(x, y, _, _)| Circle::new((*x, *y), 5, color.filled())),
            )
            .map_err(e)?;
    }
    for &standard in Standard::ALL {
        let (x, target) = (standard.index() as f64, risk_ratio_target(standard));
        chart
            .draw_series(LineSeries::new(
                [(x - 0.5, target), (x + 0.5, target)],
                BLACK.mix(0.5),
            ))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
