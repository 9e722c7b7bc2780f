//! Output files that appear whole or not at all.
//!
//! An [`AtomicFile`] writes into a hidden temporary file next to its target
//! and renames it into place on [`AtomicFile::commit`]; dropped without a
//! commit (an error), it removes the temporary. A process killed mid-write
//! (Ctrl-C) leaves at most a hidden `.NAME.PID.partial` file, never a
//! truncated `trajectory.csv` or `encounters.csv` under the name a reader
//! looks for.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::output::OutputError;

/// A file being written; see the module documentation.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temporary: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `target` (its folder must exist).
    pub fn create(target: &Path) -> Result<Self, OutputError> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| {
                OutputError::io(
                    target,
                    std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
                )
            })?;
        let temporary = target.with_file_name(format!(".{name}.{}.partial", std::process::id()));
        let file = File::create(&temporary).map_err(|e| OutputError::io(target, e))?;
        Ok(Self {
            target: target.to_owned(),
            temporary,
            writer: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The file that [`Self::commit`] will create.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes and closes the file, then renames it into place. (It is not
    /// synced: a crash of the machine may lose the file, but a reader never
    /// finds it truncated under its name.)
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        if let Some(writer) = self.writer.take() {
            writer
                .into_inner()
                .map_err(|e| OutputError::io(&self.target, e.into_error()))?;
        }
        std::fs::rename(&self.temporary, &self.target)
            .map_err(|e| OutputError::io(&self.target, e))?;
        Ok(self.target.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Buffered writing into the temporary file. (`writer` is `None` only
/// inside `commit`, which consumes the file.)
impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.writer {
            Some(writer) => writer.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.writer {
            Some(writer) => writer.flush(),
            None => Ok(()),
        }
    }
}

/// Writes `bytes` to `target` atomically.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> Result<PathBuf, OutputError> {
    let mut file = AtomicFile::create(target)?;
    file.write_all(bytes)
        .map_err(|e| OutputError::io(target, e))?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("wellclear-atomic-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_target_appears_only_on_commit() {
        let dir = scratch("commit");
        let target = dir.join("a.csv");
        let mut file = AtomicFile::create(&target).unwrap();
        file.write_all(b"x,y\n1,2\n").unwrap();
        assert!(!target.exists());
        assert_eq!(file.commit().unwrap(), target);
        assert_eq!(std::fs::read(&target).unwrap(), b"x,y\n1,2\n");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn dropped_without_commit_leaves_nothing_and_keeps_an_old_file() {
        let dir = scratch("drop");
        let target = dir.join("a.csv");
        std::fs::write(&target, b"old").unwrap();
        {
            let mut file = AtomicFile::create(&target).unwrap();
            file.write_all(b"half").unwrap();
        }
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_folder_is_an_error_naming_the_target() {
        let target = std::env::temp_dir().join("wellclear-no-such-folder-x/a.csv");
        let message = AtomicFile::create(&target).unwrap_err().to_string();
        assert!(
            message.starts_with(&target.display().to_string()),
            "{message}"
        );
    }
}
