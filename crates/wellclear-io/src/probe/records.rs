//! Byte-level CSV records for the probe: the dialect the `csv` crate reads
//! by default (which the probe used before), at the speed of a scan.
//!
//! - Fields are separated by `,`; a record ends at `\n`, `\r\n` or a lone
//!   `\r`; empty lines are skipped.
//! - A field that starts with `"` is quoted: it may hold `,`, line breaks
//!   and `""` (one `"`); text after its closing quote is kept. A `"` later
//!   in a field is an ordinary byte.
//! - Fields are trimmed of ASCII whitespace (after unquoting).
//! - Line numbers count every line break, inside quotes too, so an error
//!   names the physical line its record starts on.
//!
//! Input is cut into chunks of whole records ([`split_point`]) that are
//! parsed independently ([`Records`]).

use std::io::{self, Read};

/// The end of the last whole record in `block`, which starts at a record
/// boundary: the position after its last line break outside quotes. A lone
/// `\r` at the very end does not count (a `\n` may follow it in the next
/// block). `None` when the block holds no whole record yet.
pub(super) fn split_point(block: &[u8]) -> Option<usize> {
    if memchr::memchr(b'"', block).is_none() {
        // No quotes, the usual case: the last line break ends a record.
        if let Some(i) = memchr::memrchr(b'\n', block) {
            return Some(i + 1);
        }
        let before_last = &block[..block.len().saturating_sub(1)];
        return memchr::memrchr(b'\r', before_last).map(|i| i + 1);
    }
    split_point_quoted(block)
}

/// [`split_point`] for a block with quotes: tracks where fields start and
/// which quotes open or close a quoted field.
fn split_point_quoted(block: &[u8]) -> Option<usize> {
    let mut last = None;
    let mut at_field_start = true;
    let mut in_quotes = false;
    let mut after_closing_quote = false;
    for (i, &b) in block.iter().enumerate() {
        if in_quotes {
            if b == b'"' {
                in_quotes = false;
                after_closing_quote = true;
            }
            continue;
        }
        if after_closing_quote {
            after_closing_quote = false;
            if b == b'"' {
                // `""`: a literal quote, still inside.
                in_quotes = true;
                continue;
            }
        }
        match b {
            b'"' if at_field_start => {
                in_quotes = true;
                at_field_start = false;
            }
            b',' => at_field_start = true,
            b'\n' => {
                at_field_start = true;
                last = Some(i + 1);
            }
            b'\r' => {
                at_field_start = true;
                if block.get(i + 1).is_some_and(|&next| next != b'\n') {
                    last = Some(i + 1);
                }
            }
            _ => at_field_start = false,
        }
    }
    last
}

/// What [`ChunkReader::next_chunk`] filled in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Chunk {
    /// Whole records (the last chunk may end without a line break).
    Records,
    /// A record longer than the limit (an unclosed quote, usually): the
    /// chunk holds its first bytes.
    TooLong,
    /// The input is exhausted.
    End,
}

/// Reads the input in chunks of whole records.
pub(super) struct ChunkReader<R> {
    input: R,
    carry: Vec<u8>,
    chunk_bytes: usize,
    max_record_bytes: usize,
    at_end: bool,
}

impl<R: Read> ChunkReader<R> {
    /// Chunks of about `chunk_bytes`; a record longer than
    /// `max_record_bytes` is refused.
    pub(super) fn new(input: R, chunk_bytes: usize, max_record_bytes: usize) -> Self {
        Self {
            input,
            carry: Vec::new(),
            chunk_bytes: chunk_bytes.max(1),
            max_record_bytes,
            at_end: false,
        }
    }

    /// Fills `chunk` (cleared first) with the next whole records: at least
    /// `chunk_bytes` of them unless the input ends, more when a record
    /// crosses that size.
    pub(super) fn next_chunk(&mut self, chunk: &mut Vec<u8>) -> io::Result<Chunk> {
        chunk.clear();
        chunk.append(&mut self.carry);
        let mut target = self.chunk_bytes.max(chunk.len() + 1);
        loop {
            if !self.at_end && chunk.len() < target {
                let want = target - chunk.len();
                let got = (&mut self.input).take(want as u64).read_to_end(chunk)?;
                self.at_end = got < want;
            }
            if self.at_end {
                return Ok(if chunk.is_empty() {
                    Chunk::End
                } else {
                    Chunk::Records
                });
            }
            if let Some(end) = split_point(chunk) {
                self.carry.extend_from_slice(&chunk[end..]);
                chunk.truncate(end);
                return Ok(Chunk::Records);
            }
            if chunk.len() > self.max_record_bytes {
                return Ok(Chunk::TooLong);
            }
            // One record is longer than the chunk: read on.
            target = target.saturating_mul(2);
        }
    }
}

/// A field of a [`Record`]: a range of the chunk, or of the record's
/// unquoted copy for quoted fields.
#[derive(Clone, Copy, Debug)]
struct Field {
    start: usize,
    end: usize,
    unquoted: bool,
}

/// The fields of one record, reused from record to record (no allocation
/// once warm).
#[derive(Debug, Default)]
pub(super) struct Record {
    fields: Vec<Field>,
    unquoted: Vec<u8>,
}

impl Record {
    /// Number of fields.
    pub(super) fn len(&self) -> usize {
        self.fields.len()
    }

    /// Field `i` (trimmed, unquoted), read from the `chunk` it was parsed
    /// from.
    pub(super) fn get<'a>(&'a self, chunk: &'a [u8], i: usize) -> &'a [u8] {
        let f = self.fields[i];
        let source = if f.unquoted { &self.unquoted } else { chunk };
        &source[f.start..f.end]
    }

    fn clear(&mut self) {
        self.fields.clear();
        self.unquoted.clear();
    }
}

/// The records of a chunk, in order.
pub(super) struct Records<'a> {
    bytes: &'a [u8],
    pos: usize,
    line_breaks: u64,
}

impl<'a> Records<'a> {
    /// Records of `bytes`, which starts at a record boundary.
    pub(super) fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            pos: 0,
            line_breaks: 0,
        }
    }

    /// Line breaks passed so far.
    pub(super) fn line_breaks(&self) -> u64 {
        self.line_breaks
    }

    /// Bytes consumed so far.
    pub(super) fn position(&self) -> usize {
        self.pos
    }

    /// Ends a record that a caller read itself, at `end`: its line break
    /// (if any) is consumed and counted.
    pub(super) fn end_record_at(&mut self, end: usize) {
        self.pos = end;
        if self.pos < self.bytes.len() {
            self.line_break();
        }
    }

    /// Skips empty lines; the number of line breaks before the next record.
    pub(super) fn skip_empty_lines(&mut self) -> u64 {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b != b'\n' && b != b'\r' {
                break;
            }
            self.line_break();
        }
        self.line_breaks
    }

    /// Reads the next record into `record`: the number of line breaks
    /// before it (its line is that + 1), or `None` at the end.
    pub(super) fn next_record(&mut self, record: &mut Record) -> Option<u64> {
        let line_breaks = self.skip_empty_lines();
        if self.pos == self.bytes.len() {
            return None;
        }
        record.clear();
        loop {
            let field = if self.bytes.get(self.pos) == Some(&b'"') {
                self.quoted_field(&mut record.unquoted)
            } else {
                let start = self.pos;
                self.pos = self.unquoted_end(start);
                trimmed(self.bytes, start, self.pos, false)
            };
            record.fields.push(field);
            match self.bytes.get(self.pos) {
                Some(b',') => self.pos += 1,
                Some(_) => {
                    self.line_break();
                    break;
                }
                None => break,
            }
        }
        Some(line_breaks)
    }

    /// Consumes the line break at `pos`: `\n`, `\r\n` or `\r`.
    fn line_break(&mut self) {
        if self.bytes[self.pos] == b'\r' && self.bytes.get(self.pos + 1) == Some(&b'\n') {
            self.pos += 1;
        }
        self.pos += 1;
        self.line_breaks += 1;
    }

    /// The end of an unquoted run from `start`: the next separator or line
    /// break.
    fn unquoted_end(&self, start: usize) -> usize {
        self.bytes[start..]
            .iter()
            .position(|&b| matches!(b, b',' | b'\n' | b'\r'))
            .map_or(self.bytes.len(), |n| start + n)
    }

    /// A field starting with `"`, unquoted into `copy`. An unclosed quote
    /// runs to the end of the input, as in the `csv` crate.
    fn quoted_field(&mut self, copy: &mut Vec<u8>) -> Field {
        let start = copy.len();
        self.pos += 1;
        loop {
            let rest = &self.bytes[self.pos..];
            let Some(n) = memchr::memchr(b'"', rest) else {
                self.line_breaks += count_line_breaks(rest);
                copy.extend_from_slice(rest);
                self.pos = self.bytes.len();
                break;
            };
            self.line_breaks += count_line_breaks(&rest[..n]);
            copy.extend_from_slice(&rest[..n]);
            self.pos += n + 1;
            if self.bytes.get(self.pos) == Some(&b'"') {
                copy.push(b'"');
                self.pos += 1;
                continue;
            }
            // Closed: anything up to the separator is kept.
            let end = self.unquoted_end(self.pos);
            copy.extend_from_slice(&self.bytes[self.pos..end]);
            self.pos = end;
            break;
        }
        trimmed(copy, start, copy.len(), true)
    }
}

/// Line breaks in `bytes`: each `\n`, and each `\r` not followed by `\n`.
fn count_line_breaks(bytes: &[u8]) -> u64 {
    let mut count = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' || (b == b'\r' && bytes.get(i + 1) != Some(&b'\n')) {
            count += 1;
        }
    }
    count
}

/// `bytes[start..end]` without leading and trailing ASCII whitespace.
fn trimmed(bytes: &[u8], mut start: usize, mut end: usize, unquoted: bool) -> Field {
    while start < end && bytes[start].is_ascii_whitespace() {
        start += 1;
    }
    while end > start && bytes[end - 1].is_ascii_whitespace() {
        end -= 1;
    }
    Field {
        start,
        end,
        unquoted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every record of `text` as (line, fields).
    fn parse(text: &str) -> Vec<(u64, Vec<String>)> {
        let mut records = Records::new(text.as_bytes());
        let mut record = Record::default();
        let mut out = Vec::new();
        while let Some(breaks) = records.next_record(&mut record) {
            let fields = (0..record.len())
                .map(|i| String::from_utf8_lossy(record.get(text.as_bytes(), i)).into_owned())
                .collect();
            out.push((breaks + 1, fields));
        }
        out
    }

    fn rec(line: u64, fields: &[&str]) -> (u64, Vec<String>) {
        (line, fields.iter().map(|f| f.to_string()).collect())
    }

    #[test]
    fn fields_lines_and_terminators() {
        assert_eq!(
            parse("a,b\n c , d \r\ne,\rf"),
            [
                rec(1, &["a", "b"]),
                rec(2, &["c", "d"]),
                rec(3, &["e", ""]),
                rec(4, &["f"])
            ]
        );
        // Empty lines are skipped but counted; a line of spaces is a record.
        assert_eq!(
            parse("\n\na\r\n\r\n  \nb\n\n"),
            [rec(3, &["a"]), rec(5, &[""]), rec(6, &["b"])]
        );
        assert!(parse("").is_empty());
    }

    #[test]
    fn quoting_as_the_csv_crate() {
        assert_eq!(
            parse("\"a,b\",\"say \"\"hi\"\"\", \"x\" \n"),
            [rec(1, &["a,b", "say \"hi\"", "\"x\""])]
        );
        // Text after the closing quote is kept; a later quote is a byte.
        assert_eq!(parse("\"ab\"cd,a\"b\n"), [rec(1, &["abcd", "a\"b"])]);
        // Line breaks inside quotes belong to the field and are counted.
        assert_eq!(
            parse("\"two\nlines\",x\n\"cr\rhere\"\ny"),
            [
                rec(1, &["two\nlines", "x"]),
                rec(3, &["cr\rhere"]),
                rec(5, &["y"])
            ]
        );
        // Trimmed after unquoting; an unclosed quote runs to the end.
        assert_eq!(
            parse("\"  a \"\n\"open,b\nc"),
            [rec(1, &["a"]), rec(2, &["open,b\nc"])]
        );
    }

    #[test]
    fn split_points_fall_between_records() {
        assert_eq!(split_point(b"a,b\nc,d\ne"), Some(8));
        assert_eq!(split_point(b"a,b\r\nc"), Some(5));
        // A lone \r at the end may be the first half of \r\n.
        assert_eq!(split_point(b"a\rb\r"), Some(2));
        assert_eq!(split_point(b"abc"), None);
        // Line breaks inside quotes are not boundaries.
        assert_eq!(split_point(b"\"a\nb\",c\n\"d\ne"), Some(8));
        assert_eq!(split_point(b"\"a\nb"), None);
        // `""` stays inside; a quote later in a field opens nothing.
        assert_eq!(split_point(b"\"a\"\"\nb\"\nc"), Some(8));
        assert_eq!(split_point(b"a\"b\nc\"d\ne"), Some(8));
    }

    #[test]
    fn chunks_are_whole_records_whatever_their_size() {
        let text = "id,x\n\"a\nb\",1\r\nc,2\rd,3\n\n\"e,\"\"f\",4\ng,5";
        let expected = parse(text);
        for chunk_bytes in 1..text.len() + 2 {
            let mut reader = ChunkReader::new(text.as_bytes(), chunk_bytes, 1 << 20);
            let mut chunk = Vec::new();
            let mut got = Vec::new();
            let mut line_base = 0;
            while reader.next_chunk(&mut chunk).unwrap() == Chunk::Records {
                let chunk_text = std::str::from_utf8(&chunk).unwrap();
                let mut records = Records::new(chunk.as_slice());
                let mut record = Record::default();
                while let Some(breaks) = records.next_record(&mut record) {
                    let fields = (0..record.len())
                        .map(|i| {
                            String::from_utf8_lossy(record.get(chunk_text.as_bytes(), i))
                                .into_owned()
                        })
                        .collect();
                    got.push((line_base + breaks + 1, fields));
                }
                line_base += records.line_breaks();
            }
            assert_eq!(got, expected, "chunks of {chunk_bytes} bytes");
        }
    }

    #[test]
    fn a_record_beyond_the_limit_is_refused() {
        let text = format!("a,b\n\"{}", "x".repeat(1000));
        let mut reader = ChunkReader::new(text.as_bytes(), 8, 64);
        let mut chunk = Vec::new();
        assert_eq!(reader.next_chunk(&mut chunk).unwrap(), Chunk::Records);
        assert_eq!(chunk, b"a,b\n");
        assert_eq!(reader.next_chunk(&mut chunk).unwrap(), Chunk::TooLong);
    }
}
