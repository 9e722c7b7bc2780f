//! The connections to the autopilot, spelt as the `mavlink` crate and
//! MAVProxy spell them, over `std::net` (and the `serialport` crate).
//!
//! | Address | What it does |
//! |---|---|
//! | `udpin:0.0.0.0:14540` | binds the address; replies to the last peer heard from |
//! | `udpout:127.0.0.1:14580` | binds an ephemeral port, connected to the address (only its datagrams arrive) |
//! | `tcpout:127.0.0.1:5760` | connects to the address |
//! | `tcpin:0.0.0.0:5760` | listens on the address and accepts one client |
//! | `serial:/dev/ttyACM0:57600` | opens the serial port at the baud rate (8N1, no flow control): a byte stream, as TCP |
//!
//! Hosts are IP literals (IPv6 in brackets, `udpin:[::1]:14540`) or
//! `localhost` (127.0.0.1): no name resolution, so that a link never waits
//! on DNS.

use std::io::{ErrorKind, Read, Write};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::time::{Duration, Instant};

/// The largest datagram (and TCP read) [`Link::recv`] takes at once.
pub const MAX_READ_BYTES: usize = 65_536;

/// How long a TCP send may block before it is an error: a peer that does
/// not read for that long is gone in all but name.
const WRITE_TIMEOUT: Duration = Duration::from_secs(1);

/// The shortest read timeout: the sockets refuse a zero one.
const MIN_READ_TIMEOUT: Duration = Duration::from_millis(1);

/// How often a `tcpin` listener looks for its client.
const ACCEPT_POLL: Duration = Duration::from_millis(5);

/// Where the link goes (see the [module](self) table).
///
/// ```
/// use wellclear_mavlink::link::LinkAddress;
/// let address: LinkAddress = "udpout:localhost:14580".parse()?;
/// assert_eq!(address.to_string(), "udpout:127.0.0.1:14580");
/// let err = "udp:1.2.3.4:5".parse::<LinkAddress>().unwrap_err();
/// assert!(err.reason.starts_with("unknown scheme"));
/// # Ok::<(), wellclear_mavlink::link::LinkAddressError>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LinkAddress {
    /// UDP, bound to this address, answering the last peer heard from.
    UdpIn(SocketAddr),
    /// UDP, from an ephemeral port to this address.
    UdpOut(SocketAddr),
    /// TCP, listening on this address for one client.
    TcpIn(SocketAddr),
    /// TCP, connecting to this address.
    TcpOut(SocketAddr),
    /// A serial port at a baud rate.
    Serial {
        /// The device, e.g. `/dev/ttyACM0`.
        path: String,
        /// The baud rate, e.g. 57600.
        baud: u32,
    },
}

/// A connection text that is not a [`LinkAddress`]: the text and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid connection {text:?}: {reason}")]
pub struct LinkAddressError {
    /// The text as given.
    pub text: String,
    /// What is wrong with it, e.g. `missing port`.
    pub reason: String,
}

impl std::str::FromStr for LinkAddress {
    type Err = LinkAddressError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let fail = |reason: String| LinkAddressError {
            text: text.to_owned(),
            reason,
        };
        let Some((scheme, rest)) = text.split_once(':') else {
            return Err(fail(
                "missing scheme (udpin:, udpout:, tcpin:, tcpout: or serial:)".to_owned(),
            ));
        };
        let address = match scheme {
            "udpin" => Self::UdpIn(parse_socket(rest).map_err(fail)?),
            "udpout" => Self::UdpOut(parse_socket(rest).map_err(fail)?),
            "tcpin" => Self::TcpIn(parse_socket(rest).map_err(fail)?),
            "tcpout" => Self::TcpOut(parse_socket(rest).map_err(fail)?),
            "serial" => parse_serial(rest).map_err(fail)?,
            _ => {
                return Err(fail(format!(
                    "unknown scheme {scheme:?} (expected udpin, udpout, tcpin, tcpout or serial)"
                )));
            }
        };
        Ok(address)
    }
}

/// `HOST:PORT` with HOST an IP literal (IPv6 in brackets) or `localhost`.
fn parse_socket(text: &str) -> Result<SocketAddr, String> {
    let Some((host, port)) = text.rsplit_once(':').filter(|(_, port)| !port.is_empty()) else {
        return Err("missing port".to_owned());
    };
    let port: u16 = port
        .parse()
        .map_err(|_| format!("bad port {port:?} (a number from 0 to 65535)"))?;
    let ip = if host == "localhost" {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        let bare = host
            .strip_prefix('[')
            .and_then(|h| h.strip_suffix(']'))
            .unwrap_or(host);
        let ip: IpAddr = bare
            .parse()
            .map_err(|_| format!("bad host {host:?} (an IP address or localhost)"))?;
        // An IPv6 address must be bracketed, else its colons and the
        // port's are ambiguous.
        if ip.is_ipv6() && bare == host {
            return Err(format!(
                "bad host {host:?} (write IPv6 addresses in brackets)"
            ));
        }
        ip
    };
    Ok(SocketAddr::new(ip, port))
}

/// `PATH:BAUD`.
fn parse_serial(text: &str) -> Result<LinkAddress, String> {
    let Some((path, baud)) = text.rsplit_once(':') else {
        return Err("missing baud (serial:PATH:BAUD)".to_owned());
    };
    if path.is_empty() {
        return Err("missing path (serial:PATH:BAUD)".to_owned());
    }
    let baud: u32 = baud
        .parse()
        .map_err(|_| format!("baud {baud:?} is not a number"))?;
    Ok(LinkAddress::Serial {
        path: path.to_owned(),
        baud,
    })
}

impl std::fmt::Display for LinkAddress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::UdpIn(address) => write!(f, "udpin:{address}"),
            Self::UdpOut(address) => write!(f, "udpout:{address}"),
            Self::TcpIn(address) => write!(f, "tcpin:{address}"),
            Self::TcpOut(address) => write!(f, "tcpout:{address}"),
            Self::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

/// Why a link could not be opened or used; each names the address.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The operating system refused (or a `tcpin` client did not come in
    /// time: [`ErrorKind::TimedOut`]).
    #[error("{address}: {source}")]
    Io {
        /// The link's address, as [`LinkAddress`] displays it.
        address: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The TCP peer closed (or reset) the connection.
    #[error("{address}: the peer closed the connection")]
    Closed {
        /// The link's address.
        address: String,
    },
}

/// The socket under a [`Link`].
enum Socket {
    Udp(UdpSocket),
    Tcp(TcpStream),
    /// A serial port (8N1, no flow control): a byte stream like TCP, which
    /// never "closes" (a cable pulled is silence, handled by the
    /// companion's link-lost failsafe; a device gone is an I/O error).
    Serial(Box<dyn serialport::SerialPort>),
}

/// An open connection: whole datagrams (UDP) or a byte stream (TCP).
pub struct Link {
    address: LinkAddress,
    socket: Socket,
    /// `udpin`: the last peer heard from; `udpout`: the connected peer.
    peer: Option<SocketAddr>,
}

impl Link {
    /// Opens the link. `connect_timeout` bounds a `tcpout` connection and
    /// how long `tcpin` waits for its client.
    ///
    /// # Errors
    /// [`LinkError::Io`] if a socket cannot be bound, connected or accepted
    /// in time, or a serial port cannot be opened.
    pub fn open(address: &LinkAddress, connect_timeout: Duration) -> Result<Self, LinkError> {
        let io = |source: std::io::Error| LinkError::Io {
            address: address.to_string(),
            source,
        };
        let (socket, peer) = match address {
            LinkAddress::UdpIn(local) => (Socket::Udp(UdpSocket::bind(local).map_err(io)?), None),
            LinkAddress::UdpOut(remote) => {
                let any: IpAddr = if remote.is_ipv4() {
                    Ipv4Addr::UNSPECIFIED.into()
                } else {
                    std::net::Ipv6Addr::UNSPECIFIED.into()
                };
                let socket = UdpSocket::bind(SocketAddr::new(any, 0)).map_err(io)?;
                socket.connect(remote).map_err(io)?;
                (Socket::Udp(socket), Some(*remote))
            }
            LinkAddress::TcpOut(remote) => {
                let timeout = connect_timeout.max(MIN_READ_TIMEOUT);
                let stream = TcpStream::connect_timeout(remote, timeout).map_err(io)?;
                (Socket::Tcp(stream), None)
            }
            LinkAddress::TcpIn(local) => (
                Socket::Tcp(accept_one(local, connect_timeout).map_err(io)?),
                None,
            ),
            LinkAddress::Serial { path, baud } => {
                let port = serialport::new(path, *baud)
                    .timeout(MIN_READ_TIMEOUT)
                    .open()
                    .map_err(|e| io(e.into()))?;
                (Socket::Serial(port), None)
            }
        };
        if let Socket::Tcp(stream) = &socket {
            // Small frames at 20 Hz: send each at once.
            stream.set_nodelay(true).map_err(io)?;
            stream.set_write_timeout(Some(WRITE_TIMEOUT)).map_err(io)?;
        }
        Ok(Self {
            address: address.clone(),
            socket,
            peer,
        })
    }

    /// The address the link was opened with.
    pub fn address(&self) -> &LinkAddress {
        &self.address
    }

    /// Whether reads give whole datagrams (UDP) rather than a stream (TCP):
    /// tells [`Wire::decode_datagram`](crate::wire::Wire::decode_datagram)
    /// from [`Wire::decode_stream`](crate::wire::Wire::decode_stream).
    pub fn is_datagram(&self) -> bool {
        matches!(self.socket, Socket::Udp(_))
    }

    /// Clears `buffer` and fills it with what arrives within `timeout` (one
    /// datagram, or what one TCP read gives, at most [`MAX_READ_BYTES`]);
    /// returns the count, 0 if nothing came. A `udpin` link remembers the
    /// sender as the peer to reply to. An ICMP "port unreachable" on UDP
    /// (the peer not up yet) is nothing received, not an error.
    ///
    /// # Errors
    /// [`LinkError::Closed`] when the TCP peer has closed the connection;
    /// [`LinkError::Io`] for other socket errors.
    pub fn recv(&mut self, timeout: Duration, buffer: &mut Vec<u8>) -> Result<usize, LinkError> {
        buffer.clear();
        buffer.resize(MAX_READ_BYTES, 0);
        let wait = timeout.max(MIN_READ_TIMEOUT);
        let timeout = Some(wait);
        let result =
            match &mut self.socket {
                Socket::Udp(socket) => socket.set_read_timeout(timeout).and_then(|()| {
                    if matches!(self.address, LinkAddress::UdpIn(_)) {
                        let (count, from) = socket.recv_from(buffer)?;
                        self.peer = Some(from);
                        Ok(count)
                    } else {
                        socket.recv(buffer)
                    }
                }),
                Socket::Tcp(stream) => stream.set_read_timeout(timeout).and_then(|()| match stream
                    .read(buffer)
                {
                    Ok(0) => Err(ErrorKind::UnexpectedEof.into()),
                    other => other,
                }),
                Socket::Serial(port) => port
                    .set_timeout(wait)
                    .map_err(std::io::Error::from)
                    .and_then(|()| port.read(buffer)),
            };
        let count = match result {
            Ok(count) => count,
            Err(err) => {
                buffer.clear();
                return self.quiet_or_error(err).map(|()| 0);
            }
        };
        buffer.truncate(count);
        Ok(count)
    }

    /// Sends `bytes` (one datagram, or written whole to the stream);
    /// `Ok(false)` when there is nobody to send to: a `udpin` link before
    /// any peer was heard, or a UDP peer not up yet (port unreachable).
    ///
    /// # Errors
    /// [`LinkError::Closed`] when the TCP peer has closed the connection;
    /// [`LinkError::Io`] for other socket errors (a TCP write blocked
    /// longer than 1 s among them).
    pub fn send(&mut self, bytes: &[u8]) -> Result<bool, LinkError> {
        let result = match (&mut self.socket, &self.address) {
            (Socket::Udp(socket), LinkAddress::UdpIn(_)) => match self.peer {
                Some(peer) => socket.send_to(bytes, peer).map(|_| ()),
                None => return Ok(false),
            },
            (Socket::Udp(socket), _) => socket.send(bytes).map(|_| ()),
            (Socket::Tcp(stream), _) => stream.write_all(bytes),
            (Socket::Serial(port), _) => port.write_all(bytes),
        };
        match result {
            Ok(()) => Ok(true),
            Err(err) => self.quiet_or_error(err).map(|()| false),
        }
    }

    /// Our end's address (the bound port of `udpin:0.0.0.0:0`, say).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.socket {
            Socket::Udp(socket) => socket.local_addr().ok(),
            Socket::Tcp(stream) => stream.local_addr().ok(),
            Socket::Serial(_) => None,
        }
    }

    /// The other end: the TCP peer, the `udpout` target, or the last peer a
    /// `udpin` link heard from (`None` before any).
    pub fn peer_addr(&self) -> Option<SocketAddr> {
        match &self.socket {
            Socket::Udp(_) => self.peer,
            Socket::Tcp(stream) => stream.peer_addr().ok(),
            Socket::Serial(_) => None,
        }
    }

    /// `Ok` for the errors that mean "nothing happened" (a timeout, a
    /// signal, a UDP peer not listening), else the error for the caller.
    fn quiet_or_error(&self, err: std::io::Error) -> Result<(), LinkError> {
        let udp = self.is_datagram();
        match err.kind() {
            ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted => Ok(()),
            ErrorKind::ConnectionRefused if udp => Ok(()),
            ErrorKind::UnexpectedEof
            | ErrorKind::ConnectionReset
            | ErrorKind::ConnectionAborted
            | ErrorKind::BrokenPipe
                if !udp =>
            {
                Err(LinkError::Closed {
                    address: self.address.to_string(),
                })
            }
            _ => Err(LinkError::Io {
                address: self.address.to_string(),
                source: err,
            }),
        }
    }
}

/// Listens on `local` and accepts the first client within `timeout`.
fn accept_one(local: &SocketAddr, timeout: Duration) -> std::io::Result<TcpStream> {
    let listener = TcpListener::bind(local)?;
    // Non-blocking accept polled against a deadline: std has no accept
    // timeout.
    listener.set_nonblocking(true)?;
    // `Instant + Duration` panics past the clock's range: a time-out that
    // long waits for ever.
    let deadline = Instant::now().checked_add(timeout);
    loop {
        match listener.accept() {
            Ok((stream, _)) => {
                stream.set_nonblocking(false)?;
                return Ok(stream);
            }
            Err(err) if err.kind() == ErrorKind::WouldBlock => {
                let now = Instant::now();
                let left = deadline.map_or(ACCEPT_POLL, |d| d.saturating_duration_since(now));
                if left.is_zero() {
                    return Err(std::io::Error::new(
                        ErrorKind::TimedOut,
                        format!("no client connected within {:.1} s", timeout.as_secs_f64()),
                    ));
                }
                std::thread::sleep(ACCEPT_POLL.min(left));
            }
            Err(err) if err.kind() == ErrorKind::Interrupted => {}
            Err(err) => return Err(err),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WAIT: Duration = Duration::from_secs(2);

    fn parse(text: &str) -> LinkAddress {
        text.parse().unwrap()
    }

    fn reason(text: &str) -> String {
        let err = text.parse::<LinkAddress>().unwrap_err();
        assert_eq!(err.text, text);
        assert!(err.to_string().contains(text), "{err}");
        err.reason
    }

    /// Receives until something arrives (bounded), for the tests' peers.
    fn recv_some(link: &mut Link, buffer: &mut Vec<u8>) -> usize {
        for _ in 0..20 {
            let count = link.recv(Duration::from_millis(100), buffer).unwrap();
            if count > 0 {
                return count;
            }
        }
        0
    }

    #[test]
    fn addresses_parse_and_display() {
        for text in [
            "udpin:0.0.0.0:14540",
            "udpout:127.0.0.1:14580",
            "tcpout:127.0.0.1:5760",
            "tcpin:0.0.0.0:5760",
            "serial:/dev/ttyACM0:57600",
            "udpin:[::1]:14540",
        ] {
            assert_eq!(parse(text).to_string(), text);
            assert_eq!(parse(&parse(text).to_string()), parse(text));
        }
        assert_eq!(
            parse("udpout:127.0.0.1:14580"),
            LinkAddress::UdpOut("127.0.0.1:14580".parse().unwrap())
        );
        assert_eq!(
            parse("tcpout:localhost:5760").to_string(),
            "tcpout:127.0.0.1:5760"
        );
        assert_eq!(
            parse("serial:/dev/ttyACM0:57600"),
            LinkAddress::Serial {
                path: "/dev/ttyACM0".to_owned(),
                baud: 57_600
            }
        );
    }

    #[test]
    fn malformed_addresses_say_why() {
        assert!(reason("udp:127.0.0.1:14540").starts_with("unknown scheme \"udp\""));
        assert!(reason("127.0.0.1").starts_with("missing scheme"));
        assert_eq!(reason("udpin:0.0.0.0"), "missing port");
        assert_eq!(reason("udpin:0.0.0.0:"), "missing port");
        assert_eq!(reason("udpin:"), "missing port");
        assert!(reason("udpout:127.0.0.1:port").starts_with("bad port \"port\""));
        assert!(reason("udpout:127.0.0.1:70000").starts_with("bad port \"70000\""));
        assert!(reason("tcpout:example.com:5760").starts_with("bad host \"example.com\""));
        assert!(reason("tcpout::5760").starts_with("bad host \"\""));
        assert!(reason("tcpin:999.0.0.1:5760").starts_with("bad host"));
        assert!(reason("udpin:::1:14540").contains("brackets"));
        assert_eq!(
            reason("serial:/dev/ttyACM0:fast"),
            "baud \"fast\" is not a number"
        );
        assert!(reason("serial:/dev/ttyACM0").starts_with("missing baud"));
        assert!(reason("serial::57600").starts_with("missing path"));
        let err = "udp:x".parse::<LinkAddress>().unwrap_err();
        assert!(
            err.to_string()
                .starts_with("invalid connection \"udp:x\": unknown scheme")
        );
    }

    /// A pseudo-terminal pair stands in for the autopilot's serial port.
    #[cfg(unix)]
    #[test]
    fn serial_ports_carry_bytes_both_ways() {
        use serialport::SerialPort as _;
        let (mut autopilot, port) = serialport::TTYPort::pair().unwrap();
        let path = port.name().unwrap();
        drop(port);
        let mut link = Link::open(&parse(&format!("serial:{path}:57600")), WAIT).unwrap();
        assert!(!link.is_datagram());
        assert_eq!((link.local_addr(), link.peer_addr()), (None, None));
        autopilot.write_all(b"to the companion").unwrap();
        let mut buffer = Vec::new();
        let mut received = Vec::new();
        while received.len() < 16 {
            recv_some(&mut link, &mut buffer);
            received.extend_from_slice(&buffer);
        }
        assert_eq!(received, b"to the companion");
        assert!(link.send(b"to the autopilot").unwrap());
        let mut back = [0u8; 16];
        autopilot.set_timeout(WAIT).unwrap();
        autopilot.read_exact(&mut back).unwrap();
        assert_eq!(&back, b"to the autopilot");
        // Nothing arriving is a quiet wait, not an error.
        assert_eq!(
            link.recv(Duration::from_millis(20), &mut buffer).unwrap(),
            0
        );
    }

    #[test]
    fn a_missing_serial_port_is_an_io_error_naming_it() {
        let Err(err) = Link::open(&parse("serial:/dev/wellclear-no-such-port:57600"), WAIT) else {
            panic!("opened");
        };
        assert!(matches!(err, LinkError::Io { .. }), "{err:?}");
        assert!(
            err.to_string()
                .starts_with("serial:/dev/wellclear-no-such-port:57600: "),
            "{err}"
        );
    }

    #[test]
    fn udp_in_replies_to_the_last_peer_and_udp_out_hears_only_its_peer() {
        let mut server = Link::open(&parse("udpin:127.0.0.1:0"), WAIT).unwrap();
        assert!(server.is_datagram());
        let port = server.local_addr().unwrap().port();
        assert!(!server.send(b"nobody").unwrap());
        assert_eq!(server.peer_addr(), None);

        let mut client = Link::open(&parse(&format!("udpout:127.0.0.1:{port}")), WAIT).unwrap();
        assert_eq!(client.peer_addr(), server.local_addr());
        let mut buffer = vec![1, 2, 3];
        assert_eq!(
            client.recv(Duration::from_millis(20), &mut buffer).unwrap(),
            0
        );
        assert!(buffer.is_empty());
        assert!(client.send(b"hello").unwrap());
        assert_eq!(recv_some(&mut server, &mut buffer), 5);
        assert_eq!(buffer, b"hello");
        assert_eq!(server.peer_addr(), client.local_addr());
        assert!(server.send(b"back").unwrap());
        assert_eq!(recv_some(&mut client, &mut buffer), 4);
        assert_eq!(buffer, b"back");

        // A stranger's datagram does not reach the connected udpout link.
        let stranger = UdpSocket::bind("127.0.0.1:0").unwrap();
        stranger
            .send_to(b"spoof", client.local_addr().unwrap())
            .unwrap();
        assert_eq!(
            client
                .recv(Duration::from_millis(100), &mut buffer)
                .unwrap(),
            0
        );
        // But udpin answers whoever spoke last.
        stranger
            .send_to(b"hi", server.local_addr().unwrap())
            .unwrap();
        assert_eq!(recv_some(&mut server, &mut buffer), 2);
        assert_eq!(server.peer_addr(), stranger.local_addr().ok());
    }

    #[test]
    fn udp_out_to_nobody_is_not_an_error() {
        // A port just freed: nobody listens there.
        let port = UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut link = Link::open(&parse(&format!("udpout:127.0.0.1:{port}")), WAIT).unwrap();
        let mut buffer = Vec::new();
        for _ in 0..3 {
            link.send(b"x").unwrap();
            assert_eq!(
                link.recv(Duration::from_millis(20), &mut buffer).unwrap(),
                0
            );
        }
    }

    #[test]
    fn tcp_out_connects_and_reports_the_peer_closing() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let mut link = Link::open(&parse(&format!("tcpout:127.0.0.1:{port}")), WAIT).unwrap();
        assert!(!link.is_datagram());
        let (mut peer, _) = listener.accept().unwrap();
        assert_eq!(link.peer_addr(), listener.local_addr().ok());
        assert!(link.send(b"abc").unwrap());
        let mut got = [0u8; 3];
        peer.read_exact(&mut got).unwrap();
        assert_eq!(&got, b"abc");
        let mut buffer = Vec::new();
        assert_eq!(
            link.recv(Duration::from_millis(20), &mut buffer).unwrap(),
            0
        );
        peer.write_all(b"defg").unwrap();
        assert_eq!(recv_some(&mut link, &mut buffer), 4);
        assert_eq!(buffer, b"defg");
        drop(peer);
        let err = link.recv(WAIT, &mut buffer).unwrap_err();
        assert!(matches!(err, LinkError::Closed { .. }), "{err}");
    }

    #[test]
    fn tcp_out_to_nobody_fails() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let Err(err) = Link::open(&parse(&format!("tcpout:127.0.0.1:{port}")), WAIT) else {
            panic!("connected to nobody");
        };
        assert!(matches!(err, LinkError::Io { .. }));
        assert!(
            err.to_string()
                .starts_with(&format!("tcpout:127.0.0.1:{port}: ")),
            "{err}"
        );
    }

    #[test]
    fn tcp_in_accepts_one_client() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let address = format!("127.0.0.1:{port}");
        let client = std::thread::spawn(move || {
            for _ in 0..200 {
                if let Ok(mut stream) = TcpStream::connect(&address) {
                    stream.write_all(b"ping").unwrap();
                    let mut got = [0u8; 4];
                    stream.read_exact(&mut got).unwrap();
                    return got;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            panic!("no listener");
        });
        let mut link = Link::open(&parse(&format!("tcpin:127.0.0.1:{port}")), WAIT).unwrap();
        let mut buffer = Vec::new();
        assert_eq!(recv_some(&mut link, &mut buffer), 4);
        assert_eq!(buffer, b"ping");
        assert!(link.send(b"pong").unwrap());
        assert_eq!(&client.join().unwrap(), b"pong");
        assert_eq!(link.address(), &parse(&format!("tcpin:127.0.0.1:{port}")));
    }

    #[test]
    fn tcp_in_without_a_client_times_out() {
        let started = Instant::now();
        let Err(err) = Link::open(&parse("tcpin:127.0.0.1:0"), Duration::from_millis(100)) else {
            panic!("accepted nobody");
        };
        let LinkError::Io { source, .. } = &err else {
            panic!("{err}");
        };
        assert_eq!(source.kind(), ErrorKind::TimedOut);
        assert!(started.elapsed() < Duration::from_secs(2));
    }

    #[test]
    fn udp_in_bind_failure_names_the_address() {
        let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
        let text = format!("udpin:{}", taken.local_addr().unwrap());
        let Err(err) = Link::open(&parse(&text), WAIT) else {
            panic!("bound twice");
        };
        assert!(err.to_string().starts_with(&text), "{err}");
    }
}
