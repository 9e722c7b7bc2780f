//! Avoidance under limits in the Monte Carlo, through the real binary
//! (issue 9 §3): `--protect`, `--steering`, `--threat-time` reach the
//! configuration and the report, bad values are refused with one line, and
//! steering by velocity resolves the traffic from behind that the paper's
//! steering cannot.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `mc --json --model geometric` with `args`.
fn mc(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["mc", "--json", "--model", "geometric", "--threads", "2"];
    all.extend_from_slice(args);
    let out = wellclear(&all);
    assert!(out.status.success(), "{all:?}: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The fixed-wing at its cruise, avoiding the F3442-shaped ellipsoid.
const FIXED_WING_F3442: &[&str] = &[
    "--vehicle",
    "fixed-wing",
    "--speed-mps",
    "22",
    "--shape",
    "ellipsoid",
    "--protect",
    "astm-f3442",
];

/// Intruders overtaking the ownship from behind (approach within 20° of
/// the same direction, 40–60 m/s against the fixed-wing's 22 m/s), all
/// on collision courses (miss distances inside the NMAC cylinder).
const OVERTAKING: &str = "[geometry]\napproach_deg = [-20.0, 20.0]\nhmd_m = [0.0, 100.0]\nvmd_m = [-20.0, 20.0]\n[geometric]\nspeed_mps = [40.0, 60.0]\n";

/// The `report.md` of `mc --model geometric --encounters 2` with `args`,
/// written into a scratch folder named by `tag`.
fn report_of(tag: &str, args: &[&str]) -> String {
    let dir = scratch(tag);
    let mut all = vec!["mc", "--model", "geometric", "--encounters", "2"];
    all.extend_from_slice(args);
    all.extend(["--out", dir.to_str().unwrap()]);
    let out = wellclear(&all);
    assert!(out.status.success(), "{all:?}: {}", text(&out.stderr));
    std::fs::read_to_string(dir.join("report.md")).unwrap()
}

fn mitigated(summary: &serde_json::Value, standard: &str) -> u64 {
    summary["configurations"][0]["by_standard"][standard]["mitigated_count"]
        .as_u64()
        .unwrap()
}

/// The paper's steering cannot fly to aiming points behind the ownship, so
/// every overtaking intruder collides; steering by velocity turns away
/// from each of them and keeps the F3442 cylinder clear.
#[test]
fn steering_by_velocity_resolves_traffic_from_behind() {
    let dir = scratch("mc-overtaking");
    let config = dir.join("overtaking.toml");
    std::fs::write(&config, OVERTAKING).unwrap();
    let run = |steering: &str| {
        let mut args = vec!["--config", config.to_str().unwrap(), "--encounters", "24"];
        args.extend_from_slice(FIXED_WING_F3442);
        args.extend(["--steering", steering]);
        mc(&args)
    };
    let paper = run("waypoint");
    let nmac = &paper["configurations"][0]["by_standard"]["nmac"];
    assert_eq!(nmac["unmitigated_count"], 24);
    assert_eq!(mitigated(&paper, "nmac"), 24, "the paper's steering");
    let velocity = run("velocity");
    assert_eq!(mitigated(&velocity, "nmac"), 0);
    assert_eq!(mitigated(&velocity, "astm-f3442"), 0);
    let config = &velocity["config"];
    assert_eq!(config["steering"], "velocity");
    assert_eq!(config["protect"], "astm-f3442");
    assert_eq!(config["threat_time"], "closest-approach");
}

/// `--protect` sizes the safe distances to contain the cylinder (`a = r√2`,
/// `c = h√2` by default) and the report says so.
#[test]
fn protect_sizes_the_ellipsoid_around_the_cylinder() {
    let dir = scratch("mc-protect");
    let out = wellclear(&[
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "4",
        "--protect",
        "nmac",
        "--threat-time",
        "entry",
        "--switching",
        "hysteresis",
        "--release-margin",
        "0.2",
        "--arrival",
        "paced",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // NMAC: 152.4 m √2 = 215.53 m, 30.48 m √2 = 43.11 m.
    assert!(
        report.contains(
            "safe distances [215.5261469056597, 215.5261469056597, 43.105229381131934] m"
        ),
        "{report}"
    );
    assert!(report.contains(
        "Avoidance: steering waypoint, threat time entry, switching hysteresis (release margin 0.2), arrival paced, t_safe 60 s, inflation 0.01, safe distances containing the nmac cylinder (horizontal share 0.5)."
    ));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let config = &summary["config"];
    assert_eq!(config["switching"], "hysteresis", "{summary}");
    assert_eq!(config["release_margin"], 0.2, "{summary}");
    assert_eq!(config["arrival"], "paced", "{summary}");
}

/// `--safe-time maneuver` reaches the configuration and the report, and
/// starting each maneuver only when the fixed-wing needs it makes fewer of
/// them than the constant 60 s on the same encounters.
#[test]
fn maneuver_safe_time_starts_later_and_maneuvers_less() {
    let run = |safe_time: &str| {
        let mut args = vec!["--encounters", "40"];
        args.extend_from_slice(FIXED_WING_F3442);
        args.extend(["--steering", "velocity", "--safe-time", safe_time]);
        args.extend(["--safe-time-factor", "5"]);
        mc(&args)
    };
    let rate = |s: &serde_json::Value| s["configurations"][0]["maneuver_rate"].as_f64().unwrap();
    let constant = run("constant");
    let maneuver = run("maneuver");
    assert_eq!(constant["config"]["safe_time"], "constant");
    assert_eq!(maneuver["config"]["safe_time"], "maneuver");
    assert_eq!(maneuver["config"]["safe_time_factor"], 5.0);
    assert!(
        rate(&maneuver) < rate(&constant),
        "{} against {}",
        rate(&maneuver),
        rate(&constant)
    );
    let report = report_of("mc-safe-time", &["--safe-time", "maneuver"]);
    assert!(
        report.contains("t_safe from the maneuver (8 times its least time, at most 60 s)"),
        "{report}"
    );
}

/// `--avoidance-speed within-limits` reaches the configuration, the report
/// and the planner: on the same encounters the multirotor flies other
/// maneuvers (other costs) than at its cruise speed, and keeps the F3442
/// cylinder clear at least as often.
#[test]
fn avoidance_speed_within_the_limits_reaches_the_planner() {
    let run = |speed: &str, dir: &std::path::Path| {
        let mut args = vec!["--encounters", "40", "--vehicle", "multirotor"];
        args.extend(["--speed-mps", "10", "--shape", "ellipsoid"]);
        args.extend(["--protect", "astm-f3442", "--steering", "velocity"]);
        args.extend(["--avoidance-speed", speed, "--out", dir.to_str().unwrap()]);
        mc(&args)
    };
    let (cruise_dir, within_dir) = (scratch("mc-speed-cruise"), scratch("mc-speed-within"));
    let cruise = run("cruise", &cruise_dir);
    let within = run("within-limits", &within_dir);
    assert_eq!(cruise["config"]["avoidance_speed"], "cruise");
    assert_eq!(within["config"]["avoidance_speed"], "within-limits");
    let cost = |s: &serde_json::Value| s["configurations"][0]["mean_cost"].as_f64().unwrap();
    assert!(cost(&cruise) != cost(&within), "{}", cost(&cruise));
    assert!(mitigated(&within, "astm-f3442") <= mitigated(&cruise, "astm-f3442"));
    let report = std::fs::read_to_string(within_dir.join("report.md")).unwrap();
    assert!(
        report.contains("steering velocity (at any speed within the vehicle's limits)"),
        "{report}"
    );
    // With the paper's steering the option has no effect, and the report
    // says so rather than nothing.
    let report = report_of("mc-speed-waypoint", &["--avoidance-speed", "within-limits"]);
    assert!(
        report.contains("steering waypoint (avoidance speed within-limits unused"),
        "{report}"
    );
}

/// One line naming the key, exit 2, for every bad combination.
#[test]
fn bad_avoidance_settings_are_refused_with_one_line() {
    let dir = scratch("mc-avoidance-bad");
    let cases: [(&str, &[&str], &str); 8] = [
        (
            "both.toml",
            &[],
            "safe_distance_m: set either safe_distance_m or protect, which sizes them",
        ),
        (
            "share.toml",
            &[],
            "protect_horizontal_share: must be in (0, 1), got 1.5",
        ),
        ("", &["--steering", "sideways"], "invalid value 'sideways'"),
        ("", &["--safe-time", "soon"], "invalid value 'soon'"),
        ("", &["--avoidance-speed", "fast"], "invalid value 'fast'"),
        (
            "",
            &["--release-margin", "-1"],
            "release_margin: release_margin must be in [0, 10], got -1",
        ),
        (
            "",
            &["--safe-time-factor", "0.5"],
            "safe_time_factor: safe_time_factor must be in [1, 10], got 0.5",
        ),
        (
            "",
            &["--protect", "astm-f3442", "--safe-distance-m", "1,1,1"],
            "cannot be used with",
        ),
    ];
    let files = [
        (
            "both.toml",
            "protect = \"astm-f3442\"\nsafe_distance_m = [100.0, 100.0, 10.0]\n",
        ),
        (
            "share.toml",
            "protect = \"do365\"\nprotect_horizontal_share = 1.5\n",
        ),
    ];
    for (name, body) in files {
        std::fs::write(dir.join(name), body).unwrap();
    }
    for (file, args, expected) in cases {
        let mut all = vec!["mc", "--model", "geometric", "--encounters", "2"];
        let path = dir.join(file);
        if !file.is_empty() {
            all.extend(["--config", path.to_str().unwrap()]);
        }
        all.extend_from_slice(args);
        let out = wellclear(&all);
        assert_eq!(out.status.code(), Some(2), "{all:?}");
        let stderr = text(&out.stderr);
        assert!(stderr.contains(expected), "{all:?}: {stderr}");
        if !file.is_empty() {
            assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        }
    }
}
