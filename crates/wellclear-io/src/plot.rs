//! Plots of a run, as SVG and PNG: a top view (x–y) and a side view (x–z)
//! with each obstacle's ellipsoid cross-section and the aiming points used
//! (as in the paper's Figs. 3–4), and the estimated path of each tracked
//! obstacle; the command magnitude against time; and, when a sensor's
//! tracks followed an obstacle, the `track` figure ([`track`]). Every title
//! names the run: its law, shape, seed and noise, or `unmitigated`.
//!
//! PNG text uses the DejaVu Sans font embedded by the `dejavu` crate, so no
//! system font is needed.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use wellclear_core::planner::Target;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario};

use crate::atomic::{TemporaryPath, write_atomically};
use crate::output::OutputError;

pub mod track;

/// Pixel size of every plot.
pub const PLOT_SIZE: (u32, u32) = (1100, 650);

/// Most trajectory rows a plot draws: longer trajectories are thinned evenly
/// (a 250 s run at 75 Hz, 18 751 rows, is drawn whole).
pub const MAX_PLOTTED_ROWS: usize = 20_000;

/// Space right of the plotting area, px: half the widest tick label
/// ("10000.0" at 16 px) fits, so the last x tick is not clipped.
const RIGHT_MARGIN_PX: u32 = 50;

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

    fn name(self) -> &'static str {
        match self {
            View::Top => "top view",
            View::Side => "side view",
        }
    }

    /// The view's coordinates of a point.
    fn project(self, p: &nalgebra::Point3<f64>) -> (f64, f64) {
        (p.x, self.sign() * p[self.axis()])
    }
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];

/// `color` halfway to white, opaque. Tracks are drawn in it rather than
/// with transparency: plotters' bitmap backend drops 1-px translucent
/// segments that run leftwards or upwards (its fast path builds an empty
/// rectangle for them), which is how the PNG of scenario D lost the
/// intruder's track while the SVG kept it.
fn lighter(color: RGBColor) -> RGBColor {
    let half = |c: u8| ((u16::from(c) + 255) / 2) as u8;
    RGBColor(half(color.0), half(color.1), half(color.2))
}

/// The title of a plot: the scenario and what flew in it.
fn title(scenario: &Scenario, summary: &RunSummary, what: &str) -> String {
    format!("{} ({}): {what}", scenario.name, summary.label())
}

fn padded(lo: f64, hi: f64, fraction: f64, minimum: f64) -> std::ops::Range<f64> {
    let span = (hi - lo).max(minimum);
    let mid = 0.5 * (lo + hi);
    (mid - 0.5 * span * (1.0 + fraction))..(mid + 0.5 * span * (1.0 + fraction))
}

/// An obstacle's cross-section in a view, where it is at its closest
/// approach, and where the ownship is then.
struct Outline {
    id: String,
    label: String,
    centre: (f64, f64),
    semi_axes: (f64, f64),
    ownship: Option<(f64, f64)>,
    color: RGBColor,
    /// The obstacle's track, when it moves.
    track: Option<Vec<(f64, f64)>>,
    /// Its position as a confirmed track estimated it, every
    /// [`PATH_STRIDE`] rows (`None`: not tracked then).
    estimate: Vec<Option<(f64, f64)>>,
}

/// Rows between the points of an obstacle's drawn paths.
const PATH_STRIDE: usize = 15;

/// The row nearest to `time_s` (rows are in time order).
fn row_at(rows: &[TrajectoryRow], time_s: f64) -> Option<&TrajectoryRow> {
    let after = rows.partition_point(|r| r.time_s < time_s);
    [after.checked_sub(1), Some(after)]
        .into_iter()
        .flatten()
        .filter_map(|i| rows.get(i))
        .min_by(|a, b| {
            (a.time_s - time_s)
                .abs()
                .total_cmp(&(b.time_s - time_s).abs())
        })
}

fn outlines(
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
    view: View,
) -> Vec<Outline> {
    scenario
        .obstacles
        .iter()
        .zip(&summary.obstacles)
        .enumerate()
        .map(|(k, (o, s))| {
            let axes = o.safety.semi_axes_m();
            let moving = o.is_moving();
            let track = moving.then(|| {
                rows.iter()
                    .step_by(PATH_STRIDE)
                    .filter_map(|r| r.obstacle_positions_ned_m.get(k).map(|p| view.project(p)))
                    .collect()
            });
            Outline {
                id: o.id.clone(),
                label: format!(
                    "{}: d_safe at t = {:.1} s (closest approach; ○ ownship then)",
                    o.id, s.time_of_min_s
                ),
                centre: view.project(&o.position_at(s.time_of_min_s)),
                semi_axes: (axes.x, axes[view.axis()]),
                ownship: row_at(rows, s.time_of_min_s).map(|r| view.project(&r.position_ned_m)),
                color: PALETTE[k % PALETTE.len()],
                track,
                estimate: track::estimated_path(rows, k, PATH_STRIDE, |p| view.project(p)),
            }
        })
        .collect()
}

/// The ranges of a view that hold the path, the destination and the
/// obstacles' outlines.
fn view_ranges(
    trajectory: &[(f64, f64)],
    destination: (f64, f64),
    obstacles: &[Outline],
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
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
    for o in obstacles {
        let ((cx, cy), (ax, ay)) = (o.centre, o.semi_axes);
        include((cx - ax, cy - ay));
        include((cx + ax, cy + ay));
    }
    (
        padded(x_lo, x_hi, 0.05, 10.0),
        padded(y_lo, y_hi, 0.15, 10.0),
    )
}

fn draw_view<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
    view: View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let trajectory: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| view.project(&r.position_ned_m))
        .collect();
    let obstacles = outlines(scenario, rows, summary, view);
    let destination = view.project(&scenario.destination.position_ned_m);
    let (x_range, y_range) = view_ranges(&trajectory, destination, &obstacles);
    let in_view = |(x, y): &(f64, f64)| x_range.contains(x) && y_range.contains(y);

    let mut chart = ChartBuilder::on(root)
        .caption(title(scenario, summary, view.name()), (FONT, 26))
        .margin(15)
        .margin_right(RIGHT_MARGIN_PX)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())?;
    chart
        .configure_mesh()
        .x_desc("x (north) [m]")
        .y_desc(view.y_label())
        .label_style((FONT, 16))
        .draw()?;

    for o in &obstacles {
        draw_outline(&mut chart, o, &in_view)?;
    }
    draw_path(&mut chart, rows, &trajectory, destination, view, &in_view)?;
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

type ViewChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An obstacle's cross-section, its centre and the ownship then, its true
/// track (when it moves) and its estimated path (when tracked).
fn draw_outline<DB: DrawingBackend>(
    chart: &mut ViewChart<'_, DB>,
    o: &Outline,
    in_view: &dyn Fn(&(f64, f64)) -> bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let ((cx, cy), (ax, ay), color) = (o.centre, o.semi_axes, o.color);
    let outline: Vec<(f64, f64)> = (0..=180)
        .map(|i| {
            let a = f64::from(i) * std::f64::consts::TAU / 180.0;
            (cx + ax * a.cos(), cy + ay * a.sin())
        })
        .collect();
    chart
        .draw_series(LineSeries::new(outline, color.stroke_width(2)))?
        .label(o.label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    chart.draw_series(std::iter::once(Circle::new((cx, cy), 4, color.filled())))?;
    if let Some(at) = o.ownship {
        chart.draw_series(std::iter::once(Circle::new(at, 7, color.stroke_width(2))))?;
    }
    if let Some(track) = &o.track {
        let track: Vec<(f64, f64)> = track.iter().copied().filter(in_view).collect();
        let light = lighter(color);
        chart
            .draw_series(LineSeries::new(track, light.stroke_width(2)))?
            .label(format!("{} track", o.id))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], light.stroke_width(2))
            });
    }
    // The estimate dashed in the obstacle's colour, beside the lighter truth.
    let dashed = o.color.stroke_width(2);
    let in_view_only = o.estimate.iter().map(|p| p.filter(in_view));
    for (n, run) in track::runs(in_view_only).into_iter().enumerate() {
        let drawn = chart.draw_series(DashedLineSeries::new(run, 6, 4, dashed))?;
        if n == 0 {
            drawn
                .label(format!("{} estimate (confirmed track)", o.id))
                .legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 20, y)], 6, 4, dashed)
                });
        }
    }
    Ok(())
}

/// The aiming points used, the ownship's path and the destination.
fn draw_path<DB: DrawingBackend>(
    chart: &mut ViewChart<'_, DB>,
    rows: &[TrajectoryRow],
    trajectory: &[(f64, f64)],
    destination: (f64, f64),
    view: View,
    in_view: &dyn Fn(&(f64, f64)) -> bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    // Aiming points of far moving obstacles can lie outside the view: skip those.
    let aiming: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| matches!(r.target, Target::Obstacle { .. }))
        .step_by(15)
        .map(|r| view.project(&r.waypoint_ned_m))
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
        .draw_series(LineSeries::new(trajectory.to_vec(), BLUE.stroke_width(2)))?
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
            title(
                scenario,
                summary,
                &format!("command, J = {:.3}", summary.cost),
            ),
            (FONT, 26),
        )
        .margin(15)
        .margin_right(RIGHT_MARGIN_PX)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, 0.0..u_max * 1.08)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("|u| [m/s²]")
        .label_style((FONT, 16))
        .draw()?;
    // Shade the rows spent on aiming points, each as wide as the rows'
    // spacing (one step, or more when the trajectory is thinned).
    let row_spacing_s = match rows {
        [first, second, ..] => second.time_s - first.time_s,
        _ => 1.0 / scenario.simulation.rate_hz,
    };
    let maneuvering = rows
        .iter()
        .filter(|r| matches!(r.target, Target::Obstacle { .. }))
        .map(|r| (r.time_s, u_max * 1.08));
    chart.draw_series(maneuvering.map(|(t, h)| {
        Rectangle::new(
            [(t, 0.0), (t + row_spacing_s, h)],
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

    /// Its size in pixels.
    fn size(&self) -> (u32, u32) {
        PLOT_SIZE
    }
}

/// Writes `figure` as `dir/stem.svg` and `dir/stem.png`, each whole or not
/// at all (see [`crate::atomic`]); returns both paths.
pub(crate) fn write_figure(
    dir: &Path,
    stem: &str,
    figure: &impl Figure,
) -> Result<[PathBuf; 2], OutputError> {
    let svg = dir.join(format!("{stem}.svg"));
    let mut text = String::new();
    figure
        .draw(&SVGBackend::with_string(&mut text, figure.size()).into_drawing_area())
        .map_err(|e| plot_error(&svg, e))?;
    write_atomically(&svg, text.as_bytes())?;
    let png = dir.join(format!("{stem}.png"));
    let temporary = TemporaryPath::new(&png)?;
    figure
        .draw(&BitMapBackend::new(temporary.path(), figure.size()).into_drawing_area())
        .map_err(|e| plot_error(&png, e))?;
    temporary.commit()?;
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

/// At most [`MAX_PLOTTED_ROWS`] of `rows`, evenly spaced, the first kept.
fn thinned(rows: &[TrajectoryRow]) -> Vec<TrajectoryRow> {
    let stride = rows.len().div_ceil(MAX_PLOTTED_ROWS).max(1);
    rows.iter().step_by(stride).cloned().collect()
}

/// Writes `top_view`, `side_view` and `command` plots, and `track` when a
/// confirmed track followed an obstacle ([`track`]; never with the paper's
/// sensor alone), each as `.svg` and `.png`, into `dir`; returns the paths
/// written.
pub fn write_run_plots(
    dir: &Path,
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    summary: &RunSummary,
) -> Result<Vec<PathBuf>, OutputError> {
    ensure_font()?;
    let thin;
    let rows = if rows.len() > MAX_PLOTTED_ROWS {
        thin = thinned(rows);
        &thin[..]
    } else {
        rows
    };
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
    let obstacles = track::tracked_obstacles(rows);
    if !obstacles.is_empty() {
        let figure = track::TrackFigure {
            scenario,
            rows,
            summary,
            obstacles,
        };
        written.extend(write_figure(dir, track::STEM, &figure)?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wellclear_sim::TrajectoryRecorder;

    fn flown(name: &str, avoidance: bool) -> (Scenario, Vec<TrajectoryRow>, RunSummary) {
        let (mut scenario, _) = crate::builtin(name).unwrap().unwrap();
        scenario.simulation.avoidance = avoidance;
        let mut recorder = TrajectoryRecorder::new();
        let summary = wellclear_sim::run(&scenario, &mut recorder).unwrap();
        (scenario, recorder.rows, summary)
    }

    fn svg(
        plot: Plot,
        (scenario, rows, summary): &(Scenario, Vec<TrajectoryRow>, RunSummary),
    ) -> String {
        ensure_font().unwrap();
        let mut text = String::new();
        let figure = RunFigure {
            plot,
            scenario,
            rows,
            summary,
        };
        figure
            .draw(&SVGBackend::with_string(&mut text, PLOT_SIZE).into_drawing_area())
            .unwrap();
        text
    }

    /// The texts of an SVG with their right edge, px (estimated: DejaVu
    /// Sans digits are 0.64 em wide).
    pub(super) fn texts(svg: &str) -> Vec<(String, f64)> {
        svg.split("<text ")
            .skip(1)
            .map(|element| {
                let attribute = |name: &str| {
                    element
                        .split(&format!("{name}=\""))
                        .nth(1)
                        .and_then(|rest| rest.split('"').next())
                        .unwrap_or("")
                        .to_owned()
                };
                let content = element
                    .split_once('>')
                    .and_then(|(_, rest)| rest.split_once("</text>"))
                    .map_or("", |(text, _)| text.trim())
                    .to_owned();
                let x: f64 = attribute("x").parse().unwrap_or(0.0);
                let size: f64 = attribute("font-size").parse().unwrap_or(16.0);
                let width = content.chars().count() as f64 * 0.64 * size;
                let right = match attribute("text-anchor").as_str() {
                    "middle" => x + width / 2.0,
                    "end" => x,
                    _ => x + width,
                };
                (content, right)
            })
            .collect()
    }

    /// Issue 7, finding 13 (a): the PNG top view of D had lost the
    /// intruder's track (the SVG had it): plotters' bitmap backend drops
    /// translucent 1-px segments drawn leftwards, and the intruder flies
    /// towards −x.
    #[test]
    fn the_png_top_view_of_d_shows_the_intruders_track() {
        let run = flown("D", true);
        ensure_font().unwrap();
        let (w, h) = PLOT_SIZE;
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        let figure = RunFigure {
            plot: Plot::Top,
            scenario: &run.0,
            rows: &run.1,
            summary: &run.2,
        };
        figure
            .draw(&BitMapBackend::with_buffer(&mut pixels, PLOT_SIZE).into_drawing_area())
            .unwrap();
        let RGBColor(r, g, b) = lighter(PALETTE[0]);
        let track_pixels = pixels
            .chunks_exact(3)
            .filter(|p| p[0].abs_diff(r) <= 2 && p[1].abs_diff(g) <= 2 && p[2].abs_diff(b) <= 2)
            .count();
        // The track crosses most of the 1000-px plot, 2 px wide.
        assert!(track_pixels > 1000, "{track_pixels} track pixels");
    }

    /// Issue 7, finding 13 (b, d, e): titles name the law, shape, seed and
    /// noise, or "unmitigated"; the cross-section says when it is drawn.
    #[test]
    fn titles_name_the_run_and_the_cross_section_its_time() {
        let run = flown("D", true);
        let top = svg(Plot::Top, &run);
        let labels: Vec<String> = texts(&top).into_iter().map(|(t, _)| t).collect();
        assert!(
            labels.contains(&"D (spn, ellipsoid, seed 1, noise on): top view".to_owned()),
            "{labels:?}"
        );
        let time = run.2.obstacles[0].time_of_min_s;
        let legend =
            format!("intruder: d_safe at t = {time:.1} s (closest approach; ○ ownship then)");
        assert!(labels.contains(&legend), "{labels:?}");
        assert!(labels.contains(&"intruder track".to_owned()), "{labels:?}");
        let command = svg(Plot::Command, &run);
        let title = format!(
            "D (spn, ellipsoid, seed 1, noise on): command, J = {:.3}",
            run.2.cost
        );
        assert!(command.contains(&title), "{title}");
        let unmitigated = texts(&svg(Plot::Side, &flown("D", false)));
        assert!(
            unmitigated
                .iter()
                .any(|(t, _)| t == "D (unmitigated): side view"),
            "{unmitigated:?}"
        );
    }

    /// Issue 7, finding 13 (c): the last x tick of the command plot was
    /// clipped ("250.C").
    #[test]
    fn no_tick_label_leaves_the_figure() {
        let run = flown("S", true);
        for plot in [Plot::Top, Plot::Side, Plot::Command] {
            let ticks = texts(&svg(plot, &run))
                .into_iter()
                .filter(|(text, _)| text.parse::<f64>().is_ok());
            for (text, right) in ticks {
                assert!(
                    right <= f64::from(PLOT_SIZE.0),
                    "{plot:?}: {text:?} ends at {right} px"
                );
            }
        }
    }

    #[test]
    fn long_trajectories_are_thinned_for_plots() {
        let run = flown("A", true);
        let many: Vec<TrajectoryRow> = run
            .1
            .iter()
            .cycle()
            .take(3 * MAX_PLOTTED_ROWS + 1)
            .cloned()
            .collect();
        let thin = thinned(&many);
        assert!(thin.len() <= MAX_PLOTTED_ROWS, "{}", thin.len());
        assert_eq!(thin[0], many[0]);
    }
}
