//! `encounters.csv`: one row per encounter, written in index order and read
//! back exactly (for merges).

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use wellclear_core::Named;
use wellclear_core::volume::{PerStandard, Standard};
use wellclear_mc::outcome::MitigatedRun;
use wellclear_mc::{EncounterOutcome, McConfig, RunOutcome};

use super::field;
use crate::output::OutputError;
use crate::scenario_file::InputError;

/// Names of the runs of each encounter: `unmitigated`, then one per shape.
pub fn run_labels(config: &McConfig) -> Vec<String> {
    std::iter::once("unmitigated".to_owned())
        .chain(config.shapes.iter().map(ToString::to_string))
        .collect()
}

/// The columns of each run after its `violated_<standard>` ones.
const RUN_FIELDS: [&str; 7] = [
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

/// Columns per run: one per standard, then [`RUN_FIELDS`].
const COLUMNS_PER_RUN: usize = Standard::ALL.len() + RUN_FIELDS.len();

/// The header of `encounters.csv`: the encounter's columns, then for each
/// run (`unmitigated`, then each shape) `<run>_violated_<standard>` for
/// every standard and `<run>_<field>` for the other fields.
pub fn outcome_header(config: &McConfig) -> Vec<String> {
    let mut header: Vec<String> = ENCOUNTER_FIELDS.iter().map(|s| (*s).to_owned()).collect();
    for label in run_labels(config) {
        for standard in Standard::ALL {
            header.push(format!("{label}_violated_{standard}"));
        }
        for f in RUN_FIELDS {
            header.push(format!("{label}_{f}"));
        }
    }
    header
}

fn push_run(record: &mut Vec<String>, r: &RunOutcome) {
    // `{}` on f64 is the shortest text that parses back to the same bits, so
    // a merge recomputes exactly the same summary.
    record.extend(r.violated.values().iter().map(ToString::to_string));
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
            for run in &o.mitigated {
                push_run(&mut self.record, &run.outcome);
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
            let first = ENCOUNTER_FIELDS.len() + k * COLUMNS_PER_RUN;
            let mut violated = PerStandard::default();
            for (standard, v) in violated.iter_mut() {
                *v = boolean(first + standard.index())?;
            }
            let b = first + Standard::ALL.len();
            Ok(RunOutcome {
                violated,
                min_horizontal_m: number(b)?,
                vertical_at_min_horizontal_m: number(b + 1)?,
                min_normalized_separation: number(b + 2)?,
                cost: number(b + 3)?,
                maneuvered: boolean(b + 4)?,
                first_maneuver_s: optional(b + 5)?,
                reached: boolean(b + 6)?,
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
            mitigated: config
                .shapes
                .iter()
                .enumerate()
                .map(|(k, &shape)| run_at(k + 1).map(|outcome| MitigatedRun { shape, outcome }))
                .collect::<Result<_, _>>()?,
        };
        each(outcome)?;
    }
    Ok(())
}
