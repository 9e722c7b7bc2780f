//! The Monte Carlo with vehicles, wind and mission headings, through the
//! real binary (issue 9 §4): the configuration in summary.json, the
//! unmitigated run flown where the shadow is not exact, and bad values
//! refused with one line naming the key.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `mc --json` with `args`, the geometric source unless replaying, two
/// threads unless told.
fn mc(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["mc", "--json"];
    if !args.contains(&"--replay") {
        all.extend(["--model", "geometric"]);
    }
    if !args.contains(&"--threads") {
        all.extend(["--threads", "2"]);
    }
    all.extend_from_slice(args);
    let out = wellclear(&all);
    assert!(out.status.success(), "{all:?}: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The fixed-wing flies both runs of every encounter on uniform headings;
/// summary.json says so.
#[test]
fn a_fixed_wing_monte_carlo_reports_its_configuration() {
    const FIXED_WING_IN_GUSTS: [&str; 10] = [
        "--encounters",
        "8",
        "--vehicle",
        "fixed-wing",
        "--speed-mps",
        "22",
        "--wind-mps",
        "0,4,0",
        "--gust-sigma-mps",
        "1",
    ];
    let s = mc(&FIXED_WING_IN_GUSTS);
    let config = &s["config"];
    assert_eq!(config["vehicle"]["model"], "fixed-wing");
    assert_eq!(config["vehicle"]["max_bank_deg"], 65.0);
    assert_eq!(config["heading"], "uniform");
    assert_eq!(config["mission"]["speed_mps"], 22.0);
    assert_eq!(
        config["wind"]["velocity_mps"],
        serde_json::json!([0.0, 4.0, 0.0])
    );
    assert_eq!(config["wind"]["gust_sigma_mps"], 1.0);
    assert_eq!(s["encounters"], 8);
    // The same command twice: the same numbers (gusts from each
    // encounter's seed).
    let again = mc(&[&FIXED_WING_IN_GUSTS[..], &["--threads", "1"]].concat());
    assert_eq!(s["configurations"], again["configurations"]);
}

/// `--heading 0` is the world-aligned Monte Carlo of before headings; a
/// fixed heading is written to the configuration; replayed sets keep the
/// heading they were generated with.
#[test]
fn headings_are_drawn_fixed_and_replayed() {
    let dir = scratch("mc-heading");
    let set = dir.join("set.jsonl");
    let north = mc(&["--encounters", "6", "--heading", "0"]);
    assert_eq!(north["config"]["heading"], 0.0);
    let turned = mc(&[
        "--encounters",
        "6",
        "--heading",
        "-123.4",
        "--save-encounters",
        set.to_str().unwrap(),
    ]);
    assert_eq!(turned["config"]["heading"], -123.4);
    let saved = std::fs::read_to_string(&set).unwrap();
    assert_eq!(saved.lines().count(), 6);
    assert!(
        saved.lines().all(|l| l.contains("\"heading_deg\":-123.4")),
        "{saved}"
    );
    let replayed = mc(&["--replay", set.to_str().unwrap()]);
    assert_eq!(replayed["configurations"], turned["configurations"]);
    // A set of before headings (no heading_deg) replays north: the
    // heading has its own stream, so these are the north run's encounters.
    let old: String = saved.replace("\"heading_deg\":-123.4,", "");
    assert!(!old.contains("heading_deg"));
    let old_set = dir.join("old.jsonl");
    std::fs::write(&old_set, old).unwrap();
    let old_run = mc(&["--replay", old_set.to_str().unwrap()]);
    assert_eq!(old_run["configurations"], north["configurations"]);
    // --heading does not apply to a replayed set.
    let out = wellclear(&["mc", "--replay", set.to_str().unwrap(), "--heading", "5"]);
    assert_eq!(out.status.code(), Some(2));
}

/// `--rate-hz` sets the guidance and integration rate: summary.json says
/// so, the numbers are those of a `--config` file's `rate_hz` (which the
/// flag overrides), and they are not the paper's 75 Hz ones.
#[test]
fn the_step_rate_is_set_on_the_command_line() {
    const FIXED_WING: [&str; 6] = [
        "--encounters",
        "4",
        "--vehicle",
        "fixed-wing",
        "--speed-mps",
        "22",
    ];
    let paper = mc(&FIXED_WING);
    assert_eq!(paper["config"]["rate_hz"], 75.0);
    let flag = mc(&[&FIXED_WING[..], &["--rate-hz", "37.5"]].concat());
    assert_eq!(flag["config"]["rate_hz"], 37.5);
    assert_ne!(flag["configurations"], paper["configurations"]);
    let dir = scratch("mc-rate");
    let config = dir.join("mc.toml");
    std::fs::write(&config, "rate_hz = 37.5\n").unwrap();
    let config = config.to_str().unwrap();
    let file = mc(&[&FIXED_WING[..], &["--config", config]].concat());
    assert_eq!(file["configurations"], flag["configurations"]);
    let overridden = mc(&[&FIXED_WING[..], &["--config", config, "--rate-hz", "75"]].concat());
    assert_eq!(overridden["configurations"], paper["configurations"]);
}

/// A mission speed outside the vehicle's envelope, a bad heading, wind,
/// vehicle setting or step rate: exit 2 and one line naming the key.
#[test]
fn bad_vehicle_wind_and_heading_values_are_one_line() {
    let dir = scratch("mc-vehicle-bad");
    let config = dir.join("mc.toml");
    std::fs::write(
        &config,
        "[vehicle]\nmodel = \"fixed-wing\"\nmax_bank_deg = 95.0\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["--rate-hz", "5"], "rate_hz"),
        (&["--rate-hz", "nan"], "rate_hz"),
        (&["--rate-hz", "1e4"], "rate_hz"),
        (&["--vehicle", "fixed-wing"], "mission.speed_mps"),
        (&["--vehicle", "multirotor"], "mission.speed_mps"),
        (&["--heading", "400"], "--heading"),
        (&["--wind-mps", "0,1"], "--wind-mps"),
        (&["--gust-sigma-mps", "-1"], "wind.gust_sigma_mps"),
        (
            &["--config", config, "--speed-mps", "22"],
            "vehicle.max_bank_deg",
        ),
    ];
    for (args, key) in cases {
        let mut all = vec!["mc", "--encounters", "3", "--model", "geometric"];
        all.extend_from_slice(args);
        let out = wellclear(&all);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        if !key.starts_with("--") {
            assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        }
    }
}
