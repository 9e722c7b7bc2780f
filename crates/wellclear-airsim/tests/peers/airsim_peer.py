#!/usr/bin/env python3
"""Drives an AirSim server with an official AirSim Python client.

The point is that code nobody at wellclear wrote (microsoft/AirSim's `airsim`
1.8.1 or Cosys-AirSim's `cosysairsim` 3.5.0, with their own msgpack-rpc
transports) packs our requests and unpacks our replies: every call goes
through the client's public methods and types (Vector3r, Pose, YawMode, ...).
Run by crates/wellclear-airsim/tests/peers.rs against the stand-in
(`wellclear-airsim-standin --clock-speed 10 --vehicle Drone1
--object Intruder=100,0,-10`); the expectations are those of a real AirSim
server (AirLib's RpcLibServerBase.cpp / MultirotorApiBase.cpp), with flown
distances checked for the commanded axis and sign, not for perfect tracking
(see MIN_TRACKED_SHARE).

Prints one line per check, "ok   NAME: detail"; on the first failure prints
"FAIL NAME: reason" (and, if the client raised, its traceback on stderr) and
exits 1. The last line on success is
"peer: all N checks passed in T s (CLIENT VERSION against the FLAVOUR stand-in)".

Usage: airsim_peer.py --port PORT --client airsim|cosysairsim
                      [--server airsim|cosys-airsim] [--host 127.0.0.1]
"""

import argparse
import contextlib
import importlib
import io
import math
import sys
import time
import traceback

# Server versions a real server reports (getServerVersion,
# getMinRequiredClientVersion): AirSim/Colosseum 1/1, Cosys-AirSim 4/4.
SERVER_VERSIONS = {"airsim": (1, 1), "cosys-airsim": (4, 4)}
OWN_FLAVOUR = {"airsim": "airsim", "cosysairsim": "cosys-airsim"}

VEHICLE = "Drone1"
OBJECT = "Intruder"
OBJECT_NED_M = (100.0, 0.0, -10.0)
ADDED_VEHICLE = "Intruder2"
# Per-call timeout (s). The clients default to 3600 s, which would hang CI.
RPC_TIMEOUT_S = 10
# Position tolerances (m): flown manoeuvres, and poses that are only stored
# (the server sends float32, so 1e-3 m is float rounding with room).
FLOWN_TOL_M = 0.5
STORED_TOL_M = 1e-3
# A velocity command is followed with a lag, in the stand-in as in AirSim's
# simple_flight (microsoft/AirSim#443: "takes a while to reach the desired
# velocity"): a move of speed v for t s from a hover covers less than v t.
# What it must show is the axis and sign of the command (our bytes unpacked
# as vx, vy, vz): at least this share of v t along the command, at most
# v t + FLOWN_TOL_M, and within FLOWN_TOL_M of its line.
MIN_TRACKED_SHARE = 0.1
# Slower than this is still (m/s); how long (wall s) a hover may take to get
# there, and simContinueForTime to pause again.
STILL_MPS = 0.05
SETTLE_LIMIT_S = 5.0


class CheckFailed(Exception):
    """A check's expectation did not hold; the message says what was seen."""


def expect(condition, reason):
    if not condition:
        raise CheckFailed(reason)


def fmt_vec(v):
    return "(%.3f, %.3f, %.3f)" % (v.x_val, v.y_val, v.z_val)


def near(v, ned, tol_m):
    return all(abs(a - b) <= tol_m for a, b in zip((v.x_val, v.y_val, v.z_val), ned))


def along(before, after, command_ned, duration_s):
    """How a move by `command_ned` (m/s) for `duration_s` went from `before` to
    `after`: (progress along the command m, off its line m, ideal v t m)."""
    d = [after.x_val - before.x_val, after.y_val - before.y_val, after.z_val - before.z_val]
    speed = math.sqrt(sum(c * c for c in command_ned))
    unit = [c / speed for c in command_ned]
    progress = sum(x * u for x, u in zip(d, unit))
    off = math.sqrt(sum((x - progress * u) ** 2 for x, u in zip(d, unit)))
    return progress, off, speed * duration_s


def check_tracked(what, before, after, command_ned, duration_s):
    progress, off, ideal = along(before, after, command_ned, duration_s)
    expect(MIN_TRACKED_SHARE * ideal <= progress <= ideal + FLOWN_TOL_M and off <= FLOWN_TOL_M,
           "%s: moved from %s to %s: %.3f m along the command (expected %.2f..%.2f m, v t = %.2f m), "
           "%.3f m off its line" % (what, fmt_vec(before), fmt_vec(after), progress, MIN_TRACKED_SHARE * ideal,
                                    ideal + FLOWN_TOL_M, ideal, off))
    return "%s -> %s: %.2f m along (v t %.1f m), %.2f m off" % (
        fmt_vec(before), fmt_vec(after), progress, ideal, off)


def same_rotation(q, r, tol=1e-3):
    # q and -q are the same rotation.
    dot = q.w_val * r.w_val + q.x_val * r.x_val + q.y_val * r.y_val + q.z_val * r.z_val
    return abs(abs(dot) - 1.0) <= tol


def finite_pose(pose):
    p, q = pose.position, pose.orientation
    return all(math.isfinite(x) for x in (p.x_val, p.y_val, p.z_val, q.w_val, q.x_val, q.y_val, q.z_val))


def yaw_quaternion(airsim, yaw_rad):
    # airsim has to_quaternion(pitch, roll, yaw); cosysairsim renamed it to
    # euler_to_quaternion(roll, pitch, yaw). Both return the client's Quaternionr.
    if hasattr(airsim, "to_quaternion"):
        return airsim.to_quaternion(0.0, 0.0, yaw_rad)
    return airsim.euler_to_quaternion(0.0, 0.0, yaw_rad)


class Peer:
    """The checks, in order; each returns a one-line detail or raises."""

    def __init__(self, airsim, msgpackrpc, args):
        self.airsim = airsim
        self.msgpackrpc = msgpackrpc
        self.args = args
        self.client = airsim.MultirotorClient(ip=args.host, port=args.port, timeout_value=RPC_TIMEOUT_S)
        self.pending_move = None

    def position(self, vehicle_name=""):
        return self.client.getMultirotorState(vehicle_name=vehicle_name).kinematics_estimated.position

    def check_confirm_connection(self):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            self.client.confirmConnection()
        text = out.getvalue() + err.getvalue()
        expect("Connected!" in text, "no 'Connected!' in %r" % text)
        server_ver, server_min_client = SERVER_VERSIONS[self.args.server]
        client_ver = self.client.getClientVersion()
        client_min_server = self.client.getMinRequiredServerVersion()
        ver_info = "Client Ver:%d (Min Req: %d), Server Ver:%d (Min Req: %d)" % (
            client_ver, server_min_client, server_ver, client_min_server)
        expect(ver_info in text, "expected %r in %r" % (ver_info, text))
        if server_ver < client_min_server:
            warning = "server is of older version and not supported by this client"
        elif client_ver < server_min_client:
            warning = "client is of older version and not supported by this server"
        else:
            expect("older version" not in text, "unexpected version warning in %r" % text)
            return ver_info
        expect(warning in text, "expected the warning %r in %r" % (warning, text))
        expect(ver_info in err.getvalue(), "version info not on stderr: %r" % err.getvalue())
        return "version mismatch warned as expected: %s (%s)" % (warning, ver_info)

    def check_ping(self):
        reply = self.client.ping()
        expect(reply is True, "ping returned %r" % (reply,))
        return "True"

    def check_versions(self):
        server_ver = self.client.getServerVersion()
        min_client = self.client.getMinRequiredClientVersion()
        expected = SERVER_VERSIONS[self.args.server]
        expect((server_ver, min_client) == expected,
               "getServerVersion/getMinRequiredClientVersion = %r/%r, expected %r/%r"
               % ((server_ver, min_client) + expected))
        return "server %d, min client %d" % (server_ver, min_client)

    def check_list_vehicles(self):
        names = self.client.listVehicles()
        expect(names == [VEHICLE], "listVehicles returned %r, expected %r" % (names, [VEHICLE]))
        return repr(names)

    def check_landed_state(self):
        state = self.client.getMultirotorState()
        a = self.airsim
        expect(isinstance(state, a.MultirotorState), "got %r" % type(state))
        k = state.kinematics_estimated
        expect(isinstance(k, a.KinematicsState) and isinstance(k.position, a.Vector3r)
               and isinstance(k.orientation, a.Quaternionr) and isinstance(state.gps_location, a.GeoPoint)
               and isinstance(state.collision, a.CollisionInfo),
               "nested types: %r" % {key: type(v).__name__ for key, v in vars(state).items()})
        expect(isinstance(state.timestamp, int) and state.timestamp > 0,
               "timestamp %r, expected a positive int (ns)" % (state.timestamp,))
        expect(state.landed_state == a.LandedState.Landed,
               "landed_state %r before takeoff, expected Landed (0)" % (state.landed_state,))
        expect(near(k.position, (0.0, 0.0, 0.0), FLOWN_TOL_M),
               "position %s, expected the origin" % fmt_vec(k.position))
        return "Landed at %s, timestamp %d ns" % (fmt_vec(k.position), state.timestamp)

    def check_api_control(self):
        reply = self.client.enableApiControl(True)
        expect(reply is None, "enableApiControl returned %r, expected None" % (reply,))
        armed = self.client.armDisarm(True)
        expect(armed is True, "armDisarm(True) returned %r" % (armed,))
        return "enableApiControl None, armDisarm True"

    def check_takeoff(self):
        start = time.monotonic()
        future = self.client.takeoffAsync(timeout_sec=20)
        future.join()
        expect(future.error is None, "takeoff error %r" % (future.error,))
        expect(future.result is True, "takeoff result %r" % (future.result,))
        state = self.client.getMultirotorState()
        pos = state.kinematics_estimated.position
        expect(state.landed_state == self.airsim.LandedState.Flying,
               "landed_state %r after takeoff, expected Flying (1)" % (state.landed_state,))
        expect(near(pos, (0.0, 0.0, -3.0), FLOWN_TOL_M),
               "position %s, expected about (0, 0, -3)" % fmt_vec(pos))
        return "Flying at %s after %.2f s wall" % (fmt_vec(pos), time.monotonic() - start)

    def wait_still(self):
        """Polls until the vehicle (hovering, unpaused) is still; returns the sim
        seconds that took. The moves start from rest, so their checks do not
        measure what a previous manoeuvre left."""
        first = self.client.getMultirotorState()
        deadline = time.monotonic() + SETTLE_LIMIT_S
        while True:
            state = self.client.getMultirotorState()
            v = state.kinematics_estimated.linear_velocity
            speed = math.sqrt(v.x_val ** 2 + v.y_val ** 2 + v.z_val ** 2)
            if speed < STILL_MPS:
                return (state.timestamp - first.timestamp) * 1e-9, state.kinematics_estimated.position
            expect(time.monotonic() < deadline,
                   "still %.3f m/s (velocity %s) %.0f s after the task" % (speed, fmt_vec(v), SETTLE_LIMIT_S))
            time.sleep(0.01)

    def check_settle_after_takeoff(self):
        sim_s, pos = self.wait_still()
        expect(near(pos, (0.0, 0.0, -3.0), FLOWN_TOL_M),
               "settled at %s, expected about (0, 0, -3)" % fmt_vec(pos))
        return "still at %s after %.1f s sim" % (fmt_vec(pos), sim_s)

    def check_settle_after_move(self):
        sim_s, pos = self.wait_still()
        return "still at %s after %.1f s sim" % (fmt_vec(pos), sim_s)

    def check_move_by_velocity(self):
        a = self.airsim
        before = self.position()
        future = self.client.moveByVelocityAsync(2, 0, 0, 1, drivetrain=a.DrivetrainType.MaxDegreeOfFreedom,
                                                 yaw_mode=a.YawMode(False, 0))
        future.join()
        expect(future.error is None and future.result is True,
               "moveByVelocity error %r result %r, expected True" % (future.error, future.result))
        return check_tracked("2 m/s north for 1 s", before, self.position(), (2.0, 0.0, 0.0), 1.0)

    def check_pause(self):
        reply = self.client.simPause(True)
        expect(reply is None, "simPause returned %r" % (reply,))
        paused = self.client.simIsPause()
        expect(paused is True, "simIsPause() %r after simPause(True)" % (paused,))
        return "simIsPause True"

    def check_continue_for_time(self):
        before = self.position()
        # Not joined: the reply comes when the 2 s task ends or is cancelled,
        # which exercises replies matched by msgid while other calls go on.
        self.pending_move = self.client.moveByVelocityAsync(0, 3, 0, 2)
        self.client.simContinueForTime(1.0)
        # AirSim's simContinueForTime returns at once and pauses again after
        # the sim time; wait (a bounded while) for the pause to come back.
        deadline = time.monotonic() + SETTLE_LIMIT_S
        while not self.client.simIsPause():
            expect(time.monotonic() < deadline,
                   "simIsPause() still False %.0f s after simContinueForTime(1.0)" % SETTLE_LIMIT_S)
            time.sleep(0.02)
        state = self.client.getMultirotorState()
        k = state.kinematics_estimated
        detail = check_tracked("3 m/s east for 1 s (paused, simContinueForTime)", before, k.position,
                               (0.0, 3.0, 0.0), 1.0)
        # Mid-move: the velocity the server reports must point east too.
        v = k.linear_velocity
        expect(v.y_val >= MIN_TRACKED_SHARE * 3.0 and abs(v.x_val) <= FLOWN_TOL_M
               and abs(v.z_val) <= FLOWN_TOL_M,
               "linear_velocity %s mid-move, expected east (0, %.1f..3, 0)"
               % (fmt_vec(v), MIN_TRACKED_SHARE * 3.0))
        move = self.pending_move
        expect(move.result is None and move.error is None,
               "the 2 s move already answered (result %r, error %r) after 1 s" % (move.result, move.error))
        return "%s, velocity %s, paused again, move still running" % (detail, fmt_vec(v))

    def check_vehicle_pose(self):
        a = self.airsim
        pose = self.client.simGetVehiclePose()
        expect(isinstance(pose, a.Pose) and finite_pose(pose), "simGetVehiclePose() gave %r" % vars(pose))
        state_pos = self.position()
        expect(near(pose.position, (state_pos.x_val, state_pos.y_val, state_pos.z_val), 0.01),
               "pose %s but state %s" % (fmt_vec(pose.position), fmt_vec(state_pos)))
        target = a.Pose(a.Vector3r(10.0, 20.0, -5.0), yaw_quaternion(a, 0.5))
        reply = self.client.simSetVehiclePose(target, True)
        expect(reply is None, "simSetVehiclePose returned %r" % (reply,))
        got = self.client.simGetVehiclePose(vehicle_name=VEHICLE)
        expect(near(got.position, (10.0, 20.0, -5.0), STORED_TOL_M),
               "set (10, 20, -5), got %s" % fmt_vec(got.position))
        expect(same_rotation(got.orientation, target.orientation),
               "set orientation %r, got %r" % (vars(target.orientation), vars(got.orientation)))
        return "was %s, set and read back %s yaw 0.5 rad" % (fmt_vec(pose.position), fmt_vec(got.position))

    def check_object_pose(self):
        a = self.airsim
        pose = self.client.simGetObjectPose(OBJECT)
        expect(isinstance(pose, a.Pose), "simGetObjectPose gave %r" % (pose,))
        expect(near(pose.position, OBJECT_NED_M, STORED_TOL_M)
               and same_rotation(pose.orientation, a.Quaternionr()),
               "%s at %s %r, expected %r identity"
               % (OBJECT, fmt_vec(pose.position), vars(pose.orientation), OBJECT_NED_M))
        target = a.Pose(a.Vector3r(90.0, 5.0, -12.0), yaw_quaternion(a, -1.0))
        moved = self.client.simSetObjectPose(OBJECT, target, True)
        expect(moved is True, "simSetObjectPose(%s) returned %r" % (OBJECT, moved))
        got = self.client.simGetObjectPose(OBJECT)
        expect(near(got.position, (90.0, 5.0, -12.0), STORED_TOL_M)
               and same_rotation(got.orientation, target.orientation),
               "set (90, 5, -12) yaw -1, got %s %r" % (fmt_vec(got.position), vars(got.orientation)))
        return "%s at %s, moved to %s" % (OBJECT, fmt_vec(pose.position), fmt_vec(got.position))

    def check_unknown_object(self):
        a = self.airsim
        pose = self.client.simGetObjectPose("NoSuchObject")
        expect(isinstance(pose, a.Pose) and pose.containsNan(),
               "simGetObjectPose(NoSuchObject) gave %s, expected a NaN pose" % fmt_vec(pose.position))
        moved = self.client.simSetObjectPose("NoSuchObject", a.Pose(a.Vector3r(1.0, 2.0, 3.0)))
        expect(moved is False, "simSetObjectPose(NoSuchObject) returned %r, expected False" % (moved,))
        return "NaN pose, set returned False"

    def check_add_vehicle(self):
        a = self.airsim
        added = self.client.simAddVehicle(ADDED_VEHICLE, "simpleflight", a.Pose(a.Vector3r(0.0, 50.0, -3.0)))
        expect(added is True, "simAddVehicle returned %r" % (added,))
        names = self.client.listVehicles()
        expect(sorted(names) == sorted([VEHICLE, ADDED_VEHICLE]), "listVehicles returned %r" % (names,))
        pose = self.client.simGetVehiclePose(vehicle_name=ADDED_VEHICLE)
        # AirSim's PawnSimApi::getPose is toLocalNed: the vehicle's own frame,
        # whose origin is its spawn point (the sim is paused: it has not sunk).
        expect(finite_pose(pose) and near(pose.position, (0.0, 0.0, 0.0), FLOWN_TOL_M),
               "simGetVehiclePose(%s) gave %s, expected its spawn, the local origin"
               % (ADDED_VEHICLE, fmt_vec(pose.position)))
        return "listVehicles %r, %s at %s (local frame)" % (names, ADDED_VEHICLE, fmt_vec(pose.position))

    def check_unpause(self):
        self.client.simPause(False)
        paused = self.client.simIsPause()
        expect(paused is False, "simIsPause() %r after simPause(False)" % (paused,))
        return "simIsPause False"

    def check_hover(self):
        z_m = self.position().z_val
        future = self.client.hoverAsync()
        future.join()
        expect(future.error is None and future.result is True,
               "hover error %r result %r, expected True" % (future.error, future.result))
        # hover cancels the running move (AirSim's SingleTaskCall): that reply
        # is False if it was cancelled, True if its last second ran out first.
        move = self.pending_move
        move.join()
        expect(move.error is None and isinstance(move.result, bool),
               "the pending move answered error %r result %r" % (move.error, move.result))
        state = self.client.getMultirotorState()
        pos = state.kinematics_estimated.position
        expect(state.landed_state == self.airsim.LandedState.Flying,
               "landed_state %r after hover" % (state.landed_state,))
        expect(abs(pos.z_val - z_m) <= FLOWN_TOL_M, "z %.3f after hover, was %.3f" % (pos.z_val, z_m))
        return "hover True, pending move answered %r, at %s" % (move.result, fmt_vec(pos))

    def check_cancel_last_task(self):
        reply = self.client.cancelLastTask()
        expect(reply is None, "cancelLastTask returned %r" % (reply,))
        return "None"

    def check_unknown_method(self):
        rpc_error = self.msgpackrpc.error
        try:
            reply = self.client.client.call("noSuchMethod")
        except (rpc_error.TimeoutError, rpc_error.TransportError) as error:
            raise CheckFailed("expected an error reply, got %s: %s" % (type(error).__name__, error))
        except rpc_error.RPCError as error:
            message = str(error)
        else:
            raise CheckFailed("noSuchMethod returned %r, expected an RPC error" % (reply,))
        expect(self.client.ping() is True, "ping after the error failed")
        return "RPCError %r, connection still answers ping" % message

    CHECKS = [
        "confirm_connection", "ping", "versions", "list_vehicles", "landed_state", "api_control", "takeoff",
        "settle_after_takeoff", "move_by_velocity", "settle_after_move", "pause", "continue_for_time",
        "vehicle_pose", "object_pose", "unknown_object",
        "add_vehicle", "unpause", "hover", "cancel_last_task", "unknown_method",
    ]


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--client", choices=sorted(OWN_FLAVOUR), required=True)
    parser.add_argument("--server", choices=sorted(SERVER_VERSIONS),
                        help="the server's flavour (default: the client's own)")
    args = parser.parse_args()
    args.server = args.server or OWN_FLAVOUR[args.client]
    return args


def main():
    args = parse_args()
    airsim = importlib.import_module(args.client)
    import msgpackrpc  # both clients' transports install under this name

    start = time.monotonic()
    peer = Peer(airsim, msgpackrpc, args)
    for name in Peer.CHECKS:
        try:
            detail = getattr(peer, "check_" + name)()
        except CheckFailed as failure:
            print("FAIL %s: %s" % (name, failure), flush=True)
            return 1
        except Exception as error:  # the client raised: a reply it could not take
            print("FAIL %s: %s: %s" % (name, type(error).__name__, error), flush=True)
            traceback.print_exc()
            return 1
        print("ok   %s: %s" % (name, detail), flush=True)
    peer.client.client.close()
    print("peer: all %d checks passed in %.1f s (%s %s against the %s stand-in)"
          % (len(Peer.CHECKS), time.monotonic() - start, args.client, airsim.__version__, args.server),
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
