//! Rejection of MIT LL model tracks (`[track_bounds]`), through the real
//! binary: the count in `encounters.csv` and `summary.json`, its merge from
//! shards, replayed sets, and unusable bounds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

use std::path::Path;
use std::process::Output;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn mc(args: &[&str]) -> Output {
    let mut all = vec![
        "mc",
        "--model",
        "rotorcraft",
        "--encounters",
        "12",
        "--shape",
        "sphere",
    ];
    all.extend_from_slice(args);
    wellclear(&all)
}

/// The `rejected_tracks` column of an `encounters.csv`.
fn rejected_column(csv: &str) -> Vec<u64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "rejected_tracks").unwrap();
    lines
        .map(|l| l.split(',').nth(column).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn rejected_tracks_are_counted_and_merge_from_shards() {
    let base = scratch("rejection");
    let whole = base.join("whole");
    let out = mc(&["--threads", "1", "--out", whole.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&whole.join("summary.json"))).unwrap();
    let column = rejected_column(&read(&whole.join("encounters.csv")));
    assert_eq!(column.len(), 12);
    let total: u64 = column.iter().sum();
    // About a quarter of the rotorcraft tracks leave the bounds.
    assert!(total > 0, "{column:?}");
    assert_eq!(summary["rejected_tracks"], total);
    let bounds = &summary["track_bounds"];
    assert!((bounds["airspeed_mps"][1].as_f64().unwrap() - 165.0 * 1852.0 / 3600.0).abs() < 1e-9);
    assert!((bounds["altitude_m"][0].as_f64().unwrap() - 15.24).abs() < 1e-9);
    assert!(read(&whole.join("report.md")).contains(&format!("Model tracks: {total} of")));

    let mut shards = Vec::new();
    for k in 1..=2 {
        let dir = base.join(format!("shard-{k}"));
        let shard = format!("{k}/2");
        let out = mc(&[
            "--threads",
            "2",
            "--shard",
            &shard,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        shards.push(dir.to_str().unwrap().to_owned());
    }
    let merged = base.join("merged");
    let out = wellclear(&[
        "mc",
        "merge",
        &shards[0],
        &shards[1],
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Two threads and two shards: the same counts, byte for byte.
    for file in ["summary.json", "encounters.csv"] {
        assert_eq!(read(&whole.join(file)), read(&merged.join(file)), "{file}");
    }

    // Without rejection every first draw is flown: nothing is counted.
    let config = base.join("mc.toml");
    std::fs::write(&config, "[track_bounds]\nreject = false\n").unwrap();
    let out = mc(&["--config", config.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["rejected_tracks"], 0);
    assert!(v["track_bounds"].is_null());
}

#[test]
fn replayed_sets_keep_their_count_and_old_sets_still_load() {
    let base = scratch("rejection-replay");
    let set = base.join("set.jsonl");
    let first = mc(&["--json", "--save-encounters", set.to_str().unwrap()]);
    assert!(first.status.success(), "{}", text(&first.stderr));
    let generated: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    let replay = |path: &Path| {
        let out = wellclear(&[
            "mc",
            "--replay",
            path.to_str().unwrap(),
            "--shape",
            "sphere",
            "--json",
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    assert_eq!(
        replay(&set)["rejected_tracks"],
        generated["rejected_tracks"]
    );
    // A set written before rejection existed has no `rejected_tracks`.
    let old: String = read(&set)
        .lines()
        .map(|line| {
            let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
            v.as_object_mut()
                .unwrap()
                .remove("rejected_tracks")
                .unwrap();
            v.to_string() + "\n"
        })
        .collect();
    let old_set = base.join("old.jsonl");
    std::fs::write(&old_set, old).unwrap();
    let replayed = replay(&old_set);
    assert_eq!(replayed["rejected_tracks"], 0);
    assert!(generated["by_standard"]["nmac"].is_object(), "{generated}");
    assert_eq!(replayed["by_standard"], generated["by_standard"]);
}

#[test]
fn unusable_track_bounds_are_exit_2_naming_the_key() {
    let base = scratch("rejection-bad");
    let cases = [
        ("max_attempts = 0", "track_bounds.max_attempts"),
        ("airspeed_mps = [50.0, 10.0]", "track_bounds.airspeed_mps"),
        ("altitude_m = [-5.0, 10.0]", "track_bounds.altitude_m"),
        ("speed_mps = [1.0, 2.0]", "speed_mps: unknown field"),
        // Valid, but no track can keep it.
        (
            "altitude_m = [100000.0, 200000.0]\nmax_attempts = 3",
            "track_bounds: encounter 0: no sampled track kept the bounds in 3 attempts",
        ),
    ];
    for (table, expected) in cases {
        let config = base.join("mc.toml");
        std::fs::write(&config, format!("[track_bounds]\n{table}\n")).unwrap();
        let out = mc(&["--config", config.to_str().unwrap()]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{table}: {err}");
        assert!(err.contains(expected), "{table}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty(), "{table}: partial output");
    }
}
