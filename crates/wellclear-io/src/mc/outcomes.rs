//! `encounters.csv`: one row per encounter, written in index order and read
//! back exactly (for merges).

use std::ops::Range;
use std::path::{Path, PathBuf};

use wellclear_core::Named;
use wellclear_core::volume::{PerStandard, Standard};
use wellclear_mc::outcome::MitigatedRun;
use wellclear_mc::{EncounterOutcome, McConfig, RunOutcome};

use super::field;
use crate::atomic::AtomicFile;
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

/// Streams per-encounter outcomes into a CSV file, which appears (whole) on
/// [`OutcomeWriter::finish`].
pub struct OutcomeWriter {
    path: PathBuf,
    csv: csv::Writer<AtomicFile>,
    record: Vec<String>,
}

impl OutcomeWriter {
    /// Starts writing `path` with the header.
    pub fn create(path: &Path, config: &McConfig) -> Result<Self, OutputError> {
        let mut csv = csv::Writer::from_writer(AtomicFile::create(path)?);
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

    /// Flushes the file and puts it in place.
    pub fn finish(self) -> Result<PathBuf, OutputError> {
        let file = self
            .csv
            .into_inner()
            .map_err(|e| OutputError::io(&self.path, e.into_error()))?;
        file.commit()
    }
}

/// The domain of a number column: any finite value, or finite and `>= 0`.
#[derive(Clone, Copy)]
enum Domain {
    Finite,
    NonNegative,
}

/// The domains of [`ENCOUNTER_FIELDS`] after the index (`cpa_time_s` …
/// `intruder_speed_mps`).
const ENCOUNTER_DOMAINS: [Domain; 5] = [
    Domain::NonNegative,
    Domain::Finite,
    Domain::Finite,
    Domain::Finite,
    Domain::NonNegative,
];

/// Reads a number of `domain`, or says why not.
fn parse_number(text: &str, domain: Domain) -> Result<f64, String> {
    let value: f64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a number"))?;
    if !value.is_finite() {
        return Err(format!("{text} is not finite"));
    }
    match domain {
        Domain::NonNegative if value < 0.0 => Err(format!("{text} is negative (must be >= 0)")),
        _ => Ok(value),
    }
}

/// Reads an `encounters.csv` written for `config`, whose rows must be the
/// encounters `expected`, in order: an iterator over its outcomes. Every
/// number must be finite and in its domain (distances, costs, times and
/// speeds `>= 0`), so a merge cannot carry a corrupted value into its
/// summary; an error names the file, the line and the column. A file that
/// ends early is an error after its last row.
pub struct OutcomeReader {
    origin: String,
    header: Vec<String>,
    config: McConfig,
    records: csv::StringRecordsIntoIter<std::fs::File>,
    expected: Range<u64>,
    next: u64,
    line: usize,
    done: bool,
}

impl OutcomeReader {
    /// Opens `path` and checks its header against `config`.
    pub fn open(path: &Path, config: &McConfig, expected: Range<u64>) -> Result<Self, InputError> {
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
        Ok(Self {
            origin,
            header,
            config: config.clone(),
            records: reader.into_records(),
            next: expected.start,
            expected,
            line: 1,
            done: false,
        })
    }

    /// The encounters the file must hold, as `a–b`.
    fn span(&self) -> String {
        format!(
            "{}–{}",
            self.expected.start,
            self.expected.end.saturating_sub(1)
        )
    }

    fn row(
        &mut self,
        record: Result<csv::StringRecord, csv::Error>,
    ) -> Result<EncounterOutcome, InputError> {
        let line = self.line;
        let record =
            record.map_err(|e| field(&self.origin, format!("line {line}"), e.to_string()))?;
        let outcome =
            parse_row(&record, &self.header, &self.config).map_err(|(column, reason)| {
                let name = self.header.get(column).map_or("?", String::as_str);
                field(&self.origin, format!("line {line}: {name}"), reason)
            })?;
        if outcome.index != self.next || !self.expected.contains(&outcome.index) {
            return Err(field(
                &self.origin,
                format!("line {line}: index"),
                format!(
                    "{} where encounter {} was expected (the file holds encounters {} in order)",
                    outcome.index,
                    self.next,
                    self.span()
                ),
            ));
        }
        self.next += 1;
        Ok(outcome)
    }
}

impl Iterator for OutcomeReader {
    type Item = Result<EncounterOutcome, InputError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        self.line += 1;
        let item = match self.records.next() {
            Some(record) => self.row(record),
            None if self.next == self.expected.end => {
                self.done = true;
                return None;
            }
            None => Err(field(
                &self.origin,
                "rows",
                format!(
                    "{} rows, expected {} (encounters {})",
                    self.next - self.expected.start,
                    self.expected.end - self.expected.start,
                    self.span()
                ),
            )),
        };
        self.done = item.is_err();
        Some(item)
    }
}

/// One row of `encounters.csv`, or the column at fault and why.
fn parse_row(
    record: &csv::StringRecord,
    header: &[String],
    config: &McConfig,
) -> Result<EncounterOutcome, (usize, String)> {
    if record.len() != header.len() {
        return Err((
            record.len().min(header.len().saturating_sub(1)),
            format!("{} fields, expected {}", record.len(), header.len()),
        ));
    }
    let get = |column: usize| record.get(column).unwrap_or("");
    let number = |column: usize, domain: Domain| {
        parse_number(get(column), domain).map_err(|reason| (column, reason))
    };
    let boolean = |column: usize| match get(column) {
        "true" => Ok(true),
        "false" => Ok(false),
        other => Err((column, format!("{other:?} is not true/false"))),
    };
    let run_at = |k: usize| -> Result<RunOutcome, (usize, String)> {
        let first = ENCOUNTER_FIELDS.len() + k * COLUMNS_PER_RUN;
        let mut violated = PerStandard::default();
        for (standard, v) in violated.iter_mut() {
            *v = boolean(first + standard.index())?;
        }
        let b = first + Standard::ALL.len();
        let first_maneuver_s = match get(b + 5) {
            "" => None,
            _ => Some(number(b + 5, Domain::NonNegative)?),
        };
        Ok(RunOutcome {
            violated,
            min_horizontal_m: number(b, Domain::NonNegative)?,
            vertical_at_min_horizontal_m: number(b + 1, Domain::NonNegative)?,
            min_normalized_separation: number(b + 2, Domain::NonNegative)?,
            cost: number(b + 3, Domain::NonNegative)?,
            maneuvered: boolean(b + 4)?,
            first_maneuver_s,
            reached: boolean(b + 6)?,
        })
    };
    let index = get(0)
        .parse::<u64>()
        .map_err(|_| (0, format!("{:?} is not an index", get(0))))?;
    let [cpa_time_s, hmd_m, vmd_m, approach_deg, intruder_speed_mps] = {
        let mut values = [0.0; 5];
        for (k, (value, domain)) in values.iter_mut().zip(ENCOUNTER_DOMAINS).enumerate() {
            *value = number(1 + k, domain)?;
        }
        values
    };
    Ok(EncounterOutcome {
        index,
        cpa_time_s,
        hmd_m,
        vmd_m,
        approach_deg,
        intruder_speed_mps,
        rejected_tracks: get(6)
            .parse::<u32>()
            .map_err(|_| (6, format!("{:?} is not a count", get(6))))?,
        unmitigated: run_at(0)?,
        mitigated: config
            .shapes
            .iter()
            .enumerate()
            .map(|(k, &shape)| run_at(k + 1).map(|outcome| MitigatedRun { shape, outcome }))
            .collect::<Result<_, _>>()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use wellclear_core::assessment::AvoidanceShape;

    fn outcome(index: u64) -> EncounterOutcome {
        let run = |cost: f64| RunOutcome {
            violated: PerStandard::from_fn(|s| s == Standard::Do365),
            min_horizontal_m: 250.0 + index as f64,
            vertical_at_min_horizontal_m: 0.1 + 0.2,
            min_normalized_separation: 1.0 / 3.0,
            cost,
            maneuvered: cost > 0.0,
            first_maneuver_s: (cost > 0.0).then_some(41.5),
            reached: true,
        };
        EncounterOutcome {
            index,
            cpa_time_s: 100.0,
            hmd_m: -12.5,
            vmd_m: 3.0,
            approach_deg: 181.0,
            intruder_speed_mps: 40.0,
            rejected_tracks: 2,
            unmitigated: run(0.0),
            mitigated: vec![MitigatedRun {
                shape: AvoidanceShape::Sphere,
                outcome: run(std::f64::consts::PI),
            }],
        }
    }

    fn config() -> McConfig {
        McConfig {
            shapes: vec![AvoidanceShape::Sphere],
            ..McConfig::default()
        }
    }

    fn written(tag: &str, outcomes: &[EncounterOutcome]) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("wellclear-outcomes-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("encounters.csv");
        let mut writer = OutcomeWriter::create(&path, &config()).unwrap();
        writer.write(outcomes).unwrap();
        writer.finish().unwrap();
        path
    }

    fn read(path: &Path, expected: Range<u64>) -> Result<Vec<EncounterOutcome>, String> {
        OutcomeReader::open(path, &config(), expected)
            .map_err(|e| e.to_string())?
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())
    }

    #[test]
    fn outcomes_round_trip_exactly() {
        let outcomes: Vec<EncounterOutcome> = (5..9).map(outcome).collect();
        let path = written("round-trip", &outcomes);
        assert_eq!(read(&path, 5..9).unwrap(), outcomes);
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    #[test]
    fn rows_outside_the_range_or_missing_are_named() {
        let path = written("range", &(5..9).map(outcome).collect::<Vec<_>>());
        let origin = path.display().to_string();
        assert_eq!(
            read(&path, 4..9).unwrap_err(),
            format!(
                "{origin}: line 2: index: 5 where encounter 4 was expected (the file holds encounters 4–8 in order)"
            )
        );
        assert_eq!(
            read(&path, 5..10).unwrap_err(),
            format!("{origin}: rows: 4 rows, expected 5 (encounters 5–9)")
        );
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    #[test]
    fn every_number_is_finite_and_in_its_domain() {
        let path = written("domain", &[outcome(0)]);
        let origin = path.display().to_string();
        let good = std::fs::read_to_string(&path).unwrap();
        let header: Vec<String> = outcome_header(&config());
        for (column, value, reason) in [
            ("sphere_cost", "NaN", "NaN is not finite"),
            ("sphere_cost", "-1", "-1 is negative (must be >= 0)"),
            ("unmitigated_min_horizontal_m", "inf", "inf is not finite"),
            ("hmd_m", "1e400", "1e400 is not finite"),
            ("vmd_m", "x", "\"x\" is not a number"),
            (
                "sphere_first_maneuver_s",
                "-2",
                "-2 is negative (must be >= 0)",
            ),
            ("sphere_reached", "yes", "\"yes\" is not true/false"),
            ("rejected_tracks", "-1", "\"-1\" is not a count"),
        ] {
            let at = header.iter().position(|h| h == column).unwrap();
            let mut lines: Vec<String> = good.lines().map(str::to_owned).collect();
            let mut fields: Vec<&str> = lines[1].split(',').collect();
            fields[at] = value;
            lines[1] = fields.join(",");
            std::fs::write(&path, lines.join("\n") + "\n").unwrap();
            assert_eq!(
                read(&path, 0..1).unwrap_err(),
                format!("{origin}: line 2: {column}: {reason}"),
            );
        }
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }
}
