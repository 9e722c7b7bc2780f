//! The RPC methods: a request's name and arguments turned into calls on
//! the [`World`], and its answer (or the task it waits for).
//!
//! Frames, as in AirSim: `getMultirotorState`'s kinematics and
//! `simGetVehiclePose`/`simSetVehiclePose` are in the vehicle's local NED
//! frame, whose origin is its spawn point (PawnSimApi's `toLocalNed`;
//! both Python clients document "in the frame of the vehicle's starting
//! point"); `simAddVehicle`'s pose and `simGetObjectPose` are in the world
//! frame. A vehicle is also an object named after it, so
//! `simGetObjectPose("Drone2")` gives its world pose.

use nalgebra::{Point3, Quaternion, Vector3};
use wellclear_core::geodetic::{Geodetic, LocalNed};

use super::args::{Args, CallError, RawPose};
use super::drone::{ControlError, Drone, Started, TaskId};
use super::world::{MAX_ADVANCE_S, World, WorldError};
use crate::client::ServerFlavour;
use crate::rpc::Value;
use crate::types::{
    CollisionInfo, FloatWidth, GeoPoint, KinematicsState, LandedState, MultirotorState, Pose,
    Quaternionr, Vector3r, rc_data_zero,
};

/// AirSim's default `OriginGeopoint` (settings.json), the world origin's
/// latitude (deg), longitude (deg) and altitude (m).
pub(crate) const HOME_GEOPOINT: (f64, f64, f64) = (47.641_468, -122.140_165, 122.0);

/// The answer to a request.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Outcome {
    /// Answered now with this result.
    Now(Value),
    /// Answered when the task finishes.
    Later(TaskId),
}

/// Runs `method` with `params`: its outcome, or why it failed (format
/// with [`CallError::message`]).
pub(crate) fn dispatch(
    world: &mut World,
    flavour: ServerFlavour,
    method: &str,
    params: &[Value],
) -> Result<Outcome, CallError> {
    let now = |value: Value| Ok(Outcome::Now(value));
    match method {
        "ping" => Args::exactly(params, 0).and_then(|_| now(Value::from(true))),
        "getServerVersion" => {
            Args::exactly(params, 0).and_then(|_| now(Value::from(flavour.server_version())))
        }
        "getMinRequiredClientVersion" => Args::exactly(params, 0)
            .and_then(|_| now(Value::from(flavour.min_required_client_version()))),
        "listVehicles" => {
            Args::exactly(params, 0)?;
            let names = world.vehicle_names().into_iter().map(Value::from).collect();
            now(Value::Array(names))
        }
        "simPause" => {
            let paused = Args::exactly(params, 1)?.bool(0, "is_paused")?;
            world.set_paused(paused);
            now(Value::Nil)
        }
        "simIsPaused" => Args::exactly(params, 0).and_then(|_| now(Value::from(world.paused()))),
        "simContinueForTime" => continue_for_time(world, &Args::exactly(params, 1)?),
        "simAddVehicle" => add_vehicle(world, &Args::exactly(params, 4)?),
        "simGetObjectPose" => get_object_pose(world, flavour, params),
        "simSetObjectPose" => set_object_pose(world, &Args::exactly(params, 3)?),
        _ => vehicle_method(world, method, params),
    }
}

/// The methods about one vehicle, named by their last argument.
fn vehicle_method(world: &mut World, method: &str, params: &[Value]) -> Result<Outcome, CallError> {
    let vehicle_error = |e| vehicle_error(e, false);
    match method {
        "enableApiControl" => {
            let args = Args::exactly(params, 2)?;
            let enabled = args.bool(0, "is_enabled")?;
            let name = args.string(1, "vehicle_name")?;
            world
                .update(name, |d, f| d.set_api_control(enabled, f))
                .map_err(vehicle_error)?;
            Ok(Outcome::Now(Value::Nil))
        }
        "isApiControlEnabled" => {
            let name = Args::exactly(params, 1)?.string(0, "vehicle_name")?;
            let enabled = world.drone(name).map_err(vehicle_error)?.api_control();
            Ok(Outcome::Now(Value::from(enabled)))
        }
        "armDisarm" => {
            let args = Args::exactly(params, 2)?;
            let arm = args.bool(0, "arm")?;
            let name = args.string(1, "vehicle_name")?;
            let done = world
                .update(name, |d, f| d.arm_disarm(arm, f))
                .map_err(vehicle_error)?;
            Ok(Outcome::Now(Value::from(done)))
        }
        "cancelLastTask" => {
            let name = Args::exactly(params, 1)?.string(0, "vehicle_name")?;
            world.update(name, Drone::cancel).map_err(vehicle_error)?;
            Ok(Outcome::Now(Value::Nil))
        }
        "takeoff" => {
            let args = Args::exactly(params, 2)?;
            let timeout_s = args.finite(0, "timeout_sec")?;
            let name = args.string(1, "vehicle_name")?;
            started(world.command(name, |d, id, now, f| d.takeoff(id, timeout_s, now, f)))
        }
        "hover" => {
            let name = Args::exactly(params, 1)?.string(0, "vehicle_name")?;
            started(world.command(name, |d, _, _, f| d.hover(f)))
        }
        "moveByVelocity" | "moveByVelocityZ" => move_by_velocity(world, method, params),
        "getMultirotorState" => {
            let name = Args::exactly(params, 1)?.string(0, "vehicle_name")?;
            let drone = world.drone(name).map_err(vehicle_error)?;
            Ok(Outcome::Now(multirotor_state(drone, world.time_ns())))
        }
        "simGetVehiclePose" => {
            let name = Args::exactly(params, 1)?.string(0, "vehicle_name")?;
            let drone = world
                .drone(name)
                .map_err(|e| self::vehicle_error(e, true))?;
            Ok(Outcome::Now(pose_value(
                drone.local_position_ned_m(),
                drone.orientation(),
            )))
        }
        "simSetVehiclePose" => set_vehicle_pose(world, &Args::exactly(params, 3)?),
        _ => Err(CallError::UnknownMethod),
    }
}

/// AirSim's exception for an unknown vehicle (its `getVehicleApi` or,
/// for the `sim*` methods, `getVehicleSimApi`), or a refused command.
fn vehicle_error(error: WorldError, sim_api: bool) -> CallError {
    CallError::Exception(match error {
        WorldError::UnknownVehicle(name) if sim_api => format!(
            "Vehicle Sim-API for '{name}' is not available. This could either because this is \
             not a simulation or this vehicle does not exist"
        ),
        WorldError::UnknownVehicle(name) => format!(
            "Vehicle API for '{name}' is not available. This could either because this is \
             simulation-only API or this vehicle does not exist"
        ),
        WorldError::Control(ControlError::NoApiControl) => {
            "Vehicle cannot be controlled because it is not in API control mode: \
             requestApiControl() must be called before using API control"
                .to_owned()
        }
        WorldError::Control(ControlError::NotArmed) => {
            "Vehicle cannot be controlled because it is not armed: armDisarm(true) must be \
             called before moving it"
                .to_owned()
        }
        WorldError::Control(ControlError::Moving(speed)) => format!(
            "Cannot perform takeoff because vehicle is already moving with velocity {speed:.6} m/s"
        ),
    })
}

/// A started command as an outcome.
fn started(result: Result<Started, WorldError>) -> Result<Outcome, CallError> {
    match result.map_err(|e| vehicle_error(e, false))? {
        Started::Done(answer) => Ok(Outcome::Now(Value::from(answer))),
        Started::Pending(id) => Ok(Outcome::Later(id)),
    }
}

/// `moveByVelocity(vx, vy, vz, duration, drivetrain, yaw_mode, name)` or
/// `moveByVelocityZ(vx, vy, z, ...)`. Drivetrain and yaw are read and
/// checked, not flown: the point mass does not turn.
fn move_by_velocity(
    world: &mut World,
    method: &str,
    params: &[Value],
) -> Result<Outcome, CallError> {
    let hold_z = method == "moveByVelocityZ";
    let args = Args::exactly(params, 7)?;
    let vx = args.finite(0, "vx")?;
    let vy = args.finite(1, "vy")?;
    let vz_or_z = args.finite(2, if hold_z { "z" } else { "vz" })?;
    let duration_s = args.finite(3, "duration")?;
    args.integer(4, "drivetrain")?;
    args.yaw_mode(5, "yaw_mode")?;
    let name = args.string(6, "vehicle_name")?;
    let (velocity, hold_z_m) = if hold_z {
        (Vector3::new(vx, vy, 0.0), Some(vz_or_z))
    } else {
        (Vector3::new(vx, vy, vz_or_z), None)
    };
    // The vehicle's local z is its world z less its spawn's.
    let spawn_z = world.drone(name).map(|d| d.spawn_ned_m().z).unwrap_or(0.0);
    let hold_z_m = hold_z_m.map(|z| z + spawn_z);
    started(world.command(name, |d, id, now, f| {
        d.move_by_velocity(id, velocity, hold_z_m, duration_s, now, f)
    }))
}

/// `simContinueForTime(seconds)`: advances the paused world by `seconds`
/// before answering, then stays paused (see the module docs of `standin`).
fn continue_for_time(world: &mut World, args: &Args<'_>) -> Result<Outcome, CallError> {
    let seconds = args.finite(0, "seconds")?;
    if !(0.0..=MAX_ADVANCE_S).contains(&seconds) {
        return Err(CallError::Exception(format!(
            "seconds = {seconds}: the stand-in continues for 0 to {MAX_ADVANCE_S} s at a time"
        )));
    }
    world.advance_s(seconds);
    world.set_paused(true);
    Ok(Outcome::Now(Value::Nil))
}

/// `simSetVehiclePose(pose, ignore_collision, name)`, pose in the
/// vehicle's local frame; NaN components keep their current values (the
/// Python client's documented use), a NaN anywhere in the orientation
/// keeps the orientation.
fn set_vehicle_pose(world: &mut World, args: &Args<'_>) -> Result<Outcome, CallError> {
    let pose = args.pose(0, "pose")?;
    args.bool(1, "ignore_collision")?;
    let name = args.string(2, "vehicle_name")?;
    world
        .update(name, |d, _| {
            let current = d.local_position_ned_m();
            let keep = |new: f64, old: f64| if new.is_nan() { old } else { new };
            let local = Point3::new(
                keep(pose.position_ned_m.x, current.x),
                keep(pose.position_ned_m.y, current.y),
                keep(pose.position_ned_m.z, current.z),
            );
            let world_position = local + d.spawn_ned_m().coords;
            let orientation = if pose.orientation.coords.iter().any(|x| x.is_nan()) {
                d.orientation()
            } else {
                pose.orientation
            };
            d.teleport(world_position, orientation);
        })
        .map_err(|e| vehicle_error(e, true))?;
    Ok(Outcome::Now(Value::Nil))
}

/// `simAddVehicle(name, type, pose, pawn_path)`, pose in the world frame.
fn add_vehicle(world: &mut World, args: &Args<'_>) -> Result<Outcome, CallError> {
    let name = args.string(0, "vehicle_name")?;
    let vehicle_type = args.string(1, "vehicle_type")?;
    let pose: RawPose = args.pose(2, "pose")?;
    args.string(3, "pawn_path")?;
    let added = pose.is_finite()
        && world.add_vehicle(name, vehicle_type, pose.position_ned_m, pose.orientation);
    Ok(Outcome::Now(Value::from(added)))
}

/// `simGetObjectPose(name)` (AirSim) or `(name, ned)` (Cosys-AirSim);
/// an unknown object is a pose of NaNs, as AirSim's `Pose::nanPose()`.
/// `ned = false` (Unreal's frame) is answered in NED too.
fn get_object_pose(
    world: &World,
    flavour: ServerFlavour,
    params: &[Value],
) -> Result<Outcome, CallError> {
    let args = Args::between(params, 1, 2).map_err(|_| CallError::Arity {
        expected: if flavour == ServerFlavour::CosysAirSim {
            2
        } else {
            1
        },
    })?;
    let name = args.string(0, "object_name")?;
    if args.len() == 2 {
        args.bool(1, "ned")?;
    }
    let (position, orientation) = world.object_pose(name).unwrap_or((
        Point3::new(f64::NAN, f64::NAN, f64::NAN),
        Quaternion::new(f64::NAN, f64::NAN, f64::NAN, f64::NAN),
    ));
    Ok(Outcome::Now(pose_value(position, orientation)))
}

/// `simSetObjectPose(name, pose, teleport)`: false for an unknown object.
fn set_object_pose(world: &mut World, args: &Args<'_>) -> Result<Outcome, CallError> {
    let name = args.string(0, "object_name")?;
    let pose = args.pose(1, "pose")?;
    args.bool(2, "teleport")?;
    let moved = world.move_object(name, pose.position_ned_m, pose.orientation);
    Ok(Outcome::Now(Value::from(moved)))
}

/// AirSim's quaternion struct.
fn quaternion(q: Quaternion<f64>) -> Quaternionr {
    Quaternionr {
        w_val: q.w,
        x_val: q.i,
        y_val: q.j,
        z_val: q.k,
    }
}

/// A Pose map, floats as float32 like rpclib's.
fn pose_value(position_ned_m: Point3<f64>, orientation: Quaternion<f64>) -> Value {
    Pose {
        position: Vector3r::from_ned(&position_ned_m.coords),
        orientation: quaternion(orientation),
    }
    .to_value_f32()
}

/// The geodetic position of a world point (default origin geopoint).
fn gps_of(position_ned_m: Point3<f64>) -> GeoPoint {
    let (lat, lon, alt) = HOME_GEOPOINT;
    Geodetic::try_from_degrees(lat, lon, alt)
        .and_then(|home| LocalNed::new(home).try_geodetic_from_ned(&position_ned_m))
        .map(|g| GeoPoint {
            latitude: g.latitude_rad().to_degrees(),
            longitude: g.longitude_rad().to_degrees(),
            altitude: g.altitude_m(),
        })
        .unwrap_or_default()
}

/// `getMultirotorState`: kinematics in the vehicle's local frame,
/// timestamp the sim time in ns.
fn multirotor_state(drone: &Drone, time_ns: u64) -> Value {
    let kinematics = KinematicsState {
        position: Vector3r::from_ned(&drone.local_position_ned_m().coords),
        orientation: quaternion(drone.orientation()),
        linear_velocity: Vector3r::from_ned(&drone.velocity_ned_mps()),
        angular_velocity: Vector3r::default(),
        linear_acceleration: Vector3r::from_ned(&drone.acceleration_ned_mps2()),
        angular_acceleration: Vector3r::default(),
    };
    MultirotorState {
        collision: CollisionInfo::default(),
        kinematics_estimated: kinematics,
        gps_location: gps_of(drone.position_ned_m()),
        timestamp: time_ns,
        landed_state: if drone.landed() {
            LandedState::Landed
        } else {
            LandedState::Flying
        },
        rc_data: rc_data_zero(FloatWidth::F32),
    }
    .to_value_f32()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]
    use super::*;

    fn world() -> World {
        let vehicles = [(
            "Drone1".to_owned(),
            Point3::origin(),
            Quaternion::identity(),
        )];
        World::new(&vehicles, &[]).unwrap()
    }

    fn call(w: &mut World, method: &str, params: Vec<Value>) -> Result<Outcome, String> {
        let argc = params.len();
        dispatch(w, ServerFlavour::AirSim, method, &params).map_err(|e| e.message(method, argc))
    }

    #[test]
    fn versions_follow_the_flavour() {
        let mut w = world();
        for (flavour, version) in [(ServerFlavour::AirSim, 1), (ServerFlavour::CosysAirSim, 4)] {
            for method in ["getServerVersion", "getMinRequiredClientVersion"] {
                let got = dispatch(&mut w, flavour, method, &[]).unwrap();
                assert_eq!(got, Outcome::Now(Value::from(version)));
            }
        }
    }

    #[test]
    fn floats_are_sent_as_float32() {
        let mut w = world();
        let Outcome::Now(Value::Map(pose)) =
            call(&mut w, "simGetVehiclePose", vec![Value::from("")]).unwrap()
        else {
            panic!("not a map");
        };
        let Value::Map(position) = &pose[0].1 else {
            panic!()
        };
        assert!(matches!(position[0].1, Value::F32(_)));
    }

    #[test]
    fn unknown_vehicles_are_airsims_exceptions() {
        let mut w = world();
        let e = call(&mut w, "getMultirotorState", vec![Value::from("Nope")]).unwrap_err();
        assert!(e.contains("Vehicle API for 'Nope' is not available"), "{e}");
        let e = call(&mut w, "simGetVehiclePose", vec![Value::from("Nope")]).unwrap_err();
        assert!(e.contains("Vehicle Sim-API for 'Nope'"), "{e}");
    }

    #[test]
    fn object_pose_takes_one_or_two_arguments() {
        let mut w = world();
        for params in [
            vec![Value::from("Cube")],
            vec![Value::from("Cube"), Value::from(true)],
        ] {
            let Outcome::Now(pose) = call(&mut w, "simGetObjectPose", params).unwrap() else {
                panic!()
            };
            let pose = Pose::try_from_value(&pose);
            assert!(pose.is_err(), "a NaN pose is refused by the strict decoder");
        }
        let three = vec![Value::from("Cube"), Value::from(true), Value::from(1)];
        let e = call(&mut w, "simGetObjectPose", three).unwrap_err();
        assert!(e.ends_with("Expected: 1, got: 3"), "{e}");
    }

    #[test]
    fn continue_for_time_advances_and_pauses() {
        let mut w = world();
        call(&mut w, "simContinueForTime", vec![Value::F64(0.5)]).unwrap();
        assert_eq!(w.time_ns(), 500_000_000);
        assert!(w.paused());
        let e = call(&mut w, "simContinueForTime", vec![Value::F64(-1.0)]).unwrap_err();
        assert!(e.contains("threw an exception"), "{e}");
        let e = call(&mut w, "simContinueForTime", vec![Value::F64(f64::NAN)]).unwrap_err();
        assert!(e.contains("not finite"), "{e}");
    }
}
