//! The `wellclear` binary, run as a user runs it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear, with_closed_stdout};

use std::path::{Path, PathBuf};
use std::process::Output;

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `text` without the TOML section that starts with `header`.
fn without_section(text: &str, header: &str) -> String {
    let start = text.find(header).unwrap();
    let end = text[start + 1..]
        .find("\n[")
        .map_or(text.len(), |i| start + 2 + i);
    format!("{}{}", &text[..start], &text[end..])
}

fn json(output: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(output)).unwrap_or_else(|e| panic!("{e}: {}", stdout(output)))
}

#[test]
fn scenarios_lists_and_shows_the_builtins() {
    let out = wellclear(&["scenarios"]);
    assert!(out.status.success());
    for name in ["S ", "D ", "H ", "A "] {
        assert!(
            stdout(&out).lines().any(|l| l.starts_with(name)),
            "{}",
            stdout(&out)
        );
    }
    let out = wellclear(&["scenarios", "show", "D"]);
    assert!(out.status.success());
    assert!(stdout(&out).contains("velocity_mps = [-41.0, 0.0, 0.0]"));
    // What `show` prints runs as a file.
    let dir = scratch("show");
    let file = write(&dir, "d.toml", &stdout(&out));
    let run = wellclear(&["run", file.to_str().unwrap(), "--json"]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(json(&run)["scenario"], "D");
    let out = wellclear(&["scenarios", "show", "Q"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no built-in scenario named \"Q\""));
}

#[test]
fn every_builtin_runs_with_both_laws_with_and_without_noise() {
    for name in ["S", "D", "H", "A"] {
        for guidance in ["spn", "sor"] {
            for noise in [true, false] {
                let mut args = vec!["run", name, "--guidance", guidance, "--json"];
                if !noise {
                    args.push("--no-noise");
                }
                let out = wellclear(&args);
                assert!(out.status.success(), "{args:?}: {}", stderr(&out));
                let v = json(&out);
                assert_eq!(v["scenario"], name);
                assert_eq!(v["guidance"], guidance);
                assert_eq!(v["noise"], noise);
                assert_eq!(v["reached_destination"], true, "{args:?}: {v}");
                assert!(
                    v["arrival_error_m"].as_f64().unwrap() < 2.0,
                    "{args:?}: {v}"
                );
                let separation = v["min_normalized_separation"].as_f64().unwrap();
                assert!(
                    separation >= if noise { 0.95 } else { 0.99 },
                    "{args:?}: {v}"
                );
                assert_eq!(v["maneuvered"], true);
                for key in ["seed", "steps", "flight_time_s", "cost"] {
                    assert!(v[key].is_number(), "{key} missing: {v}");
                }
                let obstacle = &v["obstacles"][0];
                for key in [
                    "id",
                    "min_normalized_separation",
                    "min_distance_m",
                    "time_of_min_s",
                    "violated",
                ] {
                    assert!(!obstacle[key].is_null(), "{key} missing: {v}");
                }
            }
        }
    }
}

#[test]
fn seed_flag_changes_the_noise_and_is_deterministic() {
    let a = json(&wellclear(&["run", "S", "--seed", "7", "--json"]));
    let b = json(&wellclear(&["run", "S", "--seed", "7", "--json"]));
    let c = json(&wellclear(&["run", "S", "--seed", "8", "--json"]));
    assert_eq!(a, b);
    assert_eq!(a["seed"], 7);
    assert_ne!(a["cost"], c["cost"]);
}

#[test]
fn human_summary_is_short_and_readable() {
    let out = wellclear(&["run", "S", "--no-noise"]);
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(
        text.starts_with("scenario S (spn, ellipsoid, seed 1, noise off)"),
        "{text}"
    );
    assert!(text.contains("reached the destination"), "{text}");
    assert!(
        text.contains("obstacle-1: min normalized separation"),
        "{text}"
    );
    assert!(text.lines().count() <= 10, "{text}");
}

#[test]
fn out_writes_csv_json_and_plots() {
    let dir = scratch("out");
    let out = wellclear(&["run", "D", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    for file in [
        "trajectory.csv",
        "summary.json",
        "top_view.svg",
        "top_view.png",
        "side_view.svg",
        "side_view.png",
        "command.svg",
        "command.png",
    ] {
        let meta = std::fs::metadata(dir.join(file)).unwrap_or_else(|_| panic!("{file} missing"));
        assert!(meta.len() > 500, "{file} is too small");
    }
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("time_s,own_n_m,own_e_m,own_d_m,own_vn_mps"),
        "{header}"
    );
    assert!(
        header.ends_with(
            "intruder_n_m,intruder_e_m,intruder_d_m,intruder_normalized_separation,\
             intruder_track_id,intruder_est_n_m,intruder_est_e_m,intruder_est_d_m,\
             intruder_est_vn_mps,intruder_est_ve_mps,intruder_est_vd_mps,\
             intruder_position_sigma_m,intruder_velocity_sigma_mps"
        ),
        "{header}"
    );
    let rows = csv.lines().count() - 1;
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(rows as u64, summary["steps"].as_u64().unwrap());
    assert!(
        csv.contains(",intruder,"),
        "the target column names the obstacle"
    );
    let png = std::fs::read(dir.join("top_view.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    let dir = scratch("bad");
    let valid = stdout(&wellclear(&["scenarios", "show", "S"]));
    let cases = [
        (
            "syntax.toml",
            valid.replacen("[ownship]", "[ownship", 1),
            "syntax.toml:",
        ),
        (
            "unknown.toml",
            valid.replacen("seed = 1", "seed = 1\ncolour = \"red\"", 1),
            "sensor.colour: unknown field",
        ),
        (
            "missing.toml",
            without_section(&valid, "[destination]"),
            "missing field `destination`",
        ),
        (
            "type.toml",
            valid.replacen("seed = 1", "seed = \"one\"", 1),
            "sensor.seed: invalid type",
        ),
        (
            "nan.toml",
            valid.replacen("[2500.0, 100.0, -100.0]", "[nan, 100.0, -100.0]", 1),
            "obstacle[0].position_m: must be finite",
        ),
        (
            "negative.toml",
            valid.replacen("[300.0, 250.0, 250.0]", "[300.0, -250.0, 250.0]", 1),
            "obstacle[0].safe_distance_m",
        ),
        (
            "speed.toml",
            valid.replacen(
                "velocity_mps = [32.0, 0.5, 0.5]",
                "velocity_mps = [-32.0, 0.5, 0.5]",
                1,
            ),
            "forward (x) speed must be > 0",
        ),
        (
            "behind.toml",
            valid.replacen("[8000.0, 250.0, -10.0]", "[-8000.0, 250.0, -10.0]", 1),
            "must be ahead of the ownship in x",
        ),
        (
            "leg.toml",
            valid
                .replacen("frame = \"world\"", "frame = \"leg\"", 1)
                .replacen("[8000.0, 250.0, -10.0]", "[0.0, 0.0, 0.0]", 1),
            "destination.position_m: leg of 0 m has no direction",
        ),
        (
            "rate.toml",
            valid.replacen("rate_hz = 75.0", "rate_hz = -75.0", 1),
            "simulation.rate_hz: must be finite and > 0",
        ),
        (
            "sensor.toml",
            valid.replacen("rate_hz = 15.0", "rate_hz = 100.0", 1),
            "must be at most the simulation rate",
        ),
        (
            "sigma.toml",
            valid.replacen("position_sigma_m = 5.0", "position_sigma_m = -1.0", 1),
            "sensor.position_sigma_m",
        ),
        (
            "inflation.toml",
            valid.replacen("inflation = 0.01", "inflation = 1.0", 1),
            "avoidance.inflation: inflation must be in [0, 1), got 1",
        ),
    ];
    for (name, text, expected) in cases {
        let file = write(&dir, name, &text);
        let out = wellclear(&["run", file.to_str().unwrap()]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: the message names the file: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = wellclear(&["run", "no-such-scenario"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no such file"));
    let out = wellclear(&["run", "S", "--guidance", "zigzag"]);
    assert_eq!(out.status.code(), Some(2));
    let out = wellclear(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
    let out = wellclear(&["run", "S", "--set", "sensor.rate_hz=0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("sensor.rate_hz"), "{}", stderr(&out));
}

#[test]
fn starting_inside_an_ellipsoid_warns_and_runs() {
    let dir = scratch("inside");
    let valid = stdout(&wellclear(&["scenarios", "show", "S"]));
    let file = write(
        &dir,
        "inside.toml",
        &valid.replacen("[2500.0, 100.0, -100.0]", "[100.0, 0.0, 0.0]", 1),
    );
    let out = wellclear(&["run", file.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("warning:"), "{}", stderr(&out));
    assert!(stderr(&out).contains("inside its safety ellipsoid"));
    assert_eq!(json(&out)["obstacles"][0]["violated"], true);
}

#[test]
fn set_overrides_keys_of_a_builtin() {
    let v = json(&wellclear(&[
        "run",
        "D",
        "--no-noise",
        "--json",
        "--set",
        "avoidance.shape=sphere",
    ]));
    assert_eq!(v["shape"], "sphere");
}

#[test]
fn demo_prints_the_reproduction_table_and_writes_plots() {
    let dir = scratch("demo");
    let out = wellclear(&["demo", "--seeds", "2", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    for row in ["| S | spn |", "| S | sor |", "| D | spn |", "| D | sor |"] {
        assert!(text.contains(row), "{text}");
    }
    for paper in ["26.211", "63.384", "30.615", "28.443"] {
        assert!(text.contains(paper), "{text}");
    }
    for sub in ["S-spn", "S-sor", "D-spn", "D-sor"] {
        assert!(dir.join(sub).join("top_view.png").exists(), "{sub}");
    }
    assert!(dir.join("reproduction.md").exists());
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reproduction.json")).unwrap())
            .unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 4);
    // No progress bar when stderr is not a terminal: at most plain progress
    // lines (a slow debug build can take longer than their interval).
    assert!(
        stderr(&out).lines().all(|l| l.starts_with("progress: ")),
        "{}",
        stderr(&out)
    );
}

/// Every enum argument is read by its library name: `--help` lists the
/// names, a bad one exits 2 listing them, and any guidance law the library
/// can name is accepted (clap's own enums knew only `spn` and `sor`).
#[test]
fn enum_arguments_use_the_library_names() {
    let help = stdout(&wellclear(&["mc", "--help"]));
    for listed in [
        "[possible values: geometric, fwse, rotorcraft, 1200code]",
        "[possible values: ellipsoid, sphere]",
        "[possible values: spn, sor, \"optimal(m=M, n=N)\"]",
    ] {
        assert!(help.contains(listed), "{listed}: {help}");
    }
    let help = stdout(&wellclear(&["probe", "--help"]));
    assert!(
        help.contains("[possible values: nmac, astm-f3442, do365]"),
        "{help}"
    );
    for (args, names) in [
        (
            &["mc", "--model", "glider"][..],
            "geometric, fwse, rotorcraft, 1200code",
        ),
        (&["mc", "--shape", "ellipsoid,cube"], "ellipsoid, sphere"),
        (
            &["probe", "--standard", "nmax", "x.csv"],
            "nmac, astm-f3442, do365",
        ),
        (
            &["run", "S", "--guidance", "optimal(m=-1, n=0)"],
            "terminal weight m = -1",
        ),
    ] {
        let out = wellclear(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(names), "{args:?}: {}", stderr(&out));
    }
    let out = wellclear(&[
        "run",
        "S",
        "--no-noise",
        "--json",
        "--guidance",
        "optimal(m=inf, n=inf)",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(json(&out)["guidance"], "optimal(m=inf, n=inf)");
    let out = wellclear(&[
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "4",
        "--shape",
        "sphere",
        "--guidance",
        "optimal(m=1e3,n=0.5)",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(json(&out)["config"]["guidance"], "optimal(m=1000, n=0.5)");
}

/// The Monte Carlo report names the guidance as every other output does
/// ("guidance spn", not the Rust variant "Spn"), and its rate.
#[test]
fn mc_report_names_the_guidance_law() {
    let out = wellclear(&["mc", "--model", "geometric", "--encounters", "4"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains(", guidance spn at 75 Hz, "),
        "{}",
        stdout(&out)
    );
    let args = [
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "4",
        "--rate-hz",
        "37.5",
    ];
    let out = wellclear(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains(", guidance spn at 37.5 Hz, "),
        "{}",
        stdout(&out)
    );
}

/// Issue 7, finding 1: `wellclear demo | head -1` exited 101 ("failed
/// printing to stdout: Broken pipe"), `run … | head` and `scenarios … |
/// head` sometimes. They end quietly, as ripgrep does, and the demo's files
/// are all written (they come before the table).
#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = scratch("pipe");
    let demo_dir = dir.join("demo");
    let run_dir = dir.join("run");
    let cases: [&[&str]; 6] = [
        &["demo", "--seeds", "2", "--out", demo_dir.to_str().unwrap()],
        &["run", "S"],
        &["run", "D", "--json", "--out", run_dir.to_str().unwrap()],
        &["scenarios", "show", "S"],
        &["scenarios"],
        &["run", "S", "--no-noise", "--set", "sensor.seed=2"],
    ];
    for args in cases {
        let out = with_closed_stdout(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        assert_eq!(stderr(&out), "", "{args:?}");
    }
    assert!(demo_dir.join("reproduction.json").exists());
    assert!(demo_dir.join("D-sor").join("top_view.png").exists());
    assert!(run_dir.join("trajectory.csv").exists());
}

/// Issue 7, finding 3, through the binary: a 4-element position was
/// accepted, its fourth element dropped.
#[test]
fn a_vector_of_four_is_refused_with_its_line() {
    let dir = scratch("vector");
    let valid = stdout(&wellclear(&["scenarios", "show", "S"]));
    let file = write(
        &dir,
        "four.toml",
        &valid.replacen("position_m = [0.0, 0.0, 0.0]", "position_m = [0,0,0,0]", 1),
    );
    let out = wellclear(&["run", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("four.toml:")
            && err.ends_with("ownship.position_m: invalid length 4, expected 3 elements\n"),
        "{err}"
    );
}

/// A scenario file with `n` static obstacles in a row ahead.
fn many_obstacles(n: usize) -> String {
    let mut text = String::from(
        "name = \"many\"\n[ownship]\nposition_m = [0.0, 0.0, 0.0]\nvelocity_mps = [32.0, 0.0, 0.0]\n\
         [destination]\nposition_m = [8000.0, 0.0, 0.0]\n",
    );
    for i in 0..n {
        text.push_str(&format!(
            "[[obstacle]]\nposition_m = [{}.0, 5000.0, 0.0]\nsafe_distance_m = [10.0, 10.0, 10.0]\n",
            i
        ));
    }
    text
}

/// Issue 7, finding 5: a far destination or 10⁴ obstacles with `--out`
/// wrote trajectory.csv towards 7–12 GB without a word. Refused before the
/// run, naming the `--trajectory-every` that fits, with nothing written.
#[test]
fn a_trajectory_too_large_is_refused_before_the_run() {
    let dir = scratch("large");
    let out_dir = dir.join("out");
    let far = wellclear(&[
        "run",
        "S",
        "--set",
        "destination.position_m=[9.9e6, 0.0, 0.0]",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(far.status.code(), Some(2), "{}", stderr(&far));
    let err = stderr(&far);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("trajectory.csv would be about 17.9 GB")
            && err.contains("above the limit of 1 GB: pass --trajectory-every 18 (or more)"),
        "{err}"
    );
    let file = write(&dir, "many.toml", &many_obstacles(10_000));
    let crowded = wellclear(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(crowded.status.code(), Some(2), "{}", stderr(&crowded));
    assert!(
        stderr(&crowded).contains("130015 columns"),
        "{}",
        stderr(&crowded)
    );
    assert!(!out_dir.exists(), "nothing is written");
}

/// `--trajectory-every N` keeps steps 0, N, 2N, …; the files are renamed
/// into place whole (no temporary is left).
#[test]
fn trajectory_every_thins_the_rows() {
    let dir = scratch("every");
    let out = wellclear(&[
        "run",
        "D",
        "--trajectory-every",
        "10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let times: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 1876, "18751 steps, every 10th");
    assert!((times[1] - 10.0 / 75.0).abs() < 1e-12, "{}", times[1]);
    let names: Vec<String> = std::fs::read_dir(&*dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    let zero = wellclear(&["run", "D", "--trajectory-every", "0"]);
    assert_eq!(zero.status.code(), Some(2));
}

/// Issue 7, finding 5: no progress on a long single run. Off a terminal a
/// run prints a progress line in steps at most every
/// `WELLCLEAR_PROGRESS_SECONDS` (0 here: at every update).
#[test]
fn a_single_run_reports_progress_in_steps() {
    let out = std::process::Command::new(common::binary())
        .args(["run", "S", "--json"])
        .env("WELLCLEAR_PROGRESS_SECONDS", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.lines()
            .any(|l| l.starts_with("progress: 4096/18751 steps (21.8 %)")),
        "{err}"
    );
    assert!(err.lines().all(|l| l.starts_with("progress: ")), "{err}");
}

/// Issue 7, finding 6: `demo --scenarios S,X` (or `S,`, or an override
/// that only S can take) wrote S's 16 files, then exited 2. Everything is
/// checked first: nothing is written, one line, exit 2.
#[test]
fn demo_checks_every_scenario_before_writing() {
    let dir = scratch("demo-bad");
    let out_dir = dir.join("out");
    let out_arg = out_dir.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["--scenarios", "S,X"], "no built-in scenario named \"X\""),
        (&["--scenarios", "S,"], "--scenarios S,: an empty name"),
        (
            &["--set", "obstacle[1].id=x"],
            "built-in D: --set obstacle[1].id=x: obstacle[1] does not exist (1 present)",
        ),
        (&["--scenarios", "S,s"], "S is listed twice"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["demo", "--seeds", "2", "--out", out_arg];
        args.extend_from_slice(extra);
        let out = wellclear(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!out_dir.exists(), "{args:?} wrote {}", out_dir.display());
    }
}

/// Issue 7, finding 7: user errors on the run side exited 1 ("File exists
/// (os error 17): File exists (os error 17)"), and 1e300 sensor sigmas
/// passed validation, then failed with "numeric overflow" three times.
#[test]
fn user_errors_of_run_exit_2_in_one_line() {
    let dir = scratch("user");
    let file = write(&dir, "afile", "x");
    let sub = file.join("sub");
    let cases: [(Vec<&str>, &str); 5] = [
        (
            vec!["run", "S", "--out", file.to_str().unwrap()],
            "afile: it is a file, not a folder",
        ),
        (
            vec!["run", "S", "--out", sub.to_str().unwrap()],
            "afile is a file, not a folder",
        ),
        (
            vec!["demo", "--seeds", "2", "--out", file.to_str().unwrap()],
            "afile: it is a file, not a folder",
        ),
        (
            vec!["run", "S", "--set", "sensor.position_sigma_m=1e300"],
            "built-in S: sensor.position_sigma_m: 1e300: must be in [0, 10000]",
        ),
        (
            vec!["run", "S", "--set", "sensor.velocity_sigma_mps=1e300"],
            "built-in S: sensor.velocity_sigma_mps: 1e300: must be in [0, 1000]",
        ),
    ];
    for (args, expected) in cases {
        let out = wellclear(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!err.contains("os error 17"), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x", "untouched");
}

/// Issue 7, finding 9: `demo --set guidance.law=sor` (or `optimal`, or
/// `sensor.seed=5`) gave the default results while the header listed the
/// override. Refused, saying what to use instead.
#[test]
fn demo_refuses_the_keys_it_sets_itself() {
    for (entry, hint) in [
        ("guidance.law=sor", "wellclear run NAME --guidance LAW"),
        ("guidance.law=optimal", "demo flies both spn and sor itself"),
        ("guidance.m=3", "demo flies both spn and sor itself"),
        ("sensor.seed=5", "wellclear run NAME --seed SEED"),
        ("name=D", "named by --scenarios"),
    ] {
        // An output folder of its own: a binary that took the key would
        // write there, not into the repository.
        let dir = scratch("demo-owned");
        let out_dir = dir.join("out");
        let out_arg = out_dir.to_str().unwrap();
        let out = wellclear(&["demo", "--seeds", "2", "--out", out_arg, "--set", entry]);
        let err = stderr(&out);
        assert!(!out_dir.exists(), "{entry}");
        assert_eq!(out.status.code(), Some(2), "{entry}: {err}");
        assert_eq!(err.lines().count(), 1, "{entry}: {err}");
        assert!(err.starts_with(&format!("error: --set {entry}: ")), "{err}");
        assert!(err.contains(hint), "{entry}: {err}");
    }
}

/// Issue 7, finding 10: `min_time_to_go_s = 1e-300` gave a cost of 6.8e19
/// and |u| of 1e11 m/s².
#[test]
fn the_time_to_go_floor_has_sanity_bounds() {
    for (value, shown) in [("1e-300", "1e-300"), ("1e6", "1e6")] {
        let entry = format!("guidance.min_time_to_go_s={value}");
        let out = wellclear(&["run", "S", "--set", &entry]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert_eq!(
            stderr(&out),
            format!(
                "error: built-in S: guidance.min_time_to_go_s: must be within [0.001, 1000] s, got {shown}\n"
            )
        );
    }
}

/// Issue 7, finding 11: a destination inside an ellipsoid warned nothing.
#[test]
fn a_destination_inside_an_ellipsoid_warns_at_load() {
    let out = wellclear(&[
        "run",
        "S",
        "--json",
        "--set",
        "obstacle[1].position_m=[7900.0, 250.0, -10.0]",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.starts_with(
            "warning: built-in S: the destination lies inside the safety ellipsoid of obstacle 1 (\"obstacle-2\")"
        ),
        "{err}"
    );
    let warnings = &json(&out)["warnings"];
    assert!(
        warnings[0]
            .as_str()
            .unwrap()
            .starts_with("the destination lies inside"),
        "{warnings}"
    );
}

/// Issue 7, finding 12: a thin wall sent the ownship 1010 km sideways at
/// ~25 km/s and it "reached the destination" without a word. The summary
/// and the JSON's `warnings` say what no aircraft could fly.
#[test]
fn implausible_motion_is_warned_in_the_summary_and_the_json() {
    let wall = ["--set", "obstacle[0].safe_distance_m=[1e-3, 1e6, 1e6]"];
    let mut args = vec!["run", "S", "--no-noise"];
    args.extend_from_slice(&wall);
    let human = wellclear(&args);
    assert!(human.status.success(), "{}", stderr(&human));
    let text = stdout(&human);
    assert!(
        text.contains("  warning: implausible motion: the command reaches"),
        "{text}"
    );
    assert!(
        text.contains("above the forward speed of 32.0 m/s"),
        "{text}"
    );
    args.push("--json");
    let v = json(&wellclear(&args));
    let warnings: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warnings
            .iter()
            .filter(|w| w.starts_with("implausible motion"))
            .count()
            >= 2,
        "{warnings:?}"
    );
    // The paper's scenarios are plausible.
    for name in ["S", "D", "H", "A"] {
        for guidance in ["spn", "sor"] {
            let v = json(&wellclear(&["run", name, "--guidance", guidance, "--json"]));
            assert_eq!(v["warnings"], serde_json::json!([]), "{name} {guidance}");
        }
    }
}

/// Issue 7, finding 13 (b, e): the unmitigated run's summary said guidance
/// spn, shape ellipsoid; plots did not name the run or its seed.
#[test]
fn summaries_and_plots_name_what_flew() {
    let v = json(&wellclear(&[
        "run",
        "D",
        "--json",
        "--set",
        "simulation.avoidance=false",
    ]));
    assert_eq!(v["avoidance"], false);
    assert_eq!(v["guidance"], serde_json::Value::Null);
    assert_eq!(v["shape"], serde_json::Value::Null);
    let text = stdout(&wellclear(&[
        "run",
        "D",
        "--set",
        "simulation.avoidance=false",
    ]));
    assert!(text.starts_with("scenario D (unmitigated)\n"), "{text}");
    let dir = scratch("titles");
    let out = wellclear(&[
        "demo",
        "--seeds",
        "2",
        "--scenarios",
        "D",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let command = std::fs::read_to_string(dir.join("D-sor").join("command.svg")).unwrap();
    assert!(
        command.contains("D (sor, ellipsoid, seed 1, noise on): command, J = "),
        "the D/SOR command plot names its seed"
    );
    let top = std::fs::read_to_string(dir.join("D-spn").join("top_view.svg")).unwrap();
    assert!(
        top.contains("intruder: d_safe at t = "),
        "the cross-section says when"
    );
}

/// Issue 7, finding 14: seeds are integers in [0, 2⁶³ − 1] everywhere.
#[test]
fn seeds_are_63_bit_integers() {
    let v = json(&wellclear(&[
        "run",
        "S",
        "--json",
        "--seed",
        "9223372036854775807",
    ]));
    assert_eq!(v["seed"], 9_223_372_036_854_775_807_u64);
    let out = wellclear(&["run", "S", "--seed", "9223372036854775808"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out)
            .lines()
            .next()
            .unwrap()
            .ends_with("9223372036854775808 is not in 0..=9223372036854775807"),
        "{}",
        stderr(&out)
    );
    let out = wellclear(&["run", "S", "--set", "sensor.seed=15090661603340918188"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: built-in S: sensor.seed: seed 15090661603340918188 is above the limit of 9223372036854775807 (2^63 - 1): seeds are integers in [0, 9223372036854775807]\n"
    );
}

/// Issue 7, finding 15: 1e-300 m safe distances were "numeric overflow
/// (inputs too large)"; `--seeds -5` was "unexpected argument".
#[test]
fn messages_say_what_is_wrong() {
    let out = wellclear(&[
        "run",
        "S",
        "--set",
        "obstacle[0].safe_distance_m=[1e-300, 250.0, 250.0]",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: built-in S: obstacle[0].safe_distance_m: x safe distance 1e-300 m is too small: must be at least 1e-3 m\n"
    );
    let dir = scratch("negative");
    let out_dir = dir.join("out");
    for args in [
        &["demo", "--seeds", "-5", "--out", out_dir.to_str().unwrap()][..],
        &["run", "S", "--trajectory-every", "-5"],
    ] {
        let out = wellclear(args);
        assert_eq!(out.status.code(), Some(2));
        assert!(
            stderr(&out).starts_with("error: invalid value '-5' for '--"),
            "{args:?}: {}",
            stderr(&out)
        );
    }
}

/// Issue 7, finding 16: `-` reads the scenario from stdin, as `probe` does.
#[test]
fn run_reads_a_scenario_from_stdin() {
    use std::io::Write;
    let text = stdout(&wellclear(&["scenarios", "show", "D"]));
    let mut child = std::process::Command::new(common::binary())
        .args(["run", "-", "--json", "--no-noise"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(json(&out)["scenario"], "D");
    let mut child = std::process::Command::new(common::binary())
        .args(["run", "-"])
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"name = 3\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).starts_with("error: stdin:1:8: name: invalid type"),
        "{}",
        stderr(&out)
    );
}

/// `scenarios show` prints each built-in exactly (the io tests check that
/// every built-in shows every key of the format).
#[test]
fn scenarios_show_prints_the_builtin_text() {
    for (name, text) in wellclear_io::BUILTINS {
        let out = wellclear(&["scenarios", "show", name]);
        assert!(out.status.success());
        // The file's text, then its sensing as comments.
        assert!(stdout(&out).starts_with(text), "{name}");
    }
}
