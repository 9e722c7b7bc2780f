//! Sensing through the real binary: `--sensor` on run, the per-obstacle
//! detection and track results, the track figure of a tracked run, an
//! image-in-the-loop camera writing its annotated frames, and the Monte
//! Carlo refusing image cameras.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn a_tracked_sensor_reports_detection_and_track_quality() {
    let out = wellclear(&["run", "D", "--sensor", "position", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["sensors"], "position");
    let intruder = &summary["obstacles"][0];
    assert_eq!(intruder["first_detection_time_s"], 0.0);
    // Confirmed on the third of the 15 Hz scans (3 of 5).
    let confirmed = intruder["first_track_time_s"].as_f64().unwrap();
    assert!((confirmed - 2.0 / 15.0).abs() < 1e-9, "{confirmed}");
    let position_rms = intruder["track_rms_position_error_m"].as_f64().unwrap();
    let velocity_rms = intruder["track_rms_velocity_error_mps"].as_f64().unwrap();
    assert!(position_rms > 0.5 && position_rms < 5.0, "{position_rms}");
    assert!(velocity_rms > 0.1 && velocity_rms < 10.0, "{velocity_rms}");
    // The paper's sensor: the truth's velocity, so no velocity error.
    let paper = wellclear(&["run", "D", "--json"]);
    let paper: serde_json::Value = serde_json::from_slice(&paper.stdout).unwrap();
    assert_eq!(paper["sensors"], "paper");
    assert_eq!(paper["obstacles"][0]["track_rms_velocity_error_mps"], 0.0);
}

/// Issue 8 §5: a camera run of H writes the `track` figure beside the
/// views; its top view draws the track's estimated path.
#[test]
fn a_tracked_run_writes_the_track_figure() {
    let dir = scratch("track-figure");
    let out = wellclear(&[
        "run",
        "H",
        "--sensor",
        "camera",
        "--set",
        "obstacle[0].wingspan_m=1.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let png = std::fs::read(dir.join("track.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let svg = std::fs::read_to_string(dir.join("track.svg")).unwrap();
    assert!(svg.contains("hovering-intruder (track "), "{svg}");
    assert!(svg.contains("first confirmed track, t = "), "{svg}");
    let top = std::fs::read_to_string(dir.join("top_view.svg")).unwrap();
    assert!(top.contains("hovering-intruder estimate (confirmed track)"));
}

#[test]
fn bad_sensor_names_exit_2_in_one_line() {
    for (args, expected) in [
        (vec!["run", "D", "--sensor", "lidar"], "lidar"),
        (
            vec!["run", "D", "--sensor", "paper+camera"],
            "cannot be combined",
        ),
        (
            vec!["mc", "--sensor", "adsb+adsb", "--encounters", "2"],
            "at most once",
        ),
        (
            vec!["mc", "--equipage", "1.5", "--encounters", "2"],
            "equipage",
        ),
    ] {
        let out = wellclear(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = text(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

/// A short head-on flight seen by an image-in-the-loop camera (5 Hz).
const IMAGES: &str = r#"
name = "images"
[simulation]
rate_hz = 25.0
[sensor]
seed = 3
[[sensors]]
kind = "camera"
rate_hz = 5.0
images = true
[ownship]
position_m = [0.0, 0.0, 0.0]
velocity_mps = [20.0, 0.0, 0.0]
[destination]
position_m = [1200.0, 0.0, 0.0]
[[obstacle]]
id = "intruder"
position_m = [1500.0, 5.0, -5.0]
velocity_mps = [-20.0, 0.0, 0.0]
safe_distance_m = [100.0, 100.0, 30.0]
"#;

#[test]
fn an_image_camera_detects_tracks_and_writes_annotated_frames() {
    let dir = scratch("images");
    let file = dir.join("images.toml");
    std::fs::write(&file, IMAGES).unwrap();
    let out_dir = dir.join("out");
    let out = wellclear(&[
        "run",
        file.to_str().unwrap(),
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let intruder = &summary["obstacles"][0];
    assert!(
        intruder["first_detection_time_s"].as_f64().is_some(),
        "{summary}"
    );
    assert!(
        intruder["first_track_time_s"].as_f64().is_some(),
        "{summary}"
    );
    assert!(summary["maneuvered"].as_bool().unwrap(), "{summary}");
    let frames: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            name.starts_with("camera-frame-").then_some(name)
        })
        .collect();
    assert!(!frames.is_empty() && frames.len() <= 8, "{frames:?}");
    // The Monte Carlo refuses image cameras.
    let config = dir.join("mc.toml");
    std::fs::write(&config, "[[sensors]]\nkind = \"camera\"\nimages = true\n").unwrap();
    let mc = wellclear(&[
        "mc",
        "--config",
        config.to_str().unwrap(),
        "--encounters",
        "2",
    ]);
    assert_eq!(mc.status.code(), Some(2));
    assert!(
        text(&mc.stderr).contains("sensors[0].images"),
        "{}",
        text(&mc.stderr)
    );
}
