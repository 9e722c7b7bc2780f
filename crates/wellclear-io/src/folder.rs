//! The output folder of a command (`--out`), checked before anything runs.

use std::path::{Path, PathBuf};

use crate::atomic::AtomicFile;
use crate::output::OutputError;

/// An output folder that exists and can be written. Made by
/// [`OutputFolder::prepare`] before a run, so that an unusable `--out`
/// fails at once; dropped without [`OutputFolder::keep`] (the run failed),
/// the folders it created are removed again, so a failed run leaves no
/// half-filled folder behind. (Files are written atomically, so a folder
/// that existed before keeps its files whole.)
#[derive(Debug)]
pub struct OutputFolder {
    path: PathBuf,
    /// The outermost folder this created, if any.
    created: Option<PathBuf>,
}

impl OutputFolder {
    /// Creates `path` (and its parents) if needed and checks that a file
    /// can be written in it. A file at `path`, or below a file, is an error
    /// naming the path, with the system's reason once.
    ///
    /// ```
    /// # let base = std::env::temp_dir().join(format!("wellclear-doc-folder-{}", std::process::id()));
    /// # std::fs::create_dir_all(&base).unwrap();
    /// use wellclear_io::OutputFolder;
    /// let folder = OutputFolder::prepare(&base.join("run/out")).unwrap();
    /// assert!(base.join("run/out").is_dir());
    /// drop(folder); // a failed run: the folders made are removed
    /// assert!(!base.join("run").exists());
    /// std::fs::write(base.join("afile"), "x").unwrap();
    /// let e = OutputFolder::prepare(&base.join("afile")).unwrap_err();
    /// assert!(e.to_string().ends_with("afile: it is a file, not a folder"));
    /// # std::fs::remove_dir_all(&base).unwrap();
    /// ```
    pub fn prepare(path: &Path) -> Result<Self, OutputError> {
        if let Some(file) = path.ancestors().find(|a| a.exists() && !a.is_dir()) {
            let reason = if file == path {
                "it is a file, not a folder".to_owned()
            } else {
                format!("{} is a file, not a folder", file.display())
            };
            return Err(OutputError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotADirectory, reason),
            ));
        }
        let created = path
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .last()
            .map(Path::to_path_buf);
        std::fs::create_dir_all(path).map_err(|e| OutputError::io(path, e))?;
        let folder = Self {
            path: path.to_owned(),
            created,
        };
        // A file that can be created can be written: try one (removed on drop).
        AtomicFile::create(&path.join(".wellclear-write-check"))?;
        Ok(folder)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The run succeeded: keep the folder.
    pub fn keep(mut self) -> PathBuf {
        self.created = None;
        self.path.clone()
    }
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if let Some(created) = self.created.take() {
            // Only what this run created, and it wrote nothing the user needs.
            let _ = std::fs::remove_dir_all(created);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("wellclear-folder-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_kept_folder_stays_and_an_existing_one_is_never_removed() {
        let base = scratch("keep");
        let kept = OutputFolder::prepare(&base.join("a/b")).unwrap().keep();
        assert!(kept.is_dir());
        std::fs::write(kept.join("old.txt"), "old").unwrap();
        drop(OutputFolder::prepare(&kept).unwrap());
        assert_eq!(
            std::fs::read_to_string(kept.join("old.txt")).unwrap(),
            "old"
        );
        // The write check leaves nothing behind.
        assert_eq!(std::fs::read_dir(&kept).unwrap().count(), 1);
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn below_a_file_is_an_error_naming_the_file() {
        let base = scratch("file");
        std::fs::write(base.join("afile"), "x").unwrap();
        let message = OutputFolder::prepare(&base.join("afile/sub"))
            .unwrap_err()
            .to_string();
        let file = base.join("afile").display().to_string();
        assert!(
            message.ends_with(&format!("afile/sub: {file} is a file, not a folder")),
            "{message}"
        );
        assert!(!base.join("afile/sub").exists());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
