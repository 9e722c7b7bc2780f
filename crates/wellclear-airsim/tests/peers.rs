//! Peer tests: the official AirSim Python clients against our stand-in.
//!
//! Each test starts the `wellclear-airsim-standin` binary (`--listen
//! 127.0.0.1:0 --clock-speed 10 --vehicle Drone1 --object
//! Intruder=100,0,-10`), reads the port from its one line `listening on
//! 127.0.0.1:PORT`, and runs `tests/peers/airsim_peer.py` under a venv's
//! python with microsoft/AirSim's `airsim` 1.8.1 or Cosys-AirSim's
//! `cosysairsim` 3.5.0. Those clients (and their msgpack-rpc transports) are
//! code nobody here wrote, so a pass shows that the stand-in speaks the real
//! protocol, not just our own reading of it. The script prints one line per
//! check and exits 1 on the first failure.
//!
//! Environment:
//! - `WELLCLEAR_PEERS`: the absolute path of the directory holding the venvs
//!   `airsim/` and `cosysairsim/`, which `.ci/peers` creates (in
//!   `target/peers`); `.ci/run` runs it and exports the variable.
//! - **Unset**: each test prints a one-line notice and passes, so local
//!   development needs no Python.
//! - **Set**: a missing venv, a stand-in that does not start, a script that
//!   fails or takes too long, or a stand-in that outlives its closed stdin
//!   fails the test. CI therefore cannot pass by skipping.
//!
//! Run them: `.ci/peers && WELLCLEAR_PEERS=$PWD/target/peers cargo test -p
//! wellclear-airsim --test peers -- --nocapture` (the script's lines show with
//! `--nocapture`, and in the message of a failing test).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stdout
)]

use std::io::{BufRead as _, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::thread;
use std::time::{Duration, Instant};

const STANDIN: &str = env!("CARGO_BIN_EXE_wellclear-airsim-standin");
const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/airsim_peer.py");
/// How long the stand-in may take to print its port.
const START_LIMIT: Duration = Duration::from_secs(20);
/// A whole script run; it takes about 1 s at clock speed 10 (each call has
/// its own 10 s timeout inside the script, so a hang ends well before this).
const SCRIPT_LIMIT: Duration = Duration::from_secs(60);
/// How long the stand-in may take to exit once its stdin closes.
const EXIT_LIMIT: Duration = Duration::from_secs(5);
/// How long a dead process's pipe may stay open before we stop reading it.
const DRAIN_LIMIT: Duration = Duration::from_secs(2);

/// The venv of `client` under `$WELLCLEAR_PEERS`, or `None` (after a notice)
/// when the variable is unset; panics when it is set but the venv is missing.
fn venv_python(client: &str) -> Option<PathBuf> {
    let Some(peers) = std::env::var_os("WELLCLEAR_PEERS") else {
        println!("peers: WELLCLEAR_PEERS unset, not running the {client} client (see .ci/peers)");
        return None;
    };
    let bin = if cfg!(windows) {
        "Scripts/python.exe"
    } else {
        "bin/python"
    };
    let python = Path::new(&peers).join(client).join(bin);
    assert!(
        python.is_file(),
        "WELLCLEAR_PEERS is set but {} is missing: run .ci/peers {}",
        python.display(),
        Path::new(&peers).display()
    );
    Some(python)
}

/// Reads a pipe to its end on a thread, so a chatty child cannot block on a
/// full pipe; the text arrives on the channel when the pipe closes.
fn drain(pipe: impl Read + Send + 'static) -> Receiver<String> {
    let (sender, receiver) = mpsc::channel();
    thread::spawn(move || {
        let mut text = String::new();
        let _ = BufReader::new(pipe).read_to_string(&mut text);
        let _ = sender.send(text);
    });
    receiver
}

/// The text of a drained pipe, waiting at most `DRAIN_LIMIT` after the
/// process ended: a grandchild that kept the pipe open must not hang the test.
fn collect(pipe: &Receiver<String>) -> String {
    pipe.recv_timeout(DRAIN_LIMIT)
        .unwrap_or_else(|_| format!("<pipe still open {DRAIN_LIMIT:?} after the process ended>"))
}

/// Waits for `child` until `limit`, killing it when the limit passes.
/// Returns its status, or `None` if it had to be killed.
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

/// A running stand-in; killed on drop, so a failing test leaves no server.
struct StandIn {
    child: Child,
    stdin: Option<ChildStdin>,
    port: u16,
    stderr: Receiver<String>,
}

impl StandIn {
    fn start(flavour: &str) -> StandIn {
        let mut child = Command::new(STANDIN)
            .args([
                "--listen",
                "127.0.0.1:0",
                "--flavour",
                flavour,
                "--clock-speed",
                "10",
            ])
            .args(["--vehicle", "Drone1", "--object", "Intruder=100,0,-10"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {STANDIN}: {e}"));
        let stdin = child.stdin.take();
        let stderr = drain(child.stderr.take().unwrap());
        // The first line comes from a thread, so a stand-in that prints
        // nothing fails the test after START_LIMIT instead of hanging it.
        let (sender, receiver) = mpsc::channel();
        let stdout = child.stdout.take().unwrap();
        thread::spawn(move || {
            let mut lines = BufReader::new(stdout).lines();
            let _ = sender.send(lines.next());
            lines.for_each(drop); // keep the pipe open and read
        });
        let mut standin = StandIn {
            child,
            stdin,
            port: 0,
            stderr,
        };
        let line = match receiver.recv_timeout(START_LIMIT) {
            Ok(Some(Ok(line))) => line,
            other => {
                let stderr = standin.stop_and_stderr();
                panic!(
                    "stand-in printed no port line within {START_LIMIT:?} ({other:?}); stderr: {stderr}"
                )
            }
        };
        standin.port = match line.strip_prefix("listening on 127.0.0.1:").map(str::parse) {
            Some(Ok(port)) => port,
            _ => {
                let stderr = standin.stop_and_stderr();
                panic!(
                    "stand-in's first line {line:?} is not `listening on 127.0.0.1:PORT`; stderr: {stderr}"
                )
            }
        };
        standin
    }

    /// Kills the stand-in and returns what it wrote on stderr.
    fn stop_and_stderr(&mut self) -> String {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
        collect(&self.stderr)
    }

    /// Closes its stdin and checks that it exits (its documented way to stop).
    fn close_stdin_and_wait(mut self) {
        drop(self.stdin.take());
        let status = wait_limited(&mut self.child, EXIT_LIMIT);
        let stderr = self.stop_and_stderr();
        assert!(
            status.is_some(),
            "stand-in still running {EXIT_LIMIT:?} after its stdin closed; stderr: {stderr}"
        );
    }
}

impl Drop for StandIn {
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs the peer script with `client` against a stand-in of `flavour`;
/// returns the script's stdout after checking that every check passed.
/// `None`: WELLCLEAR_PEERS is unset.
fn run_peer(client: &str, flavour: &str) -> Option<String> {
    let python = venv_python(client)?;
    let started = Instant::now();
    let standin = StandIn::start(flavour);
    let port = standin.port.to_string();
    let mut script = Command::new(&python)
        .arg(SCRIPT)
        .args(["--port", &port, "--client", client, "--server", flavour])
        // The venv alone decides what is imported.
        .env_remove("PYTHONPATH")
        .env_remove("PYTHONHOME")
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    let stdout = drain(script.stdout.take().unwrap());
    let stderr = drain(script.stderr.take().unwrap());
    let status = wait_limited(&mut script, SCRIPT_LIMIT);
    let (stdout, stderr) = (collect(&stdout), collect(&stderr));
    println!("{stdout}");
    let passed = status.is_some_and(|s| s.success())
        && stdout
            .lines()
            .last()
            .is_some_and(|l| l.starts_with("peer: all "))
        && !stdout.lines().any(|l| l.starts_with("FAIL"));
    if !passed {
        let mut standin = standin;
        let standin_stderr = standin.stop_and_stderr();
        panic!(
            "{client} client against the {flavour} stand-in: {}\n--- script stdout\n{stdout}\n--- script stderr\n{stderr}\n--- stand-in stderr\n{standin_stderr}",
            status.map_or_else(
                || format!("killed after {SCRIPT_LIMIT:?}"),
                |s| s.to_string()
            )
        );
    }
    standin.close_stdin_and_wait();
    println!(
        "peers: {client} against {flavour} took {:.1?}",
        started.elapsed()
    );
    Some(stdout)
}

/// Runs the peer script (see [`run_peer`]) and checks that its output holds
/// each of `lines`; passes with a notice when WELLCLEAR_PEERS is unset.
fn expect_peer_lines(client: &str, flavour: &str, lines: &[&str]) {
    let Some(out) = run_peer(client, flavour) else {
        return;
    };
    for line in lines {
        assert!(out.contains(line), "no {line:?} in:\n{out}");
    }
}

#[test]
fn airsim_client_drives_the_airsim_standin() {
    expect_peer_lines(
        "airsim",
        "airsim",
        &[
            "ok   confirm_connection: Client Ver:1 (Min Req: 1), Server Ver:1 (Min Req: 1)",
            "ok   versions: server 1, min client 1",
        ],
    );
}

#[test]
fn cosysairsim_client_drives_the_cosys_standin() {
    expect_peer_lines(
        "cosysairsim",
        "cosys-airsim",
        &[
            "ok   confirm_connection: Client Ver:4 (Min Req: 4), Server Ver:4 (Min Req: 4)",
            "ok   versions: server 4, min client 4",
        ],
    );
}

/// Cosys' client wants server version 4; an AirSim-flavoured server says 1.
/// Like the real pair, confirmConnection only warns and every call works
/// (the extra `ned` argument of Cosys' simGetObjectPose included).
#[test]
fn cosysairsim_client_warns_on_the_airsim_standin_but_works() {
    expect_peer_lines(
        "cosysairsim",
        "airsim",
        &[
            "ok   confirm_connection: version mismatch warned as expected: server is of older \
             version and not supported by this client (Client Ver:4 (Min Req: 1), Server Ver:1 \
             (Min Req: 4))",
            "ok   versions: server 1, min client 1",
            "ok   object_pose: Intruder at (100.000, 0.000, -10.000)",
        ],
    );
}
