"""What the pymavlink peers share: pymavlink loaded as MAVLink 2 with the
common dialect, a clock that runs at the simulation's speed, a receiver
that counts every frame (and every frame pymavlink refused, by reason), the
geodetic conversion of the stand-ins' home, and signing.

pymavlink (ArduPilot's Python MAVLink library, 2.4.50 from PyPI) was written
by nobody here: it checks each frame's CRC with the message's CRC_EXTRA and,
once signing is set up, each signature with SHA-256 over the shared key. A
frame of ours it decodes is therefore a frame any MAVLink 2 system decodes.
"""

import json
import math
import os
import sys
import time

# Must be set before pymavlink is imported: the dialect modules pick the
# wire version at import (and MAVLink 2 is what we speak).
os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("common")
mavlink = mavutil.mavlink
assert mavlink.WIRE_PROTOCOL_VERSION == "2.0", mavlink.WIRE_PROTOCOL_VERSION

# The stand-ins' home (PX4 SITL's default, Zurich): degrees, m AMSL.
HOME_LAT_DEG = 47.397742
HOME_LON_DEG = 8.545594
HOME_ALT_M = 488.0

# WGS-84.
_A_M = 6378137.0
_E2 = 6.69437999014e-3


def ned_to_geo(north_m, east_m, down_m, lat0=HOME_LAT_DEG, lon0=HOME_LON_DEG, alt0=HOME_ALT_M):
    """Latitude, longitude (deg) and altitude AMSL (m) of a point north/east/down
    of the origin, with the ellipsoid's radii of curvature at the origin
    (metre-exact over the few km the peers fly)."""
    phi = math.radians(lat0)
    w = math.sqrt(1.0 - _E2 * math.sin(phi) ** 2)
    meridian_m = _A_M * (1.0 - _E2) / w**3 + alt0
    normal_m = _A_M / w + alt0
    lat = lat0 + math.degrees(north_m / meridian_m)
    lon = lon0 + math.degrees(east_m / (normal_m * math.cos(phi)))
    return lat, lon, alt0 - down_m


def e7(deg):
    """Degrees as MAVLink's int32 1e-7 degrees."""
    return int(round(deg * 1e7))


def px4_custom_mode(main, sub=0):
    """PX4's HEARTBEAT.custom_mode: main mode in bits 16-23, sub mode 24-31."""
    return (main << 16) | (sub << 24)


def finite(*values):
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


class Clock:
    """Simulated seconds since start: wall time times the clock speed."""

    def __init__(self, speed):
        self.speed = speed
        self.start = time.monotonic()

    def now_s(self):
        return (time.monotonic() - self.start) * self.speed

    def sleep_until(self, sim_s, limit_wall_s=0.01):
        wait = (sim_s - self.now_s()) / self.speed
        if wait > 0:
            time.sleep(min(wait, limit_wall_s))


def read_key(path):
    """A signing key file as the companion reads it: 64 hex digits."""
    with open(path) as f:
        text = f.read().strip()
    key = bytes.fromhex(text)
    if len(key) != 32:
        raise ValueError("%s: expected a 32-byte key (64 hex digits)" % path)
    return key


class Receiver:
    """Drains a connection and counts what came: frames by message name,
    pymavlink's refusals (BAD_DATA) by reason, MAVLink 1 frames, senders,
    signed frames and their link ids."""

    def __init__(self, conn):
        self.conn = conn
        self.by_type = {}
        self.bad_data = {}
        self.senders = {}
        self.mavlink1 = 0
        self.signed = 0
        self.unsigned = 0
        self.link_ids = set()
        self.first_s = None
        self.last_wall = None

    def poll(self, now_s, handle):
        """Hands every decoded message to handle(msg); returns how many."""
        count = 0
        while True:
            msg = self.conn.recv_msg()
            if msg is None:
                return count
            count += 1
            self.last_wall = time.monotonic()
            kind = msg.get_type()
            if kind == "BAD_DATA":
                reason = _reason_of(getattr(msg, "reason", "?"))
                self.bad_data[reason] = self.bad_data.get(reason, 0) + 1
                continue
            if self.first_s is None:
                self.first_s = now_s
            self.by_type[kind] = self.by_type.get(kind, 0) + 1
            sender = "%d/%d" % (msg.get_srcSystem(), msg.get_srcComponent())
            self.senders[sender] = self.senders.get(sender, 0) + 1
            if msg.get_msgbuf()[0] != mavlink.PROTOCOL_MARKER_V2:
                self.mavlink1 += 1
            if msg.get_signed():
                self.signed += 1
                self.link_ids.add(msg.get_link_id())
            else:
                self.unsigned += 1
            handle(msg)

    def summary(self):
        signing = self.conn.mav.signing
        return {
            "frames": dict(sorted(self.by_type.items())),
            "frames_total": sum(self.by_type.values()),
            "bad_data": dict(sorted(self.bad_data.items())),
            "bad_data_total": sum(self.bad_data.values()),
            "senders": dict(sorted(self.senders.items())),
            "mavlink1_frames": self.mavlink1,
            "signed_frames": self.signed,
            "unsigned_frames": self.unsigned,
            "link_ids": sorted(self.link_ids),
            "signatures_good": signing.goodsig_count,
            "signatures_bad": signing.badsig_count,
            "sequence_losses": getattr(self.conn, "mav_loss", 0),
        }


def _reason_of(text):
    """A BAD_DATA reason without its per-frame numbers, so they group."""
    text = str(text)
    for prefix in ("invalid MAVLink CRC", "Invalid signature", "invalid MAVLink message length",
                   "Bad prefix", "invalid incompat_flags", "Unable to unpack"):
        if text.startswith(prefix):
            return prefix
    return text[:60]


class Sender:
    """Sends through a connection's MAVLink object, signed when signing is
    set up, with the options to send one frame unsigned or signed with
    another key (what an attacker without the key could send)."""

    def __init__(self, conn):
        self.conn = conn
        self.mav = conn.mav

    def unsigned(self, send):
        signing = self.mav.signing
        was = signing.sign_outgoing
        signing.sign_outgoing = False
        try:
            send(self.mav)
        finally:
            signing.sign_outgoing = was

    def wrong_key(self, send, key=b"\x5a" * 32):
        signing = self.mav.signing
        saved = (signing.secret_key, signing.sign_outgoing)
        signing.secret_key, signing.sign_outgoing = key, True
        try:
            send(self.mav)
        finally:
            signing.secret_key, signing.sign_outgoing = saved


def setup_signing(conn, key_path):
    """Signs everything sent on conn with the key in key_path and refuses
    (as BAD_DATA "Invalid signature") every frame received unsigned or
    wrongly signed: pymavlink's own check of our signatures."""
    conn.setup_signing(read_key(key_path), sign_outgoing=True, allow_unsigned_callback=None, link_id=7)


def print_summary(summary):
    """The summary as one JSON line, the script's last line on stdout."""
    sys.stdout.write("peer-summary: " + json.dumps(summary, sort_keys=True) + "\n")
    sys.stdout.flush()


def announce(text):
    sys.stdout.write(text + "\n")
    sys.stdout.flush()
