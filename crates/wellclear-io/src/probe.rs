//! `wellclear probe`: a batch conflict probe over a CSV of ownship and
//! intruder states.
//!
//! Input columns (header row, any order, no others): `id`, `own_n_m`,
//! `own_e_m`, `own_d_m`, `own_vn_mps`, `own_ve_mps`, `own_vd_mps`, `int_n_m`,
//! `int_e_m`, `int_d_m`, `int_vn_mps`, `int_ve_mps`, `int_vd_mps` (NED, m and
//! m/s). Output: `id,standard,violation_now,conflict,time_in_s,time_out_s`,
//! times empty when there is no conflict. A bad row stops the probe before
//! anything is written.

use std::io::{Read, Write};

use nalgebra::Vector3;
use wellclear_core::wellclear::{RelativeState, Standard, compute_conflict_interval};
use wellclear_sim::scenario::{MAX_POSITION_M, MAX_SPEED_MPS};

/// Input column names, in the documented order.
pub const COLUMNS: [&str; 13] = [
    "id",
    "own_n_m",
    "own_e_m",
    "own_d_m",
    "own_vn_mps",
    "own_ve_mps",
    "own_vd_mps",
    "int_n_m",
    "int_e_m",
    "int_d_m",
    "int_vn_mps",
    "int_ve_mps",
    "int_vd_mps",
];

/// A probe input that cannot be accepted.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The header is wrong.
    #[error("{origin}: line 1: {reason}")]
    Header {
        /// Input name.
        origin: String,
        /// Why.
        reason: String,
    },
    /// A row is wrong.
    #[error("{origin}: line {line}: {reason}")]
    Row {
        /// Input name.
        origin: String,
        /// 1-based line number.
        line: u64,
        /// Why.
        reason: String,
    },
    /// Reading failed.
    #[error("{origin}: {source}")]
    Read {
        /// Input name.
        origin: String,
        /// Why.
        source: csv::Error,
    },
    /// Writing failed.
    #[error("writing the result: {0}")]
    Write(std::io::Error),
    /// Invalid lookahead.
    #[error("lookahead {0} s must be finite and > 0")]
    Lookahead(f64),
}

/// Probes every row of `input` against `standard` with `lookahead_s`, and
/// writes the result CSV to `output` only if every row is valid.
///
/// ```
/// let input = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps\n\
///              a,0,0,0,30,0,0,6000,0,0,-70,0,0\n";
/// let mut out = Vec::new();
/// wellclear_io::probe::probe(input.as_bytes(), "in.csv", wellclear_core::wellclear::Standard::AstmF3442, 180.0, &mut out).unwrap();
/// assert_eq!(String::from_utf8(out).unwrap(),
///     "id,standard,violation_now,conflict,time_in_s,time_out_s\na,astm-f3442,false,true,53.904,66.096\n");
/// ```
pub fn probe<R: Read, W: Write>(
    input: R,
    origin: &str,
    standard: Standard,
    lookahead_s: f64,
    output: W,
) -> Result<u64, ProbeError> {
    if !(lookahead_s.is_finite() && lookahead_s > 0.0) {
        return Err(ProbeError::Lookahead(lookahead_s));
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(input);
    let header = reader.byte_headers().map_err(|source| ProbeError::Read {
        origin: origin.to_owned(),
        source,
    })?;
    let mut position = [usize::MAX; 13];
    for (i, name) in header.iter().enumerate() {
        let name = String::from_utf8_lossy(name);
        let Some(k) = COLUMNS.iter().position(|c| *c == name) else {
            return Err(ProbeError::Header {
                origin: origin.to_owned(),
                reason: format!("unknown column {name:?} (expected: {})", COLUMNS.join(",")),
            });
        };
        if position[k] != usize::MAX {
            return Err(ProbeError::Header {
                origin: origin.to_owned(),
                reason: format!("column {name:?} appears twice"),
            });
        }
        position[k] = i;
    }
    if let Some(k) = position.iter().position(|p| *p == usize::MAX) {
        return Err(ProbeError::Header {
            origin: origin.to_owned(),
            reason: format!("missing column {:?}", COLUMNS[k]),
        });
    }
    let volume = standard.volume();
    let width = header.len();
    // The whole result is built before anything is written, so a bad row
    // leaves no partial output.
    let mut out: Vec<u8> = Vec::with_capacity(1 << 16);
    out.extend_from_slice(b"id,standard,violation_now,conflict,time_in_s,time_out_s\n");
    let mut record = csv::ByteRecord::new();
    let mut rows = 0u64;
    let mut values = [0.0f64; 12];
    let mut number: Vec<u8> = Vec::with_capacity(32);
    loop {
        let more = reader
            .read_byte_record(&mut record)
            .map_err(|source| ProbeError::Read {
                origin: origin.to_owned(),
                source,
            })?;
        if !more {
            break;
        }
        let line = record.position().map_or(rows + 2, |p| p.line());
        let row_error = |reason: String| ProbeError::Row {
            origin: origin.to_owned(),
            line,
            reason,
        };
        if record.len() != width {
            return Err(row_error(format!(
                "{} fields, expected {width}",
                record.len()
            )));
        }
        for (k, value) in values.iter_mut().enumerate() {
            let field = &record[position[k + 1]];
            let text = std::str::from_utf8(field)
                .map_err(|_| row_error(format!("{}: not UTF-8", COLUMNS[k + 1])))?;
            *value = text
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    row_error(format!(
                        "{}: {text:?} is not a finite number",
                        COLUMNS[k + 1]
                    ))
                })?;
            let (limit, unit) = if k % 6 < 3 {
                (MAX_POSITION_M, "m")
            } else {
                (MAX_SPEED_MPS, "m/s")
            };
            if value.abs() > limit {
                return Err(row_error(format!(
                    "{}: {text} is outside ±{limit:e} {unit}",
                    COLUMNS[k + 1]
                )));
            }
        }
        let id = &record[position[0]];
        if id.is_empty() {
            return Err(row_error("id: empty".to_owned()));
        }
        let v = |i: usize| Vector3::new(values[i], values[i + 1], values[i + 2]);
        let state = RelativeState::between(&v(0), &v(3), &v(6), &v(9));
        let conflict = compute_conflict_interval(&volume, &state, lookahead_s)
            .map_err(|e| row_error(e.to_string()))?;
        let now = conflict.is_some_and(|c| c.time_in_s == 0.0);
        write_csv_field(&mut out, id);
        out.push(b',');
        out.extend_from_slice(standard.name().as_bytes());
        out.extend_from_slice(if now { b",true," } else { b",false," });
        match conflict {
            Some(c) => {
                out.extend_from_slice(b"true,");
                number.clear();
                write_float(&mut number, c.time_in_s);
                out.extend_from_slice(&number);
                out.push(b',');
                number.clear();
                write_float(&mut number, c.time_out_s);
                out.extend_from_slice(&number);
            }
            None => out.extend_from_slice(b"false,,"),
        }
        out.push(b'\n');
        rows += 1;
    }
    let mut output = output;
    output.write_all(&out).map_err(ProbeError::Write)?;
    output.flush().map_err(ProbeError::Write)?;
    Ok(rows)
}

/// Shortest round-trip decimal, rounded to the nanosecond to keep the output
/// readable (the times are seconds).
fn write_float(out: &mut Vec<u8>, value: f64) {
    let rounded = (value * 1e9).round() / 1e9;
    // `{}` on f64 is the shortest representation that parses back exactly.
    let _ = write!(out, "{}", if rounded == 0.0 { 0.0 } else { rounded });
}

fn write_csv_field(out: &mut Vec<u8>, field: &[u8]) {
    if field
        .iter()
        .any(|b| matches!(b, b',' | b'"' | b'\n' | b'\r'))
    {
        out.push(b'"');
        for &b in field {
            if b == b'"' {
                out.push(b'"');
            }
            out.push(b);
        }
        out.push(b'"');
    } else {
        out.extend_from_slice(field);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps";

    fn run(body: &str, standard: Standard) -> Result<String, ProbeError> {
        let mut out = Vec::new();
        probe(
            format!("{HEADER}\n{body}").as_bytes(),
            "t.csv",
            standard,
            180.0,
            &mut out,
        )?;
        Ok(String::from_utf8(out).unwrap())
    }

    #[test]
    fn each_standard_and_a_clear_row() {
        let rows = "near,0,0,0,0,0,0,100,0,10,0,0,0\nfar,0,0,0,30,0,0,0,9000,0,30,0,0\n";
        let out = run(rows, Standard::Nmac).unwrap();
        assert_eq!(
            out,
            "id,standard,violation_now,conflict,time_in_s,time_out_s\nnear,nmac,true,true,0,180\nfar,nmac,false,false,,\n"
        );
        let out = run(rows, Standard::Do365).unwrap();
        assert!(out.contains("near,do365,true,true,0,180"));
    }

    #[test]
    fn columns_in_any_order() {
        let mut columns: Vec<&str> = HEADER.split(',').collect();
        columns.reverse();
        let values: Vec<&str> = "a,0,0,0,30,0,0,6000,0,0,-70,0,0".split(',').rev().collect();
        let input = format!("{}\n{}\n", columns.join(","), values.join(","));
        let mut out = Vec::new();
        probe(
            input.as_bytes(),
            "t.csv",
            Standard::AstmF3442,
            180.0,
            &mut out,
        )
        .unwrap();
        assert!(
            String::from_utf8(out)
                .unwrap()
                .contains("a,astm-f3442,false,true,53.904,66.096")
        );
    }

    #[test]
    fn bad_rows_name_their_line_and_write_nothing() {
        let cases = [
            (
                "ok,0,0,0,0,0,0,1,1,1,0,0,0\nbad,0,0,0,0,0,0,1,1,1,0,0\n",
                "line 3: 12 fields, expected 13",
            ),
            (
                "bad,0,0,0,0,0,0,x,1,1,0,0,0\n",
                "line 2: int_n_m: \"x\" is not a finite number",
            ),
            (
                "bad,0,0,0,0,0,0,NaN,1,1,0,0,0\n",
                "line 2: int_n_m: \"NaN\" is not a finite number",
            ),
            ("bad,0,0,0,0,0,0,inf,1,1,0,0,0\n", "line 2: int_n_m"),
            (",0,0,0,0,0,0,1,1,1,0,0,0\n", "line 2: id: empty"),
            (
                "far,1e200,0,0,32,0,0,1000,0,0,-32,0,0\n",
                "line 2: own_n_m: 1e200 is outside ±1e7 m",
            ),
            (
                "fast,0,0,0,32,0,0,1000,0,0,-1.5e150,0,0\n",
                "line 2: int_vn_mps: -1.5e150 is outside ±1e4 m/s",
            ),
        ];
        for (body, expected) in cases {
            let mut out = Vec::new();
            let e = probe(
                format!("{HEADER}\n{body}").as_bytes(),
                "t.csv",
                Standard::Nmac,
                180.0,
                &mut out,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains(expected), "{e} lacks {expected}");
            assert!(e.starts_with("t.csv: "), "{e}");
            assert!(out.is_empty(), "partial output");
        }
        let mut out = Vec::new();
        let e = probe(
            "id,own_n_m\n".as_bytes(),
            "t.csv",
            Standard::Nmac,
            180.0,
            &mut out,
        )
        .unwrap_err();
        assert!(e.to_string().contains("missing column \"own_e_m\""), "{e}");
        let e = probe(
            format!("{HEADER},extra\n").as_bytes(),
            "t.csv",
            Standard::Nmac,
            180.0,
            &mut out,
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown column \"extra\""), "{e}");
    }

    #[test]
    fn ids_with_commas_are_quoted() {
        let out = run("\"a,b\",0,0,0,0,0,0,9999,0,0,0,0,0\n", Standard::Nmac).unwrap();
        assert!(out.contains("\"a,b\",nmac,false,false,,"), "{out}");
    }
}
