//! Helpers shared by the binary's integration tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The binary under test: the one cargo built, or `WELLCLEAR_TEST_BINARY`
/// (to show that a regression test fails on an older binary).
pub fn binary() -> PathBuf {
    std::env::var_os("WELLCLEAR_TEST_BINARY").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_wellclear")),
        PathBuf::from,
    )
}

/// Runs the real `wellclear` binary, with the off-terminal progress lines
/// (every 10 s by default) held back, so that a slow debug build on a busy
/// machine does not put lines on stderr a test expects empty. Tests of
/// progress set `WELLCLEAR_PROGRESS_SECONDS` themselves.
pub fn wellclear(args: &[&str]) -> Output {
    Command::new(binary())
        .args(args)
        .env("WELLCLEAR_PROGRESS_SECONDS", "1000000")
        .output()
        .unwrap()
}

/// Runs the binary with `input` on its stdin, written from a thread so a
/// large input cannot dead-lock against the output; a broken pipe (the
/// binary stopped reading at a bad row) is fine.
pub fn with_stdin(args: &[&str], input: &[u8]) -> Output {
    use std::io::Write as _;
    use std::process::Stdio;
    let mut child = Command::new(binary())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    out
}

/// Runs the binary with stdout a pipe whose reader is gone before it
/// writes (`wellclear … | head -0`), progress lines held back.
pub fn with_closed_stdout(args: &[&str]) -> Output {
    let mut child = Command::new(binary())
        .args(args)
        .env("WELLCLEAR_PROGRESS_SECONDS", "1000000")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

/// A fresh, empty folder under the system temp dir, removed (with all it
/// holds) when dropped, so the tests leave no `wellclear-test-*` behind.
/// Derefs to its path.
#[derive(Debug)]
pub struct Scratch(PathBuf);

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

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

/// A [`Scratch`] folder named after `tag`, the process and a counter.
pub fn scratch(tag: &str) -> Scratch {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "wellclear-test-{}-{}-{tag}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}
