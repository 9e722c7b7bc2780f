//! The `track` figure of a run flown with tracking sensors: for each
//! obstacle a confirmed track followed, the estimate's error against the
//! truth over time, per axis of the position (N, E, D) and for the velocity,
//! with the ±2σ band shaded and the first detection and first confirmed
//! track marked; and the estimated paths the top and side views draw.
//!
//! σ is what `trajectory.csv` records, `√(trace/3)` of the position (or
//! velocity) covariance: the RMS over the three axes, so the one band is
//! drawn on every axis. A track's σ along the line of sight (a camera's
//! range) is larger than it, across it smaller.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use wellclear_sim::trajectory::TrajectoryRow;
use wellclear_sim::{RunSummary, Scenario};

use super::{FONT, Figure, PALETTE, PLOT_SIZE, RIGHT_MARGIN_PX, title};

/// The figure's file stem: `track.svg` and `track.png`.
pub const STEM: &str = "track";

/// Most obstacles the figure shows (the first tracked ones, in the
/// scenario's order; the title says how many it left out): each takes a
/// block 610 px high under the figure's title.
pub const MAX_TRACKED_OBSTACLES: usize = 6;

/// Height of one obstacle's block of panels, px.
const BLOCK_HEIGHT_PX: u32 = 610;

/// Height of the figure's title, px.
const TITLE_HEIGHT_PX: u32 = 40;

/// The obstacles (by index) that a confirmed track followed at some row: the
/// views of the paper's sensor and of known obstacles carry no track.
pub(super) fn tracked_obstacles(rows: &[TrajectoryRow]) -> Vec<usize> {
    let count = rows.first().map_or(0, |r| r.views.len());
    (0..count)
        .filter(|&k| rows.iter().any(|r| track_view(r, k).is_some()))
        .collect()
}

/// What a confirmed track estimated of obstacle `k` at `row`.
fn track_view(row: &TrajectoryRow, k: usize) -> Option<&wellclear_sim::perception::ObstacleView> {
    row.views
        .get(k)
        .and_then(Option::as_ref)
        .filter(|v| v.track_id.is_some())
}

/// The estimated positions of obstacle `k` every `stride` rows, projected
/// (`None` where no confirmed track followed it).
pub(super) fn estimated_path(
    rows: &[TrajectoryRow],
    k: usize,
    stride: usize,
    project: impl Fn(&nalgebra::Point3<f64>) -> (f64, f64),
) -> Vec<Option<(f64, f64)>> {
    rows.iter()
        .step_by(stride.max(1))
        .map(|r| track_view(r, k).map(|v| project(&v.position_ned_m)))
        .collect()
}

/// The runs of consecutive `Some` items: one line per stretch of a track.
pub(super) fn runs<T>(items: impl IntoIterator<Item = Option<T>>) -> Vec<Vec<T>> {
    let mut runs = vec![Vec::new()];
    for item in items {
        match item {
            Some(value) => runs.last_mut().map_or((), |run| run.push(value)),
            None if runs.last().is_some_and(|run| !run.is_empty()) => runs.push(Vec::new()),
            None => {}
        }
    }
    runs.retain(|run| !run.is_empty());
    runs
}

/// One row's estimate of an obstacle against its truth.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    time_s: f64,
    /// Estimate − truth, position N, E, D, m.
    position_error_m: [f64; 3],
    /// √(trace/3) of the position covariance, m.
    position_sigma_m: f64,
    /// Estimate − truth, velocity N, E, D, m/s.
    velocity_error_mps: [f64; 3],
    /// √(trace/3) of the velocity covariance, m/s.
    velocity_sigma_mps: f64,
}

/// Obstacle `k`'s samples, row by row (`None`: not tracked then). The true
/// position is the row's; the true velocity the scenario's at its time.
fn samples(scenario: &Scenario, rows: &[TrajectoryRow], k: usize) -> Vec<Option<Sample>> {
    let obstacle = scenario.obstacles.get(k);
    rows.iter()
        .map(|r| {
            let view = track_view(r, k)?;
            let truth = r.obstacle_positions_ned_m.get(k)?;
            let (_, velocity) = obstacle?.state_at(r.time_s);
            let dp = view.position_ned_m - truth;
            let dv = view.velocity_ned_mps - velocity;
            Some(Sample {
                time_s: r.time_s,
                position_error_m: [dp.x, dp.y, dp.z],
                position_sigma_m: view.position_sigma_m,
                velocity_error_mps: [dv.x, dv.y, dv.z],
                velocity_sigma_mps: view.velocity_sigma_mps,
            })
        })
        .collect()
}

/// The track numbers that followed obstacle `k`, in order of appearance.
fn track_ids(rows: &[TrajectoryRow], k: usize) -> Vec<u64> {
    let mut ids = Vec::new();
    for id in rows.iter().filter_map(|r| track_view(r, k)?.track_id) {
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    ids
}

/// The `track` figure of a run: one block of panels per tracked obstacle.
pub(super) struct TrackFigure<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) rows: &'a [TrajectoryRow],
    pub(super) summary: &'a RunSummary,
    /// The obstacles drawn (at most [`MAX_TRACKED_OBSTACLES`]).
    pub(super) obstacles: Vec<usize>,
}

impl Figure for TrackFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_track(root, self).map_err(|e| e.to_string())
    }

    fn size(&self) -> (u32, u32) {
        let blocks = self.obstacles.len().clamp(1, MAX_TRACKED_OBSTACLES) as u32;
        (PLOT_SIZE.0, TITLE_HEIGHT_PX + BLOCK_HEIGHT_PX * blocks)
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_track<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &TrackFigure<'_>,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let shown = &figure.obstacles[..figure.obstacles.len().min(MAX_TRACKED_OBSTACLES)];
    let mut what = "track − truth, ±2σ shaded".to_owned();
    if shown.len() < figure.obstacles.len() {
        what += &format!(
            " (first {} of {} tracked obstacles)",
            shown.len(),
            figure.obstacles.len()
        );
    }
    // 22 px, not the views' 26: a Monte Carlo run's title carries a
    // 19-digit seed and would not fit the width.
    let body = root.titled(&title(figure.scenario, figure.summary, &what), (FONT, 22))?;
    // No tracked obstacle: the title alone (write_run_plots writes none).
    let blocks = if shown.is_empty() {
        Vec::new()
    } else {
        body.split_evenly((shown.len(), 1))
    };
    for (&k, block) in shown.iter().zip(blocks) {
        draw_obstacle(&block, figure, k)?;
    }
    root.present()?;
    Ok(())
}

/// One vertical line across a panel: the first detection or the first
/// confirmed track.
#[derive(Clone, Copy)]
struct Marker {
    time_s: f64,
    label: &'static str,
    swatch: Swatch,
}

/// How a line of the figure looks, in the panels and in the key.
#[derive(Clone, Copy)]
enum Swatch {
    /// The shaded ±2σ band.
    Band,
    /// A solid line.
    Line(RGBColor),
    /// A dashed line.
    Dashed(RGBColor),
}

const BAND_COLOR: RGBColor = RGBColor(120, 120, 120);
const BAND_OPACITY: f64 = 0.25;

/// The colours of the velocity error's N, E and D components, none of the
/// obstacles' (which draw the position errors).
const VELOCITY_COLORS: [RGBColor; 3] = [BLUE, RGBColor(0, 170, 170), RGBColor(210, 0, 210)];

/// The header of obstacle `k`'s block and its markers.
fn header_and_markers(figure: &TrackFigure<'_>, k: usize) -> (String, Vec<Marker>) {
    let id = figure
        .scenario
        .obstacles
        .get(k)
        .map_or("?", |o| o.id.as_str());
    let stats = figure.summary.obstacles.get(k);
    let time = |t: Option<f64>| t.map_or_else(|| "never".to_owned(), |t| format!("{t:.2} s"));
    let detection = stats.and_then(|s| s.first_detection_time_s);
    let confirmed = stats.and_then(|s| s.first_track_time_s);
    let ids: Vec<String> = track_ids(figure.rows, k)
        .iter()
        .map(u64::to_string)
        .collect();
    let rms = stats
        .and_then(|s| {
            s.track_rms_position_error_m
                .zip(s.track_rms_velocity_error_mps)
        })
        .map_or_else(String::new, |(p, v)| {
            format!("; RMS error {p:.1} m, {v:.1} m/s")
        });
    let tracks = match ids.len() {
        0 => "no track".to_owned(),
        1 => format!("track {}", ids.join(", ")),
        2..=5 => format!("tracks {}", ids.join(", ")),
        n => format!("tracks {}, … ({n} in all)", ids[..4].join(", ")),
    };
    let header = format!(
        "{id} ({tracks}): first detection {}, first confirmed track {}{rms}",
        time(detection),
        time(confirmed),
    );
    let markers = [
        detection.map(|time_s| Marker {
            time_s,
            label: "first detection",
            swatch: Swatch::Dashed(RGBColor(90, 90, 90)),
        }),
        confirmed.map(|time_s| Marker {
            time_s,
            label: "first confirmed track",
            swatch: Swatch::Line(BLACK),
        }),
    ];
    (header, markers.into_iter().flatten().collect())
}

/// One point `(time, value)` per sample (`None`: not tracked then).
type Series = Vec<Option<(f64, f64)>>;

/// One panel: lines of errors over time with their ±2σ band.
struct Panel {
    y_label: &'static str,
    /// The lines, each with its colour.
    lines: Vec<(RGBColor, Series)>,
    /// 2σ per sample.
    band: Series,
}

/// Obstacle `k`'s four panels: N, E and D position error, velocity error.
fn panels(samples: &[Option<Sample>], color: RGBColor) -> [Panel; 4] {
    let series = |f: &dyn Fn(&Sample) -> f64| -> Series {
        samples
            .iter()
            .map(|s| s.map(|s| (s.time_s, f(&s))))
            .collect()
    };
    let position_band = series(&|s| 2.0 * s.position_sigma_m);
    let axis = |a: usize, y_label| Panel {
        y_label,
        lines: vec![(color, series(&|s| s.position_error_m[a]))],
        band: position_band.clone(),
    };
    let velocity = Panel {
        y_label: "velocity error [m/s]",
        lines: (0..3)
            .map(|a| (VELOCITY_COLORS[a], series(&|s| s.velocity_error_mps[a])))
            .collect(),
        band: series(&|s| 2.0 * s.velocity_sigma_mps),
    };
    [
        axis(0, "N error [m]"),
        axis(1, "E error [m]"),
        axis(2, "D error [m]"),
        velocity,
    ]
}

/// The key of a block: what each line and the band are.
fn key(color: RGBColor, markers: &[Marker]) -> Vec<(Swatch, String)> {
    let mut entries = vec![
        (
            Swatch::Band,
            "±2σ, σ = √(trace/3) of the position (velocity) covariance: the RMS per-axis σ"
                .to_owned(),
        ),
        (Swatch::Line(color), "position estimate − truth".to_owned()),
    ];
    for (c, axis) in VELOCITY_COLORS.into_iter().zip(["N", "E", "D"]) {
        entries.push((Swatch::Line(c), format!("velocity {axis}")));
    }
    for m in markers {
        entries.push((m.swatch, format!("{}, t = {:.2} s", m.label, m.time_s)));
    }
    entries
}

/// Height of a block's key, px: two lines.
const KEY_HEIGHT_PX: u32 = 50;

fn draw_obstacle<DB: DrawingBackend>(
    block: &DrawingArea<DB, Shift>,
    figure: &TrackFigure<'_>,
    k: usize,
) -> DrawResult<DB> {
    let (header, markers) = header_and_markers(figure, k);
    let area = block.titled(&header, (FONT, 19))?;
    let (key_area, grid) = area.split_vertically(KEY_HEIGHT_PX);
    let color = PALETTE[k % PALETTE.len()];
    draw_key(&key_area, &key(color, &markers))?;
    let samples = samples(figure.scenario, figure.rows, k);
    let t_end = figure.rows.last().map_or(1.0, |r| r.time_s.max(1e-3));
    for (panel, cell) in panels(&samples, color)
        .iter()
        .zip(grid.split_evenly((2, 2)))
    {
        draw_panel(&cell, panel, t_end, &markers)?;
    }
    Ok(())
}

/// A key's swatch, 22 px wide, starting at `(x, y)` on its centre line.
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    (x, y): (i32, i32),
) -> DrawResult<DB> {
    let line = vec![(x, y), (x + 22, y)];
    match swatch {
        Swatch::Band => area.draw(&Rectangle::new(
            [(x, y - 6), (x + 22, y + 6)],
            BAND_COLOR.mix(BAND_OPACITY).filled(),
        )),
        Swatch::Line(c) => area.draw(&PathElement::new(line, c.stroke_width(2))),
        Swatch::Dashed(c) => area.draw(&DashedPathElement::new(line, 6, 4, c.stroke_width(2))),
    }
}

/// The entries of a key left to right, wrapped to the area's width.
fn draw_key<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Swatch, String)],
) -> DrawResult<DB> {
    let style =
        TextStyle::from((FONT, 15).into_font()).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
    let width = i32::try_from(area.dim_in_pixel().0).unwrap_or(i32::MAX);
    let (left, line_height) = (70, 22);
    let (mut x, mut y) = (left, 12);
    for (swatch, text) in entries {
        let (text_w, _) = area.estimate_text_size(text, &style)?;
        let entry_w = 28 + i32::try_from(text_w).unwrap_or(i32::MAX);
        if x > left && x + entry_w > width - 10 {
            (x, y) = (left, y + line_height);
        }
        draw_swatch(area, *swatch, (x, y))?;
        area.draw(&Text::new(text.as_str(), (x + 28, y), style.clone()))?;
        x += entry_w + 24;
    }
    Ok(())
}

/// Half the height of a panel: its largest error or 2σ, with a margin.
fn half_range(panel: &Panel) -> f64 {
    let largest = panel
        .lines
        .iter()
        .flat_map(|(_, values)| values.iter().flatten())
        .chain(panel.band.iter().flatten())
        .map(|(_, v)| v.abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    (largest * 1.08).max(1.0)
}

fn draw_panel<DB: DrawingBackend>(
    cell: &DrawingArea<DB, Shift>,
    panel: &Panel,
    t_end: f64,
    markers: &[Marker],
) -> DrawResult<DB> {
    let h = half_range(panel);
    let clamp = |(t, v): (f64, f64)| (t, v.clamp(-h, h));
    let mut chart = ChartBuilder::on(cell)
        .margin(8)
        .margin_right(RIGHT_MARGIN_PX / 2)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, -h..h)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(panel.y_label)
        .label_style((FONT, 14))
        .draw()?;
    let band = BAND_COLOR.mix(BAND_OPACITY).filled();
    for run in runs(panel.band.iter().copied()) {
        let outline = run
            .iter()
            .map(|&p| clamp(p))
            .chain(run.iter().rev().map(|&(t, v)| clamp((t, -v))));
        chart.draw_series(std::iter::once(Polygon::new(
            outline.collect::<Vec<_>>(),
            band,
        )))?;
    }
    for (color, values) in &panel.lines {
        for run in runs(values.iter().copied()) {
            let line = run.into_iter().map(clamp);
            chart.draw_series(LineSeries::new(line, color.stroke_width(1)))?;
        }
    }
    // The first detection (dashed) and first confirmed track (solid).
    for m in markers {
        let line = [(m.time_s, -h), (m.time_s, h)];
        match m.swatch {
            Swatch::Dashed(c) => {
                chart.draw_series(DashedLineSeries::new(line, 6, 4, c.stroke_width(2)))
            }
            Swatch::Line(c) => chart.draw_series(LineSeries::new(line, c.stroke_width(2))),
            Swatch::Band => continue,
        }?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::texts;
    use crate::plot::{Plot, RunFigure, ensure_font, write_run_plots};
    use wellclear_sense::{SensorConfig, SensorKind};
    use wellclear_sim::TrajectoryRecorder;

    type Run = (Scenario, Vec<TrajectoryRow>, RunSummary);

    /// Built-in `name` flown with `sensor`'s defaults (`None`: the
    /// scenario's own, the paper's), its first obstacle `wingspan_m` wide.
    fn flown(name: &str, sensor: Option<SensorKind>, wingspan_m: f64) -> Run {
        let (mut scenario, _) = crate::builtin(name).unwrap().unwrap();
        if let Some(kind) = sensor {
            scenario.sensing.sensors = vec![SensorConfig::default_of(kind)];
        }
        scenario.obstacles[0].wingspan_m = wingspan_m;
        scenario.validate().unwrap();
        let mut recorder = TrajectoryRecorder::new();
        let summary = wellclear_sim::run(&scenario, &mut recorder).unwrap();
        (scenario, recorder.rows, summary)
    }

    fn labels(svg: &str) -> Vec<String> {
        texts(svg).into_iter().map(|(t, _)| t).collect()
    }

    fn track_svg((scenario, rows, summary): &Run) -> String {
        ensure_font().unwrap();
        let figure = TrackFigure {
            scenario,
            rows,
            summary,
            obstacles: tracked_obstacles(rows),
        };
        let mut text = String::new();
        figure
            .draw(&SVGBackend::with_string(&mut text, figure.size()).into_drawing_area())
            .unwrap();
        text
    }

    #[test]
    fn runs_split_at_gaps() {
        let items = [None, Some(1), Some(2), None, None, Some(3), None];
        assert_eq!(runs(items), vec![vec![1, 2], vec![3]]);
        assert!(runs([None::<u8>, None]).is_empty());
    }

    /// Issue 8 §5: estimate against truth with the ±2σ band, the detection
    /// and confirmation times marked, for each tracked obstacle.
    #[test]
    fn the_track_figure_names_the_obstacle_its_band_and_its_markers() {
        let run = flown("A", Some(SensorKind::Camera), 1.5);
        assert_eq!(tracked_obstacles(&run.1), vec![0]);
        let stats = &run.2.obstacles[0];
        let detection = stats.first_detection_time_s.unwrap();
        let confirmed = stats.first_track_time_s.unwrap();
        assert!(detection > 1.0 && confirmed > detection, "{stats:?}");
        let labels = labels(&track_svg(&run));
        let has = |text: &str| labels.iter().any(|l| l == text);
        let starts = |text: &str| labels.iter().any(|l| l.starts_with(text));
        assert!(
            has("A (spn, ellipsoid, seed 1, noise on): track − truth, ±2σ shaded"),
            "{labels:?}"
        );
        let ids = track_ids(&run.1, 0);
        let header = format!(
            "jet (track {}): first detection {detection:.2} s, first confirmed track {confirmed:.2} s; RMS error",
            ids[0]
        );
        assert!(starts(&header), "{header} in {labels:?}");
        assert!(
            has(&format!("first detection, t = {detection:.2} s")),
            "{labels:?}"
        );
        assert!(
            has(&format!("first confirmed track, t = {confirmed:.2} s")),
            "{labels:?}"
        );
        assert!(
            has("±2σ, σ = √(trace/3) of the position (velocity) covariance: the RMS per-axis σ"),
            "{labels:?}"
        );
        for axis in [
            "N error [m]",
            "E error [m]",
            "D error [m]",
            "velocity error [m/s]",
        ] {
            assert!(has(axis), "{axis} in {labels:?}");
        }
    }

    /// A camera run writes `track` beside the other plots; a run with the
    /// paper's sensor writes exactly the plots it always wrote.
    #[test]
    fn only_tracked_runs_write_the_track_figure() {
        let stems = |run: &Run| -> Vec<String> {
            let dir = tempfile::tempdir().unwrap();
            let written = write_run_plots(dir.path(), &run.0, &run.1, &run.2).unwrap();
            written
                .iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
                .collect()
        };
        let before = [
            "top_view.svg",
            "top_view.png",
            "side_view.svg",
            "side_view.png",
            "command.svg",
            "command.png",
        ];
        assert_eq!(stems(&flown("H", None, 10.0)), before);
        let tracked = stems(&flown("H", Some(SensorKind::Camera), 1.5));
        assert_eq!(tracked[..6], before);
        assert_eq!(tracked[6..], ["track.svg", "track.png"]);
    }

    /// The views draw the track's estimated path beside the true one.
    #[test]
    fn the_views_draw_the_estimated_path_of_a_tracked_obstacle() {
        let svg = |run: &Run, plot| {
            let mut text = String::new();
            let figure = RunFigure {
                plot,
                scenario: &run.0,
                rows: &run.1,
                summary: &run.2,
            };
            figure
                .draw(&SVGBackend::with_string(&mut text, PLOT_SIZE).into_drawing_area())
                .unwrap();
            labels(&text)
        };
        ensure_font().unwrap();
        let camera = flown("A", Some(SensorKind::Camera), 10.0);
        let paper = flown("A", None, 10.0);
        for plot in [Plot::Top, Plot::Side] {
            let estimate = "jet estimate (confirmed track)".to_owned();
            let (tracked, untracked) = (svg(&camera, plot), svg(&paper, plot));
            assert!(tracked.contains(&estimate), "{plot:?}: {tracked:?}");
            assert!(tracked.contains(&"jet track".to_owned()), "{tracked:?}");
            assert!(!untracked.contains(&estimate), "{plot:?}: {untracked:?}");
        }
    }
}
