//! `wellclear probe`: a batch conflict probe over a CSV of ownship and
//! intruder states.
//!
//! Input columns (header row, any order, no others): `id`, `own_n_m`,
//! `own_e_m`, `own_d_m`, `own_vn_mps`, `own_ve_mps`, `own_vd_mps`, `int_n_m`,
//! `int_e_m`, `int_d_m`, `int_vn_mps`, `int_ve_mps`, `int_vd_mps` (NED, m and
//! m/s). Output: `id,standard,violation_now,conflict,time_in_s,time_out_s`,
//! times empty when there is no conflict, rounded to the nanosecond and
//! written as the shortest decimal that reads back to the rounded value.
//! `violation_now` is true exactly when the conflict starts at 0; a conflict
//! has a positive length (see [`wellclear_core::volume`] for the
//! boundaries).
//!
//! **Checks.** Positions must be finite and within ±10⁷ m, velocities within
//! ±10⁴ m/s (the limits of scenario files,
//! [`wellclear_sim::scenario::MAX_POSITION_M`] and
//! [`MAX_SPEED_MPS`](wellclear_sim::scenario::MAX_SPEED_MPS)); every row has
//! the header's number of fields and a non-empty id. The first bad row stops
//! the probe with one error naming the line (physical, counting line breaks
//! inside quotes) and the column, and nothing is written.
//!
//! **Dialect**, that of the `csv` crate's defaults: `,` separators, `\n`,
//! `\r\n` or `\r` line ends, empty lines skipped, quoted fields (`""` for a
//! quote), fields trimmed, a leading UTF-8 byte-order mark ignored.
//!
//! **Speed and memory.** The input is read in chunks of whole records that
//! are parsed, probed and formatted in parallel (rayon: the current thread
//! pool), a few chunks per thread at a time, their outputs kept in input
//! order. Numbers are parsed from bytes (`fast-float2`) and times formatted
//! from integer nanoseconds: no allocation per row. The result waits until
//! the last row is checked: in memory up to [`ProbeOptions::memory_bytes`],
//! beyond that in an anonymous temporary file, so memory stays flat whatever
//! the input size.

mod numbers;
mod records;
mod rows;
mod staging;

use std::io::{Read, Write};

use rayon::prelude::*;
use wellclear_core::Named;
use wellclear_core::volume::Standard;

use records::{Chunk, ChunkReader, Record, Records};
use rows::{ChunkOutcome, RowContext, probe_chunk};
use staging::{Staging, StagingError};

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

/// The output's header row.
const OUTPUT_HEADER: &[u8] = b"id,standard,violation_now,conflict,time_in_s,time_out_s\n";

/// Longest accepted record, bytes: far beyond any real row, it stops an
/// unclosed quote from holding the rest of the input in memory.
const MAX_RECORD_BYTES: usize = 1 << 20;

/// How the probe runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeOptions {
    /// Lookahead of the conflict interval, s (finite, > 0).
    pub lookahead_s: f64,
    /// Input bytes per parallel chunk (whole records, so a little more).
    pub chunk_bytes: usize,
    /// Result bytes held in memory; beyond them the result is staged in a
    /// temporary file.
    pub memory_bytes: usize,
}

impl Default for ProbeOptions {
    /// 180 s lookahead, 256 KiB chunks, 8 MiB of result in memory.
    fn default() -> Self {
        Self {
            lookahead_s: 180.0,
            chunk_bytes: 256 << 10,
            memory_bytes: 8 << 20,
        }
    }
}

/// A probe that cannot be run to the end.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The header is wrong.
    #[error("{origin}: line {line}: {reason}")]
    Header {
        /// Input name.
        origin: String,
        /// 1-based line number.
        line: u64,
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
        /// Why, naming the column.
        reason: String,
    },
    /// Reading failed.
    #[error("{origin}: {source}")]
    Read {
        /// Input name.
        origin: String,
        /// Why.
        source: std::io::Error,
    },
    /// Writing failed.
    #[error("writing the result: {0}")]
    Write(#[source] std::io::Error),
    /// The temporary file holding the result failed.
    #[error("staging the result in a temporary file: {0}")]
    Stage(#[source] std::io::Error),
    /// Invalid lookahead.
    #[error("lookahead {0} s must be finite and > 0")]
    Lookahead(f64),
}

impl ProbeError {
    /// Whether the input (or the arguments) caused it, rather than the
    /// output or the machine.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ProbeError::Write(_) | ProbeError::Stage(_))
    }
}

/// A chunk's buffers, reused from batch to batch.
#[derive(Default)]
struct Slot {
    input: Vec<u8>,
    output: Vec<u8>,
    record: Record,
    outcome: ChunkOutcome,
}

/// Chunks read together and probed in parallel.
struct Batch {
    slots: Vec<Slot>,
    /// Slots holding chunks.
    filled: usize,
    /// The slot holding the start of a record beyond [`MAX_RECORD_BYTES`],
    /// where the input stops.
    too_long: Option<usize>,
}

impl Batch {
    fn new(slots: usize) -> Self {
        Self {
            slots: (0..slots).map(|_| Slot::default()).collect(),
            filled: 0,
            too_long: None,
        }
    }

    fn probe(&mut self, context: &RowContext<'_>) {
        self.slots[..self.filled].par_iter_mut().for_each(|slot| {
            slot.outcome = probe_chunk(&slot.input, context, &mut slot.record, &mut slot.output);
        });
    }
}

/// The sequential side of the probe: chunks in, results out, in input
/// order.
struct Feed<'a, R> {
    reader: ChunkReader<R>,
    staging: Staging,
    origin: &'a str,
    ended: bool,
    /// Line breaks before the next chunk to stage.
    line_breaks: u64,
    rows: u64,
}

impl<R: Read> Feed<'_, R> {
    /// Fills `batch` with the next chunks, from its slot `from` on.
    fn fill(&mut self, batch: &mut Batch, from: usize) -> Result<(), ProbeError> {
        batch.filled = from;
        batch.too_long = None;
        while !self.ended && batch.filled < batch.slots.len() {
            let chunk = self
                .reader
                .next_chunk(&mut batch.slots[batch.filled].input)
                .map_err(|source| ProbeError::Read {
                    origin: self.origin.to_owned(),
                    source,
                })?;
            match chunk {
                Chunk::Records => batch.filled += 1,
                Chunk::End => self.ended = true,
                Chunk::TooLong => {
                    batch.too_long = Some(batch.filled);
                    self.ended = true;
                }
            }
        }
        Ok(())
    }

    /// Stages the outputs of a probed batch, or returns its first error.
    fn stage(&mut self, batch: &Batch) -> Result<(), ProbeError> {
        for slot in &batch.slots[..batch.filled] {
            if let Some(error) = &slot.outcome.error {
                return Err(ProbeError::Row {
                    origin: self.origin.to_owned(),
                    line: self.line_breaks + error.line_breaks + 1,
                    reason: error.reason.clone(),
                });
            }
            self.staging
                .write(&slot.output)
                .map_err(ProbeError::Stage)?;
            self.line_breaks += slot.outcome.line_breaks;
            self.rows += slot.outcome.rows;
        }
        match batch.too_long {
            Some(i) => Err(too_long(
                self.origin,
                &batch.slots[i].input,
                self.line_breaks,
            )),
            None => Ok(()),
        }
    }
}

/// Probes every row of `input` against `standard`, and writes the result CSV
/// to `output` only if every row is valid. Returns the number of rows. Runs
/// on the current rayon thread pool (the input is read on one of its
/// threads, hence `Send`); the output does not depend on its size.
///
/// ```
/// use wellclear_io::probe::{probe, ProbeOptions};
/// let input = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps\n\
///              a,0,0,0,30,0,0,6000,0,0,-70,0,0\n\
///              b,0,0,0,0,0,0,609.6,0,0,0,0,0\n";
/// let mut out = Vec::new();
/// probe(input.as_bytes(), "in.csv", wellclear_core::volume::Standard::AstmF3442, &ProbeOptions::default(), &mut out).unwrap();
/// assert_eq!(String::from_utf8(out).unwrap(),
///     "id,standard,violation_now,conflict,time_in_s,time_out_s\n\
///      a,astm-f3442,false,true,53.904,66.096\n\
///      b,astm-f3442,true,true,0,180\n");
/// ```
pub fn probe<R: Read + Send, W: Write>(
    input: R,
    origin: &str,
    standard: Standard,
    options: &ProbeOptions,
    output: W,
) -> Result<u64, ProbeError> {
    if !(options.lookahead_s.is_finite() && options.lookahead_s > 0.0) {
        return Err(ProbeError::Lookahead(options.lookahead_s));
    }
    let mut feed = Feed {
        reader: ChunkReader::new(input, options.chunk_bytes, MAX_RECORD_BYTES),
        staging: Staging::new(options.memory_bytes),
        origin,
        ended: false,
        line_breaks: 0,
        rows: 0,
    };
    let slots = 2 * rayon::current_num_threads().max(1);
    let mut current = Batch::new(slots);

    // The header, from the first chunk.
    let first = &mut current.slots[0].input;
    let chunk = feed
        .reader
        .next_chunk(first)
        .map_err(|source| ProbeError::Read {
            origin: origin.to_owned(),
            source,
        })?;
    if chunk == Chunk::TooLong {
        return Err(too_long(origin, first, 0));
    }
    if first.starts_with(b"\xEF\xBB\xBF") {
        first.drain(..3);
    }
    let header = parse_header(first, origin)?;
    first.drain(..header.end);
    let mut column_of_field = [0; 13];
    for (column, &field) in header.field_of_column.iter().enumerate() {
        column_of_field[field] = column;
    }
    let context = RowContext {
        field_of_column: header.field_of_column,
        column_of_field,
        volume: standard.volume(),
        standard: standard.name().as_bytes(),
        lookahead_s: options.lookahead_s,
    };
    feed.line_breaks = header.line_breaks;
    feed.ended = chunk == Chunk::End;
    feed.staging
        .write(OUTPUT_HEADER)
        .map_err(ProbeError::Stage)?;
    feed.fill(&mut current, usize::from(chunk == Chunk::Records))?;

    // Probe a batch while the one before is staged and the next is read into
    // its buffers.
    let mut previous = Batch::new(slots);
    loop {
        let ((), fed) = rayon::join(
            || current.probe(&context),
            || {
                feed.stage(&previous)?;
                feed.fill(&mut previous, 0)
            },
        );
        fed?;
        std::mem::swap(&mut current, &mut previous);
        if current.filled == 0 && current.too_long.is_none() {
            break;
        }
    }
    feed.stage(&previous)?;
    feed.staging.copy_to(output).map_err(|e| match e {
        StagingError::Stage(e) => ProbeError::Stage(e),
        StagingError::Write(e) => ProbeError::Write(e),
    })?;
    Ok(feed.rows)
}

/// The error for a record beyond [`MAX_RECORD_BYTES`] at the start of
/// `chunk`, after `line_breaks` line breaks.
fn too_long(origin: &str, chunk: &[u8], line_breaks: u64) -> ProbeError {
    ProbeError::Row {
        origin: origin.to_owned(),
        line: line_breaks + Records::new(chunk).skip_empty_lines() + 1,
        reason: format!(
            "a record longer than {} MiB (an unclosed quote?)",
            MAX_RECORD_BYTES >> 20
        ),
    }
}

/// The header: where each column is.
struct Header {
    field_of_column: [usize; 13],
    /// Bytes of the chunk it took, with its line break.
    end: usize,
    /// Line breaks up to the first row.
    line_breaks: u64,
}

fn parse_header(chunk: &[u8], origin: &str) -> Result<Header, ProbeError> {
    let mut records = Records::new(chunk);
    let mut record = Record::default();
    let line = records
        .next_record(&mut record)
        .map_or(1, |breaks| breaks + 1);
    let header_error = |reason| ProbeError::Header {
        origin: origin.to_owned(),
        line,
        reason,
    };
    let mut position = [usize::MAX; 13];
    for i in 0..record.len() {
        let name = String::from_utf8_lossy(record.get(chunk, i));
        let Some(k) = COLUMNS.iter().position(|c| *c == name) else {
            return Err(header_error(format!(
                "unknown column {name:?} (expected: {})",
                COLUMNS.join(",")
            )));
        };
        if position[k] != usize::MAX {
            return Err(header_error(format!("column {name:?} appears twice")));
        }
        position[k] = i;
    }
    if let Some(k) = position.iter().position(|p| *p == usize::MAX) {
        return Err(header_error(format!("missing column {:?}", COLUMNS[k])));
    }
    Ok(Header {
        field_of_column: position,
        end: records.position(),
        line_breaks: records.line_breaks(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const HEADER: &str = "id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps";

    fn run_with(
        input: &str,
        standard: Standard,
        options: &ProbeOptions,
    ) -> Result<String, ProbeError> {
        let mut out = Vec::new();
        probe(input.as_bytes(), "t.csv", standard, options, &mut out)?;
        Ok(String::from_utf8(out).unwrap())
    }

    fn run(body: &str, standard: Standard) -> Result<String, ProbeError> {
        run_with(
            &format!("{HEADER}\n{body}"),
            standard,
            &ProbeOptions::default(),
        )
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
    fn boundaries_as_daidalus() {
        // Static exactly 609.6 m away: violated now and over the window.
        // Moving out from there, or passing tangentially: no conflict.
        let rows = "static,0,0,0,0,0,0,609.6,0,0,0,0,0\n\
                    out,0,0,0,0,0,0,609.6,0,0,1,0,0\n\
                    tangent,0,0,0,0,0,0,6000,609.6,0,-100,0,0\n\
                    level,0,0,0,0,0,0,0,0,76.2,0,0,0\n";
        let out = run(rows, Standard::AstmF3442).unwrap();
        assert!(out.ends_with(
            "static,astm-f3442,true,true,0,180\n\
             out,astm-f3442,false,false,,\n\
             tangent,astm-f3442,false,false,,\n\
             level,astm-f3442,true,true,0,180\n"
        ));
    }

    #[test]
    fn columns_in_any_order() {
        let mut columns: Vec<&str> = HEADER.split(',').collect();
        columns.reverse();
        let values: Vec<&str> = "a,0,0,0,30,0,0,6000,0,0,-70,0,0".split(',').rev().collect();
        let input = format!("{}\n{}\n", columns.join(","), values.join(","));
        let out = run_with(&input, Standard::AstmF3442, &ProbeOptions::default()).unwrap();
        assert!(out.contains("a,astm-f3442,false,true,53.904,66.096"));
    }

    #[test]
    fn dialect_as_before() {
        // BOM, CRLF, blank lines, spaces, quoted header and numbers.
        let input = format!(
            "\u{feff}\"id\",{}\r\n\r\n  a b , 0 ,0,0,0,0,0,\t100\t,0,0,0,0,\"0\"\r\n",
            &HEADER[3..]
        );
        let out = run_with(&input, Standard::Nmac, &ProbeOptions::default()).unwrap();
        assert!(out.ends_with("\na b,nmac,true,true,0,180\n"), "{out}");
        // Lone CR line ends.
        let input = format!("{HEADER}\ra,0,0,0,0,0,0,100,0,0,0,0,0\r");
        let out = run_with(&input, Standard::Nmac, &ProbeOptions::default()).unwrap();
        assert!(out.ends_with("\na,nmac,true,true,0,180\n"), "{out}");
        // Only a header: only the output header.
        let out = run_with(HEADER, Standard::Nmac, &ProbeOptions::default()).unwrap();
        assert_eq!(out, String::from_utf8_lossy(OUTPUT_HEADER));
    }

    #[test]
    fn bad_rows_name_their_line_and_column_and_write_nothing() {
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
            ("bad,0,0,0,0,0,0,0x10,1,1,0,0,0\n", "line 2: int_n_m"),
            (
                "bad,0,0,0,0,0,0,1,1,\u{ff}1,0,0,0\n",
                "line 2: int_d_m: \"ÿ1\" is not a finite number",
            ),
            (",0,0,0,0,0,0,1,1,1,0,0,0\n", "line 2: id: empty"),
            (
                "far,1e200,0,0,32,0,0,1000,0,0,-32,0,0\n",
                "line 2: own_n_m: 1e200 is outside ±1e7 m",
            ),
            (
                "fast,0,0,0,32,0,0,1000,0,0,-1.5e150,0,0\n",
                "line 2: int_vn_mps: -1.5e150 is outside ±1e4 m/s",
            ),
            (
                "\n\r\n\"two\nlines\",0,0,0,0,0,0,1,1,1,0,0,0\r\nbad,0,0,0,0,0,0,1,1,1,0,0,x\n",
                "line 6: int_vd_mps: \"x\" is not a finite number",
            ),
            (
                "\"open,0,0,0,0,0,0,1,1,1,0,0,0\n",
                "line 2: 1 fields, expected 13",
            ),
        ];
        for (body, expected) in cases {
            let e = run(body, Standard::Nmac).unwrap_err().to_string();
            assert!(e.contains(expected), "{e} lacks {expected}");
            assert!(e.starts_with("t.csv: "), "{e}");
        }
        let mut out = Vec::new();
        let bad = format!("{HEADER}\nok,0,0,0,0,0,0,1,1,1,0,0,0\nbad,x,0,0,0,0,0,1,1,1,0,0,0\n");
        probe(
            bad.as_bytes(),
            "t.csv",
            Standard::Nmac,
            &ProbeOptions::default(),
            &mut out,
        )
        .unwrap_err();
        assert!(out.is_empty(), "partial output");
        // Not UTF-8 at all.
        let mut input = format!("{HEADER}\nbad,0,0,0,0,0,0,1,1,1,0,0,").into_bytes();
        input.extend_from_slice(b"\xff\n");
        let e = probe(
            input.as_slice(),
            "t.csv",
            Standard::Nmac,
            &ProbeOptions::default(),
            &mut out,
        )
        .unwrap_err();
        assert!(
            e.to_string().ends_with("line 2: int_vd_mps: not UTF-8"),
            "{e}"
        );
    }

    #[test]
    fn an_unclosed_quote_does_not_hold_the_rest_of_the_input() {
        let rest = "x,0,0,0,0,0,0,1,1,1,0,0,0\n".repeat(200_000);
        let input = format!("{HEADER}\nok,0,0,0,0,0,0,1,1,1,0,0,0\n\n\"open,0{rest}");
        let mut out = Vec::new();
        let e = probe(
            input.as_bytes(),
            "t.csv",
            Standard::Nmac,
            &ProbeOptions::default(),
            &mut out,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv: line 4: a record longer than 1 MiB (an unclosed quote?)"
        );
        assert!(out.is_empty());
    }

    #[test]
    fn bad_headers() {
        for (input, expected) in [
            ("id,own_n_m\n", "t.csv: line 1: missing column \"own_e_m\""),
            ("", "t.csv: line 1: missing column \"id\""),
            (
                &format!("{HEADER},extra\n"),
                "t.csv: line 1: unknown column \"extra\"",
            ),
            (
                &format!("\n\n{HEADER},id\n"),
                "t.csv: line 3: column \"id\" appears twice",
            ),
        ] {
            let e = run_with(input, Standard::Nmac, &ProbeOptions::default()).unwrap_err();
            assert!(e.to_string().starts_with(expected), "{e}");
            assert!(e.is_bad_input());
        }
        for lookahead_s in [0.0, -1.0, f64::NAN] {
            let options = ProbeOptions {
                lookahead_s,
                ..ProbeOptions::default()
            };
            let e = run_with(HEADER, Standard::Nmac, &options).unwrap_err();
            assert!(matches!(e, ProbeError::Lookahead(_)), "{e}");
        }
    }

    #[test]
    fn ids_with_commas_quotes_and_line_breaks_are_quoted() {
        let out = run(
            "\"a,b\",0,0,0,0,0,0,9999,0,0,0,0,0\n\"say \"\"hi\"\"\",0,0,0,0,0,0,9999,0,0,0,0,0\n\"x\ny\",0,0,0,0,0,0,9999,0,0,0,0,0\n",
            Standard::Nmac,
        )
        .unwrap();
        assert!(out.contains("\n\"a,b\",nmac,false,false,,\n"), "{out}");
        assert!(
            out.contains("\n\"say \"\"hi\"\"\",nmac,false,false,,\n"),
            "{out}"
        );
        assert!(out.contains("\n\"x\ny\",nmac,false,false,,\n"), "{out}");
    }

    /// `n` rows of varied geometry, some with quoted ids.
    fn rows(n: usize) -> String {
        let mut text = String::new();
        for i in 0..n {
            let f = i as f64;
            let id = if i % 7 == 3 {
                format!("\"q,{i}\"")
            } else {
                format!("r{i}")
            };
            text.push_str(&format!(
                "{id},{},{},-100,32,0.5,0,{},{},{},{},{},{}\n",
                f % 100.0,
                (f * 7.0) % 50.0,
                3000.0 + (f * 13.0) % 4000.0,
                -1500.0 + (f * 17.0) % 3000.0,
                -150.0 + (f * 3.0) % 300.0,
                -60.0 + (f * 0.37) % 40.0,
                -20.0 + (f * 0.23) % 40.0,
                -3.0 + (f * 0.11) % 6.0,
            ));
        }
        text
    }

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        #[test]
        fn output_in_input_order_whatever_the_chunks_and_threads(
            n in 0usize..400,
            chunk_bytes in 1usize..5000,
            threads in 1usize..4,
            memory_bytes in prop_oneof![Just(0usize), Just(1 << 30), 0usize..20_000],
        ) {
            let input = format!("{HEADER}\n{}", rows(n));
            let reference = run_with(&input, Standard::Do365, &ProbeOptions::default()).unwrap();
            prop_assert_eq!(reference.lines().count(), n + 1);
            let options = ProbeOptions { chunk_bytes, memory_bytes, ..ProbeOptions::default() };
            let out = in_pool(threads, || run_with(&input, Standard::Do365, &options)).unwrap();
            prop_assert_eq!(out, reference);
        }

        #[test]
        fn a_bad_row_in_a_late_chunk_writes_nothing(
            n in 50usize..400,
            bad_at in 0.5f64..1.0,
            chunk_bytes in 64usize..2000,
            threads in 1usize..4,
        ) {
            let mut lines: Vec<String> = rows(n).lines().map(str::to_owned).collect();
            let bad = ((n as f64 * bad_at) as usize).min(n - 1);
            lines[bad] = lines[bad].replacen(",-100,", ",1e8,", 1);
            let input = format!("{HEADER}\n{}\n", lines.join("\n"));
            let options = ProbeOptions { chunk_bytes, memory_bytes: 512, ..ProbeOptions::default() };
            let mut out = Vec::new();
            let e = in_pool(threads, || probe(input.as_bytes(), "t.csv", Standard::Nmac, &options, &mut out)).unwrap_err();
            prop_assert!(out.is_empty());
            prop_assert_eq!(e.to_string(), format!("t.csv: line {}: own_d_m: 1e8 is outside ±1e7 m", bad + 2));
        }
    }
}
