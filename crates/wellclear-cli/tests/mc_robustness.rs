//! `wellclear mc` and `mc merge` against bad, extreme and hostile input,
//! through the real binary: one regression test per finding (issue 7, §1).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, with_closed_stdout};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn arg(path: &Path) -> String {
    path.to_str().unwrap().to_owned()
}

/// The binary with progress lines off (unless a test asks for them).
fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_wellclear"));
    command
        .args(args)
        .env("WELLCLEAR_PROGRESS_SECONDS", "1000000")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

/// Runs `command` to its end, or kills it after `limit` and fails: a check
/// that must refuse an input quickly cannot hang the suite when it does not.
fn finish(mut command: Command, limit: Duration) -> Output {
    let mut child = command.spawn().unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > limit {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("{command:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn wellclear(args: &[&str]) -> Output {
    finish(command(args), Duration::from_secs(120))
}

/// A small geometric run: 8 encounters, the sphere only.
fn mc(args: &[&str]) -> Output {
    let mut all = vec![
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "8",
        "--shape",
        "sphere",
    ];
    all.extend_from_slice(args);
    wellclear(&all)
}

/// Exit code 2, one line on stderr containing every `expected`, nothing on
/// stdout, and any OS error said at most once.
fn assert_refused(out: &Output, expected: &[&str], what: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: {err}");
    for e in expected {
        assert!(err.contains(e), "{what}: expected {e:?} in {err}");
    }
    assert!(err.matches("os error").count() <= 1, "{what}: {err}");
    assert!(out.stdout.is_empty(), "{what}: {}", text(&out.stdout));
}

/// A usage error of the command line: exit code 2, naming `expected`.
fn assert_usage_error(out: &Output, expected: &[&str], what: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    for e in expected {
        assert!(err.contains(e), "{what}: expected {e:?} in {err}");
    }
    assert!(out.stdout.is_empty(), "{what}: {}", text(&out.stdout));
}

fn assert_ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {:?} {}",
        out.status,
        text(&out.stderr)
    );
}

/// Runs shards `ks` of `n` of the small run into `base/shard-K`.
fn shards(base: &Path, ks: &[u64], n: u64) -> Vec<PathBuf> {
    ks.iter()
        .map(|k| {
            let dir = base.join(format!("shard-{k}-of-{n}"));
            let out = mc(&["--shard", &format!("{k}/{n}"), "--out", &arg(&dir)]);
            assert_ok(&out, &format!("shard {k}/{n}"));
            dir
        })
        .collect()
}

fn merge(dirs: &[PathBuf], out: &Path) -> Output {
    let mut args = vec!["mc".to_owned(), "merge".to_owned()];
    args.extend(dirs.iter().map(|d| arg(d)));
    args.extend(["--out".to_owned(), arg(out)]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    wellclear(&refs)
}

/// Finding 1: `mc … | head` and `mc merge … | head` end quietly.
#[test]
fn a_closed_stdout_ends_quietly() {
    let base = scratch("closed-pipe");
    let dirs = shards(&base, &[1, 2], 2);
    let set = base.join("set.jsonl");
    assert_ok(&mc(&["--save-encounters", &arg(&set)]), "set");
    let generated = [
        "mc",
        "--shape",
        "sphere",
        "--model",
        "geometric",
        "--encounters",
        "8",
    ];
    let (whole, inspected) = (base.join("whole"), base.join("i"));
    let mut all: Vec<Vec<&str>> = vec![
        vec![],
        vec!["--json"],
        vec!["--out", whole.to_str().unwrap()],
        vec!["--inspect", "1", "--out", inspected.to_str().unwrap()],
    ]
    .into_iter()
    .map(|extra| [&generated[..], &extra].concat())
    .collect();
    // --replay takes the model and the count from the set.
    all.push(vec![
        "mc",
        "--shape",
        "sphere",
        "--replay",
        set.to_str().unwrap(),
    ]);
    let merged = base.join("merged");
    all.push(vec![
        "mc",
        "merge",
        dirs[0].to_str().unwrap(),
        dirs[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    for args in all {
        // The reader goes away before the command writes anything.
        let out = with_closed_stdout(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(out.stderr.is_empty(), "{args:?}: {}", text(&out.stderr));
    }
}

/// Finding 4: the README's shard example runs as written (with a smaller
/// run, and the binary for `cargo run --release --`).
#[test]
fn the_readme_shard_example_runs() {
    let readme = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"));
    let lines: Vec<&str> = readme
        .lines()
        .filter(|l| l.contains("--shard") || l.contains("mc merge"))
        .take_while(|l| l.starts_with("cargo run") || l.starts_with("for "))
        .collect();
    assert!(
        lines.iter().any(|l| l.contains("--shard")) && lines.iter().any(|l| l.contains("mc merge")),
        "{lines:?}"
    );
    let binary = env!("CARGO_BIN_EXE_wellclear");
    let script: Vec<String> = lines
        .iter()
        .map(|l| {
            let code = l.split("   #").next().unwrap();
            code.replace("cargo run --release --", &format!("'{binary}'"))
                .replace(
                    "--encounters 2000",
                    "--encounters 8 --model geometric --shape sphere",
                )
        })
        .collect();
    let dir = scratch("readme-shards");
    let mut sh = Command::new("sh");
    sh.arg("-ec")
        .arg(script.join("\n"))
        .current_dir(&dir)
        .env("WELLCLEAR_PROGRESS_SECONDS", "1000000")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let out = finish(sh, Duration::from_secs(120));
    assert_ok(&out, &script.join("\n"));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&dir.join("mc/all/summary.json"))).unwrap();
    assert_eq!(summary["encounters"], 8);
}

/// Finding 4: `merge` names the missing, repeated and overlapping shards.
#[test]
fn merge_names_missing_repeated_and_overlapping_shards() {
    let base = scratch("merge-shards");
    let eighths = shards(&base, &[2, 5], 8);
    let out = merge(&eighths[..1], &base.join("m1"));
    assert_refused(&out, &["shards 1, 3–8 of 8 are missing"], "one of eight");
    let out = merge(&eighths, &base.join("m2"));
    assert_refused(
        &out,
        &["shards 1, 3–4, 6–8 of 8 are missing"],
        "two of eight",
    );
    let copy = base.join("copy");
    std::fs::create_dir_all(&copy).unwrap();
    for file in ["summary.json", "encounters.csv"] {
        std::fs::copy(eighths[0].join(file), copy.join(file)).unwrap();
    }
    let out = merge(&[eighths[0].clone(), copy.clone()], &base.join("m3"));
    assert_refused(&out, &["shard 2 of 8", "twice", "copy"], "repeated");
    // Halves and quarters that overlap: 1/2 holds 0–3, 2/4 holds 2–3.
    let mut mixed = shards(&base, &[1], 2);
    mixed.extend(shards(&base, &[2], 4));
    let out = merge(&mixed, &base.join("m4"));
    assert_refused(
        &out,
        &["encounters 2–3", "shard-1-of-2", "shard-2-of-4"],
        "overlap",
    );
    for m in ["m1", "m2", "m3", "m4"] {
        assert!(!base.join(m).exists(), "{m} was created");
    }
}

/// Finding 6: a bad encounter in the middle of a replayed set is refused
/// before anything is written, in one line naming the file and the line.
#[test]
fn a_bad_replay_line_writes_nothing() {
    let base = scratch("replay-bad");
    let set = base.join("set.jsonl");
    assert_ok(&mc(&["--save-encounters", &arg(&set)]), "set");
    let lines: Vec<String> = read(&set).lines().map(str::to_owned).collect();
    assert_eq!(lines.len(), 8);
    let mut fast: serde_json::Value = serde_json::from_str(&lines[5]).unwrap();
    fast["intruder"]["velocity_ned_mps"][0] = serde_json::json!(1e300);
    let mut cases = Vec::new();
    for (name, line, expected) in [
        ("fast.jsonl", fast.to_string(), "encounter 5"),
        ("syntax.jsonl", "{\"index\": 5,".to_owned(), "line 6"),
    ] {
        let mut edited = lines.clone();
        edited[5] = line;
        let path = base.join(name);
        std::fs::write(&path, edited.join("\n") + "\n").unwrap();
        cases.push((path, expected));
    }
    for (path, expected) in cases {
        let out_dir = base.join("out");
        let saved = base.join("again.jsonl");
        let out = wellclear(&[
            "mc",
            "--replay",
            &arg(&path),
            "--out",
            &arg(&out_dir),
            "--save-encounters",
            &arg(&saved),
        ]);
        let name = path.file_name().unwrap().to_str().unwrap();
        assert_refused(&out, &[name, "line 6", expected], name);
        // Said once (it was three times, through every layer).
        let err = text(&out.stderr);
        assert!(
            err.matches("components must be within").count() <= 1,
            "{err}"
        );
        assert!(!out_dir.exists(), "{name}: the output folder was created");
        assert!(!saved.exists(), "{name}: the set was written");
        assert_eq!(
            std::fs::read_dir(&base).unwrap().count(),
            3,
            "{name}: something was left behind"
        );
    }
}

/// Finding 7: unusable outputs are user errors, checked before anything is
/// written.
#[test]
fn unusable_outputs_are_exit_2() {
    let base = scratch("user-errors");
    let file = base.join("afile");
    std::fs::write(&file, "x").unwrap();
    let folder = base.join("folder");
    std::fs::create_dir_all(&folder).unwrap();
    let out = mc(&["--out", &arg(&file)]);
    assert_refused(&out, &["afile", "not a folder"], "--out a file");
    let out = mc(&["--out", &arg(&file.join("sub"))]);
    assert_refused(
        &out,
        &["afile/sub", "is a file, not a folder"],
        "--out below a file",
    );
    let out = mc(&["--save-encounters", &arg(&folder)]);
    assert_refused(
        &out,
        &["--save-encounters", "is a folder"],
        "--save-encounters a folder",
    );
    let out = mc(&[
        "--save-encounters",
        &arg(&folder),
        "--out",
        &arg(&base.join("unused")),
    ]);
    assert_refused(
        &out,
        &["--save-encounters"],
        "checked before anything is written",
    );
    assert!(!base.join("unused").exists());
    let dirs = shards(&base, &[1], 1);
    let out = merge(&dirs, &file);
    assert_refused(&out, &["afile", "not a folder"], "merge --out a file");
}

/// Finding 7: sensor noise that overflows the guidance ("numeric overflow"
/// three times, exit 1) is refused by the simulator's bounds, reached
/// through the Monte Carlo validation and named by the configuration's key.
#[test]
fn huge_sensor_noise_is_refused_naming_the_mc_key() {
    let base = scratch("noise");
    for key in ["position_sigma_m", "velocity_sigma_mps"] {
        let config = base.join(format!("{key}.toml"));
        std::fs::write(&config, format!("[sensor]\n{key} = 1e300\n")).unwrap();
        let out = mc(&["--config", &arg(&config)]);
        assert_refused(&out, &[&format!("sensor.{key}"), "1e300"], key);
    }
}

/// Finding 3, in the Monte Carlo configuration: arrays of the wrong length
/// were cut to size without a word (`safe_distance_m = [1, 2, 3, 4]` ran
/// as `[1, 2, 3]`); every fixed-length array now says how many it expects.
#[test]
fn configuration_arrays_of_the_wrong_length_are_refused() {
    let base = scratch("array-length");
    let cases = [
        (
            "safe_distance_m = [50, 50, 50, -1]\n",
            "safe_distance_m",
            "invalid length 4, expected 3 elements",
        ),
        (
            "safe_distance_m = [50, 50]\n",
            "safe_distance_m",
            "invalid length 2, expected 3 elements",
        ),
        (
            "[geometry]\nhmd_m = [0, 1, 2]\n",
            "hmd_m",
            "invalid length 3, expected 2 elements",
        ),
        (
            "[geometric]\nspeed_mps = [10]\n",
            "speed_mps",
            "invalid length 1, expected 2 elements",
        ),
        (
            "[track_bounds]\naltitude_m = [0, 10, 20]\n",
            "altitude_m",
            "invalid length 3, expected 2 elements",
        ),
    ];
    for (i, (toml, key, reason)) in cases.iter().enumerate() {
        let config = base.join(format!("case-{i}.toml"));
        std::fs::write(&config, toml).unwrap();
        let out = mc(&["--config", &arg(&config)]);
        assert_refused(&out, &[&arg(&config), key, reason], toml);
    }
}

/// Finding 8: a merge rejects non-finite and out-of-domain numbers, naming
/// the file, the line and the column.
#[test]
fn merge_rejects_numbers_outside_their_domain() {
    let base = scratch("merge-numbers");
    let dirs = shards(&base, &[1, 2], 2);
    let csv = read(&dirs[0].join("encounters.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (name, value) in [
        ("sphere_cost", "NaN"),
        ("sphere_cost", "inf"),
        ("sphere_cost", "-1"),
        ("sphere_cost", "1e400"),
        ("unmitigated_min_horizontal_m", "-5"),
        ("sphere_min_normalized_separation", "-0.5"),
        ("intruder_speed_mps", "-inf"),
        ("cpa_time_s", "NaN"),
        ("hmd_m", "inf"),
        ("sphere_first_maneuver_s", "-3"),
    ] {
        let edited: Vec<String> = csv
            .lines()
            .enumerate()
            .map(|(n, line)| {
                if n != 2 {
                    return line.to_owned();
                }
                let mut fields: Vec<&str> = line.split(',').collect();
                fields[column(name)] = value;
                fields.join(",")
            })
            .collect();
        std::fs::write(dirs[0].join("encounters.csv"), edited.join("\n") + "\n").unwrap();
        let merged = base.join("merged");
        let out = merge(&dirs, &merged);
        assert_refused(
            &out,
            &["encounters.csv", "line 3", name],
            &format!("{name} = {value}"),
        );
        assert!(!merged.exists());
    }
}

/// Finding 10: limits on the size of a run, and progress off a terminal.
#[test]
fn runs_have_upper_bounds_and_show_progress_off_a_terminal() {
    let base = scratch("limits");
    let quick = Duration::from_secs(20);
    for (args, expected) in [
        (vec!["--encounters", "1000000000000"], "encounters"),
        (vec!["--encounters", "18446744073709551615"], "encounters"),
    ] {
        let mut all = vec!["mc", "--model", "geometric"];
        all.extend(args);
        let out = finish(command(&all), quick);
        assert_refused(&out, &[expected, "at most"], &format!("{all:?}"));
    }
    for (setting, key) in [
        ("bootstrap_resamples = 1000000000", "bootstrap_resamples"),
        ("rate_hz = 0.001\n[sensor]\nrate_hz = 0.001", "rate_hz"),
        ("rate_hz = 1e9", "rate_hz"),
        ("[mission]\nspeed_mps = 1e5", "mission.speed_mps"),
        (
            "[geometric]\nspeed_mps = [10.0, 1e6]",
            "geometric.speed_mps",
        ),
        ("[geometry]\nhmd_m = [0.0, 1e9]", "geometry.hmd_m"),
    ] {
        let config = base.join("limits.toml");
        std::fs::write(&config, format!("encounters = 2\n{setting}\n")).unwrap();
        let out = finish(
            command(&["mc", "--model", "geometric", "--config", &arg(&config)]),
            quick,
        );
        assert_refused(&out, &[key], setting);
    }
    // Off a terminal, a progress line per interval (0 s: one per encounter).
    let set = base.join("set.jsonl");
    let dirs = [base.join("a"), base.join("b")];
    for args in [
        vec![
            "--save-encounters".to_owned(),
            arg(&set),
            "--out".into(),
            arg(&dirs[0]),
        ],
        vec![
            "--shard".to_owned(),
            "2/2".into(),
            "--out".into(),
            arg(&dirs[1]),
        ],
    ] {
        let mut all = vec![
            "mc",
            "--model",
            "geometric",
            "--encounters",
            "8",
            "--shape",
            "sphere",
        ];
        all.extend(args.iter().map(String::as_str));
        let mut cmd = command(&all);
        cmd.env("WELLCLEAR_PROGRESS_SECONDS", "0");
        let out = finish(cmd, Duration::from_secs(120));
        assert_ok(&out, "progress");
        assert!(
            text(&out.stderr).contains("progress: 8/8 encounters")
                || text(&out.stderr).contains("progress: 4/4 encounters"),
            "{}",
            text(&out.stderr)
        );
    }
}

/// Finding 13b: every run of an inspected encounter says which run it is,
/// in its `summary.json` and in its plots' titles (they all read
/// "encounter-N (spn)", and the unmitigated run claimed guidance spn and
/// shape ellipsoid). The labels come from the run outputs (`wellclear-io`).
#[test]
fn inspected_runs_are_labelled() {
    let dir = scratch("inspect-labels");
    let out = wellclear(&[
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "4",
        "--inspect",
        "1",
        "--out",
        &arg(&dir),
    ]);
    assert_ok(&out, "inspect");
    for run in ["unmitigated", "ellipsoid", "sphere"] {
        let run_dir = dir.join("encounter-1").join(run);
        let summary: serde_json::Value =
            serde_json::from_str(&read(&run_dir.join("summary.json"))).unwrap();
        let title = read(&run_dir.join("top_view.svg"));
        let title = title
            .split('>')
            .map(str::trim_start)
            .find(|t| t.starts_with("encounter-1"))
            .unwrap_or_else(|| panic!("{run}: no title"));
        if run == "unmitigated" {
            assert!(summary["guidance"].is_null(), "{run}: {summary}");
            assert!(summary["shape"].is_null(), "{run}: {summary}");
        } else {
            assert_eq!(summary["shape"], run, "{summary}");
            assert_eq!(summary["guidance"], "spn", "{summary}");
        }
        assert!(title.contains(run), "{run}: {title}");
    }
}

/// Finding 14: every seed is at most 2⁶³ − 1, so a Monte Carlo seed can be
/// given to `run`; a larger master seed is refused.
#[test]
fn seeds_fit_a_toml_integer() {
    let base = scratch("seeds");
    let set = base.join("set.jsonl");
    let out_dir = base.join("out");
    assert_ok(
        &mc(&["--save-encounters", &arg(&set), "--out", &arg(&out_dir)]),
        "run",
    );
    for line in read(&set).lines() {
        let e: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(e["sensor_seed"].is_i64(), "{}", e["sensor_seed"]);
    }
    let worst: serde_json::Value =
        serde_json::from_str(&read(&out_dir.join("worst_encounter/summary.json"))).unwrap();
    let seed = worst["seed"].as_u64().unwrap();
    assert!(worst["seed"].is_i64(), "{seed}");
    let out = wellclear(&[
        "run",
        "S",
        "--set",
        &format!("sensor.seed={seed}"),
        "--json",
    ]);
    assert_ok(&out, "run with the worst encounter's seed");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["seed"].as_u64(), Some(seed));
    for seed in ["18446744073709551615", "9223372036854775808"] {
        let out = mc(&["--seed", seed]);
        assert_refused(&out, &["seed", "9223372036854775807"], seed);
    }
}

/// Finding 15: an out-of-range index gives the valid range; negative values
/// reach the validation instead of being read as options.
#[test]
fn messages_give_the_valid_range_and_negative_values_parse() {
    let dir = scratch("messages");
    let out = mc(&["--inspect", "8", "--out", &arg(&dir)]);
    assert_refused(&out, &["--inspect 8", "valid: 0–7"], "inspect");
    let out = mc(&["--safe-distance-m", "-5,600,70"]);
    assert_refused(&out, &["safe_distance_m"], "negative safe distance");
    let out = mc(&["--seed", "-3"]);
    assert_usage_error(&out, &["invalid value '-3' for '--seed"], "negative seed");
}

/// Finding 16: defaults in `--help`, options that would be ignored are
/// refused, repeated inspections fly once, a merge cannot overwrite an
/// input, and sets replay from stdin and with a byte-order mark.
#[test]
fn options_are_honoured_or_refused() {
    let base = scratch("options");
    let help = text(&wellclear(&["mc", "--help"]).stdout);
    for default in [
        "[default: 1000]",
        "[default: fwse]",
        "[default: 1]",
        "[default: spn]",
        "[default: ellipsoid,sphere]",
        "[default: 609.6,609.6,76.2]",
    ] {
        assert!(help.contains(default), "{default}: {help}");
    }
    let set = base.join("set.jsonl");
    assert_ok(&mc(&["--save-encounters", &arg(&set)]), "set");
    for extra in [["--encounters", "3"], ["--model", "fwse"]] {
        let mut args = vec!["mc", "--replay", set.to_str().unwrap()];
        args.extend(extra);
        assert_usage_error(&wellclear(&args), &[extra[0], "--replay"], extra[0]);
    }
    let config = base.join("count.toml");
    std::fs::write(&config, "encounters = 3\n").unwrap();
    let out = wellclear(&["mc", "--replay", &arg(&set), "--config", &arg(&config)]);
    assert_refused(
        &out,
        &["encounters", "count.toml"],
        "count in the config file",
    );
    let inspect = base.join("inspect");
    for extra in [
        &["--shard", "1/2"][..],
        &["--json"],
        &["--save-encounters", "s.jsonl"],
    ] {
        let mut args = vec!["mc", "--inspect", "1", "--out", inspect.to_str().unwrap()];
        args.extend(extra);
        assert_usage_error(&wellclear(&args), &[extra[0], "--inspect"], extra[0]);
    }
    let out = mc(&["--inspect", "2", "--inspect", "2", "--out", &arg(&inspect)]);
    assert_ok(&out, "inspect twice");
    assert_eq!(
        text(&out.stdout).lines().count(),
        2,
        "{}",
        text(&out.stdout)
    );
    // A merge into one of its inputs.
    let dirs = shards(&base, &[1, 2], 2);
    let before = read(&dirs[0].join("encounters.csv"));
    let same = dirs[0].join(".");
    let out = merge(&dirs, &same);
    assert_refused(
        &out,
        &["--out", "shard-1-of-2", "input"],
        "merge into an input",
    );
    assert_eq!(read(&dirs[0].join("encounters.csv")), before);
    // Replay from stdin, and a set with a byte-order mark.
    let direct = wellclear(&["mc", "--replay", &arg(&set), "--json"]);
    assert_ok(&direct, "replay");
    let mut cmd = command(&["mc", "--replay", "-", "--json"]);
    cmd.stdin(std::fs::File::open(&set).unwrap());
    let piped = finish(cmd, Duration::from_secs(120));
    assert_ok(&piped, "replay from stdin");
    assert_eq!(piped.stdout, direct.stdout);
    let bom = base.join("bom.jsonl");
    std::fs::write(&bom, format!("\u{feff}{}", read(&set))).unwrap();
    let out = wellclear(&["mc", "--replay", &arg(&bom), "--json"]);
    assert_ok(&out, "byte-order mark");
    assert_eq!(out.stdout, direct.stdout);
}

/// Regression (review of issue 7, finding 5 in the Monte Carlo): the worst
/// encounter's and `--inspect`'s trajectories had no size limit; a valid
/// configuration (1000 Hz, a 10⁴ s mission) would write 3.6 GB per run.
/// They are refused before anything runs, naming the thinning that fits.
#[test]
fn monte_carlo_trajectories_above_the_limit_are_refused() {
    let base = scratch("mc-trajectory");
    let config = base.join("long.toml");
    std::fs::write(
        &config,
        "rate_hz = 1000.0\n[mission]\nmission_time_s = 10000.0\n",
    )
    .unwrap();
    let out_dir = base.join("out");
    for extra in [&[][..], &["--inspect", "0"][..]] {
        let mut args = vec![
            "mc",
            "--model",
            "geometric",
            "--encounters",
            "1",
            "--config",
            config.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = finish(command(&args), Duration::from_secs(60));
        assert_refused(
            &out,
            &[
                "encounter 0",
                "trajectory.csv would be about",
                "--trajectory-every",
            ],
            &format!("{extra:?}"),
        );
        assert!(!out_dir.exists(), "{extra:?}: wrote {}", out_dir.display());
    }
}

/// Regression (review of issue 7): `mc merge` trusted the shard a
/// `summary.json` records (shard 1 of 2⁶⁴ − 1 ran out of memory listing the
/// missing ones, shard 0 underflowed); a folder a killed shard left without
/// its summary gave "cannot read"; `--replay` was accepted for shards that
/// generated their encounters, and with another set of the same size.
#[test]
fn merge_checks_shard_records_unfinished_shards_and_the_replayed_set() {
    let base = scratch("merge-records");
    let dirs = shards(&base, &[1, 2], 2);
    let merged = base.join("merged");
    // An edited shard record.
    let edited = base.join("edited");
    std::fs::create_dir_all(&edited).unwrap();
    for file in ["summary.json", "encounters.csv"] {
        std::fs::copy(dirs[0].join(file), edited.join(file)).unwrap();
    }
    let summary = read(&edited.join("summary.json"));
    for bad in [
        "\"count\": 18446744073709551615",
        "\"count\": 0",
        "\"count\": 9",
    ] {
        let record = summary.replacen("\"count\": 2", bad, 1);
        assert_ne!(record, summary);
        std::fs::write(edited.join("summary.json"), record).unwrap();
        let out = merge(&[edited.clone(), dirs[1].clone()], &merged);
        assert_refused(
            &out,
            &["edited", "is not a shard of a run of 8 encounters"],
            bad,
        );
    }
    // A shard killed before its end: its folder, no summary.
    let unfinished = base.join("shard-2-killed");
    std::fs::create_dir_all(&unfinished).unwrap();
    let out = merge(&[dirs[0].clone(), unfinished.clone()], &merged);
    assert_refused(
        &out,
        &[
            "shard 2 of 2 is missing",
            "shard-2-killed holds no summary.json",
        ],
        "unfinished",
    );
    assert!(!merged.exists());
    // --replay for shards that generated their encounters.
    let set = base.join("set.jsonl");
    assert_ok(&mc(&["--save-encounters", &arg(&set)]), "set");
    let mut args = vec!["mc", "merge"];
    let (a, b) = (arg(&dirs[0]), arg(&dirs[1]));
    args.extend([a.as_str(), b.as_str(), "--out", merged.to_str().unwrap()]);
    args.extend(["--replay", set.to_str().unwrap()]);
    let out = wellclear(&args);
    assert_refused(
        &out,
        &["--replay", "the shards generated their encounters"],
        "replay",
    );
    // Shards that replayed one set, merged with another of the same size.
    let other = base.join("other.jsonl");
    assert_ok(
        &mc(&["--seed", "2", "--save-encounters", &arg(&other)]),
        "other set",
    );
    let replayed: Vec<PathBuf> = [1, 2]
        .iter()
        .map(|k| {
            let dir = base.join(format!("replayed-{k}"));
            let out = wellclear(&[
                "mc",
                "--replay",
                &arg(&set),
                "--shape",
                "sphere",
                "--shard",
                &format!("{k}/2"),
                "--out",
                &arg(&dir),
            ]);
            assert_ok(&out, "replayed shard");
            dir
        })
        .collect();
    let (a, b) = (arg(&replayed[0]), arg(&replayed[1]));
    let mut args = vec!["mc", "merge", a.as_str(), b.as_str()];
    args.extend(["--out", merged.to_str().unwrap(), "--replay"]);
    let out = wellclear(&[args.clone(), vec![other.to_str().unwrap()]].concat());
    assert_refused(
        &out,
        &["encounter 0", "differs from the --replay set's"],
        "other set",
    );
    assert!(!merged.exists());
    let out = wellclear(&[args, vec![set.to_str().unwrap()]].concat());
    assert_ok(&out, "the right set");
}

/// Regression (review of issue 7): an unknown key inside a replayed
/// encounter's intruder was ignored (the encounter itself refused them).
#[test]
fn unknown_keys_of_a_replayed_intruder_are_refused() {
    let base = scratch("replay-intruder-key");
    let set = base.join("set.jsonl");
    assert_ok(&mc(&["--save-encounters", &arg(&set)]), "set");
    let mut line: serde_json::Value =
        serde_json::from_str(read(&set).lines().next().unwrap()).unwrap();
    line["intruder"]["typo"] = serde_json::json!(1);
    let edited = base.join("typo.jsonl");
    std::fs::write(&edited, format!("{line}\n")).unwrap();
    let out = wellclear(&["mc", "--replay", &arg(&edited)]);
    assert_refused(
        &out,
        &["typo.jsonl", "line 1", "unknown field `typo`"],
        "typo",
    );
}
