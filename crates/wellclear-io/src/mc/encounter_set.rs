//! Encounter sets as JSON Lines: written by `--save-encounters`, read by
//! `--replay` (a file, or `-` for stdin).

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use wellclear_mc::Encounter;
use wellclear_mc::config::MAX_ENCOUNTERS;

use super::field;
use crate::atomic::AtomicFile;
use crate::output::OutputError;
use crate::scenario_file::InputError;

/// Streams an encounter set (JSON Lines, one encounter per line) into a file
/// that appears only on [`EncounterSetWriter::commit`].
#[derive(Debug)]
pub struct EncounterSetWriter {
    file: AtomicFile,
}

impl EncounterSetWriter {
    /// Starts writing `path`; a folder, or a file in a folder that does not
    /// exist or cannot be written, is an error now rather than after a run.
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        if path.is_dir() {
            return Err(OutputError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a folder"),
            ));
        }
        Ok(Self {
            file: AtomicFile::create(path)?,
        })
    }

    /// Appends encounters.
    pub fn write(&mut self, encounters: &[Encounter]) -> Result<(), OutputError> {
        for e in encounters {
            serde_json::to_writer(&mut self.file, e)?;
            self.file
                .write_all(b"\n")
                .map_err(|error| OutputError::io(self.file.target(), error))?;
        }
        Ok(())
    }

    /// Puts the whole set in place.
    pub fn commit(self) -> Result<PathBuf, OutputError> {
        self.file.commit()
    }
}

/// Writes an encounter set as JSON Lines (one encounter per line).
pub fn write_encounters(path: &Path, encounters: &[Encounter]) -> Result<PathBuf, OutputError> {
    let mut writer = EncounterSetWriter::create(path)?;
    writer.write(encounters)?;
    writer.commit()
}

/// Reads an encounter set from `path`, or from stdin for `-`; see
/// [`read_encounters`].
pub fn load_encounters<E: std::fmt::Display>(
    path: &Path,
    check: impl FnMut(&Encounter) -> Result<(), E>,
) -> Result<Vec<Encounter>, InputError> {
    if path.as_os_str() == "-" {
        return read_encounters(std::io::stdin().lock(), "stdin", check);
    }
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| InputError::Read {
        origin: origin.clone(),
        source,
    })?;
    read_encounters(std::io::BufReader::new(file), &origin, check)
}

/// Reads an encounter set written by [`write_encounters`]: the encounters
/// must be indexed 0, 1, 2, … in order, and each must pass `check`; the
/// first that does not is an error naming `origin`, its line and the reason.
/// Blank lines are skipped, and a byte-order mark is allowed.
///
/// ```
/// let line = r#"{"index":0,"model":"geometric","mission":{"speed_mps":32.0,"mission_time_s":200.0},"cpa_time_s":100.0,"hmd_m":0.0,"vmd_m":0.0,"approach_deg":180.0,"intruder_speed_mps":40.0,"sensor_seed":7,"intruder":{"kind":"constant_velocity","position_ned_m":[7200.0,0.0,0.0],"velocity_ned_mps":[-40.0,0.0,0.0]}}"#;
/// let ok = |_: &wellclear_mc::Encounter| Ok::<(), String>(());
/// let set = wellclear_io::mc::read_encounters(format!("\u{feff}{line}\n").as_bytes(), "set.jsonl", ok).unwrap();
/// assert_eq!(set[0].sensor_seed, 7);
/// let fast = |e: &wellclear_mc::Encounter| if e.intruder_speed_mps > 30.0 { Err("too fast") } else { Ok(()) };
/// let e = wellclear_io::mc::read_encounters(format!("\n{line}\n").as_bytes(), "set.jsonl", fast).unwrap_err();
/// assert_eq!(e.to_string(), "set.jsonl: line 2: encounter 0: too fast");
/// ```
pub fn read_encounters<R: BufRead, E: std::fmt::Display>(
    reader: R,
    origin: &str,
    mut check: impl FnMut(&Encounter) -> Result<(), E>,
) -> Result<Vec<Encounter>, InputError> {
    let mut encounters = Vec::new();
    let at = |line: usize, key: String, reason: String| InputError::Field {
        origin: origin.to_owned(),
        location: format!(": line {line}"),
        key,
        reason,
    };
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(|source| InputError::Read {
            origin: origin.to_owned(),
            source,
        })?;
        let text = if n == 0 {
            line.trim_start_matches('\u{feff}')
        } else {
            &line
        };
        if text.trim().is_empty() {
            continue;
        }
        if encounters.len() as u64 >= MAX_ENCOUNTERS {
            return Err(at(
                n + 1,
                "encounters".into(),
                format!("more than {MAX_ENCOUNTERS}, the most one run may hold"),
            ));
        }
        let encounter: Encounter = serde_json::from_str(text).map_err(|e| {
            // The position within the line; the line is ours.
            let message = e.to_string();
            let suffix = format!(" at line {} column {}", e.line(), e.column());
            let reason = message.strip_suffix(&suffix).unwrap_or(&message).to_owned();
            at(n + 1, format!("column {}", e.column()), reason)
        })?;
        if encounter.index != encounters.len() as u64 {
            return Err(at(
                n + 1,
                "index".into(),
                format!(
                    "{} out of order, expected {}",
                    encounter.index,
                    encounters.len()
                ),
            ));
        }
        check(&encounter).map_err(|reason| {
            at(
                n + 1,
                format!("encounter {}", encounter.index),
                reason.to_string(),
            )
        })?;
        encounters.push(encounter);
    }
    if encounters.is_empty() {
        return Err(field(origin, "encounters", "the file holds no encounter"));
    }
    Ok(encounters)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LINE: &str = r#"{"index":0,"model":"geometric","mission":{"speed_mps":32.0,"mission_time_s":200.0},"cpa_time_s":100.0,"hmd_m":0.0,"vmd_m":0.0,"approach_deg":180.0,"intruder_speed_mps":40.0,"sensor_seed":7,"intruder":{"kind":"constant_velocity","position_ned_m":[7200.0,0.0,0.0],"velocity_ned_mps":[-40.0,0.0,0.0]}}"#;

    fn read(text: &str) -> Result<Vec<Encounter>, String> {
        read_encounters(text.as_bytes(), "set.jsonl", |_| Ok::<(), String>(()))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn errors_name_the_line_once() {
        let second = LINE.replace("\"index\":0", "\"index\":1");
        assert_eq!(read(&format!("{LINE}\n{second}\n")).unwrap().len(), 2);
        assert_eq!(
            read(&format!("{LINE}\n{LINE}\n")).unwrap_err(),
            "set.jsonl: line 2: index: 0 out of order, expected 1"
        );
        let error = read(&format!("{LINE}\n{{\"index\": 1,\n")).unwrap_err();
        assert!(
            error.starts_with("set.jsonl: line 2: column 12: EOF while parsing"),
            "{error}"
        );
        assert!(!error.contains("at line"), "{error}");
        assert_eq!(
            read("\n\n").unwrap_err(),
            "set.jsonl: encounters: the file holds no encounter"
        );
        // A byte-order mark only at the start of the file.
        assert!(read(&format!("{LINE}\n\u{feff}{second}\n")).is_err());
    }

    #[test]
    fn a_set_is_written_whole_and_a_folder_is_refused() {
        let dir = std::env::temp_dir().join(format!("wellclear-set-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let set = read(LINE).unwrap();
        let path = dir.join("set.jsonl");
        write_encounters(&path, &set).unwrap();
        // Written back with the rejected-track count it defaulted to.
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 1);
        assert!(text.contains("\"rejected_tracks\":0"), "{text}");
        assert_eq!(read(&text).unwrap(), set);
        let error = EncounterSetWriter::create(&dir).unwrap_err().to_string();
        assert!(error.ends_with(": is a folder"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
