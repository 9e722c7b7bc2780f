//! Output files that appear whole or not at all.
//!
//! An [`AtomicFile`] writes into a hidden temporary file next to its target
//! and renames it into place on [`AtomicFile::commit`]; dropped without a
//! commit (an error), it removes the temporary. A process killed mid-write
//! (Ctrl-C) leaves at most a hidden `.STEM.PID.partial.EXT` file, never a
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

/// The hidden temporary next to `target`: `.STEM.PID.partial.EXT`, with
/// the target's extension last, for writers that choose the format by it
/// (the PNG encoder).
fn temporary_for(target: &Path) -> Result<PathBuf, OutputError> {
    let stem = target
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            OutputError::io(
                target,
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
            )
        })?;
    let extension = target
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    Ok(target.with_file_name(format!(".{stem}.{}.partial{extension}", std::process::id())))
}

impl AtomicFile {
    /// Starts writing `target` (its folder must exist).
    pub fn create(target: &Path) -> Result<Self, OutputError> {
        let temporary = temporary_for(target)?;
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

/// A temporary path for a writer that insists on opening the file itself
/// (plotters' PNG encoder): it writes [`TemporaryPath::path`], and
/// [`TemporaryPath::commit`] renames that onto the target; dropped without a
/// commit, the temporary is removed.
#[derive(Debug)]
pub struct TemporaryPath {
    target: PathBuf,
    temporary: PathBuf,
    committed: bool,
}

impl TemporaryPath {
    /// A temporary for `target` (its folder must exist); nothing is created
    /// yet.
    pub fn new(target: &Path) -> Result<Self, OutputError> {
        Ok(Self {
            target: target.to_owned(),
            temporary: temporary_for(target)?,
            committed: false,
        })
    }

    /// Where the writer writes.
    pub fn path(&self) -> &Path {
        &self.temporary
    }

    /// Renames the written temporary onto the target.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        std::fs::rename(&self.temporary, &self.target)
            .map_err(|e| OutputError::io(&self.target, e))?;
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for TemporaryPath {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temporary);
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

    /// A scratch folder, removed with its files when dropped (also when a
    /// test fails), so the tests leave nothing in the temp directory.
    struct Scratch(PathBuf);

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    impl std::ops::Deref for Scratch {
        type Target = Path;

        fn deref(&self) -> &Path {
            &self.0
        }
    }

    fn scratch(tag: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("wellclear-atomic-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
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
            std::fs::read_dir(&*dir).unwrap().count(),
            1,
            "no temporary left"
        );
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
        assert_eq!(std::fs::read_dir(&*dir).unwrap().count(), 1);
    }

    #[test]
    fn a_temporary_path_is_renamed_on_commit_and_removed_otherwise() {
        let dir = scratch("path");
        let target = dir.join("a.png");
        let temporary = TemporaryPath::new(&target).unwrap();
        std::fs::write(temporary.path(), b"png").unwrap();
        assert!(!target.exists());
        temporary.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"png");
        {
            let temporary = TemporaryPath::new(&dir.join("b.png")).unwrap();
            std::fs::write(temporary.path(), b"half").unwrap();
        }
        assert_eq!(std::fs::read_dir(&*dir).unwrap().count(), 1, "only a.png");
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
