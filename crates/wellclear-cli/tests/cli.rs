//! The `wellclear` binary, run as a user runs it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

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
        header.ends_with("intruder_n_m,intruder_e_m,intruder_d_m,intruder_normalized_separation")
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
            valid.replacen("[destination]\nposition_m = [8000.0, 250.0, -10.0]", "", 1),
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
            "rate.toml",
            valid.replacen("rate_hz = 75.0", "rate_hz = -75.0", 1),
            "simulation.rate_hz: must be finite and > 0",
        ),
        (
            "sensor.toml",
            valid.replacen("rate_hz = 15.0", "rate_hz = 100.0", 1),
            "above the simulation rate",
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
/// ("guidance spn", not the Rust variant "Spn").
#[test]
fn mc_report_names_the_guidance_law() {
    let out = wellclear(&["mc", "--model", "geometric", "--encounters", "4"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains(", guidance spn, "),
        "{}",
        stdout(&out)
    );
}
