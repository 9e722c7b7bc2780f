//! Encounter sets as JSON Lines: written by `--save-encounters`, read by
//! `--replay`.

use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

use wellclear_mc::Encounter;

use super::field;
use crate::output::OutputError;
use crate::scenario_file::InputError;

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
