//! The stand-in's simulated world: its vehicles, its scene objects and sim
//! time, advanced in fixed physics steps. No protocol here: the dispatcher
//! turns requests into these calls.

use nalgebra::{Point3, Quaternion};

use super::drone::{ControlError, Drone, Started, TaskId};

/// The physics step, ns (200 Hz).
pub(crate) const PHYSICS_STEP_NS: u64 = 5_000_000;
/// The physics step, s.
pub(crate) const PHYSICS_STEP_S: f64 = PHYSICS_STEP_NS as f64 * 1e-9;
/// The longest single advance, s (one day: a few seconds of stepping
/// with the lock held, where a bigger number is a client's mistake).
pub(crate) const MAX_ADVANCE_S: f64 = 86_400.0;
/// The most vehicles the world holds: `simAddVehicle` beyond it answers
/// false, so that a peer cannot grow the world (and every physics step)
/// without end.
pub(crate) const MAX_VEHICLES: usize = 256;

/// A scene object `simSetObjectPose` may move.
#[derive(Clone, Debug, PartialEq)]
struct Object {
    name: String,
    position_ned_m: Point3<f64>,
    orientation: Quaternion<f64>,
}

/// Why a command could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub(crate) enum WorldError {
    /// No vehicle of that name.
    #[error("no vehicle {0:?}")]
    UnknownVehicle(String),
    /// The vehicle refused.
    #[error(transparent)]
    Control(#[from] ControlError),
}

/// Vehicles, objects and time.
#[derive(Clone, Debug)]
pub(crate) struct World {
    drones: Vec<Drone>,
    objects: Vec<Object>,
    time_ns: u64,
    /// Time asked for but short of a whole step, ns.
    carry_ns: u64,
    paused: bool,
    next_task: TaskId,
    finished: Vec<(TaskId, bool)>,
}

/// A name, world position and orientation.
pub(crate) type Placement = (String, Point3<f64>, Quaternion<f64>);

impl World {
    /// The world of `vehicles` (spawn poses, world NED) and `objects`,
    /// running (not paused) at time 0.
    ///
    /// # Errors
    /// A message for a duplicate or empty vehicle name, a non-finite spawn
    /// or more than [`MAX_VEHICLES`] vehicles.
    pub(crate) fn new(vehicles: &[Placement], objects: &[Placement]) -> Result<Self, String> {
        let mut world = Self {
            drones: Vec::new(),
            objects: Vec::new(),
            time_ns: 0,
            carry_ns: 0,
            paused: false,
            next_task: 0,
            finished: Vec::new(),
        };
        for (name, position, orientation) in vehicles {
            if !world.add_vehicle(name, "simpleflight", *position, *orientation) {
                return Err(format!(
                    "vehicle {name:?}: empty or duplicate name, a spawn pose that is not finite, \
                     or more than {MAX_VEHICLES} vehicles"
                ));
            }
        }
        for (name, position, orientation) in objects {
            world.set_object(name, *position, *orientation);
        }
        Ok(world)
    }

    /// Sim time, ns since the start.
    pub(crate) fn time_ns(&self) -> u64 {
        self.time_ns
    }

    /// Whether the clock is paused (only `advance_s` moves it then).
    pub(crate) fn paused(&self) -> bool {
        self.paused
    }

    /// Pauses or resumes the clock. Pausing drops the part of a physics
    /// step the running clock had carried: that part depends on when the
    /// wall clock last ticked, so a lockstep run that starts from a pause
    /// would otherwise step at phases that differ from run to run.
    pub(crate) fn set_paused(&mut self, paused: bool) {
        if paused && !self.paused {
            self.carry_ns = 0;
        }
        self.paused = paused;
    }

    /// The vehicles' names, in the order they were added.
    pub(crate) fn vehicle_names(&self) -> Vec<String> {
        self.drones.iter().map(|d| d.name().to_owned()).collect()
    }

    /// The index of vehicle `name` (`""`: the first, AirSim's default).
    fn index_of(&self, name: &str) -> Result<usize, WorldError> {
        if name.is_empty() && !self.drones.is_empty() {
            return Ok(0);
        }
        self.drones
            .iter()
            .position(|d| d.name() == name)
            .ok_or_else(|| WorldError::UnknownVehicle(name.to_owned()))
    }

    /// The vehicle `name` (`""`: the first).
    pub(crate) fn drone(&self, name: &str) -> Result<&Drone, WorldError> {
        self.index_of(name).map(|i| &self.drones[i])
    }

    /// Adds a vehicle at a world pose (`simAddVehicle`): false for a type
    /// other than simple_flight's, an empty or taken name, a non-finite
    /// pose, or a world already holding [`MAX_VEHICLES`].
    pub(crate) fn add_vehicle(
        &mut self,
        name: &str,
        vehicle_type: &str,
        position_ned_m: Point3<f64>,
        orientation: Quaternion<f64>,
    ) -> bool {
        // AirSim lower-cases the type before comparing it.
        if !vehicle_type.eq_ignore_ascii_case("simpleflight")
            || name.is_empty()
            || self.drones.len() >= MAX_VEHICLES
            || self.drones.iter().any(|d| d.name() == name)
        {
            return false;
        }
        match Drone::new(name, position_ned_m, orientation) {
            Some(drone) => {
                self.drones.push(drone);
                true
            }
            None => false,
        }
    }

    /// Runs a command on vehicle `name` with a fresh task id and the time.
    pub(crate) fn command<F>(&mut self, name: &str, command: F) -> Result<Started, WorldError>
    where
        F: FnOnce(
            &mut Drone,
            TaskId,
            u64,
            &mut Vec<(TaskId, bool)>,
        ) -> Result<Started, ControlError>,
    {
        let index = self.index_of(name)?;
        let id = self.next_task;
        self.next_task += 1;
        let (time_ns, finished) = (self.time_ns, &mut self.finished);
        Ok(command(&mut self.drones[index], id, time_ns, finished)?)
    }

    /// Changes vehicle `name` without a task (API control, arming,
    /// teleporting, cancelling); tasks it ends are answered.
    pub(crate) fn update<T, F>(&mut self, name: &str, change: F) -> Result<T, WorldError>
    where
        F: FnOnce(&mut Drone, &mut Vec<(TaskId, bool)>) -> T,
    {
        let index = self.index_of(name)?;
        Ok(change(&mut self.drones[index], &mut self.finished))
    }

    /// The world pose of object `name`, or of the vehicle of that name (a
    /// vehicle is an actor named after it in AirSim's scene); `None` if
    /// there is neither.
    pub(crate) fn object_pose(&self, name: &str) -> Option<(Point3<f64>, Quaternion<f64>)> {
        if let Some(o) = self.objects.iter().find(|o| o.name == name) {
            return Some((o.position_ned_m, o.orientation));
        }
        let drone = self.drones.iter().find(|d| d.name() == name)?;
        Some((drone.position_ned_m(), drone.orientation()))
    }

    /// Moves scene object `name` (`simSetObjectPose`): false if there is
    /// no such object (vehicles are not moved this way) or the pose is not
    /// finite.
    pub(crate) fn move_object(
        &mut self,
        name: &str,
        position_ned_m: Point3<f64>,
        orientation: Quaternion<f64>,
    ) -> bool {
        let finite = position_ned_m
            .iter()
            .chain(orientation.coords.iter())
            .all(|x| x.is_finite());
        match self.objects.iter_mut().find(|o| o.name == name) {
            Some(object) if finite => {
                object.position_ned_m = position_ned_m;
                object.orientation = orientation;
                true
            }
            _ => false,
        }
    }

    /// Adds or replaces an object.
    fn set_object(
        &mut self,
        name: &str,
        position_ned_m: Point3<f64>,
        orientation: Quaternion<f64>,
    ) {
        self.objects.retain(|o| o.name != name);
        self.objects.push(Object {
            name: name.to_owned(),
            position_ned_m,
            orientation,
        });
    }

    /// Advances sim time by `seconds` (clamped to `[0, MAX_ADVANCE_S]`) in
    /// whole physics steps; a remainder short of a step is carried to the
    /// next advance. Returns the steps taken.
    pub(crate) fn advance_s(&mut self, seconds: f64) -> u64 {
        let seconds = if seconds.is_finite() {
            seconds.clamp(0.0, MAX_ADVANCE_S)
        } else {
            0.0
        };
        self.carry_ns += (seconds * 1e9).round() as u64;
        let steps = self.carry_ns / PHYSICS_STEP_NS;
        self.carry_ns %= PHYSICS_STEP_NS;
        for _ in 0..steps {
            self.step();
        }
        steps
    }

    /// One physics step of every vehicle.
    fn step(&mut self) {
        self.time_ns += PHYSICS_STEP_NS;
        for drone in &mut self.drones {
            drone.step(PHYSICS_STEP_S, self.time_ns, &mut self.finished);
        }
    }

    /// The tasks answered since the last call: id and answer.
    pub(crate) fn take_finished(&mut self) -> Vec<(TaskId, bool)> {
        std::mem::take(&mut self.finished)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]
    use nalgebra::Vector3;

    use super::super::drone::{TAKEOFF_HEIGHT_M, TAKEOFF_SPEED_MPS};
    use super::*;

    fn identity() -> Quaternion<f64> {
        Quaternion::identity()
    }

    /// One vehicle "Drone1" at the origin.
    fn world() -> World {
        World::new(&[("Drone1".to_owned(), Point3::origin(), identity())], &[]).unwrap()
    }

    /// `world()` with Drone1 armed under API control.
    fn armed() -> World {
        let mut w = world();
        w.update("", |d, f| {
            d.set_api_control(true, f);
            assert!(d.arm_disarm(true, f));
        })
        .unwrap();
        w
    }

    fn takeoff(w: &mut World, timeout_s: f64) -> Started {
        w.command("Drone1", |d, id, now, f| d.takeoff(id, timeout_s, now, f))
            .unwrap()
    }

    fn velocity(w: &mut World, v: Vector3<f64>, duration_s: f64) -> Result<Started, WorldError> {
        w.command("", |d, id, now, f| {
            d.move_by_velocity(id, v, None, duration_s, now, f)
        })
    }

    /// Advances until `id` is answered (at most `limit_s`): the answer and
    /// the time, s.
    fn answer_of(w: &mut World, id: TaskId, limit_s: f64) -> (bool, f64) {
        let mut waited = 0.0;
        while waited < limit_s {
            w.advance_s(PHYSICS_STEP_S);
            waited += PHYSICS_STEP_S;
            if let Some((_, answer)) = w.take_finished().into_iter().find(|(i, _)| *i == id) {
                return (answer, w.time_ns() as f64 * 1e-9);
            }
        }
        panic!("task {id} not answered within {limit_s} s");
    }

    #[test]
    fn vehicles_start_landed_disarmed_without_api_control() {
        let w = world();
        let d = w.drone("").unwrap();
        assert!(d.landed() && !d.armed() && !d.api_control());
        assert_eq!(w.vehicle_names(), ["Drone1"]);
        assert!(matches!(w.drone("Drone2"), Err(WorldError::UnknownVehicle(n)) if n == "Drone2"));
    }

    #[test]
    fn commands_need_api_control_and_arming() {
        let mut w = world();
        assert_eq!(
            velocity(&mut w, Vector3::x(), 1.0),
            Err(WorldError::Control(ControlError::NoApiControl))
        );
        // simple_flight refuses to arm without API control.
        assert!(!w.update("", |d, f| d.arm_disarm(true, f)).unwrap());
        w.update("", |d, f| d.set_api_control(true, f)).unwrap();
        assert_eq!(
            velocity(&mut w, Vector3::x(), 1.0),
            Err(WorldError::Control(ControlError::NotArmed))
        );
        assert!(!w.update("", |d, f| d.arm_disarm(false, f)).unwrap());
        assert!(w.update("", |d, f| d.arm_disarm(true, f)).unwrap());
        assert!(w.update("", |d, f| d.arm_disarm(true, f)).unwrap());
        assert!(matches!(
            velocity(&mut w, Vector3::x(), 1.0),
            Ok(Started::Pending(_))
        ));
    }

    #[test]
    fn takeoff_climbs_three_metres_and_hovers() {
        let mut w = armed();
        let Started::Pending(id) = takeoff(&mut w, 20.0) else {
            panic!("takeoff answered at once");
        };
        let (answer, at_s) = answer_of(&mut w, id, 20.0);
        assert!(answer);
        // 3 m at 1.5 m/s with the response's lag: 2.5 to 5 s.
        assert!(
            at_s > TAKEOFF_HEIGHT_M / TAKEOFF_SPEED_MPS && at_s < 5.0,
            "{at_s}"
        );
        let d = w.drone("").unwrap();
        assert!(!d.landed());
        w.advance_s(10.0);
        let d = w.drone("").unwrap();
        assert!((d.position_ned_m() - Point3::new(0.0, 0.0, -3.0)).norm() < 0.01);
        assert!(d.velocity_ned_mps().norm() < 0.01);
    }

    #[test]
    fn takeoff_times_out_false_and_refuses_while_moving() {
        let mut w = armed();
        assert_eq!(takeoff(&mut w, 0.0), Started::Done(false));
        w.advance_s(1.0);
        assert!(w.drone("").unwrap().landed());
        let Started::Pending(id) = takeoff(&mut w, 0.5) else {
            panic!("takeoff answered at once");
        };
        assert_eq!(answer_of(&mut w, id, 1.0), (false, 1.5));
        let moving = w.command("", |d, id, now, f| d.takeoff(id, 20.0, now, f));
        assert!(matches!(moving, Err(WorldError::Control(ControlError::Moving(v))) if v > 0.05));
    }

    #[test]
    fn a_timed_move_answers_true_at_its_duration_and_stops_where_it_flew() {
        let mut w = armed();
        let Started::Pending(id) = takeoff(&mut w, 20.0) else {
            panic!()
        };
        answer_of(&mut w, id, 20.0);
        w.advance_s(10.0);
        let start = w.drone("").unwrap().position_ned_m();
        let t0 = w.time_ns() as f64 * 1e-9;
        let v = Vector3::new(2.0, -1.0, 0.0);
        let Ok(Started::Pending(id)) = velocity(&mut w, v, 2.0) else {
            panic!()
        };
        let (answer, at_s) = answer_of(&mut w, id, 3.0);
        assert!(answer);
        assert!((at_s - t0 - 2.0).abs() < 1e-9, "{at_s}");
        // Then it hovers where it comes to rest: with a linear response, a
        // velocity held for t moves it v t in all.
        w.advance_s(15.0);
        let d = w.drone("").unwrap();
        let moved = d.position_ned_m() - start;
        assert!((moved - v * 2.0).norm() < 0.05, "{moved}");
        assert!(d.velocity_ned_mps().norm() < 0.01);
    }

    #[test]
    fn a_newer_task_cancels_the_last_one() {
        let mut w = armed();
        let Ok(Started::Pending(first)) = velocity(&mut w, Vector3::x(), 5.0) else {
            panic!()
        };
        w.advance_s(0.5);
        let Ok(Started::Pending(second)) = velocity(&mut w, Vector3::y(), 1.0) else {
            panic!()
        };
        assert_eq!(w.take_finished(), [(first, false)]);
        assert!(answer_of(&mut w, second, 2.0).0);
        // cancelLastTask: false, then a hover.
        let Ok(Started::Pending(third)) = velocity(&mut w, Vector3::y(), 9.0) else {
            panic!()
        };
        w.update("", |d, f| d.cancel(f)).unwrap();
        assert_eq!(w.take_finished(), [(third, false)]);
        assert_eq!(
            w.command("", |d, _, _, f| d.hover(f)),
            Ok(Started::Done(true))
        );
    }

    #[test]
    fn durations_of_zero_answer_at_once_as_airsim() {
        let mut w = armed();
        assert_eq!(velocity(&mut w, Vector3::x(), 0.0), Ok(Started::Done(true)));
        let z = w.command("", |d, id, now, f| {
            d.move_by_velocity(id, Vector3::x(), Some(-3.0), -1.0, now, f)
        });
        assert_eq!(z, Ok(Started::Done(false)));
    }

    #[test]
    fn move_by_velocity_z_holds_the_altitude() {
        let mut w = armed();
        let v = Vector3::new(1.0, 0.0, 0.0);
        let started = w.command("", |d, id, now, f| {
            d.move_by_velocity(id, v, Some(-5.0), 10.0, now, f)
        });
        assert!(matches!(started, Ok(Started::Pending(_))));
        w.advance_s(10.0);
        let d = w.drone("").unwrap();
        assert!(
            (d.position_ned_m().z + 5.0).abs() < 0.05,
            "{}",
            d.position_ned_m()
        );
        assert!((d.velocity_ned_mps().x - 1.0).abs() < 0.01);
    }

    #[test]
    fn time_advances_in_whole_steps_and_carries_the_rest() {
        let mut w = world();
        assert_eq!(w.advance_s(0.0123), 2);
        assert_eq!(w.time_ns(), 10_000_000);
        assert_eq!(w.advance_s(0.0027), 1);
        assert_eq!(w.time_ns(), 15_000_000);
        assert_eq!(w.advance_s(f64::NAN), 0);
        assert_eq!(w.advance_s(-1.0), 0);
        assert_eq!(w.advance_s(1.0), 200);
        w.set_paused(true);
        assert!(w.paused());
    }

    #[test]
    fn added_vehicles_have_local_frames_at_their_spawn() {
        let mut w = world();
        let spawn = Point3::new(10.0, -5.0, 0.0);
        assert!(w.add_vehicle("Drone2", "SimpleFlight", spawn, identity()));
        assert!(!w.add_vehicle("Drone2", "simpleflight", spawn, identity()));
        assert!(!w.add_vehicle("Car", "physxcar", spawn, identity()));
        assert!(!w.add_vehicle(
            "Nan",
            "simpleflight",
            Point3::new(f64::NAN, 0.0, 0.0),
            identity()
        ));
        let d = w.drone("Drone2").unwrap();
        assert_eq!(d.local_position_ned_m(), Point3::origin());
        assert_eq!(d.position_ned_m(), spawn);
        assert_eq!(w.object_pose("Drone2").unwrap().0, spawn);
        assert_eq!(w.vehicle_names(), ["Drone1", "Drone2"]);
    }

    #[test]
    fn a_full_world_refuses_more_vehicles() {
        let mut w = world();
        for i in 1..MAX_VEHICLES {
            assert!(w.add_vehicle(
                &format!("D{i}"),
                "simpleflight",
                Point3::origin(),
                identity()
            ));
        }
        assert!(!w.add_vehicle("OneTooMany", "simpleflight", Point3::origin(), identity()));
        assert_eq!(w.vehicle_names().len(), MAX_VEHICLES);
    }

    #[test]
    fn an_unpowered_vehicle_sinks_to_the_ground() {
        let high = Point3::new(0.0, 0.0, -10.0);
        let mut w = World::new(&[("Drone1".to_owned(), high, identity())], &[]).unwrap();
        assert!(!w.drone("").unwrap().landed());
        w.advance_s(10.0);
        let d = w.drone("").unwrap();
        assert!(d.landed(), "{}", d.position_ned_m());
        assert_eq!(d.position_ned_m().z, 0.0);
    }

    #[test]
    fn a_teleport_stops_the_vehicle_where_it_is_put() {
        let mut w = armed();
        let Ok(Started::Pending(_)) = velocity(&mut w, Vector3::new(3.0, 0.0, -1.0), 5.0) else {
            panic!()
        };
        w.advance_s(2.0);
        let to = Point3::new(50.0, 50.0, -20.0);
        w.update("", |d, _| d.teleport(to, identity())).unwrap();
        let d = w.drone("").unwrap();
        assert_eq!(
            (d.position_ned_m(), d.velocity_ned_mps()),
            (to, Vector3::zeros())
        );
        // Below the ground is the ground.
        w.update("", |d, _| {
            d.teleport(Point3::new(0.0, 0.0, 5.0), identity())
        })
        .unwrap();
        assert_eq!(w.drone("").unwrap().position_ned_m().z, 0.0);
    }

    #[test]
    fn objects_move_only_if_known() {
        let objects = [("Cube".to_owned(), Point3::new(1.0, 2.0, 3.0), identity())];
        let mut w = World::new(
            &[("Drone1".to_owned(), Point3::origin(), identity())],
            &objects,
        )
        .unwrap();
        assert_eq!(w.object_pose("Cube").unwrap().0, Point3::new(1.0, 2.0, 3.0));
        assert!(w.object_pose("Sphere").is_none());
        assert!(w.move_object("Cube", Point3::new(4.0, 5.0, 6.0), identity()));
        assert_eq!(w.object_pose("Cube").unwrap().0, Point3::new(4.0, 5.0, 6.0));
        assert!(!w.move_object("Sphere", Point3::origin(), identity()));
        assert!(!w.move_object("Drone1", Point3::origin(), identity()));
        let a = ("A".to_owned(), Point3::origin(), identity());
        assert!(World::new(&[a.clone(), a], &[]).is_err());
    }

    #[test]
    fn disarming_in_the_air_cancels_and_sinks() {
        let mut w = armed();
        let Started::Pending(id) = takeoff(&mut w, 20.0) else {
            panic!()
        };
        answer_of(&mut w, id, 20.0);
        let Ok(Started::Pending(id)) = velocity(&mut w, Vector3::x(), 10.0) else {
            panic!()
        };
        assert!(w.update("", |d, f| d.arm_disarm(false, f)).unwrap());
        assert_eq!(w.take_finished(), [(id, false)]);
        w.advance_s(10.0);
        assert!(w.drone("").unwrap().landed());
    }
}
