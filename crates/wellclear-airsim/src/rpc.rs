//! msgpack-rpc over TCP, the wire protocol of AirSim's rpclib server.
//!
//! A request is `[0, id, method, params]`, a response `[1, id, error,
//! result]` and a notification `[2, method, params]`, each one msgpack value
//! with no framing of its own: the end of a message is the end of its value.
//! [`FrameReader`] therefore first *scans* the received bytes, without
//! allocating, until one whole value is there, and only then decodes it with
//! rmpv. Scanning resumes where it stopped, so a large frame arriving in many
//! small reads costs linear rather than quadratic time, and a declared length
//! above [`MAX_FRAME_BYTES`] or a nesting deeper than 32 is refused as soon as
//! its header arrives, before anything is allocated for it.
//!
//! [`RpcClient`] is the blocking client: one TCP connection with
//! `TCP_NODELAY` (every call is a small write whose reply we wait for, so
//! Nagle's delay would only add latency), ids counting from 0 and wrapping at
//! 2^30 like Python's msgpackrpc, replies matched by id.
//! [`RpcClient::call_async`] sends without waiting, as Python's `call_async`
//! does; its reply is read and dropped when a later call reads the stream.
//! Dropping is right for AirSim: `moveByVelocity` replies only when its
//! duration has elapsed or when the next command cancels it, so the bridge
//! sends a new command every step and never wants the old one's reply.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{IpAddr, SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

pub use rmpv::Value;

/// AirSim's rpc port (`ApiServerPort` in settings.json), also the port of
/// an address given without one.
pub const DEFAULT_PORT: u16 = 41451;

/// The largest frame accepted; a larger one is malformed. AirSim's replies
/// for the methods used here are a few hundred bytes.
pub const MAX_FRAME_BYTES: usize = 16 * 1024 * 1024;

/// The deepest nesting of arrays and maps accepted. AirSim's deepest reply,
/// `getMultirotorState`, nests 4 deep inside the response array.
const MAX_NESTING: usize = 32;

/// rmpv counts a level for every value and another for every container or
/// string body: this bound lets rmpv decode whatever the scanner accepted.
const RMPV_MAX_DEPTH: usize = 2 * MAX_NESTING + 4;

/// Python's msgpackrpc wraps its ids after 2^30.
const ID_WRAP: u32 = 1 << 30;

/// Async requests whose replies are still awaited are remembered up to this
/// many; beyond it the oldest are forgotten (a reply to one of them is then
/// an [`ProtocolError::UnknownId`]). Generous: AirSim answers every request.
const MAX_OUTSTANDING_ASYNC: usize = 4096;

/// One msgpack-rpc message.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// `[0, id, method, params]`: a call that expects a response.
    Request {
        /// Matches the response to the request.
        id: u32,
        /// The rpc method name, e.g. `"moveByVelocity"`.
        method: String,
        /// Positional arguments.
        params: Vec<Value>,
    },
    /// `[1, id, error, result]`: the answer to the request `id`.
    Response {
        /// The id of the request answered.
        id: u32,
        /// `Nil` on success; otherwise the error (rpclib sends a string).
        error: Value,
        /// The result (`Nil` for a void method).
        result: Value,
    },
    /// `[2, method, params]`: a call that expects no response.
    Notify {
        /// The rpc method name.
        method: String,
        /// Positional arguments.
        params: Vec<Value>,
    },
}

impl Message {
    /// The message as one msgpack value (an array).
    #[must_use]
    pub fn to_value(&self) -> Value {
        match self {
            Self::Request { id, method, params } => Value::Array(vec![
                Value::from(0),
                Value::from(*id),
                Value::from(method.as_str()),
                Value::Array(params.clone()),
            ]),
            Self::Response { id, error, result } => Value::Array(vec![
                Value::from(1),
                Value::from(*id),
                error.clone(),
                result.clone(),
            ]),
            Self::Notify { method, params } => Value::Array(vec![
                Value::from(2),
                Value::from(method.as_str()),
                Value::Array(params.clone()),
            ]),
        }
    }

    /// Reads a message from a decoded value, checking its shape.
    ///
    /// # Errors
    /// [`ProtocolError::NotRpc`] naming what is wrong: not an array, an
    /// unknown type, the wrong length, or a field of the wrong type.
    pub fn try_from_value(value: Value) -> Result<Self, ProtocolError> {
        let Value::Array(items) = value else {
            return Err(not_rpc(format!(
                "expected an array, got {}",
                kind_of(&value)
            )));
        };
        let kind = items.first().and_then(Value::as_u64);
        let mut items = items.into_iter();
        let _kind = items.next();
        match (kind, items.len()) {
            (Some(0), 3) => {
                let id = msg_id(items.next())?;
                let method = method_name(items.next())?;
                let params = params_of(items.next())?;
                Ok(Self::Request { id, method, params })
            }
            (Some(1), 3) => {
                let id = msg_id(items.next())?;
                let error = items.next().unwrap_or(Value::Nil);
                let result = items.next().unwrap_or(Value::Nil);
                Ok(Self::Response { id, error, result })
            }
            (Some(2), 2) => {
                let method = method_name(items.next())?;
                let params = params_of(items.next())?;
                Ok(Self::Notify { method, params })
            }
            (Some(k @ 0..=2), n) => Err(not_rpc(format!(
                "a message of type {k} has {} elements, expected {}",
                n + 1,
                if k == 2 { 3 } else { 4 }
            ))),
            (Some(k), _) => Err(not_rpc(format!("unknown message type {k}"))),
            (None, 0) => Err(not_rpc("empty array".to_owned())),
            (None, _) => Err(not_rpc(
                "message type is not a non-negative integer".to_owned(),
            )),
        }
    }

    /// Appends the message as one msgpack frame to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Self::Request { id, method, params } => encode_request(out, *id, method, params),
            Self::Response { id, error, result } => {
                out.push(0x94);
                out.push(0x01);
                write_value(out, &Value::from(*id));
                write_value(out, error);
                write_value(out, result);
            }
            Self::Notify { method, params } => {
                out.push(0x93);
                out.push(0x02);
                write_str(out, method);
                write_params(out, params);
            }
        }
    }
}

/// Appends `[0, id, method, params]` without building a [`Value`] for it.
fn encode_request(out: &mut Vec<u8>, id: u32, method: &str, params: &[Value]) {
    out.push(0x94);
    out.push(0x00);
    write_value(out, &Value::from(id));
    write_str(out, method);
    write_params(out, params);
}

fn write_params(out: &mut Vec<u8>, params: &[Value]) {
    match u8::try_from(params.len()) {
        Ok(len) if len < 16 => out.push(0x90 | len),
        _ => write_long_len(out, params.len(), 0xdc, 0xdd),
    }
    for param in params {
        write_value(out, param);
    }
}

fn write_value(out: &mut Vec<u8>, value: &Value) {
    // Writing into a Vec cannot fail: rmpv's only errors are the writer's.
    let _infallible = rmpv::encode::write_value(out, value);
}

/// Writes a msgpack str (never bin: AirSim's clients decode only str).
fn write_str(out: &mut Vec<u8>, text: &str) {
    match u8::try_from(text.len()) {
        Ok(len) if len < 32 => out.push(0xa0 | len),
        Ok(len) => out.extend_from_slice(&[0xd9, len]),
        Err(_) => write_long_len(out, text.len(), 0xda, 0xdb),
    }
    out.extend_from_slice(text.as_bytes());
}

/// Writes a 16-bit or 32-bit length with its marker.
fn write_long_len(out: &mut Vec<u8>, len: usize, marker16: u8, marker32: u8) {
    if let Ok(len16) = u16::try_from(len) {
        out.push(marker16);
        out.extend_from_slice(&len16.to_be_bytes());
    } else {
        // Over 4 GiB cannot happen for a frame a peer accepts (rmpv
        // truncates the same way).
        let len32 = u32::try_from(len).unwrap_or(u32::MAX);
        out.push(marker32);
        out.extend_from_slice(&len32.to_be_bytes());
    }
}

fn not_rpc(reason: String) -> ProtocolError {
    ProtocolError::NotRpc { reason }
}

fn msg_id(value: Option<Value>) -> Result<u32, ProtocolError> {
    value
        .as_ref()
        .and_then(Value::as_u64)
        .and_then(|id| u32::try_from(id).ok())
        .ok_or_else(|| not_rpc("message id is not a 32-bit unsigned integer".to_owned()))
}

fn method_name(value: Option<Value>) -> Result<String, ProtocolError> {
    match value {
        Some(Value::String(text)) => text
            .into_str()
            .ok_or_else(|| not_rpc("method name is not valid UTF-8".to_owned())),
        other => Err(not_rpc(format!(
            "method name is {}, expected a str",
            other.as_ref().map_or("missing", kind_of)
        ))),
    }
}

fn params_of(value: Option<Value>) -> Result<Vec<Value>, ProtocolError> {
    match value {
        Some(Value::Array(params)) => Ok(params),
        other => Err(not_rpc(format!(
            "params are {}, expected an array",
            other.as_ref().map_or("missing", kind_of)
        ))),
    }
}

/// The msgpack type of a value, for error messages.
pub(crate) fn kind_of(value: &Value) -> &'static str {
    match value {
        Value::Nil => "nil",
        Value::Boolean(_) => "a bool",
        Value::Integer(_) => "an integer",
        Value::F32(_) | Value::F64(_) => "a float",
        Value::String(_) => "a string",
        Value::Binary(_) => "binary",
        Value::Array(_) => "an array",
        Value::Map(_) => "a map",
        Value::Ext(..) => "an ext",
    }
}

/// Why received bytes are not a msgpack-rpc message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtocolError {
    /// The bytes are not msgpack.
    #[error("malformed msgpack: {reason}")]
    Malformed {
        /// What is wrong.
        reason: String,
    },
    /// A frame declares more than [`MAX_FRAME_BYTES`].
    #[error("msgpack frame of at least {bytes} bytes exceeds the limit of {max} bytes")]
    TooLarge {
        /// The frame's size so far (a lower bound).
        bytes: u64,
        /// [`MAX_FRAME_BYTES`].
        max: usize,
    },
    /// Arrays and maps nest deeper than the limit.
    #[error("msgpack nested deeper than {max} levels")]
    TooDeep {
        /// The nesting limit.
        max: usize,
    },
    /// Valid msgpack that is not a msgpack-rpc message.
    #[error("not a msgpack-rpc message: {reason}")]
    NotRpc {
        /// What is wrong.
        reason: String,
    },
    /// A response to an id that no request is waiting for.
    #[error("response to unknown request id {id}")]
    UnknownId {
        /// The id in the response.
        id: u32,
    },
}

/// Where the scan of the current frame stopped.
#[derive(Debug, Default)]
struct Scan {
    /// Offset, from the frame's start, of the next item to scan.
    pos: usize,
    /// Items still to come in each open array or map, innermost last.
    open: Vec<u64>,
    /// Whether the frame's first item was seen (an empty `open` then means done).
    started: bool,
}

/// What a marker announces.
enum Item {
    /// A scalar, string, binary or ext: header plus body, in bytes.
    Bytes(u64),
    /// An array or map: header bytes and how many items follow (a map's
    /// keys and values counted separately).
    Container { header: usize, items: u64 },
}

/// Incremental decoder: push received bytes, pop whole messages.
///
/// ```
/// use wellclear_airsim::rpc::{FrameReader, Message, Value};
/// let message = Message::Response { id: 7, error: Value::Nil, result: Value::from(true) };
/// let mut bytes = Vec::new();
/// message.encode(&mut bytes);
/// let mut reader = FrameReader::new();
/// reader.push(&bytes[..3]);
/// assert_eq!(reader.next_message(), Ok(None)); // incomplete: wait for more
/// reader.push(&bytes[3..]);
/// assert_eq!(reader.next_message(), Ok(Some(message)));
/// ```
#[derive(Default)]
pub struct FrameReader {
    buf: Vec<u8>,
    /// Start of the unconsumed bytes in `buf`.
    start: usize,
    scan: Scan,
}

impl std::fmt::Debug for FrameReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameReader")
            .field("buffered_bytes", &self.buffered_bytes())
            .finish_non_exhaustive()
    }
}

impl FrameReader {
    /// An empty reader.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        // Consumed bytes are dropped lazily, when they are most of the buffer,
        // so that many small frames in one read are not each memmoved.
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes pushed but not yet returned as messages.
    #[must_use]
    pub fn buffered_bytes(&self) -> usize {
        self.buf.len() - self.start
    }

    /// The next whole message, consuming its bytes; `Ok(None)` while the
    /// buffered bytes are an incomplete frame.
    ///
    /// # Errors
    /// A [`ProtocolError`] for bytes that are not msgpack-rpc. After a
    /// malformed, too large or too deep frame the stream is out of step and
    /// the reader keeps failing: drop the connection. A well-formed frame
    /// that is not an rpc message ([`ProtocolError::NotRpc`]) is consumed.
    pub fn next_message(&mut self) -> Result<Option<Message>, ProtocolError> {
        let Some(len) = self.scan_frame()? else {
            return Ok(None);
        };
        let frame = &self.buf[self.start..self.start + len];
        let mut rest = frame;
        let value =
            rmpv::decode::read_value_with_max_depth(&mut rest, RMPV_MAX_DEPTH).map_err(|err| {
                ProtocolError::Malformed {
                    reason: err.to_string(),
                }
            })?;
        if !rest.is_empty() {
            return Err(ProtocolError::Malformed {
                reason: "frame length disagrees with the decoder".to_owned(),
            });
        }
        self.start += len;
        self.scan = Scan::default();
        check_keys(&value)?;
        Message::try_from_value(value).map(Some)
    }

    /// Scans on from where the last call stopped; `Some(len)` once a whole
    /// value of `len` bytes is buffered.
    fn scan_frame(&mut self) -> Result<Option<usize>, ProtocolError> {
        let bytes = &self.buf[self.start..];
        let scan = &mut self.scan;
        loop {
            if scan.started && scan.open.is_empty() {
                return Ok(Some(scan.pos));
            }
            let Some(item) = parse_marker(&bytes[scan.pos.min(bytes.len())..])? else {
                return Ok(None);
            };
            let end = match item {
                Item::Bytes(n) => scan.pos as u64 + n,
                Item::Container { header, items } => {
                    // Every item takes at least one byte: refuse early.
                    (scan.pos + header) as u64 + items
                }
            };
            if end > MAX_FRAME_BYTES as u64 {
                return Err(ProtocolError::TooLarge {
                    bytes: end,
                    max: MAX_FRAME_BYTES,
                });
            }
            match item {
                Item::Bytes(n) => {
                    if end > bytes.len() as u64 {
                        return Ok(None);
                    }
                    scan.pos += n as usize;
                    start_item(scan);
                    end_item(scan);
                }
                Item::Container { header, items } => {
                    scan.pos += header;
                    start_item(scan);
                    if items == 0 {
                        end_item(scan);
                    } else if scan.open.len() >= MAX_NESTING {
                        return Err(ProtocolError::TooDeep { max: MAX_NESTING });
                    } else {
                        scan.open.push(items);
                    }
                }
            }
        }
    }
}

/// Counts one item against the innermost open container. A container
/// whose last item is itself a container stays open (at zero) until that
/// item ends, so that `open.len()` is the true nesting depth.
fn start_item(scan: &mut Scan) {
    scan.started = true;
    if let Some(left) = scan.open.last_mut() {
        *left = left.saturating_sub(1);
    }
}

/// Closes the containers that the item just ended completes.
fn end_item(scan: &mut Scan) {
    while scan.open.last() == Some(&0) {
        scan.open.pop();
    }
}

/// Reads the marker (and length field) at the start of `bytes`; `None` if
/// they are not all there yet.
fn parse_marker(bytes: &[u8]) -> Result<Option<Item>, ProtocolError> {
    let Some(&marker) = bytes.first() else {
        return Ok(None);
    };
    // Big-endian length of `n` bytes after the marker.
    let len_field = |n: usize| -> Option<u64> {
        let field = bytes.get(1..1 + n)?;
        Some(
            field
                .iter()
                .fold(0_u64, |acc, &b| (acc << 8) | u64::from(b)),
        )
    };
    let sized =
        |n: usize, extra: u64| len_field(n).map(|len| Item::Bytes(1 + n as u64 + extra + len));
    let container = |n: usize, per_entry: u64| {
        len_field(n).map(|len| Item::Container {
            header: 1 + n,
            items: len * per_entry,
        })
    };
    let item = match marker {
        0x00..=0x7f | 0xe0..=0xff | 0xc0 | 0xc2 | 0xc3 => Some(Item::Bytes(1)),
        0x80..=0x8f => Some(Item::Container {
            header: 1,
            items: u64::from(marker & 0x0f) * 2,
        }),
        0x90..=0x9f => Some(Item::Container {
            header: 1,
            items: u64::from(marker & 0x0f),
        }),
        0xa0..=0xbf => Some(Item::Bytes(1 + u64::from(marker & 0x1f))),
        0xc1 => {
            return Err(ProtocolError::Malformed {
                reason: "reserved marker 0xc1".to_owned(),
            });
        }
        0xc4 | 0xd9 => sized(1, 0),
        0xc5 | 0xda => sized(2, 0),
        0xc6 | 0xdb => sized(4, 0),
        // ext 8/16/32: length, then a type byte, then the body
        0xc7 => sized(1, 1),
        0xc8 => sized(2, 1),
        0xc9 => sized(4, 1),
        0xca | 0xce | 0xd2 => Some(Item::Bytes(5)),
        0xcb | 0xcf | 0xd3 => Some(Item::Bytes(9)),
        0xcc | 0xd0 => Some(Item::Bytes(2)),
        0xcd | 0xd1 => Some(Item::Bytes(3)),
        // fixext 1/2/4/8/16: type byte and body
        0xd4 => Some(Item::Bytes(3)),
        0xd5 => Some(Item::Bytes(4)),
        0xd6 => Some(Item::Bytes(6)),
        0xd7 => Some(Item::Bytes(10)),
        0xd8 => Some(Item::Bytes(18)),
        0xdc => container(2, 1),
        0xdd => container(4, 1),
        0xde => container(2, 2),
        0xdf => container(4, 2),
    };
    Ok(item)
}

/// AirSim's maps are keyed by field names: a key that is not a UTF-8 str
/// is a sender that does not speak AirSim's protocol.
fn check_keys(value: &Value) -> Result<(), ProtocolError> {
    match value {
        Value::Array(items) => items.iter().try_for_each(check_keys),
        Value::Map(entries) => entries.iter().try_for_each(|(key, value)| {
            if key.as_str().is_none() {
                return Err(not_rpc(format!(
                    "a map key is {}, expected a UTF-8 str",
                    kind_of(key)
                )));
            }
            check_keys(value)
        }),
        _ => Ok(()),
    }
}

/// A failed rpc call.
#[derive(Debug, thiserror::Error)]
pub enum RpcError {
    /// No connection could be made to `address`.
    #[error("cannot connect to {address}: {source}")]
    Connect {
        /// The address as given.
        address: String,
        /// Why (the last address tried, if it resolved to several).
        source: io::Error,
    },
    /// Reading or writing the connection failed.
    #[error("rpc connection failed: {0}")]
    Io(#[from] io::Error),
    /// No reply within the client's timeout.
    #[error("rpc call {method} timed out after {after_s} s")]
    TimedOut {
        /// The method called.
        method: String,
        /// The timeout, s.
        after_s: f64,
    },
    /// The peer closed the connection.
    #[error("rpc call {method}: the server closed the connection")]
    Closed {
        /// The method being called.
        method: String,
    },
    /// The peer sent something that is not msgpack-rpc.
    #[error("rpc protocol error: {0}")]
    Protocol(#[from] ProtocolError),
    /// The server answered with an error.
    #[error("rpc call {method} failed on the server: {message}")]
    Remote {
        /// The method called.
        method: String,
        /// The server's error (rpclib: `"rpclib: ..."`).
        message: String,
    },
}

/// What an [`RpcClient`] has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RpcStats {
    /// Requests sent, by [`RpcClient::call`] and [`RpcClient::call_async`].
    pub calls: u64,
    /// Replies to earlier async requests (or timed-out calls) read and
    /// dropped, error replies included.
    pub async_replies_dropped: u64,
    /// Of those, the ones that were errors.
    pub async_error_replies: u64,
    /// Requests and notifications from the server, ignored (AirSim sends
    /// none; Python's client ignores them too).
    pub server_messages_ignored: u64,
}

/// A blocking msgpack-rpc client over one TCP connection.
///
/// After an [`RpcError::Io`], [`RpcError::Protocol`] or
/// [`RpcError::Closed`] the connection is out of step or gone: connect
/// again. After [`RpcError::TimedOut`] of a reply it is still usable (the
/// late reply is dropped like an async one); after a timed-out write, which
/// may have sent part of a request, it is not.
pub struct RpcClient {
    stream: TcpStream,
    reader: FrameReader,
    /// Reused for every request, so that a call allocates nothing here.
    write_buf: Vec<u8>,
    read_buf: Vec<u8>,
    next_id: u32,
    timeout: Duration,
    /// Whether the socket's read timeout was shortened within a call and
    /// must be reset to `timeout`.
    read_timeout_shortened: bool,
    /// Ids of requests whose replies are to be dropped, oldest first.
    abandoned: VecDeque<u32>,
    stats: RpcStats,
}

impl std::fmt::Debug for RpcClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RpcClient")
            .field("peer", &self.stream.peer_addr().ok())
            .field("next_id", &self.next_id)
            .field("timeout", &self.timeout)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl RpcClient {
    /// Connects to `address`, `"host:port"` (e.g. `"127.0.0.1:41451"`,
    /// `"[::1]:41451"`) or a host alone, which gets [`DEFAULT_PORT`] as
    /// Python's client does; `""` is `127.0.0.1`, also as Python has it.
    /// Each resolved address is tried with `timeout`, which is also the
    /// timeout of every call (and of every write). Name resolution itself
    /// is the system's and has no timeout.
    ///
    /// # Errors
    /// [`RpcError::Connect`] if no address could be connected (or the
    /// timeout is zero).
    pub fn connect(address: &str, timeout: Duration) -> Result<Self, RpcError> {
        let fail = |source: io::Error| RpcError::Connect {
            address: address.to_owned(),
            source,
        };
        if timeout.is_zero() {
            return Err(fail(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout is zero",
            )));
        }
        let stream = connect_any(&resolve(address).map_err(fail)?, timeout).map_err(fail)?;
        stream.set_nodelay(true).map_err(fail)?;
        stream.set_read_timeout(Some(timeout)).map_err(fail)?;
        stream.set_write_timeout(Some(timeout)).map_err(fail)?;
        Ok(Self {
            stream,
            reader: FrameReader::new(),
            write_buf: Vec::with_capacity(1024),
            read_buf: vec![0; 64 * 1024],
            next_id: 0,
            timeout,
            read_timeout_shortened: false,
            abandoned: VecDeque::new(),
            stats: RpcStats::default(),
        })
    }

    /// Calls `method` and waits for its result (`Nil` for a void method).
    ///
    /// # Errors
    /// [`RpcError::Remote`] if the server answered an error, else the
    /// connection's errors.
    pub fn call(&mut self, method: &str, params: Vec<Value>) -> Result<Value, RpcError> {
        let id = self.send(method, &params)?;
        match self.wait_for(id, method) {
            Err(err @ RpcError::TimedOut { .. }) => {
                self.abandon(id);
                Err(err)
            }
            other => other,
        }
    }

    /// Sends without waiting; its reply is read (and dropped, an error
    /// reply counted) when a later call reads the stream. Returns the
    /// request's id.
    ///
    /// # Errors
    /// The connection's errors.
    pub fn call_async(&mut self, method: &str, params: Vec<Value>) -> Result<u32, RpcError> {
        let id = self.send(method, &params)?;
        self.abandon(id);
        Ok(id)
    }

    /// What the client has done so far.
    #[must_use]
    pub fn stats(&self) -> RpcStats {
        self.stats
    }

    /// The timeout of connecting and of every call.
    #[must_use]
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    fn send(&mut self, method: &str, params: &[Value]) -> Result<u32, RpcError> {
        let id = self.next_id;
        self.next_id = (self.next_id + 1) % ID_WRAP;
        self.write_buf.clear();
        encode_request(&mut self.write_buf, id, method, params);
        self.stream
            .write_all(&self.write_buf)
            .map_err(|err| io_error(err, method, self.timeout))?;
        self.stats.calls += 1;
        Ok(id)
    }

    fn abandon(&mut self, id: u32) {
        if self.abandoned.len() >= MAX_OUTSTANDING_ASYNC {
            self.abandoned.pop_front();
        }
        self.abandoned.push_back(id);
    }

    /// Reads until the reply to `id` arrives, dropping others.
    fn wait_for(&mut self, id: u32, method: &str) -> Result<Value, RpcError> {
        let deadline = Instant::now() + self.timeout;
        if self.read_timeout_shortened {
            self.stream.set_read_timeout(Some(self.timeout))?;
            self.read_timeout_shortened = false;
        }
        let mut first_read = true;
        loop {
            while let Some(message) = self.reader.next_message()? {
                if let Some(result) = self.handle(message, id, method)? {
                    return Ok(result);
                }
            }
            if !first_read {
                // Replies to other requests (or a trickle of bytes) must not
                // stretch the call beyond its timeout.
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Err(self.timed_out(method));
                }
                self.stream.set_read_timeout(Some(left))?;
                self.read_timeout_shortened = true;
            }
            first_read = false;
            self.read_some(method)?;
        }
    }

    /// Handles one message read while waiting for `id`: `Some(result)` if
    /// it is the reply.
    fn handle(
        &mut self,
        message: Message,
        id: u32,
        method: &str,
    ) -> Result<Option<Value>, RpcError> {
        match message {
            Message::Response {
                id: got,
                error,
                result,
            } if got == id => {
                if error.is_nil() {
                    Ok(Some(result))
                } else {
                    Err(RpcError::Remote {
                        method: method.to_owned(),
                        message: error_text(&error),
                    })
                }
            }
            Message::Response { id: got, error, .. } => {
                let Some(index) = self.abandoned.iter().position(|&a| a == got) else {
                    return Err(ProtocolError::UnknownId { id: got }.into());
                };
                self.abandoned.remove(index);
                self.stats.async_replies_dropped += 1;
                if !error.is_nil() {
                    self.stats.async_error_replies += 1;
                }
                Ok(None)
            }
            Message::Request { .. } | Message::Notify { .. } => {
                self.stats.server_messages_ignored += 1;
                Ok(None)
            }
        }
    }

    fn read_some(&mut self, method: &str) -> Result<(), RpcError> {
        loop {
            match self.stream.read(&mut self.read_buf) {
                Ok(0) => {
                    return Err(RpcError::Closed {
                        method: method.to_owned(),
                    });
                }
                Ok(n) => {
                    self.reader.push(&self.read_buf[..n]);
                    return Ok(());
                }
                Err(err) if err.kind() == io::ErrorKind::Interrupted => {}
                Err(err)
                    if matches!(
                        err.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    return Err(self.timed_out(method));
                }
                Err(err) => return Err(io_error(err, method, self.timeout)),
            }
        }
    }

    fn timed_out(&self, method: &str) -> RpcError {
        RpcError::TimedOut {
            method: method.to_owned(),
            after_s: self.timeout.as_secs_f64(),
        }
    }
}

/// A connection reset or broken pipe is the peer closing; a timed-out
/// write (the server reads nothing) is a time-out.
fn io_error(err: io::Error, method: &str, timeout: Duration) -> RpcError {
    match err.kind() {
        io::ErrorKind::ConnectionReset
        | io::ErrorKind::ConnectionAborted
        | io::ErrorKind::BrokenPipe => RpcError::Closed {
            method: method.to_owned(),
        },
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => RpcError::TimedOut {
            method: method.to_owned(),
            after_s: timeout.as_secs_f64(),
        },
        _ => RpcError::Io(err),
    }
}

/// rpclib sends its error as a string; anything else is shown as msgpack.
/// Either is kept on one line (a newline or other control character from
/// the server is escaped), as every error of this crate is.
fn error_text(error: &Value) -> String {
    let text = match error {
        Value::String(text) => text
            .as_str()
            .map_or_else(|| error.to_string(), str::to_owned),
        other => other.to_string(),
    };
    if !text.contains(char::is_control) {
        return text;
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The socket addresses of `address` (see [`RpcClient::connect`]).
fn resolve(address: &str) -> io::Result<Vec<SocketAddr>> {
    let address = address.trim();
    let addrs: Vec<SocketAddr> = if address.is_empty() {
        vec![SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT))]
    } else if let Ok(ip) = address.parse::<IpAddr>() {
        // A bare IPv6 address has colons but no port.
        vec![SocketAddr::new(ip, DEFAULT_PORT)]
    } else if address.contains(':') {
        address.to_socket_addrs()?.collect()
    } else {
        (address, DEFAULT_PORT).to_socket_addrs()?.collect()
    };
    if addrs.is_empty() {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            "the address resolved to nothing",
        ));
    }
    Ok(addrs)
}

fn connect_any(addrs: &[SocketAddr], timeout: Duration) -> io::Result<TcpStream> {
    let mut last = io::Error::new(io::ErrorKind::NotFound, "no address to connect to");
    for addr in addrs {
        match TcpStream::connect_timeout(addr, timeout) {
            Ok(stream) => return Ok(stream),
            Err(err) => last = err,
        }
    }
    Err(last)
}

/// A scripted msgpack-rpc server on a loopback port, for the tests of this
/// module and of [`crate::client`].
#[cfg(test)]
pub(crate) mod test_server {
    use std::io::{Read, Write};
    use std::net::{SocketAddr, TcpListener};
    use std::sync::{Arc, Mutex};
    use std::thread::JoinHandle;

    use super::{FrameReader, Message, Value};

    /// What the server does on a request.
    pub(crate) enum Action {
        /// Sends these messages.
        Send(Vec<Message>),
        /// Sends these bytes.
        Raw(Vec<u8>),
        /// Sends these messages one by one, each after a pause.
        Slowly(Vec<Message>, std::time::Duration),
        /// Sends nothing.
        Nothing,
        /// Closes the connection.
        Close,
    }

    /// The reply `[1, id, nil, result]`.
    pub(crate) fn ok(id: u32, result: Value) -> Message {
        Message::Response {
            id,
            error: Value::Nil,
            result,
        }
    }

    /// What the server received.
    #[derive(Default)]
    pub(crate) struct Received {
        pub(crate) requests: Vec<Message>,
        pub(crate) bytes: Vec<u8>,
    }

    /// The server's address, what it received and its thread.
    pub(crate) struct Server {
        pub(crate) address: SocketAddr,
        pub(crate) received: Arc<Mutex<Received>>,
        thread: Option<JoinHandle<()>>,
    }

    impl Server {
        /// Serves one connection, answering each request by `script`.
        pub(crate) fn spawn(mut script: impl FnMut(&Message) -> Action + Send + 'static) -> Self {
            let listener = TcpListener::bind("127.0.0.1:0").unwrap();
            let address = listener.local_addr().unwrap();
            let received = Arc::new(Mutex::new(Received::default()));
            let log = Arc::clone(&received);
            let thread = std::thread::spawn(move || {
                let Ok((mut stream, _)) = listener.accept() else {
                    return;
                };
                let mut reader = FrameReader::new();
                let mut buf = [0_u8; 4096];
                loop {
                    let n = match stream.read(&mut buf) {
                        Ok(0) | Err(_) => return,
                        Ok(n) => n,
                    };
                    log.lock().unwrap().bytes.extend_from_slice(&buf[..n]);
                    reader.push(&buf[..n]);
                    while let Ok(Some(request)) = reader.next_message() {
                        log.lock().unwrap().requests.push(request.clone());
                        let mut out = Vec::new();
                        match script(&request) {
                            Action::Send(messages) => {
                                messages.iter().for_each(|m| m.encode(&mut out))
                            }
                            Action::Raw(bytes) => out = bytes,
                            Action::Slowly(messages, pause) => {
                                for message in messages {
                                    std::thread::sleep(pause);
                                    let mut one = Vec::new();
                                    message.encode(&mut one);
                                    if stream.write_all(&one).is_err() {
                                        return;
                                    }
                                }
                            }
                            Action::Nothing => {}
                            Action::Close => return,
                        }
                        if stream.write_all(&out).is_err() {
                            return;
                        }
                    }
                }
            });
            Self {
                address,
                received,
                thread: Some(thread),
            }
        }

        pub(crate) fn address(&self) -> String {
            self.address.to_string()
        }

        pub(crate) fn requests(&self) -> Vec<Message> {
            self.received.lock().unwrap().requests.clone()
        }

        pub(crate) fn bytes(&self) -> Vec<u8> {
            self.received.lock().unwrap().bytes.clone()
        }

        /// Waits for the server thread (it ends when the client disconnects).
        pub(crate) fn join(mut self) {
            if let Some(thread) = self.thread.take() {
                thread.join().unwrap();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_server::{Action, Server, ok};
    use super::*;
    use proptest::prelude::*;

    fn request(id: u32, method: &str, params: Vec<Value>) -> Message {
        Message::Request {
            id,
            method: method.to_owned(),
            params,
        }
    }

    fn encoded(messages: &[Message]) -> Vec<u8> {
        let mut out = Vec::new();
        messages.iter().for_each(|m| m.encode(&mut out));
        out
    }

    /// Every message in `reader`, until incomplete or an error.
    fn drain(reader: &mut FrameReader) -> Result<Vec<Message>, ProtocolError> {
        let mut out = Vec::new();
        while let Some(message) = reader.next_message()? {
            out.push(message);
        }
        Ok(out)
    }

    fn decode_all(bytes: &[u8]) -> Result<Vec<Message>, ProtocolError> {
        let mut reader = FrameReader::new();
        reader.push(bytes);
        drain(&mut reader)
    }

    fn state_reply(id: u32) -> Message {
        ok(id, crate::types::MultirotorState::default().to_value_f32())
    }

    fn sample_messages() -> Vec<Message> {
        vec![
            request(0, "ping", vec![]),
            request(
                1,
                "moveByVelocity",
                vec![Value::F64(1.0), Value::from(2), Value::from("Drone1")],
            ),
            state_reply(1),
            Message::Response {
                id: 2,
                error: Value::from("rpclib: boom"),
                result: Value::Nil,
            },
            Message::Notify {
                method: "tick".to_owned(),
                params: vec![Value::Binary(vec![1, 2, 3])],
            },
            request(3, &"m".repeat(300), vec![Value::from("s".repeat(70_000))]),
        ]
    }

    #[test]
    fn encode_matches_to_value() {
        for message in sample_messages() {
            let mut via_value = Vec::new();
            rmpv::encode::write_value(&mut via_value, &message.to_value()).unwrap();
            assert_eq!(
                encoded(std::slice::from_ref(&message)),
                via_value,
                "{message:?}"
            );
            assert_eq!(Message::try_from_value(message.to_value()), Ok(message));
        }
    }

    #[test]
    fn frames_split_at_every_byte() {
        let messages = sample_messages()[..5].to_vec();
        let bytes = encoded(&messages);
        for split in 0..=bytes.len() {
            let mut reader = FrameReader::new();
            reader.push(&bytes[..split]);
            let mut got = drain(&mut reader).unwrap();
            reader.push(&bytes[split..]);
            got.extend(drain(&mut reader).unwrap());
            assert_eq!(got, messages, "split at {split}");
            assert_eq!(reader.buffered_bytes(), 0);
        }
    }

    #[test]
    fn frames_byte_by_byte_and_large() {
        let messages = sample_messages();
        let bytes = encoded(&messages);
        let mut reader = FrameReader::new();
        let mut got = Vec::new();
        for byte in &bytes {
            reader.push(std::slice::from_ref(byte));
            got.extend(drain(&mut reader).unwrap());
        }
        assert_eq!(got, messages);
        assert_eq!(decode_all(&bytes).unwrap(), messages);
    }

    #[test]
    fn not_msgpack_rpc_is_named() {
        let cases: Vec<(Value, &str)> = vec![
            (Value::from(5), "expected an array, got an integer"),
            (Value::Array(vec![]), "empty array"),
            (
                Value::Array(vec![Value::from(3), Value::Nil, Value::Nil]),
                "unknown message type 3",
            ),
            (
                Value::Array(vec![Value::from(0), Value::from(1), Value::from("m")]),
                "type 0 has 3 elements, expected 4",
            ),
            (
                Value::Array(vec![Value::from(2), Value::from("m")]),
                "type 2 has 2 elements, expected 3",
            ),
            (
                Value::Array(vec![
                    Value::from(0),
                    Value::from(-1),
                    Value::from("m"),
                    Value::Array(vec![]),
                ]),
                "message id",
            ),
            (
                Value::Array(vec![
                    Value::from(1),
                    Value::from(1_u64 << 32),
                    Value::Nil,
                    Value::Nil,
                ]),
                "message id",
            ),
            (
                Value::Array(vec![
                    Value::from(0),
                    Value::from(1),
                    Value::from(5),
                    Value::Array(vec![]),
                ]),
                "method name is an integer",
            ),
            (
                Value::Array(vec![Value::from(2), Value::from("m"), Value::Nil]),
                "params are nil",
            ),
            (
                Value::Array(vec![Value::from("x"), Value::Nil, Value::Nil]),
                "not a non-negative integer",
            ),
        ];
        for (value, why) in cases {
            let mut bytes = Vec::new();
            rmpv::encode::write_value(&mut bytes, &value).unwrap();
            let err = decode_all(&bytes).unwrap_err();
            assert!(
                matches!(&err, ProtocolError::NotRpc { reason } if reason.contains(why)),
                "{value}: {err}"
            );
        }
    }

    #[test]
    fn map_keys_must_be_str() {
        let params = vec![Value::Map(vec![(
            Value::from("ok"),
            Value::Map(vec![(Value::from(1), Value::Nil)]),
        )])];
        let err = decode_all(&encoded(&[request(0, "m", params)])).unwrap_err();
        assert_eq!(
            err,
            ProtocolError::NotRpc {
                reason: "a map key is an integer, expected a UTF-8 str".to_owned()
            }
        );
        let params = vec![Value::Map(vec![(Value::Binary(b"k".to_vec()), Value::Nil)])];
        assert!(decode_all(&encoded(&[request(0, "m", params)])).is_err());
    }

    #[test]
    fn invalid_utf8_method_is_refused() {
        // [0, 0, str "\xff", []]
        let err = decode_all(&[0x94, 0x00, 0x00, 0xa1, 0xff, 0x90]).unwrap_err();
        assert_eq!(
            err,
            ProtocolError::NotRpc {
                reason: "method name is not valid UTF-8".to_owned()
            }
        );
    }

    #[test]
    fn garbage_is_malformed() {
        let err = decode_all(&[0xc1, 0x00]).unwrap_err();
        assert!(matches!(err, ProtocolError::Malformed { .. }), "{err}");
        // the reserved marker inside a valid-looking request
        let err = decode_all(&[0x94, 0x00, 0x00, 0xa1, b'm', 0x91, 0xc1]).unwrap_err();
        assert!(matches!(err, ProtocolError::Malformed { .. }), "{err}");
        // HTTP is not msgpack-rpc: 'G' is the positive fixint 71
        let err = decode_all(b"GET / HTTP/1.1\r\n").unwrap_err();
        assert!(matches!(err, ProtocolError::NotRpc { .. }), "{err}");
    }

    #[test]
    fn huge_declared_lengths_are_refused_at_once() {
        for header in [
            &[0xdd, 0xff, 0xff, 0xff, 0xff][..],   // array32 of 4 G items
            &[0xdf, 0x80, 0x00, 0x00, 0x00],       // map32 of 2 G entries
            &[0xdb, 0x7f, 0xff, 0xff, 0xff],       // str32 of 2 GiB
            &[0xc6, 0x01, 0x00, 0x00, 0x00],       // bin32 of 16 MiB + header
            &[0xc9, 0xff, 0xff, 0xff, 0xff, 0x01], // ext32 of 4 GiB
            &[0x94, 0x01, 0x00, 0xc0, 0xdb, 0xff, 0xff, 0xff, 0xff],
        ] {
            let err = decode_all(header).unwrap_err();
            assert!(
                matches!(
                    err,
                    ProtocolError::TooLarge {
                        max: MAX_FRAME_BYTES,
                        ..
                    }
                ),
                "{header:x?}: {err}"
            );
        }
        // A large but allowed declaration waits for its bytes without
        // allocating them: the reader holds only what was pushed.
        let mut reader = FrameReader::new();
        reader.push(&[0xc6, 0x00, 0xf0, 0x00, 0x00, 1, 2, 3]);
        assert_eq!(reader.next_message(), Ok(None));
        assert_eq!(reader.buffered_bytes(), 8);
        let mut reader = FrameReader::new();
        reader.push(&[0xdd, 0x00, 0x10, 0x00, 0x00, 0xc0, 0xc0]);
        assert_eq!(reader.next_message(), Ok(None));
    }

    /// `depth` nested one-element arrays around a string, inside a request.
    fn nested_request(depth: usize) -> Message {
        let mut value = Value::from("leaf");
        for level in 0..depth {
            value = if level % 2 == 0 {
                Value::Array(vec![value])
            } else {
                Value::Map(vec![(Value::from("k"), value)])
            };
        }
        request(0, "m", vec![value])
    }

    #[test]
    fn nesting_up_to_the_limit_decodes() {
        // The message array and params array are two levels.
        let deepest = nested_request(MAX_NESTING - 2);
        assert_eq!(
            decode_all(&encoded(std::slice::from_ref(&deepest))).unwrap(),
            vec![deepest]
        );
        let err = decode_all(&encoded(&[nested_request(MAX_NESTING - 1)])).unwrap_err();
        assert_eq!(err, ProtocolError::TooDeep { max: MAX_NESTING });
    }

    #[test]
    fn depth_bombs_are_refused() {
        let arrays = vec![0x91_u8; 1_000_000];
        assert_eq!(
            decode_all(&arrays).unwrap_err(),
            ProtocolError::TooDeep { max: MAX_NESTING }
        );
        let maps: Vec<u8> = std::iter::repeat_n([0x81_u8, 0xa1, b'k'], 100_000)
            .flatten()
            .collect();
        assert_eq!(
            decode_all(&maps).unwrap_err(),
            ProtocolError::TooDeep { max: MAX_NESTING }
        );
    }

    #[test]
    fn consumed_bytes_are_released() {
        let bytes = encoded(&[request(0, "ping", vec![])]);
        let mut reader = FrameReader::new();
        for _ in 0..10_000 {
            reader.push(&bytes);
            assert!(reader.next_message().unwrap().is_some());
        }
        assert_eq!(reader.buffered_bytes(), 0);
        assert!(reader.buf.len() <= 2 * bytes.len());
    }

    fn any_value() -> impl Strategy<Value = Value> {
        let leaf = prop_oneof![
            Just(Value::Nil),
            any::<bool>().prop_map(Value::from),
            any::<i64>().prop_map(Value::from),
            any::<u64>().prop_map(Value::from),
            (-1e300..1e300_f64).prop_map(Value::F64),
            (-1e30..1e30_f32).prop_map(Value::F32),
            ".{0,40}".prop_map(|s: String| Value::from(s)),
            proptest::collection::vec(any::<u8>(), 0..40).prop_map(Value::Binary),
            (any::<i8>(), proptest::collection::vec(any::<u8>(), 0..20))
                .prop_map(|(t, d)| Value::Ext(t, d)),
        ];
        leaf.prop_recursive(4, 64, 8, |inner| {
            prop_oneof![
                proptest::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
                proptest::collection::vec((".{0,10}", inner), 0..8).prop_map(|entries| Value::Map(
                    entries
                        .into_iter()
                        .map(|(k, v)| (Value::from(k), v))
                        .collect()
                )),
            ]
        })
    }

    fn any_message() -> impl Strategy<Value = Message> {
        let params = || proptest::collection::vec(any_value(), 0..6);
        prop_oneof![
            (any::<u32>(), "[a-zA-Z]{0,40}", params())
                .prop_map(|(id, method, params)| Message::Request { id, method, params }),
            (any::<u32>(), any_value(), any_value())
                .prop_map(|(id, error, result)| Message::Response { id, error, result }),
            ("[a-zA-Z]{0,40}", params())
                .prop_map(|(method, params)| Message::Notify { method, params }),
        ]
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic(
            bytes in proptest::collection::vec(any::<u8>(), 0..600),
            chunk in 1_usize..64,
        ) {
            let mut reader = FrameReader::new();
            'feed: for piece in bytes.chunks(chunk) {
                reader.push(piece);
                loop {
                    match reader.next_message() {
                        Ok(Some(_)) => {}
                        Ok(None) => break,
                        Err(_) => break 'feed,
                    }
                }
            }
        }

        #[test]
        fn messages_round_trip(
            messages in proptest::collection::vec(any_message(), 1..4),
            split in any::<prop::sample::Index>(),
        ) {
            let bytes = encoded(&messages);
            let split = split.index(bytes.len() + 1);
            let mut reader = FrameReader::new();
            reader.push(&bytes[..split]);
            let mut got = drain(&mut reader).unwrap();
            reader.push(&bytes[split..]);
            got.extend(drain(&mut reader).unwrap());
            prop_assert_eq!(got, messages);
            prop_assert_eq!(reader.buffered_bytes(), 0);
        }
    }

    #[test]
    fn resolves_addresses_like_python() {
        let port_of = |a: &str| {
            resolve(a)
                .unwrap()
                .iter()
                .map(SocketAddr::port)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            resolve("").unwrap(),
            vec![SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT))]
        );
        assert_eq!(
            resolve("127.0.0.1:5").unwrap(),
            vec![SocketAddr::from(([127, 0, 0, 1], 5))]
        );
        assert_eq!(
            resolve("10.0.0.2").unwrap(),
            vec![SocketAddr::from(([10, 0, 0, 2], DEFAULT_PORT))]
        );
        assert_eq!(
            resolve("::1").unwrap(),
            vec!["[::1]:41451".parse::<SocketAddr>().unwrap()]
        );
        assert_eq!(
            resolve("[::1]:7").unwrap(),
            vec!["[::1]:7".parse::<SocketAddr>().unwrap()]
        );
        assert!(port_of("localhost").iter().all(|&p| p == DEFAULT_PORT));
        assert!(resolve("127.0.0.1:notaport").is_err());
    }

    #[test]
    fn connect_refused_names_the_address() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let address = format!("127.0.0.1:{port}");
        let err = RpcClient::connect(&address, Duration::from_millis(200)).unwrap_err();
        assert!(
            matches!(&err, RpcError::Connect { address: a, .. } if *a == address),
            "{err}"
        );
        assert!(
            err.to_string()
                .starts_with(&format!("cannot connect to {address}: "))
        );
        let err = RpcClient::connect(&address, Duration::ZERO).unwrap_err();
        assert!(matches!(err, RpcError::Connect { .. }));
    }

    fn client(server: &Server) -> RpcClient {
        RpcClient::connect(&server.address(), Duration::from_millis(2000)).unwrap()
    }

    fn id_of(message: &Message) -> u32 {
        match message {
            Message::Request { id, .. } | Message::Response { id, .. } => *id,
            Message::Notify { .. } => u32::MAX,
        }
    }

    #[test]
    fn call_returns_the_result_and_ids_count_up() {
        let server = Server::spawn(|m| Action::Send(vec![ok(id_of(m), Value::from(id_of(m)))]));
        let mut rpc = client(&server);
        for expected in 0..3_u32 {
            assert_eq!(rpc.call("ping", vec![]).unwrap(), Value::from(expected));
        }
        assert_eq!(
            rpc.stats(),
            RpcStats {
                calls: 3,
                ..RpcStats::default()
            }
        );
        rpc.next_id = ID_WRAP - 1;
        assert_eq!(rpc.call("ping", vec![]).unwrap(), Value::from(ID_WRAP - 1));
        assert_eq!(rpc.next_id, 0);
        drop(rpc);
        let requests = server.requests();
        assert_eq!(requests[0], request(0, "ping", vec![]));
        server.join();
    }

    #[test]
    fn async_replies_are_dropped_and_counted_out_of_order() {
        // id 0 and 1 async; the server answers 1 (an error) before 0, both
        // only when the sync call 2 comes, and after the reply to 2 a notify.
        let server = Server::spawn(|m| match id_of(m) {
            2 => Action::Send(vec![
                Message::Response {
                    id: 1,
                    error: Value::from("rpclib: cancelled"),
                    result: Value::Nil,
                },
                Message::Request {
                    id: 99,
                    method: "hello".to_owned(),
                    params: vec![],
                },
                ok(0, Value::from(false)),
                ok(2, Value::from("state")),
            ]),
            3 => Action::Send(vec![
                Message::Notify {
                    method: "n".to_owned(),
                    params: vec![],
                },
                ok(3, Value::from(true)),
            ]),
            _ => Action::Nothing,
        });
        let mut rpc = client(&server);
        assert_eq!(
            rpc.call_async("moveByVelocity", vec![Value::F64(1.0)])
                .unwrap(),
            0
        );
        assert_eq!(
            rpc.call_async("moveByVelocity", vec![Value::F64(2.0)])
                .unwrap(),
            1
        );
        assert_eq!(
            rpc.call("getMultirotorState", vec![]).unwrap(),
            Value::from("state")
        );
        assert_eq!(rpc.call("ping", vec![]).unwrap(), Value::from(true));
        let stats = rpc.stats();
        assert_eq!(
            stats,
            RpcStats {
                calls: 4,
                async_replies_dropped: 2,
                async_error_replies: 1,
                server_messages_ignored: 2
            }
        );
        assert!(rpc.abandoned.is_empty());
    }

    #[test]
    fn remote_errors_name_the_method() {
        let server = Server::spawn(|m| {
            Action::Send(vec![Message::Response {
                id: id_of(m),
                error: Value::from("rpclib: boom"),
                result: Value::Nil,
            }])
        });
        let mut rpc = client(&server);
        let err = rpc.call("ERRTEST", vec![]).unwrap_err();
        assert!(
            matches!(&err, RpcError::Remote { method, message }
                if method == "ERRTEST" && message == "rpclib: boom"),
            "{err}"
        );
        assert_eq!(
            err.to_string(),
            "rpc call ERRTEST failed on the server: rpclib: boom"
        );
        assert_eq!(error_text(&Value::Array(vec![Value::from(1)])), "[1]");
    }

    #[test]
    fn a_multi_line_server_error_is_one_line() {
        let text = error_text(&Value::from("rpclib: boom\nat line 2\r\tend"));
        assert_eq!(text, "rpclib: boom\\nat line 2\\r\\tend");
        assert_eq!(text.lines().count(), 1);
    }

    #[test]
    fn time_out_then_the_late_reply_is_dropped() {
        // The first call is never answered in time; the server answers it
        // together with the second.
        let server = Server::spawn(|m| match id_of(m) {
            0 => Action::Nothing,
            id => Action::Send(vec![ok(0, Value::from(true)), ok(id, Value::from(7))]),
        });
        let mut rpc = RpcClient::connect(&server.address(), Duration::from_millis(200)).unwrap();
        let start = Instant::now();
        let err = rpc.call("takeoff", vec![]).unwrap_err();
        let waited = start.elapsed();
        assert!(
            matches!(&err, RpcError::TimedOut { method, after_s }
                if method == "takeoff" && *after_s == 0.2),
            "{err}"
        );
        assert_eq!(err.to_string(), "rpc call takeoff timed out after 0.2 s");
        assert!(
            waited >= Duration::from_millis(190) && waited < Duration::from_millis(1500),
            "{waited:?}"
        );
        assert_eq!(rpc.call("ping", vec![]).unwrap(), Value::from(7));
        assert_eq!(rpc.stats().async_replies_dropped, 1);
    }

    #[test]
    fn a_trickle_of_other_replies_does_not_stretch_the_timeout() {
        // The server answers the 50 async calls one every 20 ms, never the
        // sync one.
        let server = Server::spawn(|m| match id_of(m) {
            50 => Action::Slowly(
                (0..50).map(|id| ok(id, Value::Nil)).collect(),
                Duration::from_millis(20),
            ),
            _ => Action::Nothing,
        });
        let mut rpc = RpcClient::connect(&server.address(), Duration::from_millis(300)).unwrap();
        for _ in 0..50 {
            rpc.call_async("moveByVelocity", vec![]).unwrap();
        }
        let start = Instant::now();
        let err = rpc.call("ping", vec![]).unwrap_err();
        assert!(matches!(err, RpcError::TimedOut { .. }), "{err}");
        assert!(start.elapsed() < Duration::from_millis(1000));
    }

    #[test]
    fn closed_connection_names_the_method() {
        let server = Server::spawn(|_| Action::Close);
        let mut rpc = client(&server);
        let err = rpc.call("ping", vec![]).unwrap_err();
        assert!(
            matches!(&err, RpcError::Closed { method } if method == "ping"),
            "{err}"
        );
        server.join();
        // Writing to the closed socket fails too (reset or broken pipe),
        // or the read sees the end.
        let err = rpc.call("getServerVersion", vec![]).unwrap_err();
        assert!(
            matches!(&err, RpcError::Closed { method } if method == "getServerVersion"),
            "{err}"
        );
    }

    #[test]
    fn garbage_replies_are_protocol_errors() {
        let server = Server::spawn(|_| Action::Raw(vec![0xc1, 0xc1, 0xc1]));
        let err = client(&server).call("ping", vec![]).unwrap_err();
        assert!(
            matches!(err, RpcError::Protocol(ProtocolError::Malformed { .. })),
            "{err}"
        );

        let server = Server::spawn(|_| Action::Raw(b"HTTP/1.1 400 Bad Request\r\n\r\n".to_vec()));
        let err = client(&server).call("ping", vec![]).unwrap_err();
        assert!(
            matches!(err, RpcError::Protocol(ProtocolError::NotRpc { .. })),
            "{err}"
        );

        let server = Server::spawn(|_| Action::Send(vec![ok(12345, Value::Nil)]));
        let err = client(&server).call("ping", vec![]).unwrap_err();
        assert!(
            matches!(
                err,
                RpcError::Protocol(ProtocolError::UnknownId { id: 12345 })
            ),
            "{err}"
        );
    }
}
