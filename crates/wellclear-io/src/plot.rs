//! Plots of a run, as SVG and PNG: a top view (x–y) and a side view (x–z)
//! with each obstacle's ellipsoid cross-section and the aiming points used
//! (as in the paper's Figs. 3–4), and the command magnitude against time.
//!
//! PNG text uses the DejaVu Sans font embedded by the `dejavu` crate, so no
//! system font is needed.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use wellclear_core::planner::Target;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario};

use crate::output::OutputError;

/// Pixel size of every plot.
pub const PLOT_SIZE: (u32, u32) = (1100, 650);

const FONT: &str = "sans-serif";

/// Registers the embedded font once per process (plotters keeps a global
/// font table).
pub(crate) fn ensure_font() -> Result<(), OutputError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(OutputError::Plot {
            path: String::new(),
            message: "cannot load the embedded DejaVu Sans font".to_owned(),
        })
    }
}

/// Which projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum View {
    /// x (north) against y (east).
    Top,
    /// x (north) against −z (up).
    Side,
}

impl View {
    fn axis(self) -> usize {
        match self {
            View::Top => 1,
            View::Side => 2,
        }
    }

    /// Sign that puts "up" upwards in the side view.
    fn sign(self) -> f64 {
        match self {
            View::Top => 1.0,
            View::Side => -1.0,
        }
    }

    fn y_label(self) -> &'static str {
        match self {
            View::Top => "y (east) [m]",
            View::Side => "-z (up) [m]",
        }
    }
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];

fn padded(lo: f64, hi: f64, fraction: f64, minimum: f64) -> std::ops::Range<f64> {
    let span = (hi - lo).max(minimum);
    let mid = 0.5 * (lo + hi);
    (mid - 0.5 * span * (1.0 + fraction))..(mid + 0.5 * span * (1.0 + fraction))
}

/// An obstacle's cross-section in a view.
struct Outline {
    id: String,
    centre: (f64, f64),
    semi_axes: (f64, f64),
}

fn draw_view<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
    view: View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (axis, sign) = (view.axis(), view.sign());
    let point = |p: &nalgebra::Point3<f64>| (p.x, sign * p[axis]);
    let trajectory: Vec<(f64, f64)> = rows.iter().map(|r| point(&r.position_ned_m)).collect();
    // Obstacles drawn where they are at their closest approach.
    let obstacles: Vec<Outline> = scenario
        .obstacles
        .iter()
        .zip(&summary.obstacles)
        .map(|(o, s)| {
            let axes = o.safety.semi_axes_m();
            Outline {
                id: o.id.clone(),
                centre: point(&o.position_at(s.time_of_min_s)),
                semi_axes: (axes.x, axes[axis]),
            }
        })
        .collect();
    let destination = point(&scenario.destination.position_ned_m);

    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut include = |(x, y): (f64, f64)| {
        x_lo = x_lo.min(x);
        x_hi = x_hi.max(x);
        y_lo = y_lo.min(y);
        y_hi = y_hi.max(y);
    };
    trajectory.iter().copied().for_each(&mut include);
    include(destination);
    for Outline {
        centre: (cx, cy),
        semi_axes: (ax, ay),
        ..
    } in &obstacles
    {
        include((cx - ax, cy - ay));
        include((cx + ax, cy + ay));
    }
    let x_range = padded(x_lo, x_hi, 0.05, 10.0);
    let y_range = padded(y_lo, y_hi, 0.15, 10.0);
    let in_view = |(x, y): &(f64, f64)| x_range.contains(x) && y_range.contains(y);

    let title = match view {
        View::Top => format!("{} ({}): top view", scenario.name, summary.guidance),
        View::Side => format!("{} ({}): side view", scenario.name, summary.guidance),
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 26))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())?;
    chart
        .configure_mesh()
        .x_desc("x (north) [m]")
        .y_desc(view.y_label())
        .label_style((FONT, 16))
        .draw()?;

    for (k, outline) in obstacles.iter().enumerate() {
        let Outline {
            id,
            centre: (cx, cy),
            semi_axes: (ax, ay),
        } = outline;
        let color = PALETTE[k % PALETTE.len()];
        let outline: Vec<(f64, f64)> = (0..=180)
            .map(|i| {
                let a = f64::from(i) * std::f64::consts::TAU / 180.0;
                (cx + ax * a.cos(), cy + ay * a.sin())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(outline, color.stroke_width(2)))?
            .label(format!("{id} (d_safe at closest approach)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart.draw_series(std::iter::once(Circle::new((*cx, *cy), 4, color.filled())))?;
        if scenario.obstacles.get(k).is_some_and(|o| o.is_moving()) {
            let track: Vec<(f64, f64)> = rows
                .iter()
                .step_by(15)
                .filter_map(|r| r.obstacle_positions_ned_m.get(k).map(&point))
                .filter(in_view)
                .collect();
            chart.draw_series(LineSeries::new(track, color.mix(0.5).stroke_width(1)))?;
        }
    }
    // Aiming points of far moving obstacles can lie outside the view: skip those.
    let aiming: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| matches!(r.target, Target::Obstacle { .. }))
        .step_by(15)
        .map(|r| point(&r.waypoint_ned_m))
        .filter(in_view)
        .collect();
    if !aiming.is_empty() {
        chart
            .draw_series(
                aiming
                    .iter()
                    .map(|p| Cross::new(*p, 4, BLACK.stroke_width(1))),
            )?
            .label("aiming points used")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, BLACK.stroke_width(1)));
    }
    chart
        .draw_series(LineSeries::new(trajectory, BLUE.stroke_width(2)))?
        .label("ownship")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            destination,
            8,
            BLUE.filled(),
        )))?
        .label("destination")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLUE.filled()));
    chart
        .configure_series_labels()
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    Ok(())
}

fn draw_command<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let magnitude: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.time_s, r.command_ned_mps2.norm()))
        .collect();
    let t_end = rows.last().map_or(1.0, |r| r.time_s.max(1e-3));
    let u_max = magnitude
        .iter()
        .map(|(_, u)| *u)
        .fold(0.0, f64::max)
        .max(1e-3);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!(
                "{} ({}): command, J = {:.3}",
                scenario.name, summary.guidance, summary.cost
            ),
            (FONT, 26),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, 0.0..u_max * 1.08)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("|u| [m/s²]")
        .label_style((FONT, 16))
        .draw()?;
    // Shade the steps spent on aiming points.
    let maneuvering = rows
        .iter()
        .filter(|r| matches!(r.target, Target::Obstacle { .. }))
        .map(|r| (r.time_s, u_max * 1.08));
    chart.draw_series(maneuvering.map(|(t, h)| {
        Rectangle::new(
            [(t, 0.0), (t + 1.0 / scenario.simulation.rate_hz, h)],
            RGBColor(255, 200, 120).mix(0.35).filled(),
        )
    }))?;
    chart
        .draw_series(LineSeries::new(magnitude, BLUE.stroke_width(1)))?
        .label("|u| (shaded: steering to an aiming point)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .configure_series_labels()
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn plot_error(path: &Path, message: impl std::fmt::Display) -> OutputError {
    OutputError::Plot {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Plot {
    Top,
    Side,
    Command,
}

impl Plot {
    fn stem(self) -> &'static str {
        match self {
            Plot::Top => "top_view",
            Plot::Side => "side_view",
            Plot::Command => "command",
        }
    }
}

/// A figure that can be drawn on any plotters backend, so one drawing gives
/// both the SVG and the PNG.
pub(crate) trait Figure {
    /// Draws the figure on `root`; the error is the backend's message.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `figure` as `dir/stem.svg` and `dir/stem.png`; returns both paths.
pub(crate) fn write_figure(
    dir: &Path,
    stem: &str,
    figure: &impl Figure,
) -> Result<[PathBuf; 2], OutputError> {
    let svg = dir.join(format!("{stem}.svg"));
    figure
        .draw(&SVGBackend::new(&svg, PLOT_SIZE).into_drawing_area())
        .map_err(|e| plot_error(&svg, e))?;
    let png = dir.join(format!("{stem}.png"));
    figure
        .draw(&BitMapBackend::new(&png, PLOT_SIZE).into_drawing_area())
        .map_err(|e| plot_error(&png, e))?;
    Ok([svg, png])
}

/// One of the plots of a run, with what it is drawn from.
struct RunFigure<'a> {
    plot: Plot,
    scenario: &'a Scenario,
    rows: &'a [TrajectoryRow],
    summary: &'a RunSummary,
}

impl Figure for RunFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (scenario, rows, summary) = (self.scenario, self.rows, self.summary);
        match self.plot {
            Plot::Top => draw_view(root, scenario, rows, summary, View::Top),
            Plot::Side => draw_view(root, scenario, rows, summary, View::Side),
            Plot::Command => draw_command(root, scenario, rows, summary),
        }
        .map_err(|e| e.to_string())
    }
}

/// Writes `top_view`, `side_view` and `command` plots, each as `.svg` and
/// `.png`, into `dir`; returns the paths written.
pub fn write_run_plots(
    dir: &Path,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
) -> Result<Vec<PathBuf>, OutputError> {
    ensure_font()?;
    let mut written = Vec::new();
    for plot in [Plot::Top, Plot::Side, Plot::Command] {
        let figure = RunFigure {
            plot,
            scenario,
            rows,
            summary,
        };
        written.extend(write_figure(dir, plot.stem(), &figure)?);
    }
    Ok(written)
}
