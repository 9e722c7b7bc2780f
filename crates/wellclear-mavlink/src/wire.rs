//! MAVLink 2 frames in and out, with every rejected byte and frame counted.
//!
//! The `mavlink` crate's readers skip what they cannot parse without
//! saying so; a detect-and-avoid companion must know how much of its link
//! is noise, so [`Wire`] does its own framing and uses the crate only for
//! the dialect (payload layout, `CRC_EXTRA`) and the signature hash.
//!
//! # Rules
//!
//! - Only MAVLink 2 frames (start byte `0xFD`) are taken. MAVLink 1 frames
//!   (`0xFE`) are not looked for: their bytes are [`Rejection::Garbage`].
//! - Garbage is counted **per byte**: every byte skipped while hunting for
//!   a start byte, the start byte of a header whose incompatibility flags
//!   are other than "signed" (the specification says to drop such frames;
//!   their length cannot be trusted, so scanning resumes after the start
//!   byte), and in a datagram the start byte of a frame cut short by the
//!   datagram's end (scanning resumes after it, the rest is not carried
//!   over).
//! - A checksum mismatch is one [`Rejection::BadCrc`], which accounts for
//!   the start byte; scanning resumes one byte after it, so a real frame
//!   hidden in a corrupt one is still found.
//! - A message id not in the common dialect is one
//!   [`Rejection::UnknownMessage`] for the whole frame (its checksum cannot
//!   be checked without the message's `CRC_EXTRA`; autopilots send
//!   dialect-specific messages back to back with others, so skipping the
//!   frame keeps their payloads out of the garbage count).
//! - A payload the dialect refuses (an enum value out of range) is
//!   [`Rejection::Undecodable`]. Payloads trimmed of trailing zeros, as
//!   MAVLink 2 sends them, are zero-extended by the dialect's parser.
//! - With a signing key: an unsigned frame is [`Rejection::Unsigned`]; a
//!   signed one whose signature is wrong, or whose timestamp replays, is
//!   [`Rejection::BadSignature`]. Replay rule (the MAVLink 2 signing
//!   specification's): per stream (link id, system id, component id) the
//!   timestamp must increase strictly; a stream not heard before may not
//!   be more than 60 s older than the newest timestamp accepted from any
//!   stream. Without a key, signed frames are accepted unchecked
//!   ([`Received::signed`] is then `false`).
//!
//! Accounting invariant (property-tested): for the bytes handed to the
//! decoder, `Garbage + BadCrc + framed_bytes + pending_bytes` equals the
//! number of bytes, where [`Wire::framed_bytes`] counts the bytes of the
//! frames accepted or rejected whole and [`Wire::pending_bytes`] those of
//! a partial frame held for the next stream read.

use std::collections::HashMap;
use std::time::SystemTime;

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};
use wellclear_core::enum_map::EnumMap;
use wellclear_core::named::{Named, name_traits};

use crate::signing::SigningKey;

/// The MAVLink 2 start byte.
pub const STX_V2: u8 = 0xFD;
/// The bytes of a MAVLink 2 header, start byte included.
pub const HEADER_BYTES: usize = 10;
/// The bytes of a MAVLink 2 signature (link id, timestamp, signature).
pub const SIGNATURE_BYTES: usize = 13;
/// The largest MAVLink 2 frame: header, 255 bytes of payload, checksum,
/// signature.
pub const MAX_FRAME_BYTES: usize = HEADER_BYTES + 255 + 2 + SIGNATURE_BYTES;

/// A message's `time_boot_ms` for a time in seconds since start: rounded
/// milliseconds, wrapping at 2³² ms (49.7 days) like an autopilot's boot
/// clock; a negative or NaN time is 0.
///
/// ```
/// use wellclear_mavlink::wire::time_boot_ms;
/// assert_eq!(time_boot_ms(1.2345), 1235);
/// assert_eq!(time_boot_ms(4_294_967.296), 0);
/// assert_eq!((time_boot_ms(-1.0), time_boot_ms(f64::NAN)), (0, 0));
/// ```
pub fn time_boot_ms(time_s: f64) -> u32 {
    // `as u64` saturates; the wrap keeps the low 32 bits.
    ((time_s.max(0.0) * 1000.0).round() as u64 % (1u64 << 32)) as u32
}

/// The incompatibility flag of a signed frame.
const IFLAG_SIGNED: u8 = 0x01;
/// 60 s in the signature timestamp's 10 µs units.
const REPLAY_WINDOW: u64 = 60 * 100_000;
/// The signature timestamp is 48 bits.
const TIMESTAMP_MASK: u64 = (1 << 48) - 1;
/// 2015-01-01 00:00:00 UTC in seconds since the Unix epoch.
const SIGNING_EPOCH_UNIX_S: u64 = 1_420_070_400;

/// Who we are on the link: the system and component id of our frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// Our system id (the autopilot's, 1 by default, for a companion).
    pub system_id: u8,
    /// Our component id (191, `MAV_COMP_ID_ONBOARD_COMPUTER`, for a
    /// companion).
    pub component_id: u8,
}

/// Why bytes or a frame were not accepted (see the [module](self) rules).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// Bytes outside any MAVLink 2 frame, counted per byte.
    Garbage,
    /// A frame whose checksum did not match, counted per frame.
    BadCrc,
    /// A frame with a message id the common dialect does not have.
    UnknownMessage,
    /// A frame whose payload the dialect refuses.
    Undecodable,
    /// An unsigned frame while a signing key is set.
    Unsigned,
    /// A signed frame with a wrong signature or a replayed timestamp.
    BadSignature,
}

impl Named for Rejection {
    const KIND: &'static str = "rejection";
    const ALL: &'static [Self] = &[
        Self::Garbage,
        Self::BadCrc,
        Self::UnknownMessage,
        Self::Undecodable,
        Self::Unsigned,
        Self::BadSignature,
    ];
    fn name(self) -> &'static str {
        match self {
            Self::Garbage => "garbage-bytes",
            Self::BadCrc => "bad-crc",
            Self::UnknownMessage => "unknown-message",
            Self::Undecodable => "undecodable",
            Self::Unsigned => "unsigned",
            Self::BadSignature => "bad-signature",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}
name_traits!(Rejection);

/// A count per [`Rejection`].
pub type PerRejection = EnumMap<Rejection, u64, 6>;

/// An accepted frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Received {
    /// The sender's system and component id and the frame's sequence
    /// number.
    pub header: MavHeader,
    /// The decoded message.
    pub message: MavMessage,
    /// Whether the frame's signature was checked with our key and good
    /// (`false` without a key, even for a signed frame).
    pub signed: bool,
}

/// What the decoder did with the bytes at a start byte.
enum Step {
    /// This many bytes were accounted for.
    Consumed(usize),
    /// The frame is not all there yet.
    Incomplete,
}

/// The header fields of a MAVLink 2 frame.
struct Frame<'a> {
    bytes: &'a [u8],
    payload_len: usize,
    signed: bool,
    sequence: u8,
    system_id: u8,
    component_id: u8,
    message_id: u32,
}

/// MAVLink 2 framing: decodes datagrams and streams into [`Received`]
/// messages, counting rejections, and encodes our messages (signed when a
/// key is set).
///
/// ```
/// use wellclear_mavlink::wire::{Identity, Rejection, Wire};
/// use wellclear_mavlink::MavMessage;
/// use mavlink::dialects::common::HEARTBEAT_DATA;
///
/// let mut ours = Wire::new(Identity { system_id: 1, component_id: 191 }, None);
/// let mut frame = Vec::new();
/// ours.encode(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()), &mut frame);
/// frame.extend_from_slice(&[0x55; 3]); // noise after the frame
///
/// let mut theirs = Wire::new(Identity { system_id: 1, component_id: 1 }, None);
/// let mut received = Vec::new();
/// theirs.decode_datagram(&frame, &mut received);
/// assert_eq!(received.len(), 1);
/// assert_eq!(received[0].header.component_id, 191);
/// assert_eq!(theirs.rejected()[Rejection::Garbage], 3);
/// ```
pub struct Wire {
    identity: Identity,
    signing: Option<SigningKey>,
    sequence: u8,
    last_sent_timestamp: u64,
    streams: HashMap<(u8, u8, u8), u64>,
    newest_received_timestamp: u64,
    rejected: PerRejection,
    accepted: u64,
    framed_bytes: u64,
    pending: Vec<u8>,
}

impl Wire {
    /// A wire sending as `identity`; with `signing`, every frame sent is
    /// signed and only correctly signed frames are accepted.
    pub fn new(identity: Identity, signing: Option<SigningKey>) -> Self {
        Self {
            identity,
            signing,
            sequence: 0,
            last_sent_timestamp: 0,
            streams: HashMap::new(),
            newest_received_timestamp: 0,
            rejected: PerRejection::default(),
            accepted: 0,
            framed_bytes: 0,
            pending: Vec::with_capacity(2 * MAX_FRAME_BYTES),
        }
    }

    /// The system and component id of our frames.
    pub fn identity(&self) -> Identity {
        self.identity
    }

    /// Decodes one UDP datagram, appending its accepted frames to `out`.
    /// A frame cut short by the datagram's end is not carried over: its
    /// start byte is garbage and the bytes after it are scanned again.
    pub fn decode_datagram(&mut self, bytes: &[u8], out: &mut Vec<Received>) {
        self.scan(bytes, true, out);
    }

    /// Decodes the next bytes of a stream (TCP), appending the accepted
    /// frames to `out`; a partial frame at the end (fewer than
    /// [`MAX_FRAME_BYTES`] bytes) is kept for the next call.
    pub fn decode_stream(&mut self, bytes: &[u8], out: &mut Vec<Received>) {
        let mut pending = std::mem::take(&mut self.pending);
        pending.extend_from_slice(bytes);
        let consumed = self.scan(&pending, false, out);
        pending.drain(..consumed);
        self.pending = pending;
    }

    /// Appends the MAVLink 2 frame of `message` to `out`, with our identity
    /// and the next sequence number (wrapping), signed when we have a key.
    /// The signature timestamp is the system clock in 10 µs units since
    /// 2015-01-01 UTC, made strictly increasing.
    pub fn encode(&mut self, message: &MavMessage, out: &mut Vec<u8>) {
        let header = MavHeader {
            system_id: u32::from(self.identity.system_id),
            component_id: self.identity.component_id,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let mut raw = MAVLinkV2MessageRaw::new();
        match &self.signing {
            None => raw.serialize_message(header, message),
            Some(key) => {
                raw.serialize_message_for_signing(header, message);
                let timestamp = next_timestamp(self.last_sent_timestamp, now_10us());
                self.last_sent_timestamp = timestamp;
                *raw.signature_link_id_mut() = key.link_id();
                raw.signature_timestamp_bytes_mut()
                    .copy_from_slice(&timestamp.to_le_bytes()[..6]);
                let mut signature = [0u8; 6];
                raw.calculate_signature(key.secret(), &mut signature);
                raw.signature_value_mut().copy_from_slice(&signature);
            }
        }
        out.extend_from_slice(raw.raw_bytes());
    }

    /// How many bytes (garbage) and frames were rejected, by reason.
    pub fn rejected(&self) -> &PerRejection {
        &self.rejected
    }

    /// How many frames were accepted.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// The bytes of the frames accepted or rejected whole (unknown message,
    /// undecodable, unsigned, bad signature): with [`Rejection::Garbage`],
    /// [`Rejection::BadCrc`] (one start byte each) and
    /// [`pending_bytes`](Self::pending_bytes) they account for every byte
    /// decoded.
    pub fn framed_bytes(&self) -> u64 {
        self.framed_bytes
    }

    /// The bytes of a partial frame held for the next
    /// [`decode_stream`](Self::decode_stream) call.
    pub fn pending_bytes(&self) -> usize {
        self.pending.len()
    }

    /// Scans `bytes`; returns how many were accounted for (all of them when
    /// `at_end`, else up to the start of a partial frame).
    fn scan(&mut self, bytes: &[u8], at_end: bool, out: &mut Vec<Received>) -> usize {
        let mut at = 0;
        while let Some(rest) = bytes.get(at..).filter(|rest| !rest.is_empty()) {
            let skip = rest.iter().position(|&b| b == STX_V2).unwrap_or(rest.len());
            if skip > 0 {
                self.rejected[Rejection::Garbage] += skip as u64;
                at += skip;
                continue;
            }
            match self.frame_at(rest, out) {
                Step::Consumed(count) => at += count,
                Step::Incomplete if at_end => {
                    self.rejected[Rejection::Garbage] += 1;
                    at += 1;
                }
                Step::Incomplete => return at,
            }
        }
        at
    }

    /// Handles the frame starting (with its start byte) at `bytes[0]`.
    fn frame_at(&mut self, bytes: &[u8], out: &mut Vec<Received>) -> Step {
        let Some(header) = bytes.get(..HEADER_BYTES) else {
            return Step::Incomplete;
        };
        let incompat = header[2];
        if incompat & !IFLAG_SIGNED != 0 {
            self.rejected[Rejection::Garbage] += 1;
            return Step::Consumed(1);
        }
        let payload_len = usize::from(header[1]);
        let signed = incompat & IFLAG_SIGNED != 0;
        let frame_len = HEADER_BYTES + payload_len + 2 + if signed { SIGNATURE_BYTES } else { 0 };
        let Some(frame_bytes) = bytes.get(..frame_len) else {
            return Step::Incomplete;
        };
        let frame = Frame {
            bytes: frame_bytes,
            payload_len,
            signed,
            sequence: header[4],
            system_id: header[5],
            component_id: header[6],
            message_id: u32::from_le_bytes([header[7], header[8], header[9], 0]),
        };
        match self.check(&frame) {
            Err(Rejection::BadCrc) => {
                self.rejected[Rejection::BadCrc] += 1;
                return Step::Consumed(1);
            }
            Err(reason) => self.rejected[reason] += 1,
            Ok(received) => {
                self.accepted += 1;
                out.push(received);
            }
        }
        self.framed_bytes += frame_len as u64;
        Step::Consumed(frame_len)
    }

    /// The frame's message, or why it is rejected.
    fn check(&mut self, frame: &Frame<'_>) -> Result<Received, Rejection> {
        if MavMessage::default_message_from_id(frame.message_id).is_none() {
            return Err(Rejection::UnknownMessage);
        }
        let crc_at = HEADER_BYTES + frame.payload_len;
        let crc_bytes = frame
            .bytes
            .get(crc_at..crc_at + 2)
            .ok_or(Rejection::BadCrc)?;
        let crc = u16::from_le_bytes([crc_bytes[0], crc_bytes[1]]);
        let extra = MavMessage::extra_crc(frame.message_id);
        if crc != mavlink::calculate_crc(&frame.bytes[1..crc_at], extra) {
            return Err(Rejection::BadCrc);
        }
        let verified = self.verify_signature(frame)?;
        let payload = &frame.bytes[HEADER_BYTES..crc_at];
        let message = MavMessage::parse(MavlinkVersion::V2, frame.message_id, payload)
            .map_err(|_| Rejection::Undecodable)?;
        Ok(Received {
            header: MavHeader {
                system_id: u32::from(frame.system_id),
                component_id: frame.component_id,
                sequence: frame.sequence,
            },
            message,
            signed: verified,
        })
    }

    /// Whether the frame was verified with our key: `Ok(false)` without a
    /// key, an error for an unsigned frame, a wrong signature or a replay.
    fn verify_signature(&mut self, frame: &Frame<'_>) -> Result<bool, Rejection> {
        let Some(key) = &self.signing else {
            return Ok(false);
        };
        if !frame.signed {
            return Err(Rejection::Unsigned);
        }
        let mut raw = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        raw.get_mut(..frame.bytes.len())
            .ok_or(Rejection::BadSignature)?
            .copy_from_slice(frame.bytes);
        let raw = MAVLinkV2MessageRaw::from_bytes_unparsed(raw);
        let mut expected = [0u8; 6];
        raw.calculate_signature(key.secret(), &mut expected);
        if expected != raw.signature_value() {
            return Err(Rejection::BadSignature);
        }
        let timestamp = raw.signature_timestamp();
        let stream = (raw.signature_link_id(), frame.system_id, frame.component_id);
        let fresh = match self.streams.get(&stream) {
            Some(&last) => timestamp > last,
            None => timestamp + REPLAY_WINDOW >= self.newest_received_timestamp,
        };
        if !fresh {
            return Err(Rejection::BadSignature);
        }
        self.streams.insert(stream, timestamp);
        self.newest_received_timestamp = self.newest_received_timestamp.max(timestamp);
        Ok(true)
    }
}

/// The signature timestamp after `last`: `now` unless that is not later.
fn next_timestamp(last: u64, now: u64) -> u64 {
    now.max(last + 1) & TIMESTAMP_MASK
}

/// The system clock in 10 µs units since 2015-01-01 UTC (0 before then).
fn now_10us() -> u64 {
    let since_unix = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap_or_default();
    let micros = since_unix
        .as_micros()
        .saturating_sub(u128::from(SIGNING_EPOCH_UNIX_S) * 1_000_000);
    u64::try_from(micros / 10).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::common::*;
    use mavlink::types::CharArray;
    use proptest::prelude::*;

    use super::*;

    const COMPANION: Identity = Identity {
        system_id: 1,
        component_id: 191,
    };
    const AUTOPILOT: Identity = Identity {
        system_id: 1,
        component_id: 1,
    };

    fn key() -> SigningKey {
        SigningKey::from_bytes(std::array::from_fn(|i| i as u8 * 7)).with_link_id(3)
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0x0604_0000,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn messages() -> Vec<MavMessage> {
        vec![
            heartbeat(),
            MavMessage::ADSB_VEHICLE(ADSB_VEHICLE_DATA {
                ICAO_address: 0xABCDEF,
                lat: 473_977_420,
                lon: 85_455_940,
                altitude: 538_000,
                heading: 18_000,
                hor_velocity: 2_000,
                ver_velocity: -150,
                flags: AdsbFlags::ADSB_FLAGS_VALID_COORDS | AdsbFlags::ADSB_FLAGS_VALID_VELOCITY,
                squawk: 7000,
                altitude_type: AdsbAltitudeType::ADSB_ALTITUDE_TYPE_GEOMETRIC,
                callsign: CharArray::from("WCL123"),
                emitter_type: AdsbEmitterType::ADSB_EMITTER_TYPE_LIGHT,
                tslc: 1,
            }),
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                time_boot_ms: 12_345,
                vx: 3.5,
                vy: -1.25,
                vz: 0.5,
                type_mask: PositionTargetTypemask::from_bits_retain(3527),
                target_system: 1,
                target_component: 1,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                ..Default::default()
            }),
            MavMessage::COLLISION(COLLISION_DATA {
                id: 0xABCDEF,
                time_to_minimum_delta: 42.5,
                altitude_minimum_delta: 3.0,
                horizontal_minimum_delta: 12.0,
                src: MavCollisionSrc::MAV_COLLISION_SRC_ADSB,
                action: MavCollisionAction::MAV_COLLISION_ACTION_REPORT,
                threat_level: MavCollisionThreatLevel::MAV_COLLISION_THREAT_LEVEL_HIGH,
            }),
            MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: MavSeverity::MAV_SEVERITY_WARNING,
                text: CharArray::from("wellclear: traffic, avoiding"),
            }),
        ]
    }

    fn encoded(wire: &mut Wire, messages: &[MavMessage]) -> Vec<u8> {
        let mut bytes = Vec::new();
        for message in messages {
            wire.encode(message, &mut bytes);
        }
        bytes
    }

    /// Garbage + BadCrc (a start byte each) + framed + pending = all bytes.
    fn accounted(wire: &Wire) -> u64 {
        wire.rejected()[Rejection::Garbage]
            + wire.rejected()[Rejection::BadCrc]
            + wire.framed_bytes()
            + wire.pending_bytes() as u64
    }

    /// Recomputes the checksum of an unsigned frame after an edit.
    fn refresh_crc(frame: &mut [u8]) {
        let crc_at = HEADER_BYTES + usize::from(frame[1]);
        let id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
        let crc = mavlink::calculate_crc(&frame[1..crc_at], MavMessage::extra_crc(id));
        frame[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
    }

    #[test]
    fn round_trip_of_several_messages() {
        let mut ours = Wire::new(COMPANION, None);
        let mut theirs = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        for (index, message) in messages().iter().enumerate() {
            let mut frame = Vec::new();
            ours.encode(message, &mut frame);
            theirs.decode_datagram(&frame, &mut received);
            let last = received.last().unwrap();
            assert_eq!(&last.message, message);
            assert_eq!(last.header.system_id, 1);
            assert_eq!(last.header.component_id, 191);
            assert_eq!(usize::from(last.header.sequence), index);
            assert!(!last.signed);
        }
        assert_eq!(theirs.accepted(), 5);
        assert_eq!(theirs.rejected().values(), &[0; 6]);
        assert_eq!(ours.identity(), COMPANION);
    }

    #[test]
    fn sequence_wraps() {
        let mut wire = Wire::new(COMPANION, None);
        let mut frame = Vec::new();
        for _ in 0..256 {
            frame.clear();
            wire.encode(&heartbeat(), &mut frame);
        }
        assert_eq!(frame[4], 255);
        frame.clear();
        wire.encode(&heartbeat(), &mut frame);
        assert_eq!(frame[4], 0);
    }

    #[test]
    fn matches_the_mavlink_crates_writer_byte_for_byte() {
        for message in messages() {
            let mut ours = Vec::new();
            Wire::new(COMPANION, None).encode(&message, &mut ours);
            let mut theirs = Vec::new();
            let header = MavHeader {
                system_id: 1,
                component_id: 191,
                sequence: 0,
            };
            mavlink::write_versioned_msg(&mut theirs, MavlinkVersion::V2, header, &message)
                .unwrap();
            assert_eq!(ours, theirs);
        }
    }

    #[test]
    fn trailing_zeros_are_trimmed_and_restored() {
        let message = MavMessage::COLLISION(COLLISION_DATA {
            id: 7,
            ..Default::default()
        });
        let mut frame = Vec::new();
        Wire::new(COMPANION, None).encode(&message, &mut frame);
        // COLLISION is 19 bytes; all but the id's first byte are zero.
        assert_eq!(frame[1], 1);
        assert_eq!(frame.len(), HEADER_BYTES + 1 + 2);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&frame, &mut received);
        assert_eq!(received[0].message, message);
        // A sender may also trim less: the full-length payload is the same.
        let mut full = frame[..HEADER_BYTES].to_vec();
        full[1] = 19;
        full.extend_from_slice(&[7; 1]);
        full.extend_from_slice(&[0; 18 + 2]);
        refresh_crc(&mut full);
        wire.decode_datagram(&full, &mut received);
        assert_eq!(received[1].message, message);
    }

    #[test]
    fn garbage_is_counted_per_byte() {
        let mut wire = Wire::new(AUTOPILOT, None);
        let frame = encoded(&mut Wire::new(COMPANION, None), &[heartbeat()]);
        let mut bytes = vec![0x00, 0x55, 0xFE, 0x09, 0xAA];
        bytes.extend_from_slice(&frame);
        bytes.extend_from_slice(&[1, 2, 3]);
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert_eq!(received.len(), 1);
        assert_eq!(wire.rejected()[Rejection::Garbage], 8);
        assert_eq!(accounted(&wire), bytes.len() as u64);
    }

    #[test]
    fn mavlink_1_frames_are_garbage() {
        let mut v1 = Vec::new();
        let header = MavHeader::default();
        mavlink::write_versioned_msg(&mut v1, MavlinkVersion::V1, header, &heartbeat()).unwrap();
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&v1, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::Garbage], v1.len() as u64);
    }

    #[test]
    fn bad_crc_is_counted_and_the_next_frame_found() {
        let mut sender = Wire::new(COMPANION, None);
        let mut bytes = encoded(&mut sender, &[heartbeat()]);
        let last = bytes.len() - 1;
        bytes[last] ^= 0x01;
        let good = encoded(&mut sender, &messages()[1..2]);
        bytes.extend_from_slice(&good);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert_eq!(wire.rejected()[Rejection::BadCrc], 1);
        assert_eq!(received.len(), 1);
        assert_eq!(received[0].message, messages()[1]);
        assert_eq!(accounted(&wire), bytes.len() as u64);
    }

    #[test]
    fn unknown_message_is_counted_whole() {
        assert!(MavMessage::default_message_from_id(60_000).is_none());
        let mut frame = encoded(&mut Wire::new(COMPANION, None), &[heartbeat()]);
        frame[7..10].copy_from_slice(&60_000u32.to_le_bytes()[..3]);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&frame, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::UnknownMessage], 1);
        assert_eq!(wire.rejected()[Rejection::Garbage], 0);
        assert_eq!(wire.framed_bytes(), frame.len() as u64);
    }

    #[test]
    fn undecodable_payload_is_counted() {
        let mut frame = encoded(&mut Wire::new(COMPANION, None), &[heartbeat()]);
        // mavtype (payload byte 4) far outside MAV_TYPE.
        frame[HEADER_BYTES + 4] = 250;
        refresh_crc(&mut frame);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&frame, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::Undecodable], 1);
        assert_eq!(accounted(&wire), frame.len() as u64);
    }

    #[test]
    fn unknown_incompat_flags_are_garbage() {
        let mut frame = encoded(&mut Wire::new(COMPANION, None), &[heartbeat()]);
        frame[2] = 0x02;
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&frame, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::Garbage], frame.len() as u64);
    }

    #[test]
    fn signed_round_trip() {
        let mut ours = Wire::new(COMPANION, Some(key()));
        let bytes = encoded(&mut ours, &messages());
        let mut theirs = Wire::new(AUTOPILOT, Some(key()));
        let mut received = Vec::new();
        theirs.decode_datagram(&bytes, &mut received);
        assert_eq!(received.len(), 5);
        assert!(received.iter().all(|r| r.signed));
        let got: Vec<_> = received.into_iter().map(|r| r.message).collect();
        assert_eq!(got, messages());
        assert_eq!(theirs.rejected().values(), &[0; 6]);
        // Link id and strictly increasing timestamps.
        let mut frame = Vec::new();
        ours.encode(&heartbeat(), &mut frame);
        let first = frame.clone();
        frame.clear();
        ours.encode(&heartbeat(), &mut frame);
        let stamp = |f: &[u8]| {
            let at = f.len() - 12;
            let mut b = [0u8; 8];
            b[..6].copy_from_slice(&f[at..at + 6]);
            (f[at - 1], u64::from_le_bytes(b))
        };
        assert_eq!(stamp(&first).0, 3);
        assert!(stamp(&frame).1 > stamp(&first).1);
        // Recent: within a minute of the clock.
        assert!(stamp(&first).1.abs_diff(now_10us()) < REPLAY_WINDOW);
    }

    #[test]
    fn signed_frames_without_a_key_are_accepted_unchecked() {
        let bytes = encoded(&mut Wire::new(COMPANION, Some(key())), &[heartbeat()]);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert_eq!(received.len(), 1);
        assert!(!received[0].signed);
    }

    #[test]
    fn unsigned_rejected_with_a_key() {
        let bytes = encoded(&mut Wire::new(COMPANION, None), &messages());
        let mut wire = Wire::new(AUTOPILOT, Some(key()));
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::Unsigned], 5);
        assert_eq!(accounted(&wire), bytes.len() as u64);
    }

    #[test]
    fn wrong_key_rejected() {
        let other = SigningKey::from_bytes([9; 32]).with_link_id(3);
        let bytes = encoded(&mut Wire::new(COMPANION, Some(other)), &messages());
        let mut wire = Wire::new(AUTOPILOT, Some(key()));
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert!(received.is_empty());
        assert_eq!(wire.rejected()[Rejection::BadSignature], 5);
    }

    #[test]
    fn replayed_and_stale_frames_rejected() {
        let frame = encoded(&mut Wire::new(COMPANION, Some(key())), &[heartbeat()]);
        let mut wire = Wire::new(AUTOPILOT, Some(key()));
        let mut received = Vec::new();
        wire.decode_datagram(&frame, &mut received);
        wire.decode_datagram(&frame, &mut received);
        assert_eq!(received.len(), 1);
        assert_eq!(wire.rejected()[Rejection::BadSignature], 1);

        // A new stream more than 60 s older than the newest timestamp.
        let mut ahead = Wire::new(AUTOPILOT, Some(key()));
        ahead.last_sent_timestamp = now_10us() + 2 * REPLAY_WINDOW;
        let future = encoded(&mut ahead, &[heartbeat()]);
        let mut wire = Wire::new(COMPANION, Some(key()));
        wire.decode_datagram(&future, &mut received);
        assert_eq!(wire.accepted(), 1);
        let other = Identity {
            system_id: 2,
            component_id: 1,
        };
        let now = encoded(&mut Wire::new(other, Some(key())), &[heartbeat()]);
        wire.decode_datagram(&now, &mut received);
        assert_eq!(wire.rejected()[Rejection::BadSignature], 1);
        // Within the window, a new stream is welcome.
        let mut close = Wire::new(other, Some(key()));
        close.last_sent_timestamp = now_10us() + REPLAY_WINDOW + REPLAY_WINDOW / 2;
        wire.decode_datagram(&encoded(&mut close, &[heartbeat()]), &mut received);
        assert_eq!(wire.accepted(), 2);
    }

    #[test]
    fn two_frames_in_one_datagram_and_a_cut_one() {
        let bytes = encoded(&mut Wire::new(COMPANION, None), &messages()[..2]);
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        wire.decode_datagram(&bytes, &mut received);
        assert_eq!(received.len(), 2);
        // A datagram ending in a partial frame: not carried over.
        let cut = &bytes[..bytes.len() - 3];
        wire.decode_datagram(cut, &mut received);
        assert_eq!(received.len(), 3);
        assert_eq!(wire.pending_bytes(), 0);
        assert!(wire.rejected()[Rejection::Garbage] > 0);
        assert_eq!(accounted(&wire), (bytes.len() + cut.len()) as u64);
    }

    #[test]
    fn stream_split_at_every_byte_gives_the_same_messages() {
        let bytes = encoded(&mut Wire::new(COMPANION, Some(key())), &messages());
        for split in 0..=bytes.len() {
            let mut wire = Wire::new(AUTOPILOT, None);
            let mut received = Vec::new();
            wire.decode_stream(&bytes[..split], &mut received);
            wire.decode_stream(&bytes[split..], &mut received);
            let got: Vec<_> = received.into_iter().map(|r| r.message).collect();
            assert_eq!(got, messages(), "split at {split}");
            assert_eq!(wire.pending_bytes(), 0);
        }
        // Byte by byte.
        let mut wire = Wire::new(AUTOPILOT, None);
        let mut received = Vec::new();
        for byte in &bytes {
            wire.decode_stream(std::slice::from_ref(byte), &mut received);
            assert!(wire.pending_bytes() < MAX_FRAME_BYTES);
        }
        assert_eq!(received.len(), 5);
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic_and_are_all_counted(
            bytes in proptest::collection::vec(any::<u8>(), 0..700),
            chunk in 1usize..300,
            signing in any::<bool>(),
        ) {
            let key = signing.then(key);
            let mut datagram = Wire::new(AUTOPILOT, key.clone());
            let mut received = Vec::new();
            datagram.decode_datagram(&bytes, &mut received);
            prop_assert_eq!(accounted(&datagram), bytes.len() as u64);
            let mut stream = Wire::new(AUTOPILOT, key);
            for piece in bytes.chunks(chunk) {
                stream.decode_stream(piece, &mut received);
                prop_assert!(stream.pending_bytes() < MAX_FRAME_BYTES);
            }
            prop_assert_eq!(accounted(&stream), bytes.len() as u64);
        }

        #[test]
        fn flipped_frames_never_panic_and_are_all_counted(
            flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
            signing in any::<bool>(),
            chunk in 1usize..100,
        ) {
            let key = signing.then(key);
            let mut bytes = encoded(&mut Wire::new(COMPANION, key.clone()), &messages());
            let len = bytes.len();
            for (at, value) in &flips {
                bytes[at % len] = *value;
            }
            let mut datagram = Wire::new(AUTOPILOT, key.clone());
            let mut received = Vec::new();
            datagram.decode_datagram(&bytes, &mut received);
            prop_assert_eq!(accounted(&datagram), len as u64);
            prop_assert!(received.len() <= 5);
            if flips.is_empty() {
                prop_assert_eq!(received.len(), 5);
            }
            let mut stream = Wire::new(AUTOPILOT, key);
            let mut streamed = Vec::new();
            for piece in bytes.chunks(chunk) {
                stream.decode_stream(piece, &mut streamed);
            }
            prop_assert_eq!(accounted(&stream), len as u64);
        }
    }
}
