//! What the pymavlink peer tests share (included with `#[path]` by
//! crates/wellclear-mavlink/tests/peers.rs and
//! crates/wellclear-cli/tests/mavlink_peers.rs): the venv under
//! `WELLCLEAR_PEERS`, processes whose output is read on threads and that are
//! killed when dropped, the `listening on` and `peer-summary:` lines, and a
//! signing key file.
//!
//! `WELLCLEAR_PEERS` unset: [`pymavlink`] prints a one-line notice and the
//! test passes without running. Set: a missing venv, a process that does not
//! start, fails or takes too long fails the test, so CI cannot pass by
//! skipping.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead as _, BufReader, Read};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::thread;
use std::time::{Duration, Instant};

/// How long a process may take to print its `listening on` line (a debug
/// build on a busy machine, or Python importing pymavlink's dialect).
pub const START_LIMIT: Duration = Duration::from_secs(30);
/// How long a dead process's pipe may stay open before we stop reading it.
const DRAIN_LIMIT: Duration = Duration::from_secs(2);

/// The pymavlink venv's python under `$WELLCLEAR_PEERS`, or `None` (after a
/// notice naming `test`) when the variable is unset; panics when it is set
/// but the venv is missing.
pub fn pymavlink(test: &str) -> Option<PathBuf> {
    let Some(peers) = std::env::var_os("WELLCLEAR_PEERS") else {
        println!("peers: WELLCLEAR_PEERS unset, not running {test} (see .ci/peers)");
        return None;
    };
    let bin = if cfg!(windows) {
        "Scripts/python.exe"
    } else {
        "bin/python"
    };
    let python = Path::new(&peers).join("pymavlink").join(bin);
    assert!(
        python.is_file(),
        "WELLCLEAR_PEERS is set but {} is missing: run .ci/peers {}",
        python.display(),
        Path::new(&peers).display()
    );
    Some(python)
}

/// A peer script in crates/wellclear-mavlink/tests/peers (both crates
/// using this harness are under crates/).
pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../wellclear-mavlink/tests/peers")
        .join(name)
}

/// `python script args…`, with the venv alone deciding what is imported.
pub fn python_command(python: &Path, script_name: &str) -> Command {
    let mut command = Command::new(python);
    command
        .arg("-u")
        .arg(script(script_name))
        .env_remove("PYTHONPATH")
        .env_remove("PYTHONHOME")
        .env("PYTHONDONTWRITEBYTECODE", "1");
    command
}

/// A child process: stdout arrives line by line on a channel, stderr is
/// drained whole; killed when dropped, so a failing test leaves nothing
/// running.
pub struct Process {
    name: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    stderr: Receiver<String>,
    seen: Vec<String>,
}

impl Process {
    /// Starts `command` with piped stdin, stdout and stderr.
    pub fn spawn(name: &str, mut command: Command) -> Process {
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().unwrap();
        let (sender, lines) = mpsc::channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = drain(child.stderr.take().unwrap());
        Process {
            name: name.to_owned(),
            child,
            stdin,
            lines,
            stderr,
            seen: Vec::new(),
        }
    }

    /// The address of its first stdout line, `listening on ADDR`, within
    /// [`START_LIMIT`].
    pub fn listening_on(&mut self) -> SocketAddr {
        let line = match self.lines.recv_timeout(START_LIMIT) {
            Ok(line) => line,
            Err(e) => {
                let stderr = self.kill_and_stderr();
                panic!(
                    "{} printed no `listening on` line within {START_LIMIT:?} ({e}); stderr:\n{stderr}",
                    self.name
                )
            }
        };
        self.seen.push(line.clone());
        match line.strip_prefix("listening on ").map(str::parse) {
            Some(Ok(address)) => address,
            _ => {
                let stderr = self.kill_and_stderr();
                panic!(
                    "{}'s first line {line:?} is not `listening on ADDR`; stderr:\n{stderr}",
                    self.name
                )
            }
        }
    }

    /// Waits until it exits (killing it after `limit`) and returns its
    /// output. Panics, with its stdout and stderr, if it had to be killed or
    /// exited with a failure.
    pub fn finish(mut self, limit: Duration) -> Finished {
        drop(self.stdin.take());
        let status = wait_limited(&mut self.child, limit);
        let mut stdout = std::mem::take(&mut self.seen);
        let deadline = Instant::now() + DRAIN_LIMIT;
        while let Ok(line) = self
            .lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        {
            stdout.push(line);
        }
        let stderr = collect(&self.stderr);
        let finished = Finished {
            stdout: stdout.join("\n"),
            stderr,
        };
        match status {
            Some(status) if status.success() => finished,
            other => panic!(
                "{}: {}\n--- stdout\n{}\n--- stderr\n{}",
                self.name,
                other.map_or_else(|| format!("killed after {limit:?}"), |s| s.to_string()),
                finished.stdout,
                finished.stderr
            ),
        }
    }

    fn kill_and_stderr(&mut self) -> String {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
        collect(&self.stderr)
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What a finished process printed.
#[derive(Debug)]
pub struct Finished {
    /// Its stdout, lines joined with `\n`.
    pub stdout: String,
    /// Its stderr.
    pub stderr: String,
}

impl Finished {
    /// The JSON of the `peer-summary: {…}` line a peer script ends with.
    pub fn peer_summary(&self) -> serde_json::Value {
        let line = self
            .stdout
            .lines()
            .rev()
            .find_map(|l| l.strip_prefix("peer-summary: "))
            .unwrap_or_else(|| {
                panic!("no peer-summary line in:\n{}\n{}", self.stdout, self.stderr)
            });
        serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
    }

    /// The JSON object on its last stdout line that parses as one (the
    /// stand-in's report, the companion's `--json` summary).
    pub fn last_json(&self) -> serde_json::Value {
        self.stdout
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str::<serde_json::Value>(l.trim()).ok())
            .filter(serde_json::Value::is_object)
            .unwrap_or_else(|| panic!("no JSON line in:\n{}\n{}", self.stdout, self.stderr))
    }
}

/// Reads a pipe to its end on a thread; the text arrives when it closes.
fn drain(pipe: impl Read + Send + 'static) -> Receiver<String> {
    let (sender, receiver) = mpsc::channel();
    thread::spawn(move || {
        let mut text = String::new();
        let _ = BufReader::new(pipe).read_to_string(&mut text);
        let _ = sender.send(text);
    });
    receiver
}

fn collect(pipe: &Receiver<String>) -> String {
    pipe.recv_timeout(DRAIN_LIMIT)
        .unwrap_or_else(|_| format!("<pipe still open {DRAIN_LIMIT:?} after the process ended>"))
}

/// Waits for `child` until `limit`, killing it when the limit passes.
fn wait_limited(child: &mut Child, limit: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        thread::sleep(Duration::from_millis(20));
    }
}

/// A folder under the system temp dir, removed when dropped.
pub struct Scratch(PathBuf);

impl Scratch {
    /// A fresh folder named after `tag`, the process and a counter.
    pub fn new(tag: &str) -> Scratch {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "wellclear-peers-{}-{}-{tag}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// A path inside it.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Writes the signing key file both sides load: 64 hex digits, the
    /// SHA-256 of MAVProxy's `signing setup wellclear-peers` (any 32 bytes
    /// would do; this one is what a MAVProxy user would type).
    pub fn signing_key(&self) -> PathBuf {
        let path = self.join("key.hex");
        std::fs::write(&path, format!("{KEY_HEX}\n")).unwrap();
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// hashlib.sha256(b"wellclear-peers").hexdigest().
pub const KEY_HEX: &str = "2015ef7e850a95e5bf90ece757b845576be6a6219c38245ca63ea5ddc79101be";

/// A JSON value's field, panicking with the whole value when missing.
pub fn field<'a>(value: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    path.split('.').fold(value, |v, key| {
        v.get(key)
            .unwrap_or_else(|| panic!("no {path:?} ({key}) in {value:#}"))
    })
}

/// A JSON field as u64 (missing or not a number panics).
pub fn count(value: &serde_json::Value, path: &str) -> u64 {
    field(value, path)
        .as_u64()
        .unwrap_or_else(|| panic!("{path} is not a count in {value:#}"))
}

/// A JSON field as f64.
pub fn number(value: &serde_json::Value, path: &str) -> f64 {
    field(value, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {value:#}"))
}

/// A JSON array field's numbers as u64s.
pub fn counts(value: &serde_json::Value, path: &str) -> Vec<u64> {
    field(value, path)
        .as_array()
        .unwrap_or_else(|| panic!("{path} is not an array in {value:#}"))
        .iter()
        .map(|v| {
            v.as_u64()
                .unwrap_or_else(|| panic!("{path}: {v} in {value:#}"))
        })
        .collect()
}

/// The checks every pymavlink receiver summary must pass: frames came,
/// every one decoded with a good CRC (pymavlink refused none), all MAVLink
/// 2; `signed`: every one signed and verified with the shared key.
pub fn assert_clean_reception(summary: &serde_json::Value, signed: bool) {
    let total = count(summary, "receiver.frames_total");
    assert!(total > 0, "nothing decoded: {summary:#}");
    assert_eq!(
        count(summary, "receiver.bad_data_total"),
        0,
        "pymavlink refused frames: {:#}",
        field(summary, "receiver.bad_data")
    );
    assert_eq!(count(summary, "receiver.mavlink1_frames"), 0);
    if signed {
        assert_eq!(count(summary, "receiver.signed_frames"), total);
        assert_eq!(count(summary, "receiver.signatures_good"), total);
        assert_eq!(count(summary, "receiver.signatures_bad"), 0);
    } else {
        assert_eq!(count(summary, "receiver.signed_frames"), 0);
    }
}
