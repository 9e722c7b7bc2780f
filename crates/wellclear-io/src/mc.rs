//! Files of the Monte Carlo runner: the TOML configuration, encounter sets
//! (JSON Lines), the per-encounter CSV, `summary.json`, the side-by-side
//! report and the plots.

use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use wellclear_mc::runner::{EncounterOutcome, McConfig, RunOutcome};
use wellclear_mc::{Encounter, McSummary, RateSummary};

use crate::output::OutputError;
use crate::plot::{Figure, ensure_font, write_figure};
use crate::scenario_file::InputError;

fn field(origin: &str, key: impl Into<String>, reason: impl Into<String>) -> InputError {
    InputError::Field {
        origin: origin.to_owned(),
        location: String::new(),
        key: key.into(),
        reason: reason.into(),
    }
}

/// Parses a Monte Carlo configuration (TOML; keys as [`McConfig`], unknown
/// keys are errors, missing ones take the defaults).
///
/// ```
/// let c = wellclear_io::mc::parse_mc_config("encounters = 50\nmodel = \"geometric\"\nshapes = [\"sphere\"]", "mc.toml").unwrap();
/// assert_eq!(c.encounters, 50);
/// let e = wellclear_io::mc::parse_mc_config("encounterz = 50", "mc.toml").unwrap_err();
/// assert!(e.to_string().starts_with("mc.toml:1:1: encounterz: unknown field"));
/// ```
pub fn parse_mc_config(text: &str, origin: &str) -> Result<McConfig, InputError> {
    crate::scenario_file::deserialize_toml(text, origin)
}

/// Reads a Monte Carlo configuration file.
pub fn load_mc_config(path: &Path) -> Result<McConfig, InputError> {
    let (origin, text) = crate::scenario_file::read_input(path)?;
    parse_mc_config(&text, &origin)
}

/// Writes an encounter set as JSON Lines (one encounter per line).
pub fn write_encounters(path: &Path, encounters: &[Encounter]) -> Result<(), OutputError> {
    let file = std::fs::File::create(path).map_err(|e| OutputError::io(path, e))?;
    let mut out = BufWriter::new(file);
    for e in encounters {
        serde_json::to_writer(&mut out, e)?;
        out.write_all(b"\n").map_err(|e| OutputError::io(path, e))?;
    }
    out.flush().map_err(|e| OutputError::io(path, e))
}

/// Reads an encounter set written by [`write_encounters`]; the encounters
/// must be indexed 0, 1, 2, … in order.
pub fn read_encounters(path: &Path) -> Result<Vec<Encounter>, InputError> {
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| InputError::Read {
        origin: origin.clone(),
        source,
    })?;
    let mut encounters = Vec::new();
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| InputError::Read {
            origin: origin.clone(),
            source,
        })?;
        if line.trim().is_empty() {
            continue;
        }
        let encounter: Encounter = serde_json::from_str(&line).map_err(|e| InputError::Field {
            origin: origin.clone(),
            location: format!(":{}:{}", n + 1, e.column()),
            key: "encounter".into(),
            reason: e.to_string(),
        })?;
        if encounter.index != encounters.len() as u64 {
            return Err(InputError::Field {
                origin,
                location: format!(":{}", n + 1),
                key: "index".into(),
                reason: format!(
                    "{} out of order, expected {}",
                    encounter.index,
                    encounters.len()
                ),
            });
        }
        encounters.push(encounter);
    }
    if encounters.is_empty() {
        return Err(field(&origin, "encounters", "the file holds no encounter"));
    }
    Ok(encounters)
}

/// Names of the runs of each encounter: `unmitigated`, then one per shape.
pub fn run_labels(config: &McConfig) -> Vec<String> {
    std::iter::once("unmitigated".to_owned())
        .chain(config.shapes.iter().map(|s| s.name().to_owned()))
        .collect()
}

const RUN_FIELDS: [&str; 10] = [
    "nmac",
    "lowc_f3442",
    "lowc_do365",
    "min_horizontal_m",
    "vertical_at_min_horizontal_m",
    "min_normalized_separation",
    "cost",
    "maneuvered",
    "first_maneuver_s",
    "reached",
];

const ENCOUNTER_FIELDS: [&str; 7] = [
    "index",
    "cpa_time_s",
    "hmd_m",
    "vmd_m",
    "approach_deg",
    "intruder_speed_mps",
    "rejected_tracks",
];

/// The header of `encounters.csv`.
pub fn outcome_header(config: &McConfig) -> Vec<String> {
    let mut header: Vec<String> = ENCOUNTER_FIELDS.iter().map(|s| (*s).to_owned()).collect();
    for label in run_labels(config) {
        for f in RUN_FIELDS {
            header.push(format!("{label}_{f}"));
        }
    }
    header
}

fn push_run(record: &mut Vec<String>, r: &RunOutcome) {
    // `{}` on f64 is the shortest text that parses back to the same bits, so
    // a merge recomputes exactly the same summary.
    record.push(r.nmac.to_string());
    record.push(r.lowc_f3442.to_string());
    record.push(r.lowc_do365.to_string());
    record.push(r.min_horizontal_m.to_string());
    record.push(r.vertical_at_min_horizontal_m.to_string());
    record.push(r.min_normalized_separation.to_string());
    record.push(r.cost.to_string());
    record.push(r.maneuvered.to_string());
    record.push(
        r.first_maneuver_s
            .map_or_else(String::new, |t| t.to_string()),
    );
    record.push(r.reached.to_string());
}

/// Streams per-encounter outcomes into a CSV file.
pub struct OutcomeWriter {
    path: PathBuf,
    csv: csv::Writer<BufWriter<std::fs::File>>,
    record: Vec<String>,
}

impl OutcomeWriter {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, config: &McConfig) -> Result<Self, OutputError> {
        let file = std::fs::File::create(path).map_err(|e| OutputError::io(path, e))?;
        let mut csv = csv::Writer::from_writer(BufWriter::new(file));
        csv.write_record(outcome_header(config))
            .map_err(|source| OutputError::Csv {
                path: path.display().to_string(),
                source,
            })?;
        Ok(Self {
            path: path.to_owned(),
            csv,
            record: Vec::new(),
        })
    }

    /// Appends outcomes.
    pub fn write(&mut self, outcomes: &[EncounterOutcome]) -> Result<(), OutputError> {
        for o in outcomes {
            self.record.clear();
            self.record.push(o.index.to_string());
            for v in [
                o.cpa_time_s,
                o.hmd_m,
                o.vmd_m,
                o.approach_deg,
                o.intruder_speed_mps,
            ] {
                self.record.push(v.to_string());
            }
            self.record.push(o.rejected_tracks.to_string());
            push_run(&mut self.record, &o.unmitigated);
            for m in &o.mitigated {
                push_run(&mut self.record, m);
            }
            self.csv
                .write_record(&self.record)
                .map_err(|source| OutputError::Csv {
                    path: self.path.display().to_string(),
                    source,
                })?;
        }
        Ok(())
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), OutputError> {
        self.csv.flush().map_err(|e| OutputError::io(&self.path, e))
    }
}

/// Reads `encounters.csv` written for `config`, calling `each` per row.
pub fn read_outcomes(
    path: &Path,
    config: &McConfig,
    mut each: impl FnMut(EncounterOutcome) -> Result<(), InputError>,
) -> Result<(), InputError> {
    let origin = path.display().to_string();
    let mut reader =
        csv::Reader::from_path(path).map_err(|e| field(&origin, "file", e.to_string()))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| field(&origin, "header", e.to_string()))?
        .iter()
        .map(str::to_owned)
        .collect();
    if header != outcome_header(config) {
        return Err(field(
            &origin,
            "header",
            "columns do not match the run's configuration",
        ));
    }
    let runs = run_labels(config).len();
    for (n, record) in reader.records().enumerate() {
        let line = n + 2;
        let record = record.map_err(|e| field(&origin, format!("line {line}"), e.to_string()))?;
        let bad = |column: usize, what: &str| {
            field(
                &origin,
                format!("line {line}"),
                format!("{}: {what}", header.get(column).map_or("?", String::as_str)),
            )
        };
        let number = |column: usize| -> Result<f64, InputError> {
            record
                .get(column)
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| bad(column, "not a number"))
        };
        let boolean = |column: usize| -> Result<bool, InputError> {
            match record.get(column) {
                Some("true") => Ok(true),
                Some("false") => Ok(false),
                _ => Err(bad(column, "not true/false")),
            }
        };
        let optional = |column: usize| -> Result<Option<f64>, InputError> {
            match record.get(column) {
                Some("") => Ok(None),
                _ => number(column).map(Some),
            }
        };
        let run_at = |k: usize| -> Result<RunOutcome, InputError> {
            let b = ENCOUNTER_FIELDS.len() + k * RUN_FIELDS.len();
            Ok(RunOutcome {
                nmac: boolean(b)?,
                lowc_f3442: boolean(b + 1)?,
                lowc_do365: boolean(b + 2)?,
                min_horizontal_m: number(b + 3)?,
                vertical_at_min_horizontal_m: number(b + 4)?,
                min_normalized_separation: number(b + 5)?,
                cost: number(b + 6)?,
                maneuvered: boolean(b + 7)?,
                first_maneuver_s: optional(b + 8)?,
                reached: boolean(b + 9)?,
            })
        };
        let index = record
            .get(0)
            .and_then(|t| t.parse::<u64>().ok())
            .ok_or_else(|| bad(0, "not an index"))?;
        let outcome = EncounterOutcome {
            index,
            cpa_time_s: number(1)?,
            hmd_m: number(2)?,
            vmd_m: number(3)?,
            approach_deg: number(4)?,
            intruder_speed_mps: number(5)?,
            rejected_tracks: record
                .get(6)
                .and_then(|t| t.parse::<u32>().ok())
                .ok_or_else(|| bad(6, "not a count"))?,
            unmitigated: run_at(0)?,
            mitigated: (1..runs).map(run_at).collect::<Result<_, _>>()?,
        };
        each(outcome)?;
    }
    Ok(())
}

/// Writes `summary.json`.
pub fn write_mc_summary(path: &Path, summary: &McSummary) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(path, text + "\n").map_err(|e| OutputError::io(path, e))
}

/// Reads a `summary.json`.
pub fn read_mc_summary(path: &Path) -> Result<McSummary, InputError> {
    let (origin, text) = crate::scenario_file::read_input(path)?;
    serde_json::from_str(&text).map_err(|e| InputError::Field {
        origin,
        location: format!(":{}:{}", e.line(), e.column()),
        key: "summary".into(),
        reason: e.to_string(),
    })
}

fn fmt_rate(r: &RateSummary) -> (String, String, String, String) {
    let ratio = r
        .ratio
        .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3}"));
    let ci = r.ci95.map_or_else(
        || "n/a".to_owned(),
        |[lo, hi]| format!("[{lo:.3}, {hi:.3}]"),
    );
    (
        format!("{:.4}", r.unmitigated),
        format!("{:.4}", r.mitigated),
        format!("{ratio} {ci}"),
        r.induced.to_string(),
    )
}

/// A markdown table header: the `leading` columns, then one per configuration.
fn push_table_header(out: &mut String, leading: &[&str], summary: &McSummary) {
    let shapes: Vec<&str> = summary
        .configurations
        .iter()
        .map(|k| k.shape.as_str())
        .collect();
    let columns = [leading, &shapes[..]].concat();
    out.push_str(&format!("| {} |\n", columns.join(" | ")));
    out.push_str(&format!("|{}\n", "---|".repeat(columns.len())));
}

/// The report's sentence on rejected model tracks (empty without rejection).
fn track_rejection_line(summary: &McSummary) -> String {
    let Some(b) = summary.track_bounds else {
        return String::new();
    };
    let draws = summary.rejected_tracks + summary.encounters;
    format!(
        "Model tracks: {} of {draws} drawn were rejected and redrawn ({:.2} %) for leaving airspeed [{:.1}, {:.1}] m/s or altitude [{:.1}, {:.1}] m during the flight.\n\n",
        summary.rejected_tracks,
        100.0 * summary.rejected_tracks as f64 / draws.max(1) as f64,
        b.airspeed_mps[0],
        b.airspeed_mps[1],
        b.altitude_m[0],
        b.altitude_m[1],
    )
}

/// The side-by-side report: unmitigated, then each configuration.
pub fn markdown_report(summary: &McSummary) -> String {
    let c = &summary.config;
    let mut out = format!(
        "Monte Carlo: {} encounters, model {}, seed {}, guidance {:?}, safe distances {:?} m, sensor {} Hz σ = {} m, {} bootstrap resamples.\n\n",
        summary.encounters,
        summary.model,
        summary.seed,
        c.guidance,
        c.safe_distance_m,
        c.sensor.rate_hz,
        c.sensor.position_sigma_m,
        c.bootstrap_resamples
    );
    out.push_str(&track_rejection_line(summary));
    push_table_header(&mut out, &["metric", "unmitigated"], summary);
    let Some(first) = summary.configurations.first() else {
        return out;
    };
    type Pick = fn(&wellclear_mc::ConfigurationSummary) -> &RateSummary;
    let metrics: [(&str, Pick); 3] = [
        ("NMAC", |k| &k.nmac),
        ("LoWC ASTM F3442", |k| &k.lowc_f3442),
        ("LoWC DO-365", |k| &k.lowc_do365),
    ];
    // One row: a label, the unmitigated cell, then one cell per configuration.
    let mut row = |label: &str,
                   unmitigated: &str,
                   cell: &dyn Fn(&wellclear_mc::ConfigurationSummary) -> String| {
        out.push_str(&format!("| {label} | {unmitigated} |"));
        for k in &summary.configurations {
            out.push_str(&format!(" {} |", cell(k)));
        }
        out.push('\n');
    };
    for (name, pick) in metrics {
        row(&format!("P({name})"), &fmt_rate(pick(first)).0, &|k| {
            fmt_rate(pick(k)).1
        });
        row(&format!("{name} risk ratio [95 % CI]"), "1", &|k| {
            fmt_rate(pick(k)).2
        });
        row(&format!("induced {name}"), "0", &|k| fmt_rate(pick(k)).3);
    }
    row("unnecessary-maneuver rate", "0", &|k| {
        k.unnecessary_maneuver_rate
            .map_or_else(|| "n/a".to_owned(), |r| format!("{r:.4}"))
    });
    row("maneuver rate", "0", &|k| format!("{:.4}", k.maneuver_rate));
    row("mean cost [m²/s³]", "0", &|k| {
        format!("{:.3}", k.mean_cost)
    });
    row("median cost [m²/s³]", "0", &|k| {
        format!("{:.3}", k.median_cost)
    });
    row("reached destination", "1", &|k| {
        format!("{:.4}", k.reached_rate)
    });
    out.push_str("\nBy encounter geometry (approach angle; event counts unmitigated → mitigated, ratio):\n\n");
    push_table_header(&mut out, &["geometry", "encounters", "event"], summary);
    for (i, sector) in first.by_approach.iter().enumerate() {
        for (event, pick) in [
            (
                "NMAC",
                (|s: &wellclear_mc::stats::SectorSummary| s.nmac)
                    as fn(&wellclear_mc::stats::SectorSummary) -> wellclear_mc::stats::SectorCounts,
            ),
            ("LoWC F3442", |s| s.lowc_f3442),
        ] {
            out.push_str(&format!(
                "| {} | {} | {event} |",
                sector.sector, sector.encounters
            ));
            for k in &summary.configurations {
                let c = k.by_approach.get(i).map(pick);
                out.push_str(&c.map_or_else(
                    || " n/a |".to_owned(),
                    |c| {
                        format!(
                            " {} → {} ({}) |",
                            c.unmitigated,
                            c.mitigated,
                            c.ratio
                                .map_or_else(|| "n/a".to_owned(), |r| format!("{r:.3}"))
                        )
                    },
                ));
            }
            out.push('\n');
        }
    }
    out
}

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

fn draw_ratios<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    summary: &McSummary,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut top: f64 = 1.0;
    for k in &summary.configurations {
        for r in [&k.nmac, &k.lowc_f3442, &k.lowc_do365] {
            if let Some([_, hi]) = r.ci95 {
                top = top.max(hi);
            }
        }
    }
    let groups = ["NMAC", "LoWC F3442", "LoWC DO-365"];
    let n_configs = summary.configurations.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Risk ratios (mitigated / unmitigated) with 95 % bootstrap intervals",
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..2.5, 0.0..top * 1.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(3)
        .x_label_formatter(&|x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && (0.0..=2.0).contains(&i) {
                groups[i as usize].to_owned()
            } else {
                String::new()
            }
        })
        .y_desc("risk ratio")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(e)?;
    for (c, k) in summary.configurations.iter().enumerate() {
        let color = COLORS[(c + 1) % COLORS.len()];
        let offset = (c as f64 - (n_configs - 1.0) / 2.0) * 0.2;
        let points: Vec<(f64, f64, f64, f64)> = [&k.nmac, &k.lowc_f3442, &k.lowc_do365]
            .iter()
            .enumerate()
            .filter_map(|(g, r)| {
                let ratio = r.ratio?;
                let [lo, hi] = r.ci95.unwrap_or([ratio, ratio]);
                Some((g as f64 + offset, ratio, lo, hi))
            })
            .collect();
        chart
            .draw_series(points.iter().map(|(x, y, lo, hi)| {
                ErrorBar::new_vertical(*x, *lo, *y, *hi, color.stroke_width(2), 12)
            }))
            .map_err(e)?
            .label(k.shape.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        chart
            .draw_series(
                points
                    .iter()
                    .map(|(x, y, _, _)| Circle::new((*x, *y), 5, color.filled())),
            )
            .map_err(e)?;
    }
    // The accepted targets: non-cooperative NMAC ≤ 0.3, LoWC ≤ 0.5.
    for (x0, x1, target) in [(-0.5, 0.5, 0.3), (0.5, 2.5, 0.5)] {
        chart
            .draw_series(LineSeries::new(
                [(x0, target), (x1, target)],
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
