#!/usr/bin/env python3
"""A ground station, written with pymavlink, for the autopilot stand-in.

Run by crates/wellclear-mavlink/tests/peers.rs against
`wellclear-autopilot-standin --listen 127.0.0.1:0` (UDP). As system 255,
component 190 (MAV_COMP_ID_MISSIONPLANNER) it sends a HEARTBEAT each second
and, at fixed wall-clock times:

- 0.3 s: MAV_CMD_SET_MESSAGE_INTERVAL GLOBAL_POSITION_INT at 20 Hz,
  MAV_CMD_REQUEST_MESSAGE HOME_POSITION;
- on the first MISSION_CURRENT: MISSION_REQUEST_INT of its item;
- --mode-at-s: MAV_CMD_DO_SET_MODE to Hold (PX4 AUTO.LOITER, ArduPilot
  LOITER), which an autopilot accepts;
- then (PX4 only) DO_SET_MODE OFFBOARD with no set-points streaming, which
  PX4 refuses.

It receives for --duration-s wall seconds, with every frame checked by
pymavlink (CRC with CRC_EXTRA; with --signing-key, signatures), and prints
one `peer-summary: {JSON}` line: frames by type, pymavlink's refusals,
HEARTBEAT fields, the GLOBAL_POSITION_INT rate after the request, the
ADSB_VEHICLE reports (ICAO addresses, fields in range), HOME_POSITION,
the mission item, and each COMMAND_ACK. With --spoof (and a key) it also
sends one unsigned HEARTBEAT per second, counted, for the stand-in to drop.
The Rust test asserts on the summary and on the stand-in's own report.
"""

import argparse
import math
import sys
import time

import mavpeer
from mavpeer import mavlink

SYSID, COMPID = 255, mavlink.MAV_COMP_ID_MISSIONPLANNER
# DO_SET_MODE parameters (param1 CUSTOM_MODE_ENABLED, param2, param3).
HOLD = {"px4": (1.0, 4.0, 3.0), "ardupilot": (1.0, 5.0, 0.0)}
OFFBOARD = (1.0, 6.0, 0.0)
STREAM_HZ = 20.0


class Station:
    def __init__(self, conn, args):
        self.conn = conn
        self.args = args
        self.mav = conn.mav
        self.sender = mavpeer.Sender(conn)
        self.now_s = 0.0
        self.rate_window = None
        self.rate_count = 0
        self.record = {
            "heartbeats": {"count": 0, "autopilots": [], "types": [], "custom_modes": [],
                           "base_modes": [], "senders": []},
            "adsb": {"count": 0, "icao": [], "out_of_range": 0, "flags": []},
            "global_position": {"count": 0, "out_of_range": 0, "first": None},
            "home": None,
            "mission_current": None,
            "mission_item": None,
            "acks": [],
            "sent": [],
            "spoof": {"unsigned_sent": 0},
        }

    def handle(self, msg):
        handler = getattr(self, "on_" + msg.get_type().lower(), None)
        if handler is not None:
            handler(msg)

    def on_heartbeat(self, msg):
        rec = self.record["heartbeats"]
        rec["count"] += 1
        sender = "%d/%d" % (msg.get_srcSystem(), msg.get_srcComponent())
        for key, value in (("autopilots", msg.autopilot), ("types", msg.type),
                           ("custom_modes", msg.custom_mode), ("base_modes", msg.base_mode),
                           ("senders", sender)):
            if value not in rec[key]:
                rec[key].append(value)

    def on_adsb_vehicle(self, msg):
        rec = self.record["adsb"]
        rec["count"] += 1
        if msg.ICAO_address not in rec["icao"]:
            rec["icao"].append(msg.ICAO_address)
        if msg.flags not in rec["flags"]:
            rec["flags"].append(msg.flags)
        if not (abs(msg.lat) <= 900000000 and abs(msg.lon) <= 1800000000
                and msg.ICAO_address < 1 << 24 and msg.heading < 36000):
            rec["out_of_range"] += 1

    def on_global_position_int(self, msg):
        rec = self.record["global_position"]
        rec["count"] += 1
        if self.rate_window is not None and self.rate_window[0] <= self.now_s < self.rate_window[1]:
            self.rate_count += 1
        lat, lon = msg.lat / 1e7, msg.lon / 1e7
        if rec["first"] is None:
            rec["first"] = {"lat_deg": lat, "lon_deg": lon, "alt_m": msg.alt / 1000.0,
                            "relative_alt_m": msg.relative_alt / 1000.0}
        # Within 10 km of home: the stand-in flies a 2 km (3 km) leg.
        north = (lat - mavpeer.HOME_LAT_DEG) * 111000.0
        east = (lon - mavpeer.HOME_LON_DEG) * 111000.0 * math.cos(math.radians(lat))
        if math.hypot(north, east) > 10000.0:
            rec["out_of_range"] += 1

    def on_mission_current(self, msg):
        # The current item, downloaded once: PX4 numbers the mission from 0,
        # ArduPilot keeps home as item 0 and flies from 1.
        if self.record["mission_current"] is None:
            self.record["mission_current"] = msg.seq
            self.mav.mission_request_int_send(1, 1, msg.seq, mavlink.MAV_MISSION_TYPE_MISSION)

    def on_home_position(self, msg):
        self.record["home"] = {"lat_deg": msg.latitude / 1e7, "lon_deg": msg.longitude / 1e7,
                               "alt_m": msg.altitude / 1000.0}

    def on_mission_item_int(self, msg):
        self.record["mission_item"] = {"seq": msg.seq, "frame": msg.frame,
                                       "command": msg.command, "lat_deg": msg.x / 1e7,
                                       "lon_deg": msg.y / 1e7, "z_m": msg.z,
                                       "mission_type": msg.mission_type}

    def on_command_ack(self, msg):
        self.record["acks"].append({"time_s": round(self.now_s, 2), "command": msg.command,
                                    "result": msg.result,
                                    "target": "%d/%d" % (msg.target_system, msg.target_component)})

    def command(self, command, *params):
        params = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(1, 1, command, 0, *params)
        self.record["sent"].append({"time_s": round(self.now_s, 2), "command": command,
                                    "params": params[:3]})

    def heartbeat(self):
        self.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                mavlink.MAV_STATE_ACTIVE)
        if self.args.spoof:
            self.sender.unsigned(lambda mav: mav.heartbeat_send(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink.MAV_STATE_ACTIVE))
            self.record["spoof"]["unsigned_sent"] += 1

    def schedule(self):
        """(wall time s, action) pairs, in order."""
        a = self.args
        actions = [
            (0.3, lambda: self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                       mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                                       1e6 / STREAM_HZ)),
            (0.3, lambda: self.command(mavlink.MAV_CMD_REQUEST_MESSAGE,
                                       mavlink.MAVLINK_MSG_ID_HOME_POSITION)),
            (a.mode_at_s, lambda: self.command(mavlink.MAV_CMD_DO_SET_MODE, *HOLD[a.autopilot])),
        ]
        if a.autopilot == "px4":
            actions.append((a.mode_at_s + 0.5,
                            lambda: self.command(mavlink.MAV_CMD_DO_SET_MODE, *OFFBOARD)))
        return actions

    def summary(self):
        out = dict(self.record)
        if self.rate_window is not None:
            wall = self.rate_window[1] - self.rate_window[0]
            out["global_position"]["rate_hz"] = round(
                self.rate_count / (wall * self.args.clock_speed), 2)
        out["time_s"] = round(self.now_s, 2)
        return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--clock-speed", type=float, default=1.0,
                        help="the stand-in's, to give rates in its simulated time")
    parser.add_argument("--duration-s", type=float, default=4.0)
    parser.add_argument("--mode-at-s", type=float, default=2.0)
    parser.add_argument("--signing-key")
    parser.add_argument("--spoof", action="store_true")
    args = parser.parse_args()

    conn = mavpeer.mavutil.mavlink_connection(
        "udpout:127.0.0.1:%d" % args.port, source_system=SYSID, source_component=COMPID)
    if args.signing_key:
        mavpeer.setup_signing(conn, args.signing_key)
    receiver = mavpeer.Receiver(conn)
    station = Station(conn, args)
    # GLOBAL_POSITION_INT counted from 1 s after the interval request to
    # the end, so the new rate alone is measured.
    station.rate_window = (1.3, args.duration_s)
    actions = station.schedule()
    start = time.monotonic()
    next_heartbeat = 0.0
    while True:
        now = time.monotonic() - start
        station.now_s = now
        if now >= args.duration_s:
            break
        if now >= next_heartbeat:
            station.heartbeat()
            next_heartbeat += 1.0
        while actions and actions[0][0] <= now:
            actions.pop(0)[1]()
        receiver.poll(now, station.handle)
        time.sleep(0.002)
    summary = station.summary()
    summary["receiver"] = receiver.summary()
    import pymavlink

    summary["pymavlink"] = pymavlink.__version__
    mavpeer.print_summary(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
