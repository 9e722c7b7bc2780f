//! One chunk of probe rows: check, probe and format each row.

use nalgebra::Vector3;
use wellclear_core::volume::{RelativeState, Volume, compute_conflict_interval};
use wellclear_sim::scenario::{MAX_POSITION_M, MAX_SPEED_MPS};

use super::COLUMNS;
use super::numbers::{Fraction, parse_finite, parse_number_prefix, write_csv_field, write_time};
use super::records::{Record, Records};

/// Where each column is in the records, and what to probe them against.
pub(super) struct RowContext<'a> {
    /// Field index of each of [`COLUMNS`].
    pub(super) field_of_column: [usize; 13],
    /// Index in [`COLUMNS`] of each field (every column appears once, so a
    /// record has 13 fields).
    pub(super) column_of_field: [usize; 13],
    /// The standard's volume.
    pub(super) volume: Volume,
    /// The standard's name, as written in the output.
    pub(super) standard: &'a [u8],
    /// Lookahead of the conflict interval, s.
    pub(super) lookahead_s: f64,
}

/// The first bad row of a chunk.
#[derive(Debug)]
pub(super) struct RowError {
    /// Line breaks before the row, from the start of the chunk.
    pub(super) line_breaks: u64,
    /// What is wrong, naming the column.
    pub(super) reason: String,
}

/// What a chunk gave.
#[derive(Debug, Default)]
pub(super) struct ChunkOutcome {
    /// Rows probed.
    pub(super) rows: u64,
    /// Line breaks in the chunk.
    pub(super) line_breaks: u64,
    /// The first bad row; the chunk's output stops before it.
    pub(super) error: Option<RowError>,
}

/// Probes every row of `chunk` (whole records) into `out` (cleared first),
/// stopping at the first bad row. `record` is scratch space.
pub(super) fn probe_chunk(
    chunk: &[u8],
    context: &RowContext<'_>,
    record: &mut Record,
    out: &mut Vec<u8>,
) -> ChunkOutcome {
    probe_chunk_with(chunk, context, record, out, true)
}

/// [`probe_chunk`], with or without the fast path for plain rows (the
/// tests check that it changes nothing).
fn probe_chunk_with(
    chunk: &[u8],
    context: &RowContext<'_>,
    record: &mut Record,
    out: &mut Vec<u8>,
    fast_path: bool,
) -> ChunkOutcome {
    out.clear();
    let mut records = Records::new(chunk);
    let mut rows = 0;
    loop {
        let line_breaks = records.skip_empty_lines();
        let start = records.position();
        if start == chunk.len() {
            break;
        }
        let plain = if fast_path {
            read_plain_row(chunk, start, context)
        } else {
            None
        };
        let probed = match plain {
            Some(row) => {
                records.end_record_at(row.end);
                write_probed(out, &chunk[row.id.0..row.id.1], &row.values, context)
            }
            None => {
                records.next_record(record);
                probe_record(chunk, record, context, out)
            }
        };
        if let Err(reason) = probed {
            return ChunkOutcome {
                rows,
                line_breaks: records.line_breaks(),
                error: Some(RowError {
                    line_breaks,
                    reason,
                }),
            };
        }
        rows += 1;
    }
    ChunkOutcome {
        rows,
        line_breaks: records.line_breaks(),
        error: None,
    }
}

/// A row read by the fast path.
struct PlainRow {
    values: [f64; 12],
    /// The id's byte range.
    id: (usize, usize),
    /// Where the record ends: its line break, or the end of the chunk.
    end: usize,
}

/// The fast path, for the usual row: unquoted fields, every number valid
/// and in range. Each number is parsed where it stands (the parser finds
/// its end), so the bytes are read once. Anything else (quotes, a bad or
/// missing field) is `None`, and the general path reads the row again and
/// names what is wrong, exactly as if this path did not exist.
#[inline]
fn read_plain_row(bytes: &[u8], start: usize, context: &RowContext<'_>) -> Option<PlainRow> {
    let mut pos = start;
    let mut numbers = [Fraction::default(); 12];
    let mut id = (0, 0);
    for (i, &column) in context.column_of_field.iter().enumerate() {
        if i > 0 {
            if bytes.get(pos) != Some(&b',') {
                return None;
            }
            pos += 1;
        }
        pos = skip_blanks(bytes, pos);
        if column == 0 {
            if bytes.get(pos) == Some(&b'"') {
                return None;
            }
            let id_start = pos;
            while let Some(&b) = bytes.get(pos) {
                if matches!(b, b',' | b'\n' | b'\r') {
                    break;
                }
                pos += 1;
            }
            let mut id_end = pos;
            while id_end > id_start && bytes[id_end - 1].is_ascii_whitespace() {
                id_end -= 1;
            }
            id = (id_start, id_end);
        } else {
            let (number, len) = parse_number_prefix(&bytes[pos..])?;
            numbers[column - 1] = number;
            pos = skip_blanks(bytes, pos + len);
        }
    }
    if !matches!(bytes.get(pos), None | Some(b'\n' | b'\r')) || id.1 == id.0 {
        return None;
    }
    let values = numbers.map(Fraction::value);
    for (k, value) in values.iter().enumerate() {
        if !(value.abs() <= limit(k).0) {
            return None;
        }
    }
    Some(PlainRow {
        values,
        id,
        end: pos,
    })
}

/// Skips the blanks that trimming removes inside a line.
#[inline]
fn skip_blanks(bytes: &[u8], mut pos: usize) -> usize {
    while matches!(bytes.get(pos), Some(b' ' | b'\t' | b'\x0c')) {
        pos += 1;
    }
    pos
}

/// The sanity limit and unit of value `k` (in the order of [`COLUMNS`]
/// after `id`): positions, then velocities, for the ownship and the
/// intruder.
#[inline]
fn limit(k: usize) -> (f64, &'static str) {
    if k % 6 < 3 {
        (MAX_POSITION_M, "m")
    } else {
        (MAX_SPEED_MPS, "m/s")
    }
}

/// The general path: a parsed record checked field by field, in column
/// order, then probed and written.
fn probe_record(
    chunk: &[u8],
    record: &Record,
    context: &RowContext<'_>,
    out: &mut Vec<u8>,
) -> Result<(), String> {
    if record.len() != context.column_of_field.len() {
        return Err(format!(
            "{} fields, expected {}",
            record.len(),
            context.column_of_field.len()
        ));
    }
    let mut values = [0.0f64; 12];
    for (k, value) in values.iter_mut().enumerate() {
        let field = record.get(chunk, context.field_of_column[k + 1]);
        *value = parse_value(field, k)?;
    }
    let id = record.get(chunk, context.field_of_column[0]);
    if id.is_empty() {
        return Err("id: empty".to_owned());
    }
    write_probed(out, id, &values, context)
}

/// Probes one row's values and writes its output line.
#[inline]
fn write_probed(
    out: &mut Vec<u8>,
    id: &[u8],
    values: &[f64; 12],
    context: &RowContext<'_>,
) -> Result<(), String> {
    let v = |i: usize| Vector3::new(values[i], values[i + 1], values[i + 2]);
    let state = RelativeState::between(&v(0), &v(3), &v(6), &v(9));
    let conflict = compute_conflict_interval(&context.volume, &state, context.lookahead_s)
        .map_err(|e| e.to_string())?;
    // In violation now exactly when the conflict starts now (as DAIDALUS's
    // violation is its conflict over [0, 0]; core's `test_violation` is the
    // same set): the two columns cannot contradict each other.
    let now = conflict.is_some_and(|c| c.time_in_s == 0.0);
    write_csv_field(out, id);
    out.push(b',');
    out.extend_from_slice(context.standard);
    out.extend_from_slice(if now { b",true," } else { b",false," });
    match conflict {
        Some(c) => {
            out.extend_from_slice(b"true,");
            write_time(out, c.time_in_s);
            out.push(b',');
            write_time(out, c.time_out_s);
        }
        None => out.extend_from_slice(b"false,,"),
    }
    out.push(b'\n');
    Ok(())
}

/// Value `k` (a position in m or a velocity in m/s): finite and within the
/// sanity limits of scenario files.
fn parse_value(field: &[u8], k: usize) -> Result<f64, String> {
    let column = COLUMNS[k + 1];
    let Some(value) = parse_finite(field) else {
        return Err(match std::str::from_utf8(field) {
            Ok(text) => format!("{column}: {text:?} is not a finite number"),
            Err(_) => format!("{column}: not UTF-8"),
        });
    };
    let (limit, unit) = limit(k);
    if value.abs() > limit {
        // The field parsed as a number, so it is ASCII.
        let text = String::from_utf8_lossy(field);
        return Err(format!("{column}: {text} is outside ±{limit:e} {unit}"));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use wellclear_core::volume::Standard;

    fn context(column_of_field: [usize; 13]) -> RowContext<'static> {
        let mut field_of_column = [0; 13];
        for (field, &column) in column_of_field.iter().enumerate() {
            field_of_column[column] = field;
        }
        RowContext {
            field_of_column,
            column_of_field,
            volume: Standard::Do365.volume(),
            standard: b"do365",
            lookahead_s: 180.0,
        }
    }

    fn outcome(chunk: &[u8], context: &RowContext<'_>, fast_path: bool) -> (String, String) {
        let mut out = Vec::new();
        let o = probe_chunk_with(chunk, context, &mut Record::default(), &mut out, fast_path);
        let error = o.error.map(|e| format!("{} {}", e.line_breaks, e.reason));
        (
            String::from_utf8_lossy(&out).into_owned(),
            format!("{} {} {error:?}", o.rows, o.line_breaks),
        )
    }

    /// The text of one field: mostly valid numbers, sometimes anything a
    /// file may hold.
    fn field() -> impl Strategy<Value = String> {
        prop_oneof![
            8 => (-5e3f64..5e3).prop_map(|v| format!("{v}")),
            2 => (-5e3f64..5e3, 0usize..4).prop_map(|(v, d)| format!("{v:.d$}")),
            1 => (-50f64..50.0).prop_map(|v| format!("{v:e}")),
            1 => (-50f64..50.0).prop_map(|v| format!(" \t{v} ")),
            1 => (-50f64..50.0).prop_map(|v| format!("\"{v}\"")),
            1 => prop_oneof![
                Just("".to_owned()),
                Just("x".to_owned()),
                Just("1e".to_owned()),
                Just("1e5x".to_owned()),
                Just("inf".to_owned()),
                Just("NaN".to_owned()),
                Just("0x10".to_owned()),
                Just("+3".to_owned()),
                Just(".5".to_owned()),
                Just("5.".to_owned()),
                Just("-0".to_owned()),
                Just("2e7".to_owned()),
                Just("1e200".to_owned()),
                Just("1.5.3".to_owned()),
                Just("\"a\"\"b\"".to_owned()),
                Just("a\"b".to_owned()),
                Just("\"x,\ny\"".to_owned()),
            ],
        ]
    }

    fn id() -> impl Strategy<Value = String> {
        prop_oneof![
            6 => "[a-z0-9-]{1,6}",
            1 => Just(String::new()),
            1 => Just(" a b ".to_owned()),
            1 => Just("\"q,1\"".to_owned()),
            1 => Just("\"say \"\"hi\"\"\"".to_owned()),
            1 => Just("a\"b".to_owned()),
            1 => Just("\"two\nlines\"".to_owned()),
        ]
    }

    /// A row: an id and 12 fields, sometimes one too few or too many, with
    /// one of the line ends.
    fn row() -> impl Strategy<Value = String> {
        (
            id(),
            prop::collection::vec(field(), 11..=13),
            prop_oneof![Just("\n"), Just("\r\n"), Just("\r"), Just("\n\n")],
        )
            .prop_map(|(id, fields, end)| format!("{id},{}{end}", fields.join(",")))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn the_fast_path_changes_nothing(
            rows in prop::collection::vec(row(), 1..6),
            reversed in any::<bool>(),
        ) {
            let mut columns: [usize; 13] = std::array::from_fn(|i| i);
            if reversed {
                columns.reverse();
            }
            let context = context(columns);
            let chunk = rows.concat();
            prop_assert_eq!(outcome(chunk.as_bytes(), &context, true), outcome(chunk.as_bytes(), &context, false));
        }
    }
}
