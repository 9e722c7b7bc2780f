//! Standard output, and how a command's failure is told.
//!
//! A reader that goes away (`wellclear demo | head -1`) is not a failure of
//! the command: writing then fails with a broken pipe, which `main` turns
//! into a quiet exit with status 0, as ripgrep does. Everything the binary
//! prints on stdout goes through [`write_stdout`] (or the [`out!`](crate::out) macro), so
//! no `println!` can panic on a closed pipe.

use std::io::Write;

/// Writes `text` to stdout and flushes it.
pub fn write_stdout(text: &str) -> std::io::Result<()> {
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(text.as_bytes())?;
    stdout.flush()
}

/// `print!` that returns an `std::io::Result` instead of panicking.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::stdout::write_stdout(&format!($($arg)*))
    };
}

/// Whether `error` is, or was caused by, a closed stdout (broken pipe).
pub fn is_closed_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The error as one line: its causes joined by `": "`, each said once (a
/// cause whose text the line already holds is left out, so an OS error
/// wrapped by several layers appears once), whitespace folded.
pub fn one_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if text.is_empty() || line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error that prints its source and also exposes it, as the
    /// libraries' `thiserror` types do.
    #[derive(Debug)]
    struct PathError {
        path: String,
        source: std::io::Error,
    }

    impl std::fmt::Display for PathError {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "{}: {}", self.path, self.source)
        }
    }

    impl std::error::Error for PathError {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::from_raw_os_error(17);
        let text = io.to_string();
        let error = anyhow::Error::from(PathError {
            path: "out".into(),
            source: io,
        })
        .context("writing outputs to out");
        assert_eq!(
            one_line(&error),
            format!("writing outputs to out: out: {text}")
        );
    }

    #[test]
    fn a_nested_message_is_not_repeated_and_lines_are_folded() {
        let error = anyhow::anyhow!("numeric overflow")
            .context("obstacle 0: numeric overflow")
            .context("guidance failed at t = 0 s: obstacle 0: numeric overflow")
            .context("running\nbuilt-in S");
        assert_eq!(
            one_line(&error),
            "running built-in S: guidance failed at t = 0 s: obstacle 0: numeric overflow"
        );
    }

    #[test]
    fn a_broken_pipe_is_recognised_through_context() {
        let pipe = std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert!(is_closed_pipe(
            &anyhow::Error::from(pipe).context("printing")
        ));
        let other = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        assert!(!is_closed_pipe(&anyhow::Error::from(other)));
    }
}
