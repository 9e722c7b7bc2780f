//! `wellclear probe` and `wellclear mc`, through the real binary.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear};

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const HEADER: &str = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps";

#[test]
fn probe_reports_each_standard() {
    let dir = scratch("probe");
    let input = dir.join("states.csv");
    std::fs::write(
        &input,
        format!("{HEADER}\nhead-on,0,0,0,30,0,0,6000,0,0,-70,0,0\nclear,0,0,0,30,0,0,0,5000,-1000,30,0,0\ninside,0,0,0,30,0,0,100,0,10,30,0,0\n"),
    )
    .unwrap();
    let out = wellclear(&["probe", "--standard", "astm-f3442", input.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout),
        "id,standard,violation_now,conflict,time_in_s,time_out_s\n\
         head-on,astm-f3442,false,true,53.904,66.096\n\
         clear,astm-f3442,false,false,,\n\
         inside,astm-f3442,true,true,0,180\n"
    );
    let out = wellclear(&[
        "probe",
        "--standard",
        "nmac",
        "--lookahead-s",
        "30",
        input.to_str().unwrap(),
    ]);
    assert!(text(&out.stdout).contains("head-on,nmac,false,false,,"));
    let out = wellclear(&["probe", "--standard", "do365", input.to_str().unwrap()]);
    let head_on = text(&out.stdout).lines().nth(1).unwrap().to_owned();
    assert!(
        head_on.starts_with("head-on,do365,false,true,"),
        "{head_on}"
    );
    // From stdin.
    let mut child = Command::new(env!("CARGO_BIN_EXE_wellclear"))
        .args(["probe", "--standard", "nmac", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(read(&input).as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(text(&out.stdout).contains("inside,nmac,true,true,0,180"));
}

#[test]
fn probe_bad_rows_exit_2_with_the_line_and_no_output() {
    let dir = scratch("probe-bad");
    let cases = [
        (
            "missing.csv",
            format!("{HEADER}\na,0,0,0,30,0,0,6000,0,0,-70,0\n"),
            "line 2: 12 fields",
        ),
        (
            "text.csv",
            format!(
                "{HEADER}\na,0,0,0,30,0,0,6000,0,0,-70,0,0\nb,0,0,zero,30,0,0,6000,0,0,-70,0,0\n"
            ),
            "line 3: own_d_m",
        ),
        (
            "nan.csv",
            format!("{HEADER}\na,0,0,0,30,0,0,NaN,0,0,-70,0,0\n"),
            "line 2: int_n_m",
        ),
        ("header.csv", "id,x\n".to_owned(), "line 1: unknown column"),
    ];
    for (name, content, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, content).unwrap();
        let out = wellclear(&["probe", "--standard", "nmac", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(out.stdout.is_empty(), "{name}: partial output");
        let err = text(&out.stderr);
        assert!(
            err.contains(expected) && err.contains(name),
            "{name}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let out = wellclear(&[
        "probe",
        "--standard",
        "nmac",
        dir.join("absent.csv").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = wellclear(&["probe", "--standard", "bogus", "x.csv"]);
    assert_eq!(out.status.code(), Some(2));
}

fn mc(args: &[&str]) -> Output {
    let mut all = vec![
        "mc",
        "--model",
        "geometric",
        "--encounters",
        "24",
        "--shape",
        "ellipsoid",
    ];
    all.extend_from_slice(args);
    wellclear(&all)
}

#[test]
fn mc_json_summary_has_every_field() {
    let out = mc(&["--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["encounters"], 24);
    assert_eq!(v["seed"], 1);
    for standard in ["nmac", "astm-f3442", "do365"] {
        let rate = &v["by_standard"][standard];
        for key in ["unmitigated", "mitigated", "induced"] {
            assert!(rate[key].is_number(), "{standard}.{key}: {v}");
        }
        assert!(rate.get("ratio").is_some() && rate.get("ci95").is_some());
        for sector in ["head-on", "crossing", "same-direction"] {
            let counts = &v["by_approach"][sector]["by_standard"][standard];
            assert!(counts["mitigated"].is_number(), "{sector}.{standard}: {v}");
        }
    }
    assert_eq!(v["by_standard"], v["configurations"][0]["by_standard"]);
    assert!(v["unnecessary_maneuver_rate"].is_number() || v["unnecessary_maneuver_rate"].is_null());
    assert!(v["mean_cost"].is_number());
    assert_eq!(v["config"]["model"], "geometric");
    assert_eq!(v["config"]["shapes"][0], "ellipsoid");
    // Without a terminal there is no progress bar.
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

#[test]
fn mc_results_do_not_depend_on_threads_or_shards() {
    let base = scratch("mc");
    let whole = base.join("whole");
    let out = mc(&["--threads", "1", "--out", whole.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let two = base.join("two");
    assert!(
        mc(&["--threads", "2", "--out", two.to_str().unwrap()])
            .status
            .success()
    );
    assert_eq!(
        read(&whole.join("summary.json")),
        read(&two.join("summary.json"))
    );
    assert_eq!(
        read(&whole.join("encounters.csv")),
        read(&two.join("encounters.csv"))
    );
    let header = read(&whole.join("encounters.csv"));
    let header = header.lines().next().unwrap();
    for column in [
        "unmitigated_violated_nmac",
        "ellipsoid_violated_astm-f3442",
        "ellipsoid_violated_do365",
        "ellipsoid_min_normalized_separation",
    ] {
        assert!(header.split(',').any(|c| c == column), "{column}: {header}");
    }
    let mut shards = Vec::new();
    for k in 1..=3 {
        let dir = base.join(format!("shard-{k}"));
        let shard = format!("{k}/3");
        let out = mc(&["--shard", &shard, "--out", dir.to_str().unwrap()]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        shards.push(dir);
    }
    let merged = base.join("merged");
    let mut args = vec!["mc", "merge"];
    let names: Vec<String> = shards
        .iter()
        .rev()
        .map(|d| d.to_str().unwrap().to_owned())
        .collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let out = wellclear(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        read(&whole.join("summary.json")),
        read(&merged.join("summary.json"))
    );
    assert_eq!(
        read(&whole.join("encounters.csv")),
        read(&merged.join("encounters.csv"))
    );
    for file in [
        "report.md",
        "separation_cdf.svg",
        "separation_cdf.png",
        "risk_ratios.svg",
        "risk_ratios.png",
        "worst_encounter/top_view.png",
    ] {
        assert!(merged.join(file).exists(), "{file}");
        assert!(whole.join(file).exists(), "{file}");
    }
    // A missing shard is refused.
    let out = wellclear(&[
        "mc",
        "merge",
        shards[0].to_str().unwrap(),
        "--out",
        base.join("bad").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("shards 2–3 of 3 are missing"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn mc_encounter_sets_can_be_saved_and_replayed() {
    let dir = scratch("replay");
    let set = dir.join("set.jsonl");
    let first = mc(&["--json", "--save-encounters", set.to_str().unwrap()]);
    assert!(first.status.success(), "{}", text(&first.stderr));
    assert_eq!(read(&set).lines().count(), 24);
    let replay = wellclear(&[
        "mc",
        "--replay",
        set.to_str().unwrap(),
        "--shape",
        "ellipsoid",
        "--json",
    ]);
    assert!(replay.status.success(), "{}", text(&replay.stderr));
    let mut a: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    let mut b: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(b["replayed"], true);
    a.as_object_mut().unwrap().remove("replayed");
    b.as_object_mut().unwrap().remove("replayed");
    assert_eq!(a, b);
}

#[test]
fn mc_model_runs_and_inspection() {
    let dir = scratch("model");
    let out = wellclear(&[
        "mc",
        "--model",
        "rotorcraft",
        "--encounters",
        "6",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["model"], "rotorcraft");
    assert_eq!(v["configurations"].as_array().unwrap().len(), 2);
    let out = wellclear(&[
        "mc",
        "--model",
        "fwse",
        "--encounters",
        "6",
        "--inspect",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for run in ["unmitigated", "ellipsoid", "sphere"] {
        assert!(
            dir.join("encounter-3")
                .join(run)
                .join("side_view.png")
                .exists(),
            "{run}"
        );
    }
}

#[test]
fn mc_bad_input_is_exit_2() {
    let dir = scratch("mc-bad");
    let config = dir.join("mc.toml");
    std::fs::write(&config, "encounters = 10\nencounterz = 3\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--shard".into(), "4/3".into()], "--shard 4/3"),
        (
            vec!["--safe-distance-m".into(), "1,2".into()],
            "expected X,Y,Z",
        ),
        (
            vec!["--safe-distance-m".into(), "600,-1,70".into()],
            "safe_distance_m",
        ),
        (
            vec!["--encounters".into(), "0".into()],
            "encounters: 0: must be at least 1",
        ),
        (
            vec!["--config".into(), config.to_str().unwrap().into()],
            "encounterz: unknown field",
        ),
        (
            vec![
                "--replay".into(),
                dir.join("none.jsonl").to_str().unwrap().into(),
            ],
            "none.jsonl",
        ),
        (vec!["--threads".into(), "0".into()], "--threads"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["mc".to_owned()];
        // A replayed set gives the model itself.
        if !extra.iter().any(|a| a == "--replay") {
            args.extend(["--model".into(), "geometric".into()]);
        }
        args.extend(extra);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = wellclear(&refs);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}
