//! Vehicle dynamics through the real binary: `--vehicle` and `[vehicle]` on
//! run and demo, the summary's vehicle and acceleration flown, the wind,
//! and bad vehicle or wind input refused with one line naming the key.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn summary(args: &[&str]) -> serde_json::Value {
    let out = wellclear(args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Issue 9 §2 and §5: each model flies H; the summary names it, its
/// acceleration flown stays within its limits; H flies the multirotor by
/// default, and the double integrator, which has no climb limits to pace
/// the arrival to, flies the paper's run unchanged.
#[test]
fn each_vehicle_flies_h_within_its_limits() {
    let paper = summary(&[
        "run",
        "H",
        "--vehicle",
        "double-integrator",
        "--set",
        "guidance.arrival=constant-speed",
        "--json",
    ]);
    let double = summary(&["run", "H", "--vehicle", "double-integrator", "--json"]);
    assert_eq!(paper, double);
    assert_eq!(paper["vehicle"], "double-integrator");

    let multirotor = summary(&["run", "H", "--vehicle", "multirotor", "--json"]);
    assert_eq!(multirotor, summary(&["run", "H", "--json"]));
    assert_eq!(multirotor["vehicle"], "multirotor");
    assert_eq!(multirotor["reached_destination"], true);
    // PX4's defaults: 5 m/s² horizontally, 3 vertically.
    let flown = multirotor["max_acceleration_mps2"].as_f64().unwrap();
    assert!(
        flown > 0.0 && flown <= 34f64.sqrt() * (1.0 + 1e-9),
        "{flown}"
    );
    assert!(multirotor["min_normalized_separation"].as_f64().unwrap() > 1.0);

    let fixed_wing = summary(&["run", "H", "--vehicle", "fixed-wing", "--json"]);
    assert_eq!(fixed_wing["vehicle"], "fixed-wing");
    assert_ne!(fixed_wing["cost"], paper["cost"]);
    assert!(fixed_wing["min_normalized_separation"].as_f64().unwrap() > 1.0);
    assert_eq!(fixed_wing["reached_destination"], true);
}

/// A `[vehicle]` table in a file, and `--set` on its keys, give the same
/// flight as `--vehicle` with the same settings.
#[test]
fn a_vehicle_table_and_its_keys_are_read() {
    let dir = scratch("vehicle-table");
    let shown = wellclear(&["scenarios", "show", "H"]);
    assert!(shown.status.success());
    let mut file = text(&shown.stdout);
    let table = "[vehicle]                       # the paper flew H and A with an AirSim quadcopter\nmodel = \"multirotor\"";
    assert!(file.contains(table), "{file}");
    file = file.replacen(
        table,
        "[vehicle]\nmax_descent_rate_mps = 3.0\nmodel = \"multirotor\"",
        1,
    );
    let path = dir.join("h.toml");
    std::fs::write(&path, &file).unwrap();
    let path = path.to_str().unwrap();
    let from_file = summary(&["run", path, "--json"]);
    let from_set = summary(&[
        "run",
        "H",
        "--set",
        "vehicle.model=multirotor",
        "--set",
        "vehicle.max_descent_rate_mps=3.0",
        "--json",
    ]);
    assert_eq!(from_file["vehicle"], "multirotor");
    assert_eq!(from_file["cost"], from_set["cost"]);
    assert_eq!(from_file["arrival_error_m"], from_set["arrival_error_m"]);
    let defaults = summary(&["run", "H", "--vehicle", "multirotor", "--json"]);
    assert_ne!(
        from_file["cost"], defaults["cost"],
        "the descent limit was read"
    );
}

/// Issue 9 §7: bad vehicle settings and an initial state outside the
/// envelope exit 2 with one line naming the file, the key and the reason.
#[test]
fn bad_vehicle_input_is_refused_with_one_line() {
    let dir = scratch("vehicle-bad");
    let demo_out = dir.join("demo-out");
    let demo_out = demo_out.to_str().unwrap();
    for (args, expected) in [
        (
            vec!["run", "S", "--vehicle", "multirotor"],
            "error: built-in S: --vehicle multirotor: ownship.velocity_mps: initial horizontal airspeed (m/s) 32.00390601161052 is outside the vehicle's envelope: above max_speed_mps of the multirotor vehicle",
        ),
        (
            vec!["run", "S", "--set", "vehicle.model=fixed-wing"],
            "error: built-in S: ownship.velocity_mps: initial airspeed (m/s) 32.00781154655844 is outside the vehicle's envelope: outside [min_speed_mps, max_speed_mps] of the fixed-wing vehicle",
        ),
        (
            vec![
                "run",
                "H",
                "--set",
                "vehicle.model=fixed-wing",
                "--set",
                "vehicle.max_bank_deg=95",
            ],
            "error: built-in H: vehicle.max_bank_deg: 95 must be in (0, 90)",
        ),
        (
            vec![
                "run",
                "H",
                "--set",
                "vehicle.model=fixed-wing",
                "--set",
                "vehicle.min_speed_mps=40",
            ],
            "error: built-in H: vehicle.min_speed_mps: 40 must be below max_speed_mps",
        ),
        (
            vec![
                "run",
                "H",
                "--set",
                "vehicle.model=multirotor",
                "--set",
                "vehicle.response_time_s=-1",
            ],
            "error: built-in H: vehicle.response_time_s: -1 must be finite and > 0",
        ),
        (
            vec!["run", "S", "--set", "vehicle.max_bank_deg=30"],
            "error: built-in S: vehicle.max_bank_deg: not a setting of the double-integrator vehicle, which has none",
        ),
        (
            vec![
                "demo",
                "--vehicle",
                "fixed-wing",
                "--seeds",
                "2",
                "--out",
                demo_out,
            ],
            "error: built-in S: --vehicle fixed-wing: ownship.velocity_mps: initial airspeed (m/s) 32.00781154655844 is outside the vehicle's envelope: outside [min_speed_mps, max_speed_mps] of the fixed-wing vehicle",
        ),
    ] {
        let out = wellclear(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert_eq!(text(&out.stderr), format!("{expected}\n"), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    assert!(!std::path::Path::new(demo_out).exists(), "nothing written");
}

/// Issue 9 §2: a constant wind does not change the double integrator's
/// flight over ground (its acceleration is its command), gusts do, the
/// same for the same seed and differently for another.
#[test]
fn the_ownship_flies_through_the_wind() {
    let still = summary(&["run", "H", "--vehicle", "fixed-wing", "--json"]);
    let windy = summary(&[
        "run",
        "H",
        "--vehicle",
        "fixed-wing",
        "--set",
        "wind.velocity_mps=[0.0, 5.0, 0.0]",
        "--json",
    ]);
    assert_ne!(still["cost"], windy["cost"]);
    let calm = summary(&["run", "H", "--vehicle", "double-integrator", "--json"]);
    let drift = summary(&[
        "run",
        "H",
        "--vehicle",
        "double-integrator",
        "--set",
        "wind.velocity_mps=[0.0, 5.0, 0.0]",
        "--json",
    ]);
    let relative = |a: &serde_json::Value, b: &serde_json::Value, key: &str| {
        let (a, b) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
        (a - b).abs() / a.abs().max(1e-300)
    };
    assert!(relative(&calm, &drift, "cost") < 1e-9);
    assert!(relative(&calm, &drift, "min_normalized_separation") < 1e-9);
    let gusts = ["run", "H", "--set", "wind.gust_sigma_mps=1.5", "--json"];
    let (a, b) = (summary(&gusts), summary(&gusts));
    assert_eq!(a, b);
    assert_ne!(a["cost"], calm["cost"]);
    let other = summary(&[
        "run",
        "H",
        "--set",
        "wind.gust_sigma_mps=1.5",
        "--seed",
        "2",
        "--json",
    ]);
    assert_ne!(a["cost"], other["cost"]);
    for (set, expected) in [
        (
            "wind.gust_sigma_mps=-1",
            "error: built-in H: wind.gust_sigma_mps: must be within [0, 30] m/s, got -1",
        ),
        (
            "wind.gust_length_m=0",
            "error: built-in H: wind.gust_length_m: 0 must be in (0, 100000] m",
        ),
        (
            "wind.velocity_mps=[0.0, 500.0, 0.0]",
            "error: built-in H: wind.velocity_mps: each component must be finite and within ±100 m/s",
        ),
    ] {
        let out = wellclear(&["run", "H", "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}");
        assert_eq!(text(&out.stderr), format!("{expected}\n"), "{set}");
    }
}
