//! The stand-in's sockets and threads: one thread accepts, one per
//! connection reads requests and writes replies, one ticks the clock.
//!
//! The world, the pending tasks' routes and the finished replies waiting
//! for their connection live behind one mutex ([`Core`]). A connection
//! reads with a short timeout, so that between reads it can write the
//! replies of tasks that finished meanwhile (pipelining, out of order).

use std::collections::HashMap;
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use super::dispatch::{Outcome, dispatch};
use super::drone::TaskId;
use super::world::World;
use super::{Faults, StandInOptions};
use crate::client::ServerFlavour;
use crate::rpc::{FrameReader, Message, Value};

/// How long a connection waits for bytes before looking for finished
/// replies (the latency of a pending reply).
const POLL: Duration = Duration::from_millis(2);
/// How often the clock ticks when running.
const TICK: Duration = Duration::from_millis(2);
/// How long a write may block before the connection is dropped.
const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// What `garbage_after_calls` answers: a reserved msgpack marker (0xc1)
/// then text, malformed from its first byte.
pub(crate) const GARBAGE: &[u8] = b"\xc1 this is not msgpack-rpc\n";
/// The most method names [`StandIn::calls`] keeps: a peer may call without
/// end (the count the faults go by is kept apart and never stops).
const MAX_LOGGED_CALLS: usize = 1 << 20;
/// A logged method name is cut to this many bytes: a peer may send a name
/// of megabytes.
const MAX_LOGGED_METHOD_BYTES: usize = 64;

/// A connection's number.
type ConnId = u64;

/// A reply waiting for its connection, and how long to hold it back.
type Reply = (Message, Option<Duration>);

/// What the threads share under one lock.
struct Core {
    world: World,
    /// Where a pending task's answer goes: connection, request id, delay.
    routes: HashMap<TaskId, (ConnId, u32, Option<Duration>)>,
    /// Finished replies not yet taken by their connection.
    outboxes: HashMap<ConnId, Vec<Reply>>,
    /// Methods received, in order (the first [`MAX_LOGGED_CALLS`]).
    calls: Vec<String>,
    /// Requests and notifies received, for the faults.
    call_count: usize,
}

impl Core {
    /// Sends the answers of finished tasks to their connections' outboxes.
    fn route_finished(&mut self) {
        for (task, answer) in self.world.take_finished() {
            let Some((conn, id, delay)) = self.routes.remove(&task) else {
                continue;
            };
            if let Some(outbox) = self.outboxes.get_mut(&conn) {
                let reply = Message::Response {
                    id,
                    error: Value::Nil,
                    result: Value::from(answer),
                };
                outbox.push((reply, delay));
            }
        }
    }
}

/// Everything the threads share.
struct Shared {
    core: Mutex<Core>,
    /// Set by shutdown, or by `vanish_after_calls`: every thread ends.
    stop: AtomicBool,
    flavour: ServerFlavour,
    clock_speed: f64,
    faults: Faults,
    malformed: AtomicUsize,
    next_conn: AtomicUsize,
}

impl Shared {
    /// The core, even if a thread panicked holding it (it is then still
    /// consistent enough for a test server: keep serving).
    fn core(&self) -> MutexGuard<'_, Core> {
        self.core.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

/// A running stand-in server (threads inside); stops on
/// [`StandIn::shutdown`] or drop.
pub struct StandIn {
    local_addr: SocketAddr,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for StandIn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StandIn")
            .field("local_addr", &self.local_addr)
            .finish_non_exhaustive()
    }
}

impl StandIn {
    /// Binds `address` (`127.0.0.1:0` picks a free port) and serves the
    /// world of `options` on background threads.
    ///
    /// # Errors
    /// The bind's error, or `InvalidInput` for options that make no world
    /// (a duplicate or empty vehicle name, a non-finite pose, more than 256
    /// vehicles, a clock speed that is not finite and positive).
    pub fn spawn(address: &str, options: StandInOptions) -> std::io::Result<StandIn> {
        let invalid = |message: String| std::io::Error::new(ErrorKind::InvalidInput, message);
        if !(options.clock_speed.is_finite() && options.clock_speed > 0.0) {
            return Err(invalid(format!(
                "clock speed {} must be finite and > 0",
                options.clock_speed
            )));
        }
        let placement = |(name, pose): &(String, crate::types::Pose)| {
            let q = &pose.orientation;
            let orientation = nalgebra::Quaternion::new(q.w_val, q.x_val, q.y_val, q.z_val);
            (name.clone(), pose.position_ned_m(), orientation)
        };
        let vehicles: Vec<_> = options.vehicles.iter().map(placement).collect();
        let objects: Vec<_> = options.objects.iter().map(placement).collect();
        let world = World::new(&vehicles, &objects).map_err(invalid)?;
        let listener = TcpListener::bind(address)?;
        listener.set_nonblocking(true)?;
        let local_addr = listener.local_addr()?;
        let shared = Arc::new(Shared {
            core: Mutex::new(Core {
                world,
                routes: HashMap::new(),
                outboxes: HashMap::new(),
                calls: Vec::new(),
                call_count: 0,
            }),
            stop: AtomicBool::new(false),
            flavour: options.flavour,
            clock_speed: options.clock_speed,
            faults: options.faults,
            malformed: AtomicUsize::new(0),
            next_conn: AtomicUsize::new(0),
        });
        let accept = {
            let shared = Arc::clone(&shared);
            thread::Builder::new()
                .name("standin-accept".to_owned())
                .spawn(move || accept_loop(&listener, &shared))?
        };
        let ticker = {
            let shared = Arc::clone(&shared);
            thread::Builder::new()
                .name("standin-clock".to_owned())
                .spawn(move || tick_loop(&shared))?
        };
        Ok(StandIn {
            local_addr,
            shared,
            threads: vec![accept, ticker],
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The methods received so far (requests and notifies, every
    /// connection), in order: the first 2^20 of them, each name cut to 64
    /// bytes.
    pub fn calls(&self) -> Vec<String> {
        self.shared.core().calls.clone()
    }

    /// How many connections were closed for sending bytes that are not
    /// msgpack-rpc requests.
    pub fn malformed_connections(&self) -> usize {
        self.shared.malformed.load(Ordering::SeqCst)
    }

    /// Whether it still listens (false after `vanish_after_calls` struck).
    pub fn is_serving(&self) -> bool {
        !self.shared.stopped()
    }

    /// Stops listening, closes every connection and joins the threads
    /// (also on drop).
    pub fn shutdown(self) {}
}

impl Drop for StandIn {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for thread in self.threads.drain(..) {
            // A thread that panicked has nothing left to clean up.
            let _ = thread.join();
        }
    }
}

/// Accepts connections until stopped, then drops the listener (no longer
/// listening) and joins the connections' threads.
fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    let mut connections = Vec::new();
    while !shared.stopped() {
        match listener.accept() {
            Ok((stream, _)) => {
                let shared = Arc::clone(shared);
                let conn = shared.next_conn.fetch_add(1, Ordering::SeqCst) as ConnId;
                let spawned = thread::Builder::new()
                    .name(format!("standin-conn-{conn}"))
                    .spawn(move || serve(stream, conn, &shared));
                if let Ok(handle) = spawned {
                    connections.push(handle);
                }
                connections.retain(|h: &JoinHandle<()>| !h.is_finished());
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => thread::sleep(POLL),
            // A connection that failed before it was accepted: go on.
            Err(_) => thread::sleep(POLL),
        }
    }
    for handle in connections {
        let _ = handle.join();
    }
}

/// Advances the running clock at `clock_speed` × wall time until stopped.
fn tick_loop(shared: &Shared) {
    let mut last = Instant::now();
    while !shared.stopped() {
        thread::sleep(TICK);
        let now = Instant::now();
        let wall_s = now.duration_since(last).as_secs_f64();
        last = now;
        let mut core = shared.core();
        if !core.world.paused() {
            core.world.advance_s(wall_s * shared.clock_speed);
            core.route_finished();
        }
    }
}

/// What to do after a message.
enum Next {
    /// Write these bytes (maybe none) and go on.
    Write(Vec<u8>),
    /// Close this connection.
    Close,
}

/// Serves one connection until it closes, sends garbage, or the server
/// stops.
fn serve(mut stream: TcpStream, conn: ConnId, shared: &Shared) {
    shared.core().outboxes.insert(conn, Vec::new());
    // Where an accepted socket inherits the listener's non-blocking mode
    // (the BSDs, macOS), reads would spin and writes fail: block, with
    // the timeouts below.
    if stream.set_nonblocking(false).is_ok()
        && stream.set_nodelay(true).is_ok()
        && stream.set_read_timeout(Some(POLL)).is_ok()
        && stream.set_write_timeout(Some(WRITE_TIMEOUT)).is_ok()
    {
        let _ = connection_loop(&mut stream, conn, shared);
    }
    let mut core = shared.core();
    core.outboxes.remove(&conn);
    core.routes.retain(|_, (c, _, _)| *c != conn);
}

/// The read-dispatch-write loop of [`serve`]; `Err` ends it.
fn connection_loop(stream: &mut TcpStream, conn: ConnId, shared: &Shared) -> Result<(), ()> {
    let mut reader = FrameReader::new();
    let mut held: Vec<(Instant, Vec<u8>)> = Vec::new();
    let mut buf = vec![0_u8; 64 * 1024];
    while !shared.stopped() {
        match stream.read(&mut buf) {
            Ok(0) => return Ok(()),
            Ok(n) => reader.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) => {}
            Err(_) => return Err(()),
        }
        let mut out = Vec::new();
        loop {
            match reader.next_message() {
                Ok(None) => break,
                Ok(Some(message)) => match handle(message, conn, shared) {
                    Next::Write(bytes) => out.extend_from_slice(&bytes),
                    Next::Close => return Err(()),
                },
                Err(_) => {
                    shared.malformed.fetch_add(1, Ordering::SeqCst);
                    return Err(());
                }
            }
        }
        collect_finished(conn, shared, &mut out, &mut held);
        if !out.is_empty() {
            stream.write_all(&out).map_err(|_| ())?;
        }
    }
    Ok(())
}

/// Appends to `out` the finished replies of `conn` that are due; replies
/// to hold back (`delay_on`) wait in `held` until their time.
fn collect_finished(
    conn: ConnId,
    shared: &Shared,
    out: &mut Vec<u8>,
    held: &mut Vec<(Instant, Vec<u8>)>,
) {
    let replies = shared
        .core()
        .outboxes
        .get_mut(&conn)
        .map(std::mem::take)
        .unwrap_or_default();
    let now = Instant::now();
    for (reply, delay) in replies {
        let mut bytes = Vec::new();
        reply.encode(&mut bytes);
        match delay {
            // A delay past the end of `Instant` never comes: not sent.
            Some(delay) => held.extend(now.checked_add(delay).map(|due| (due, bytes))),
            None => out.extend_from_slice(&bytes),
        }
    }
    // In order of their time: a later-delayed reply may overtake none.
    held.sort_by_key(|(due, _)| *due);
    let due = held.iter().take_while(|(at, _)| *at <= now).count();
    for (_, bytes) in held.drain(..due) {
        out.extend_from_slice(&bytes);
    }
}

/// Runs one message under the lock: the bytes to write, or close.
fn handle(message: Message, conn: ConnId, shared: &Shared) -> Next {
    let (id, method, params) = match message {
        Message::Request { id, method, params } => (Some(id), method, params),
        Message::Notify { method, params } => (None, method, params),
        // A response sent to a server is a peer out of step.
        Message::Response { .. } => {
            shared.malformed.fetch_add(1, Ordering::SeqCst);
            return Next::Close;
        }
    };
    let mut core = shared.core();
    core.call_count += 1;
    if core.calls.len() < MAX_LOGGED_CALLS {
        core.calls.push(logged_name(&method));
    }
    let count = core.call_count;
    let faults = &shared.faults;
    if faults.vanish_after_calls.is_some_and(|n| count > n) {
        shared.stop.store(true, Ordering::SeqCst);
        return Next::Close;
    }
    let Some(id) = id else {
        // A notify: run it, answer nothing.
        let _ = dispatch(&mut core.world, shared.flavour, &method, &params);
        core.route_finished();
        return Next::Write(Vec::new());
    };
    if faults.garbage_after_calls.is_some_and(|n| count > n) {
        return Next::Write(GARBAGE.to_vec());
    }
    let delay = faults
        .delay_on
        .as_ref()
        .filter(|(m, _)| *m == method)
        .and_then(|(_, s)| Duration::try_from_secs_f64(*s).ok());
    let answer = if faults.error_on.as_deref() == Some(method.as_str()) {
        Err(fault_message(&method, params.len()))
    } else {
        match dispatch(&mut core.world, shared.flavour, &method, &params) {
            Ok(Outcome::Now(result)) => Ok(result),
            Ok(Outcome::Later(task)) => {
                core.routes.insert(task, (conn, id, delay));
                core.route_finished();
                return Next::Write(Vec::new());
            }
            Err(e) => Err(e.message(&method, params.len())),
        }
    };
    core.route_finished();
    let reply = match answer {
        Ok(result) => Message::Response {
            id,
            error: Value::Nil,
            result,
        },
        Err(text) => Message::Response {
            id,
            error: Value::from(text),
            result: Value::Nil,
        },
    };
    if let Some(outbox) = core.outboxes.get_mut(&conn) {
        outbox.push((reply, delay));
    }
    Next::Write(Vec::new())
}

/// `method` cut to at most [`MAX_LOGGED_METHOD_BYTES`], at a character
/// boundary.
fn logged_name(method: &str) -> String {
    let mut end = method.len().min(MAX_LOGGED_METHOD_BYTES);
    while !method.is_char_boundary(end) {
        end -= 1;
    }
    method[..end].to_owned()
}

/// The error `error_on` answers, in rpclib's form.
fn fault_message(method: &str, argc: usize) -> String {
    super::args::CallError::Exception("fault injected by the stand-in (error_on)".to_owned())
        .message(method, argc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logged_names_are_cut_at_a_character_boundary() {
        assert_eq!(logged_name("ping"), "ping");
        let long = "é".repeat(MAX_LOGGED_METHOD_BYTES);
        let cut = logged_name(&long);
        assert_eq!(cut.len(), MAX_LOGGED_METHOD_BYTES);
        assert!(long.starts_with(&cut));
        let odd = format!("x{long}");
        assert_eq!(logged_name(&odd).len(), MAX_LOGGED_METHOD_BYTES - 1);
    }
}
