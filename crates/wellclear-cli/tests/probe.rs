//! `wellclear probe` through the real binary: sanity limits, boundaries,
//! and nothing written on bad input however large the input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{scratch, wellclear, with_closed_stdout};

use std::fmt::Write as _;
use std::path::Path;
use std::process::Output;

const HEADER: &str = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps";

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Probes `body` (rows after the header) in a file of its own.
fn probe_rows(dir: &Path, standard: &str, body: &str) -> Output {
    let path = dir.join(format!("{standard}.csv"));
    std::fs::write(&path, format!("{HEADER}\n{body}")).unwrap();
    wellclear(&["probe", "--standard", standard, path.to_str().unwrap()])
}

/// Finding 1.2: squares of huge positions or speeds overflowed into a false
/// conflict over the whole window, with exit 0.
#[test]
fn positions_and_speeds_beyond_the_sanity_limits_are_refused() {
    let dir = scratch("probe-limits");
    for (row, expected) in [
        (
            "far,1e200,0,0,32,0,0,1000,0,0,-32,0,0",
            "line 3: own_n_m: 1e200 is outside ±1e7 m",
        ),
        (
            "far,0,0,0,32,0,0,1000,0,-1.5e154,-32,0,0",
            "line 3: int_d_m: -1.5e154 is outside ±1e7 m",
        ),
        (
            "fast,0,0,0,1e150,0,0,1000,0,0,-32,0,0",
            "line 3: own_vn_mps: 1e150 is outside ±1e4 m/s",
        ),
        (
            "fast,0,0,0,32,0,0,1000,0,0,-32,0,10000.5",
            "line 3: int_vd_mps: 10000.5 is outside ±1e4 m/s",
        ),
    ] {
        let out = probe_rows(
            &dir,
            "astm-f3442",
            &format!("ok,0,0,0,0,0,0,1,0,0,0,0,0\n{row}\n"),
        );
        assert_eq!(out.status.code(), Some(2), "{row}");
        assert!(out.stdout.is_empty(), "{row}: partial output");
        let err = text(&out.stderr);
        assert!(
            err.contains(expected) && err.contains("astm-f3442.csv: "),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    // At the limits: accepted, and far apart is clear.
    let out = probe_rows(
        &dir,
        "nmac",
        "edge,1e7,-1e7,0,1e4,0,-1e4,-1e7,1e7,0,-1e4,0,1e4\n",
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).ends_with("\nedge,nmac,false,false,,\n"));
}

/// Issue 7 §2: a static intruder exactly 609.6 m away was not in violation
/// now while its conflict interval was [0, 180].
#[test]
fn boundaries_follow_daidalus() {
    let dir = scratch("probe-boundaries");
    let rows = "static,0,0,-150,0,0,0,609.6,0,-150,0,0,0\n\
                moving-out,0,0,-150,0,0,0,609.6,0,-150,5,0,0\n\
                level,0,0,-150,0,0,0,0,0,-73.8,0,0,0\n\
                tangent,0,0,-150,32,0,0,6000,609.6,-150,-68,0,0\n";
    let out = probe_rows(&dir, "astm-f3442", rows);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout),
        "id,standard,violation_now,conflict,time_in_s,time_out_s\n\
         static,astm-f3442,true,true,0,180\n\
         moving-out,astm-f3442,false,false,,\n\
         level,astm-f3442,true,true,0,180\n\
         tangent,astm-f3442,false,false,,\n"
    );
    // NMAC at its radius; DO-365 passing exactly DTHR abeam: d_cpa ≤ DTHR,
    // a conflict from 35 s before CPA (60 s) to CPA.
    let out = probe_rows(&dir, "nmac", "static,0,0,0,0,0,0,0,152.4,30.48,0,0,0\n");
    assert!(text(&out.stdout).ends_with("\nstatic,nmac,true,true,0,180\n"));
    let out = probe_rows(&dir, "do365", "abeam,0,0,0,0,0,0,6000,1219.2,0,-100,0,0\n");
    assert!(
        text(&out.stdout).ends_with("\nabeam,do365,false,true,25,60\n"),
        "{}",
        text(&out.stdout)
    );
}

/// A zero or negative lookahead is refused by the probe's own check; a
/// negative one may follow the option directly (`--lookahead-s -5`, as the
/// README says of negative values; clap took it for an option before).
#[test]
fn a_zero_or_negative_lookahead_is_refused() {
    for value in ["0", "-5"] {
        let out = common::with_stdin(
            &["probe", "--standard", "nmac", "--lookahead-s", value, "-"],
            format!("{HEADER}\n").as_bytes(),
        );
        assert_eq!(out.status.code(), Some(2), "{value}");
        let err = text(&out.stderr);
        assert!(
            err.contains(&format!("lookahead {value} s must be finite and > 0")),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty());
    }
}

/// Rows beyond the probe's in-memory result (8 MiB), so the result is staged
/// in a temporary file; `bad` replaces one row.
fn large_input(rows: usize, bad: Option<(usize, &str)>) -> String {
    let mut text = format!("{HEADER}\n");
    for i in 0..rows {
        match bad {
            Some((at, row)) if at == i => text.push_str(row),
            _ => {
                let f = i as f64;
                let _ = write!(
                    text,
                    "row-{i},0,0,-150,32,0,0,{},{},-150,-40,{},0",
                    2000.0 + f % 3000.0,
                    -800.0 + f % 1600.0,
                    (f % 9.0) - 4.0
                );
            }
        }
        text.push('\n');
    }
    text
}

#[test]
fn a_bad_row_late_in_a_large_input_writes_nothing() {
    let rows = 300_000;
    let good = large_input(rows, None);
    let out = common::with_stdin(&["probe", "--standard", "do365", "-"], good.as_bytes());
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(out.stdout.iter().filter(|&&b| b == b'\n').count(), rows + 1);
    assert!(out.stdout.len() > 8 << 20, "small enough to stay in memory");
    let dir = scratch("probe-large");
    let path = dir.join("large.csv");
    for (at, row, expected) in [
        (
            rows - 2,
            "bad,0,0,-150,32,0,0,1,1,-150,-40,x,0",
            format!("line {}: int_ve_mps: \"x\" is not a finite number", rows),
        ),
        (
            rows - 1,
            "bad,0,0,-150,32,0,0,1,1,-150,-40,0",
            format!("line {}: 12 fields, expected 13", rows + 1),
        ),
    ] {
        let input = large_input(rows, Some((at, row)));
        std::fs::write(&path, &input).unwrap();
        for out in [
            wellclear(&["probe", "--standard", "do365", path.to_str().unwrap()]),
            common::with_stdin(&["probe", "--standard", "do365", "-"], input.as_bytes()),
        ] {
            assert_eq!(out.status.code(), Some(2));
            assert!(out.stdout.is_empty(), "partial output");
            let err = text(&out.stderr);
            assert!(err.contains(&expected), "{err} lacks {expected}");
        }
    }
}

/// Regression (review of issue 7, finding 1.1 for the probe): with stdout
/// closed, the probe printed "error: writing the result: Broken pipe" and
/// exited 1 (its write error did not expose the OS error as its cause).
/// Small inputs (written from memory) and large ones (spilled to a
/// temporary file) end quietly.
#[test]
fn a_closed_stdout_ends_the_probe_quietly() {
    let dir = scratch("probe-pipe");
    for rows in [3, 200_000] {
        let mut body = String::new();
        for i in 0..rows {
            writeln!(body, "r{i},0,0,0,32,0,0,{},0,0,-32,0,0", 1000 + i % 5000).unwrap();
        }
        let path = dir.join(format!("{rows}.csv"));
        std::fs::write(&path, format!("{HEADER}\n{body}")).unwrap();
        let out = with_closed_stdout(&["probe", "--standard", "nmac", path.to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{rows} rows: {}",
            text(&out.stderr)
        );
        assert!(out.stderr.is_empty(), "{rows} rows: {}", text(&out.stderr));
    }
}
