//! `wellclear track` through the real binary: tracks from position rows
//! and from a mixed ADS-B and camera log, a camera's biased ranges, stdin,
//! bad rows (exit 2, one line, nothing written), a closed stdout, and the
//! documented example.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear, with_closed_stdout};

use std::fmt::Write as _;
use std::path::Path;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

const OUTPUT_HEADER: &str = "time_s,track_id,confirmed,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,position_sigma_m,velocity_sigma_mps,icao";

/// One output row.
#[derive(Debug, Clone, Copy)]
struct Row {
    time_s: f64,
    track_id: u64,
    confirmed: bool,
    position_ned_m: [f64; 3],
    velocity_ned_mps: [f64; 3],
    position_sigma_m: f64,
    velocity_sigma_mps: f64,
    icao: Option<u32>,
}

fn parse_output(stdout: &[u8]) -> Vec<Row> {
    let out = text(stdout);
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some(OUTPUT_HEADER), "{out}");
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 12, "{line}");
            let n = |i: usize| f[i].parse::<f64>().unwrap();
            Row {
                time_s: n(0),
                track_id: f[1].parse().unwrap(),
                confirmed: match f[2] {
                    "true" => true,
                    "false" => false,
                    other => panic!("confirmed {other:?}"),
                },
                position_ned_m: [n(3), n(4), n(5)],
                velocity_ned_mps: [n(6), n(7), n(8)],
                position_sigma_m: n(9),
                velocity_sigma_mps: n(10),
                icao: (!f[11].is_empty()).then(|| u32::from_str_radix(f[11], 16).unwrap()),
            }
        })
        .collect()
}

/// The rows at the last time of the output.
fn last_block(rows: &[Row]) -> Vec<Row> {
    let last_s = rows.last().unwrap().time_s;
    rows.iter()
        .copied()
        .filter(|r| r.time_s == last_s)
        .collect()
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// SplitMix64 with Box–Muller normals: seeded noise without a dependency.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        // 53 bits in (0, 1].
        ((z >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A constant-velocity target, NED.
const START_M: [f64; 3] = [3000.0, -500.0, -300.0];
const VELOCITY_MPS: [f64; 3] = [-40.0, 10.0, 2.0];

fn truth_at(time_s: f64) -> [f64; 3] {
    [0, 1, 2].map(|i| START_M[i] + VELOCITY_MPS[i] * time_s)
}

/// 20 s of 15 Hz position rows, σ = 5 m, seeded.
fn position_log(seed: u64) -> String {
    let mut noise = Noise(seed);
    let mut csv = String::from("time_s,kind,n_m,e_m,d_m\n");
    for k in 0..300 {
        let time_s = f64::from(k) / 15.0;
        let p = truth_at(time_s).map(|x| x + 5.0 * noise.normal());
        writeln!(csv, "{time_s},position,{},{},{}", p[0], p[1], p[2]).unwrap();
    }
    csv
}

/// The final confirmed track of `path`, tracked with `options`.
fn final_track(path: &Path, options: &[&str]) -> (Row, Vec<Row>) {
    let mut args = vec!["track"];
    args.extend_from_slice(options);
    args.push(path.to_str().unwrap());
    let out = wellclear(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
    let rows = parse_output(&out.stdout);
    let last = last_block(&rows);
    let confirmed: Vec<&Row> = last.iter().filter(|r| r.confirmed).collect();
    assert_eq!(confirmed.len(), 1, "{last:?}");
    (*confirmed[0], rows)
}

#[test]
fn position_rows_give_one_confirmed_track_with_the_true_velocity() {
    let dir = scratch("track-position");
    for seed in [1, 2, 3] {
        let path = dir.join(format!("{seed}.csv"));
        std::fs::write(&path, position_log(seed)).unwrap();
        let (track, rows) = final_track(&path, &[]);
        // One block per scan time, in order.
        let mut times: Vec<f64> = rows.iter().map(|r| r.time_s).collect();
        times.dedup();
        assert_eq!(times.len(), 300, "seed {seed}");
        assert!(times.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(track.time_s, 299.0 / 15.0);
        // The default 4 m²/s³ lets the velocity wander: σ ≈ 2.1 m/s per
        // axis at 15 Hz and 5 m. The error is within 4 σ (the 3-D error
        // exceeds that with probability 0.1 %).
        assert!(
            track.velocity_sigma_mps > 1.0 && track.velocity_sigma_mps < 3.0,
            "{track:?}"
        );
        let error_mps = distance(track.velocity_ned_mps, VELOCITY_MPS);
        assert!(
            error_mps < 4.0 * track.velocity_sigma_mps,
            "seed {seed}: velocity error {error_mps} m/s: {track:?}"
        );
        assert!(
            track.position_sigma_m > 0.0 && track.position_sigma_m < 5.0,
            "{track:?}"
        );
        let error_m = distance(track.position_ned_m, truth_at(track.time_s));
        assert!(
            error_m < 4.0 * track.position_sigma_m,
            "seed {seed}: position error {error_m} m"
        );
        // The same track from its confirmation (the third scan) on.
        let first_confirmed = rows.iter().find(|r| r.confirmed).unwrap();
        assert_eq!(first_confirmed.track_id, track.track_id);
        assert_eq!(first_confirmed.time_s, 2.0 / 15.0, "{first_confirmed:?}");
        // A target known not to manoeuvre: a small acceleration density
        // gives σ ≈ 0.5 m/s, and the error follows.
        let (steady, _) = final_track(&path, &["--acceleration-psd-m2ps3", "0.1"]);
        assert!(steady.velocity_sigma_mps < 0.7, "{steady:?}");
        let error_mps = distance(steady.velocity_ned_mps, VELOCITY_MPS);
        assert!(
            error_mps < 2.0,
            "seed {seed}: velocity error {error_mps} m/s: {steady:?}"
        );
    }
}

#[test]
fn stdin_out_file_and_confirmed_only() {
    let log = position_log(7);
    let from_stdin = common::with_stdin(&["track", "-"], log.as_bytes());
    assert!(from_stdin.status.success(), "{}", text(&from_stdin.stderr));
    let dir = scratch("track-stdin");
    let input = dir.join("in.csv");
    std::fs::write(&input, &log).unwrap();
    let from_file = wellclear(&["track", input.to_str().unwrap()]);
    assert_eq!(from_stdin.stdout, from_file.stdout, "stdin and file differ");
    let output = dir.join("tracks.csv");
    let to_file = wellclear(&[
        "track",
        input.to_str().unwrap(),
        "--out",
        output.to_str().unwrap(),
    ]);
    assert!(to_file.status.success(), "{}", text(&to_file.stderr));
    assert!(to_file.stdout.is_empty());
    assert_eq!(std::fs::read(&output).unwrap(), from_file.stdout);
    assert_eq!(
        std::fs::read_dir(&*dir).unwrap().count(),
        2,
        "a temporary left"
    );
    let confirmed = common::with_stdin(&["track", "--confirmed-only", "-"], log.as_bytes());
    let rows = parse_output(&confirmed.stdout);
    assert!(!rows.is_empty() && rows.iter().all(|r| r.confirmed));
    assert!(rows.len() < parse_output(&from_file.stdout).len());
}

/// An intruder reporting ADS-B at 1 Hz and seen by the ownship's camera at
/// 15 Hz: one confirmed track, the ADS-B and camera rows of the same target
/// associated together.
#[test]
fn adsb_and_camera_rows_of_one_target_make_one_track() {
    let mut noise = Noise(11);
    let own = |time_s: f64| [30.0 * time_s, 0.0, -150.0];
    let mut csv = String::from(
        "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,nacp,nacv,icao,own_n_m,own_e_m,own_d_m,azimuth_rad,elevation_rad\n",
    );
    for k in 0..300 {
        let time_s = f64::from(k) / 15.0;
        if k % 15 == 0 {
            let sigma_m = 30.0 / 2.4477;
            let p = truth_at(time_s);
            let v = VELOCITY_MPS;
            writeln!(
                csv,
                "{time_s},adsb,{},{},{},{},{},{},9,2,A1B2C3,,,,,",
                p[0] + sigma_m * noise.normal(),
                p[1] + sigma_m * noise.normal(),
                p[2],
                v[0] + 1.2 * noise.normal(),
                v[1] + 1.2 * noise.normal(),
                v[2],
            )
            .unwrap();
        }
        let o = own(time_s);
        let (azimuth, elevation, _) = camera_angles(&mut noise, o, truth_at(time_s));
        writeln!(
            csv,
            "{time_s},camera,,,,,,,,,,{},{},{},{azimuth},{elevation}",
            o[0], o[1], o[2]
        )
        .unwrap();
    }
    let out = common::with_stdin(&["track", "-"], csv.as_bytes());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = parse_output(&out.stdout);
    let last = last_block(&rows);
    assert_eq!(last.len(), 1, "one track at the end: {last:?}");
    let track = last[0];
    assert!(track.confirmed, "{track:?}");
    // The track names the address of the reports it holds.
    assert_eq!(track.icao, Some(0xA1B2C3), "{track:?}");
    let ids: std::collections::BTreeSet<u64> = rows.iter().map(|r| r.track_id).collect();
    assert_eq!(ids.len(), 1, "tracks {ids:?}");
    let error_m = distance(track.position_ned_m, truth_at(track.time_s));
    assert!(
        error_m < 4.0 * track.position_sigma_m,
        "position error {error_m} m: {track:?}"
    );
    let error_mps = distance(track.velocity_ned_mps, VELOCITY_MPS);
    assert!(
        error_mps < 4.0 * track.velocity_sigma_mps,
        "velocity error {error_mps} m/s: {track:?}"
    );
}

/// A camera at `own` seeing `target`: azimuth and elevation with 0.5 mrad
/// of noise, and the true range.
fn camera_angles(noise: &mut Noise, own: [f64; 3], target: [f64; 3]) -> (f64, f64, f64) {
    let r = [0, 1, 2].map(|i| target[i] - own[i]);
    let azimuth = r[1].atan2(r[0]) + 0.5e-3 * noise.normal();
    let elevation = (-r[2]).atan2(r[0].hypot(r[1])) + 0.5e-3 * noise.normal();
    (azimuth, elevation, distance(target, own))
}

/// 20 s of a camera's bearings and size-based ranges that all read 20 %
/// long (one wrong wingspan guess), 20 m of noise per frame, with
/// `range_scale_sigma` given as `scale` (empty: the camera's default).
fn biased_camera_log(scale: &str) -> String {
    let mut noise = Noise(5);
    let own = |time_s: f64| [30.0 * time_s, 0.0, -150.0];
    let mut csv = String::from(
        "time_s,kind,own_n_m,own_e_m,own_d_m,azimuth_rad,elevation_rad,range_m,sigma_range_m,range_scale_sigma\n",
    );
    for k in 0..300 {
        let time_s = f64::from(k) / 15.0;
        let o = own(time_s);
        let (azimuth, elevation, range_m) = camera_angles(&mut noise, o, truth_at(time_s));
        let measured_m = 1.2 * range_m + 20.0 * noise.normal();
        writeln!(
            csv,
            "{time_s},camera,{},{},{},{azimuth},{elevation},{measured_m},20,{scale}",
            o[0], o[1], o[2]
        )
        .unwrap();
    }
    csv
}

/// Regression test of the overconfident camera tracks: ranges that share
/// a bias leave the track's σ as wide as the bias (the error, 20 % of the
/// range, within 3 σ of the track), unless the log says they have none,
/// when the track believes their average (error beyond 10 σ).
#[test]
fn a_shared_range_bias_stays_in_the_track_sigma() {
    let dir = scratch("track-bias");
    for (scale, consistent) in [("", true), ("0", false)] {
        let input = dir.join("camera.csv");
        std::fs::write(&input, biased_camera_log(scale)).unwrap();
        let (track, _) = final_track(&input, &[]);
        let error_m = distance(track.position_ned_m, truth_at(track.time_s));
        assert!(error_m > 300.0, "the ranges read long: {error_m} m");
        let ratio = error_m / track.position_sigma_m;
        if consistent {
            assert!(ratio < 3.0, "error {error_m} m, {ratio} σ: {track:?}");
        } else {
            assert!(ratio > 10.0, "error {error_m} m, {ratio} σ: {track:?}");
        }
    }
}

#[test]
fn a_bad_row_exits_2_with_one_line_and_writes_nothing() {
    let dir = scratch("track-bad");
    let header = "time_s,kind,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,icao";
    for (body, expected) in [
        (
            "1,position,1,2,x,,,,",
            "line 4: d_m: \"x\" is not a finite number",
        ),
        (
            "1,position,1,2,,,,,",
            "line 4: d_m: empty; a position row needs it",
        ),
        (
            "1,position,1,2,3,4,,,",
            "line 4: vn_mps: \"4\": must be empty in a position row",
        ),
        (
            "1,adsb,1,2,3,0,0,0,XYZ",
            "line 4: icao: \"XYZ\" is not a 24-bit address",
        ),
        (
            "1,sonar,1,2,3,,,,",
            "line 4: kind: \"sonar\": expected position, adsb, camera or radar",
        ),
        ("1,position,1,2,3,,,", "line 4: 8 fields, expected 9"),
    ] {
        let input = dir.join("bad.csv");
        std::fs::write(
            &input,
            format!("{header}\n0,position,1,2,3,,,,\n\n{body}\n"),
        )
        .unwrap();
        let output = dir.join("tracks.csv");
        let out = wellclear(&[
            "track",
            input.to_str().unwrap(),
            "--out",
            output.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{body}");
        let err = text(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.contains(&format!("bad.csv: {expected}")),
            "{err} lacks {expected}"
        );
        assert!(!output.exists(), "{body}: output written");
        assert_eq!(
            std::fs::read_dir(&*dir).unwrap().count(),
            1,
            "a temporary left"
        );
        // Stdin: named `stdin`, nothing on stdout.
        let out = common::with_stdin(&["track", "-"], &std::fs::read(&input).unwrap());
        assert_eq!(out.status.code(), Some(2));
        assert!(out.stdout.is_empty(), "partial output");
        assert!(
            text(&out.stderr).contains(&format!("stdin: {expected}")),
            "{}",
            text(&out.stderr)
        );
    }
    // An unknown column, a missing file.
    let out = common::with_stdin(&["track", "-"], b"time_s,kind,speed_mps\n");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("stdin: line 1: unknown column \"speed_mps\""),
        "{}",
        text(&out.stderr)
    );
    let out = wellclear(&["track", dir.join("none.csv").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

#[test]
fn tracker_options_are_checked() {
    let log = "time_s,kind,n_m,e_m,d_m\n0,position,1,2,3\n";
    for (args, expected) in [
        (
            &["--confirm", "6/5"][..],
            "--confirm: 6 of 5: need 1 <= hits <= window <= 64",
        ),
        (
            &["--gate-probability", "1"],
            "--gate-probability: 1: must be in (0, 1)",
        ),
        (
            &["--acceleration-psd-m2ps3", "-1"],
            "--acceleration-psd-m2ps3: -1: must be in [0, 10000]",
        ),
        (
            &["--delete-after-s", "0"],
            "--delete-after-s: 0: must be in (0, 10000]",
        ),
    ] {
        let mut all = vec!["track"];
        all.extend_from_slice(args);
        all.push("-");
        let out = common::with_stdin(&all, log.as_bytes());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = text(&out.stderr);
        assert!(err.contains(expected), "{err} lacks {expected}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty());
    }
    // A usage error of clap's own: exit 2 too.
    let out = common::with_stdin(&["track", "--confirm", "3", "-"], log.as_bytes());
    assert_eq!(out.status.code(), Some(2));
    // Accepted values change nothing else.
    let out = common::with_stdin(
        &[
            "track",
            "--confirm",
            "1/1",
            "--gate-probability",
            "0.99",
            "-",
        ],
        log.as_bytes(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = parse_output(&out.stdout);
    assert_eq!(rows.len(), 1);
    assert!(rows[0].confirmed, "1/1 confirms on the first hit");
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = scratch("track-pipe");
    let path = dir.join("in.csv");
    std::fs::write(&path, position_log(5)).unwrap();
    let out = with_closed_stdout(&["track", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

/// The example of docs/track.md: one ADS-B intruder (`A1B2C3`, 2 km ahead,
/// 35 m/s towards the ownship) also seen by the camera and the radar.
#[test]
fn the_documented_example_tracks_its_intruder() {
    let docs_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs");
    let example = docs_dir.join("examples/measurements.csv");
    // docs/track.md quotes the file's first rows.
    let docs = std::fs::read_to_string(docs_dir.join("track.md")).unwrap();
    let csv = std::fs::read_to_string(&example).unwrap();
    let head: Vec<&str> = csv.lines().take(4).collect();
    assert!(
        docs.contains(&head.join("\n")),
        "docs/track.md quotes other rows"
    );
    assert_eq!(csv.lines().count(), 21, "20 rows and the header");
    let out = wellclear(&["track", example.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = parse_output(&out.stdout);
    let last = last_block(&rows);
    assert_eq!(last.len(), 1, "{last:?}");
    let track = last[0];
    assert!(track.confirmed, "{track:?}");
    assert_eq!(track.time_s, 4.75);
    // The truth: (2000, 400, −200) + t (−35, −5, 0).
    let truth = [2000.0 - 35.0 * 4.75, 400.0 - 5.0 * 4.75, -200.0];
    let error_m = distance(track.position_ned_m, truth);
    assert!(error_m < 20.0, "position error {error_m} m: {track:?}");
    let error_mps = distance(track.velocity_ned_mps, [-35.0, -5.0, 0.0]);
    assert!(error_mps < 3.0, "velocity error {error_mps} m/s: {track:?}");
}
