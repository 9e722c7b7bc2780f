#!/usr/bin/env python3
"""A minimal PX4 or ArduPilot Copter autopilot, written with pymavlink, for
`wellclear mavlink`.

Run by crates/wellclear-cli/tests/mavlink_peers.rs. It listens on UDP
(127.0.0.1, a free port), prints `listening on 127.0.0.1:PORT`, and once the
companion (`wellclear mavlink --connect udpout:127.0.0.1:PORT`) is heard it
plays a multirotor (system 1, component 1) flying its mission north at
10 m/s, 50 m above home:

- HEARTBEAT 1 Hz: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4 (--autopilot px4) or
  MAV_AUTOPILOT_ARDUPILOTMEGA (ardupilot), custom_mode of its mode (PX4
  AUTO.MISSION = main 4, sub 4; ArduPilot AUTO = 3, at start);
- GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE at the intervals asked
  with MAV_CMD_SET_MESSAGE_INTERVAL (4 Hz until then); HOME_POSITION when
  asked with MAV_CMD_REQUEST_MESSAGE; MISSION_CURRENT 1 Hz and the mission
  as MISSION_ITEM_INT on MISSION_REQUEST_INT: PX4's one waypoint (2000 m
  north) is item 0; ArduPilot's item 0 is home and the waypoint item 1;
- ADSB_VEHICLE 1 Hz of a head-on intruder (same altitude, flying south);
- COMMAND_ACK for every command addressed to it; DO_SET_MODE as the
  firmware does it: PX4 enters OFFBOARD (main 6) only while set-points
  stream (else TEMPORARILY_REJECTED) and leaves it for AUTO.LOITER when they
  stop for COM_OF_LOSS_T = 1 s; ArduPilot enters GUIDED (4) at any time and
  holds the last set-point GUID_TIMEOUT = 3 s, then stops;
- in OFFBOARD / GUIDED it flies the set-points (velocity or acceleration
  type_mask), which it ignores in any other mode.

It records everything the companion sends, as pymavlink decodes it (CRC
with CRC_EXTRA checked; with --signing-key every signature too), and prints
one `peer-summary: {JSON}` line at the end, which the Rust test asserts on.
With --spoof (and a key) it also sends, each second, an unsigned and a
wrongly signed ADSB_VEHICLE of two other intruders on the same collision
course: a companion that drops them reports neither.

It ends at --duration-s (simulated) or when the companion has been silent
for --quiet-s wall seconds after it was heard. Exit 1 if the companion was
never heard (after --wait-s wall seconds).
"""

import argparse
import math
import sys
import time

import mavpeer
from mavpeer import mavlink

SYSID = 1
COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1
ALTITUDE_REL_M = 50.0
WAYPOINT_NORTH_M = 2000.0
# base_mode of an armed vehicle in a custom mode (CUSTOM_MODE_ENABLED |
# STABILIZE | GUIDED | AUTO | SAFETY_ARMED), as PX4 SITL reports in AUTO.
BASE_MODE = 157
DEFAULT_INTERVAL_US = 250000
INTRUDER_ICAO = 0xABC123
SPOOF_UNSIGNED_ICAO = 0x5900F1
SPOOF_WRONG_KEY_ICAO = 0x5900F2
MAX_SPEED_MPS = 20.0
WELL_CLEAR_HORIZONTAL_M, WELL_CLEAR_VERTICAL_M = 609.6, 76.2
NMAC_HORIZONTAL_M, NMAC_VERTICAL_M = 152.4, 30.48


class Px4:
    """PX4's modes (custom_mode = main << 16 | sub << 24) and its OFFBOARD
    rules: entered only while set-points stream (a set-point within 0.5 s),
    left for AUTO.LOITER after COM_OF_LOSS_T = 1 s without one."""

    autopilot = mavlink.MAV_AUTOPILOT_PX4
    MAIN_POSCTL, MAIN_AUTO, MAIN_OFFBOARD = 3, 4, 6
    SUB_LOITER, SUB_MISSION = 3, 4
    OFFBOARD_SIGNAL_S = 0.5
    COM_OF_LOSS_T_S = 1.0
    start_mode = mavpeer.px4_custom_mode(MAIN_AUTO, SUB_MISSION)
    hold_mode = mavpeer.px4_custom_mode(MAIN_AUTO, SUB_LOITER)
    pilot_mode = mavpeer.px4_custom_mode(MAIN_POSCTL)
    # The mission: one waypoint, item 0.
    mission_current = 0

    def name(self, custom_mode):
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main == self.MAIN_OFFBOARD:
            return "OFFBOARD"
        names = {(self.MAIN_AUTO, self.SUB_MISSION): "AUTO.MISSION",
                 (self.MAIN_AUTO, self.SUB_LOITER): "AUTO.LOITER",
                 (self.MAIN_POSCTL, 0): "POSCTL"}
        return names.get((main, sub), "main %d sub %d" % (main, sub))

    def role(self, custom_mode):
        return {"AUTO.MISSION": "mission", "OFFBOARD": "avoidance"}.get(
            self.name(custom_mode), "hold")

    def set_mode(self, main, sub, setpoint_age_s):
        """(MAV_RESULT, the new custom_mode or None)."""
        if main == self.MAIN_OFFBOARD:
            if setpoint_age_s is None or setpoint_age_s > self.OFFBOARD_SIGNAL_S:
                return mavlink.MAV_RESULT_TEMPORARILY_REJECTED, None
            sub = 0
        return mavlink.MAV_RESULT_ACCEPTED, mavpeer.px4_custom_mode(main, sub)

    def setpoint_lost(self, setpoint_age_s):
        """In the avoidance mode without set-points for this long: the new
        custom_mode (a failsafe), or None; and whether to fly the last one."""
        if setpoint_age_s is None or setpoint_age_s > self.COM_OF_LOSS_T_S:
            return self.hold_mode, False
        return None, True

    def mission_items(self):
        return {0: (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, WAYPOINT_NORTH_M, ALTITUDE_REL_M)}


class ArduCopter:
    """ArduPilot Copter's mode numbers and its GUIDED rules: GUIDED accepted
    at any time, set-points flown in GUIDED only, a velocity held for
    GUID_TIMEOUT = 3 s after the last set-point, then a stop (mode kept)."""

    autopilot = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    AUTO, GUIDED, LOITER, RTL, LAND, POSHOLD = 3, 4, 5, 6, 9, 16
    GUID_TIMEOUT_S = 3.0
    start_mode = AUTO
    hold_mode = LOITER
    pilot_mode = POSHOLD
    # ArduPilot keeps home as mission item 0; the waypoint is item 1.
    mission_current = 1

    def name(self, custom_mode):
        names = {self.AUTO: "AUTO", self.GUIDED: "GUIDED", self.LOITER: "LOITER",
                 self.RTL: "RTL", self.LAND: "LAND", self.POSHOLD: "POSHOLD"}
        return names.get(custom_mode, "mode %d" % custom_mode)

    def role(self, custom_mode):
        return {self.AUTO: "mission", self.GUIDED: "avoidance"}.get(custom_mode, "hold")

    def set_mode(self, main, sub, setpoint_age_s):
        if main not in (self.AUTO, self.GUIDED, self.LOITER, self.RTL, self.LAND, self.POSHOLD):
            return mavlink.MAV_RESULT_DENIED, None
        return mavlink.MAV_RESULT_ACCEPTED, main

    def setpoint_lost(self, setpoint_age_s):
        return None, setpoint_age_s is not None and setpoint_age_s <= self.GUID_TIMEOUT_S

    def mission_items(self):
        return {0: (mavlink.MAV_FRAME_GLOBAL_INT, 0.0, mavpeer.HOME_ALT_M),
                1: (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, WAYPOINT_NORTH_M, ALTITUDE_REL_M)}


FIRMWARE = {"px4": Px4, "ardupilot": ArduCopter}


class Vehicle:
    """A point-mass multirotor whose velocity follows the wanted one with a
    0.5 s lag, flying its mission, holding, or the set-points of its
    avoidance mode (OFFBOARD, GUIDED)."""

    def __init__(self, speed_mps, custom_mode):
        self.pos = [0.0, 0.0, -ALTITUDE_REL_M]
        self.vel = [speed_mps, 0.0, 0.0]
        self.cruise_mps = speed_mps
        self.custom_mode = custom_mode

    def wanted_velocity(self, role, setpoint):
        if role == "mission":
            dn = WAYPOINT_NORTH_M - self.pos[0]
            de, dd = -self.pos[1], -ALTITUDE_REL_M - self.pos[2]
            dist = math.sqrt(dn * dn + de * de + dd * dd)
            if dist < 1.0:
                return [0.0, 0.0, 0.0]
            speed = min(self.cruise_mps, dist)
            return [speed * dn / dist, speed * de / dist, speed * dd / dist]
        if role == "avoidance" and setpoint is not None:
            mask = setpoint.type_mask
            if mask & 0b111000 == 0:  # velocity used
                return [setpoint.vx, setpoint.vy, setpoint.vz]
            if mask & 0b111000000 == 0:  # acceleration used: integrated
                return [self.vel[0] + setpoint.afx * 0.5, self.vel[1] + setpoint.afy * 0.5,
                        self.vel[2] + setpoint.afz * 0.5]
            return list(self.vel)
        return [0.0, 0.0, 0.0]

    def step(self, dt_s, role, setpoint):
        wanted = self.wanted_velocity(role, setpoint)
        speed = math.sqrt(sum(w * w for w in wanted))
        if not math.isfinite(speed):
            wanted = [0.0, 0.0, 0.0]
        elif speed > MAX_SPEED_MPS:
            wanted = [w * MAX_SPEED_MPS / speed for w in wanted]
        share = min(1.0, dt_s / 0.5)
        for i in range(3):
            self.vel[i] += (wanted[i] - self.vel[i]) * share
            self.pos[i] += self.vel[i] * dt_s


class Autopilot:
    def __init__(self, conn, args):
        self.conn = conn
        self.args = args
        self.mav = conn.mav
        self.sender = mavpeer.Sender(conn)
        self.firmware = FIRMWARE[args.autopilot]()
        self.vehicle = Vehicle(args.ownship_speed_mps, self.firmware.start_mode)
        self.intervals_us = {}
        self.next_send_s = {}
        self.setpoint = None
        self.setpoint_time_s = None
        self.now_s = 0.0
        self.record = {
            "heartbeats": {"count": 0, "types": [], "autopilots": [], "system_status": []},
            "collision": {"count": 0, "ids": [], "srcs": [], "actions": [], "threat_levels": [],
                          "nonfinite": 0, "first_time_s": None},
            "setpoints": {"count": 0, "type_masks": [], "frames": [], "targets": [],
                          "nonfinite": 0, "max_horizontal_mps": 0.0, "max_climb_mps": 0.0,
                          "max_descent_mps": 0.0,
                          "max_acceleration_mps2": 0.0, "first_time_s": None},
            "commands": [],
            "set_mode": [],
            "intervals_requested": {},
            "messages_requested": [],
            "mission_requests": [],
            "statustext": [],
            "modes": [{"time_s": 0.0, "mode": self.mode_name(), "cause": "start"}],
            "misaddressed_commands": 0,
            "spoof": {"unsigned_sent": 0, "wrong_key_sent": 0},
            "min_horizontal_separation_m": None,
            "min_distance_m": None,
            "loss_of_well_clear_f3442": False,
            "nmac": False,
        }

    # ---- what the companion sends

    def handle(self, msg):
        kind = msg.get_type()
        handler = getattr(self, "on_" + kind.lower(), None)
        if handler is not None:
            handler(msg)

    def on_heartbeat(self, msg):
        rec = self.record["heartbeats"]
        rec["count"] += 1
        for key, value in (("types", msg.type), ("autopilots", msg.autopilot),
                           ("system_status", msg.system_status)):
            if value not in rec[key]:
                rec[key].append(value)

    def on_collision(self, msg):
        rec = self.record["collision"]
        rec["count"] += 1
        if rec["first_time_s"] is None:
            rec["first_time_s"] = round(self.now_s, 2)
        for key, value in (("ids", msg.id), ("srcs", msg.src), ("actions", msg.action),
                           ("threat_levels", msg.threat_level)):
            if value not in rec[key]:
                rec[key].append(value)
        if not mavpeer.finite(msg.time_to_minimum_delta, msg.altitude_minimum_delta,
                              msg.horizontal_minimum_delta):
            rec["nonfinite"] += 1

    def on_set_position_target_local_ned(self, msg):
        rec = self.record["setpoints"]
        rec["count"] += 1
        if rec["first_time_s"] is None:
            rec["first_time_s"] = round(self.now_s, 2)
        for key, value in (("type_masks", msg.type_mask), ("frames", msg.coordinate_frame),
                           ("targets", "%d/%d" % (msg.target_system, msg.target_component))):
            if value not in rec[key]:
                rec[key].append(value)
        values = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz,
                  msg.yaw, msg.yaw_rate)
        used = _used_fields(msg.type_mask, values)
        if not mavpeer.finite(*used):
            rec["nonfinite"] += 1
            return
        if msg.type_mask & 0b111000 == 0:
            rec["max_horizontal_mps"] = max(rec["max_horizontal_mps"], math.hypot(msg.vx, msg.vy))
            rec["max_climb_mps"] = max(rec["max_climb_mps"], -msg.vz)
            rec["max_descent_mps"] = max(rec["max_descent_mps"], msg.vz)
        if msg.type_mask & 0b111000000 == 0:
            rec["max_acceleration_mps2"] = max(
                rec["max_acceleration_mps2"], math.sqrt(msg.afx**2 + msg.afy**2 + msg.afz**2))
        if (msg.target_system, msg.target_component) == (SYSID, COMPID):
            self.setpoint, self.setpoint_time_s = msg, self.now_s

    def on_statustext(self, msg):
        text = msg.text
        if isinstance(text, bytes):
            text = text.decode("utf-8", "replace")
        self.record["statustext"].append({"time_s": round(self.now_s, 2),
                                          "severity": msg.severity, "text": text.rstrip("\0")})

    def on_mission_request_int(self, msg):
        self.record["mission_requests"].append(msg.seq)
        item = self.firmware.mission_items().get(msg.seq)
        if item is None:
            return
        frame, north_m, z_m = item
        lat, lon, _ = mavpeer.ned_to_geo(north_m, 0.0, 0.0)
        current = int(msg.seq == self.firmware.mission_current)
        self.mav.mission_item_int_send(
            msg.get_srcSystem(), msg.get_srcComponent(), msg.seq, frame,
            mavlink.MAV_CMD_NAV_WAYPOINT, current, 1, 0.0, 0.0, 0.0, float("nan"),
            mavpeer.e7(lat), mavpeer.e7(lon), z_m, mavlink.MAV_MISSION_TYPE_MISSION)

    def on_command_long(self, msg):
        params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7]
        self.command(msg, msg.command, params)

    def on_command_int(self, msg):
        params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z]
        self.command(msg, msg.command, params)

    def command(self, msg, command, params):
        entry = {"time_s": round(self.now_s, 2), "command": command,
                 "params": [p if mavpeer.finite(p) else str(p) for p in params]}
        self.record["commands"].append(entry)
        if msg.target_system not in (0, SYSID) or msg.target_component not in (0, COMPID):
            self.record["misaddressed_commands"] += 1
            return
        result = self.execute(command, params)
        entry["result"] = result
        self.mav.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def execute(self, command, params):
        if command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id, interval = int(params[0]), params[1]
            self.record["intervals_requested"][str(msg_id)] = interval
            self.intervals_us[msg_id] = interval
            self.next_send_s.pop(msg_id, None)
            return mavlink.MAV_RESULT_ACCEPTED
        if command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            msg_id = int(params[0])
            self.record["messages_requested"].append(msg_id)
            if msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                self.send_home()
                return mavlink.MAV_RESULT_ACCEPTED
            return mavlink.MAV_RESULT_UNSUPPORTED
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            self.record["set_mode"].append(params[:3])
            return self.set_mode(params)
        return mavlink.MAV_RESULT_UNSUPPORTED

    def set_mode(self, params):
        if not (int(params[0]) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return mavlink.MAV_RESULT_DENIED
        result, custom_mode = self.firmware.set_mode(
            int(params[1]), int(params[2]), self.setpoint_age_s())
        if custom_mode is not None:
            self.change_mode(custom_mode, "command")
        return result

    def setpoint_age_s(self):
        return None if self.setpoint_time_s is None else self.now_s - self.setpoint_time_s

    def mode_name(self):
        return self.firmware.name(self.vehicle.custom_mode)

    def role(self):
        return self.firmware.role(self.vehicle.custom_mode)

    def change_mode(self, custom_mode, cause):
        if custom_mode != self.vehicle.custom_mode:
            self.vehicle.custom_mode = custom_mode
            self.record["modes"].append({"time_s": round(self.now_s, 2),
                                         "mode": self.mode_name(), "cause": cause})

    # ---- what the autopilot sends

    def send_home(self):
        self.mav.home_position_send(
            mavpeer.e7(mavpeer.HOME_LAT_DEG), mavpeer.e7(mavpeer.HOME_LON_DEG),
            int(round(mavpeer.HOME_ALT_M * 1000)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
            0.0, 0.0, 0.0, int(self.now_s * 1e6))

    def due(self, msg_id, default_us):
        """Is msg_id due now at its requested (or default) interval?"""
        interval = self.intervals_us.get(msg_id, 0)
        if interval == -1:
            return False
        if interval <= 0:
            interval = default_us
        next_s = self.next_send_s.get(msg_id, 0.0)
        if self.now_s + 1e-9 < next_s:
            return False
        self.next_send_s[msg_id] = max(next_s + interval / 1e6, self.now_s)
        return True

    def send_streams(self):
        v = self.vehicle
        boot_ms = int(self.now_s * 1000) & 0xFFFFFFFF
        if self.due(mavlink.MAVLINK_MSG_ID_HEARTBEAT, 1000000):
            self.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, self.firmware.autopilot,
                                    BASE_MODE, v.custom_mode, mavlink.MAV_STATE_ACTIVE)
        if self.due(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, DEFAULT_INTERVAL_US):
            lat, lon, alt = mavpeer.ned_to_geo(*v.pos)
            hdg = int(round(math.degrees(math.atan2(v.vel[1], v.vel[0])) % 360 * 100)) % 36000
            self.mav.global_position_int_send(
                boot_ms, mavpeer.e7(lat), mavpeer.e7(lon), int(round(alt * 1000)),
                int(round(-v.pos[2] * 1000)), *[int(round(c * 100)) for c in v.vel], hdg)
        if self.due(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, DEFAULT_INTERVAL_US):
            self.mav.local_position_ned_send(boot_ms, *v.pos, *v.vel)
        if self.due(mavlink.MAVLINK_MSG_ID_ATTITUDE, DEFAULT_INTERVAL_US):
            yaw = math.atan2(v.vel[1], v.vel[0])
            self.mav.attitude_send(boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
        if self.due(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT, 1000000):
            items = self.firmware.mission_items()
            self.mav.mission_current_send(self.firmware.mission_current, len(items),
                                          mavlink.MISSION_STATE_ACTIVE)
        if self.due(mavlink.MAVLINK_MSG_ID_ADSB_VEHICLE, 1000000):
            self.send_traffic()

    def intruder_ned(self, offset_m=0.0):
        north = self.args.intruder_north_m + offset_m - self.args.intruder_speed_mps * self.now_s
        return [north, 0.0, -ALTITUDE_REL_M]

    def adsb(self, icao, ned, callsign):
        lat, lon, alt = mavpeer.ned_to_geo(*ned)
        flags = (mavlink.ADSB_FLAGS_VALID_COORDS | mavlink.ADSB_FLAGS_VALID_ALTITUDE
                 | mavlink.ADSB_FLAGS_VALID_HEADING | mavlink.ADSB_FLAGS_VALID_VELOCITY
                 | mavlink.ADSB_FLAGS_VALID_CALLSIGN)
        speed_cms = int(round(self.args.intruder_speed_mps * 100))
        return lambda mav: mav.adsb_vehicle_send(
            icao, mavpeer.e7(lat), mavpeer.e7(lon), mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC,
            int(round(alt * 1000)), 18000, speed_cms, 0, callsign,
            mavlink.ADSB_EMITTER_TYPE_LIGHT, 0, flags, 1200)

    def send_traffic(self):
        self.adsb(INTRUDER_ICAO, self.intruder_ned(), b"INTRUDR1")(self.mav)
        if not self.args.spoof:
            return
        # Two more on the same course, 100 m behind and ahead of it: one
        # unsigned, one signed with a key the companion does not hold.
        self.sender.unsigned(self.adsb(SPOOF_UNSIGNED_ICAO, self.intruder_ned(-100.0), b"SPOOF1"))
        self.record["spoof"]["unsigned_sent"] += 1
        self.sender.unsigned(lambda mav: mav.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR, self.firmware.autopilot, BASE_MODE,
            self.firmware.pilot_mode, mavlink.MAV_STATE_ACTIVE))
        self.record["spoof"]["unsigned_sent"] += 1
        self.sender.wrong_key(self.adsb(SPOOF_WRONG_KEY_ICAO, self.intruder_ned(100.0), b"SPOOF2"))
        self.record["spoof"]["wrong_key_sent"] += 1

    # ---- the simulation

    def step(self, now_s):
        dt = now_s - self.now_s
        self.now_s = now_s
        v = self.vehicle
        fly = None
        if self.role() == "avoidance":
            failsafe_mode, keep = self.firmware.setpoint_lost(self.setpoint_age_s())
            if failsafe_mode is not None:
                self.change_mode(failsafe_mode, "failsafe")
            elif keep:
                fly = self.setpoint
        v.step(dt, self.role(), fly)
        intruder = self.intruder_ned()
        d = [a - b for a, b in zip(v.pos, intruder)]
        horizontal = math.hypot(d[0], d[1])
        distance = math.sqrt(horizontal**2 + d[2] ** 2)
        vertical = abs(d[2])
        for key, value in (("min_horizontal_separation_m", horizontal), ("min_distance_m", distance)):
            old = self.record[key]
            self.record[key] = value if old is None else min(old, value)
        # ASTM F3442 well clear (2000 ft horizontally, 250 ft vertically) and
        # a near mid-air collision (500 ft, 100 ft), as the Monte Carlo counts.
        if horizontal < WELL_CLEAR_HORIZONTAL_M and vertical < WELL_CLEAR_VERTICAL_M:
            self.record["loss_of_well_clear_f3442"] = True
        if horizontal < NMAC_HORIZONTAL_M and vertical < NMAC_VERTICAL_M:
            self.record["nmac"] = True
        self.send_streams()

    def summary(self):
        out = dict(self.record)
        for key in ("min_horizontal_separation_m", "min_distance_m"):
            if out[key] is not None:
                out[key] = round(out[key], 2)
        out["final_mode"] = self.mode_name()
        out["autopilot"] = self.args.autopilot
        out["ownship_ned_m"] = [round(c, 2) for c in self.vehicle.pos]
        out["time_s"] = round(self.now_s, 2)
        return out


def _used_fields(type_mask, values):
    """The SET_POSITION_TARGET fields its type_mask does not ignore (bits 0-8
    position, velocity, acceleration; 10 yaw, 11 yaw rate)."""
    bits = list(range(9)) + [10, 11]
    return [value for bit, value in zip(bits, values) if not type_mask & (1 << bit)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--autopilot", choices=sorted(FIRMWARE), default="px4")
    parser.add_argument("--duration-s", type=float, default=60.0)
    parser.add_argument("--clock-speed", type=float, default=1.0)
    parser.add_argument("--quiet-s", type=float, default=1.5)
    parser.add_argument("--wait-s", type=float, default=30.0)
    parser.add_argument("--ownship-speed-mps", type=float, default=10.0)
    parser.add_argument("--intruder-north-m", type=float, default=2500.0)
    parser.add_argument("--intruder-speed-mps", type=float, default=20.0)
    parser.add_argument("--signing-key")
    parser.add_argument("--spoof", action="store_true")
    args = parser.parse_args()

    conn = mavpeer.mavutil.mavlink_connection(
        "udpin:127.0.0.1:0", source_system=SYSID, source_component=COMPID)
    if args.signing_key:
        mavpeer.setup_signing(conn, args.signing_key)
    receiver = mavpeer.Receiver(conn)
    autopilot = Autopilot(conn, args)
    mavpeer.announce("listening on 127.0.0.1:%d" % conn.port.getsockname()[1])

    # The simulation starts when the companion is first heard, so a slow
    # start of its binary takes nothing from the encounter.
    started = time.monotonic()
    while receiver.last_wall is None:
        receiver.poll(0.0, autopilot.handle)
        if time.monotonic() - started > args.wait_s:
            mavpeer.announce("FAIL: the companion was not heard within %.0f s" % args.wait_s)
            mavpeer.print_summary({"receiver": receiver.summary(), **autopilot.summary()})
            return 1
        time.sleep(0.005)
    clock = mavpeer.Clock(args.clock_speed)
    while True:
        now_s = clock.now_s()
        receiver.poll(now_s, autopilot.handle)
        if now_s >= args.duration_s:
            end = "duration"
            break
        if time.monotonic() - receiver.last_wall > args.quiet_s:
            end = "companion silent"
            break
        autopilot.step(now_s)
        clock.sleep_until(now_s + 0.01, limit_wall_s=0.002)
    summary = autopilot.summary()
    summary["end"] = end
    summary["receiver"] = receiver.summary()
    summary["pymavlink"] = _pymavlink_version()
    mavpeer.print_summary(summary)
    return 0


def _pymavlink_version():
    import pymavlink

    return pymavlink.__version__


if __name__ == "__main__":
    sys.exit(main())
