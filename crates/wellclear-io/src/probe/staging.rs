//! Where the probe's result waits until every row is known to be valid.
//!
//! Nothing may be written before the last row is checked, so the whole
//! result must be held somewhere. It is held in memory up to a limit, and
//! beyond it in an anonymous temporary file: created unlinked where the OS
//! allows it (Linux `O_TMPFILE`), so that nothing is left behind even if the
//! process is killed. Memory thus stays flat whatever the input size; the
//! disk holds the result (about half the input) until it is copied out.

use std::fs::File;
use std::io::{self, Read, Seek, Write};

/// Why staging failed.
#[derive(Debug)]
pub(super) enum StagingError {
    /// The temporary file could not be created, written or read back.
    Stage(io::Error),
    /// Writing to the final output failed.
    Write(io::Error),
}

/// The result, staged.
pub(super) struct Staging {
    memory: Vec<u8>,
    memory_limit: usize,
    spill: Option<File>,
}

impl Staging {
    /// Holds up to `memory_limit` bytes in memory before spilling to a file.
    pub(super) fn new(memory_limit: usize) -> Self {
        Self {
            memory: Vec::new(),
            memory_limit,
            spill: None,
        }
    }

    /// Whether the result went to a temporary file.
    #[cfg(test)]
    fn spilled(&self) -> bool {
        self.spill.is_some()
    }

    /// Appends `bytes`.
    pub(super) fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        if let Some(file) = &mut self.spill {
            return file.write_all(bytes);
        }
        if self.memory.len() + bytes.len() <= self.memory_limit {
            self.memory.extend_from_slice(bytes);
            return Ok(());
        }
        let mut file = tempfile::tempfile()?;
        file.write_all(&self.memory)?;
        file.write_all(bytes)?;
        self.memory = Vec::new();
        self.spill = Some(file);
        Ok(())
    }

    /// Writes everything staged to `output` and flushes it; a spill file is
    /// deleted when it is dropped here.
    pub(super) fn copy_to<W: Write>(self, mut output: W) -> Result<(), StagingError> {
        match self.spill {
            None => output
                .write_all(&self.memory)
                .map_err(StagingError::Write)?,
            Some(mut file) => {
                file.rewind().map_err(StagingError::Stage)?;
                // Big blocks: few system calls whatever the output is (a
                // pipe gets 8 KiB writes from `io::copy`).
                let mut buffer = vec![0u8; 1 << 20];
                loop {
                    let n = match file.read(&mut buffer) {
                        Ok(0) => break,
                        Ok(n) => n,
                        Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                        Err(e) => return Err(StagingError::Stage(e)),
                    };
                    output
                        .write_all(&buffer[..n])
                        .map_err(StagingError::Write)?;
                }
            }
        }
        output.flush().map_err(StagingError::Write)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_or_spill_gives_the_same_bytes() {
        let parts: Vec<Vec<u8>> = (0..50u8).map(|i| vec![i; usize::from(i) * 7]).collect();
        let expected: Vec<u8> = parts.concat();
        for limit in [0, 1, 100, 1000, usize::MAX] {
            let mut staging = Staging::new(limit);
            for part in &parts {
                staging.write(part).unwrap();
            }
            assert_eq!(staging.spilled(), expected.len() > limit, "limit {limit}");
            let mut out = Vec::new();
            staging.copy_to(&mut out).unwrap();
            assert!(out == expected, "limit {limit}");
        }
    }
}
