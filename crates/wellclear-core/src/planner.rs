//! Sequential guidance, SPN and SOR (paper §3.1).
//!
//! Each guidance step:
//! 1. assesses every obstacle ([`assess_obstacle`](crate::assessment::assess_obstacle);
//!    in the leg's frame, one out of reach of every test is left out
//!    unassessed, see [`SequentialPlanner::plan`]);
//! 2. takes the critical one with the least time to go (ties: the first in
//!    the slice);
//! 3. steers to its aiming point, or to the destination when none is critical,
//!    with the configured law ([`compute_command`], Eq. 24).
//!
//! With [`GuidanceLaw::ProportionalNavigation`] this is SPN, with
//! [`GuidanceLaw::OptimalRendezvous`] SOR.

use nalgebra::{Point3, Vector3};

use crate::assessment::{
    AssessmentError, AssessmentOptions, Obstacle, ObstacleId, Threat, ThreatKind, assess_nominal,
    blocks_return, is_out_of_reach, relative_state,
};
use crate::frame::{FrameError, GuidanceFrame, MissionFrame};
use crate::guidance::{
    GuidanceError, GuidanceLaw, GuidanceOptions, command_with_time_to_go, compute_command,
    time_to_go_s,
};
use crate::named::{Named, name_traits};
use crate::steering::{
    AvoidanceSpeed, Steering, hold_speed, steer_by_velocity, steer_by_velocity_within,
};
use crate::uncertainty::{UncertaintyMode, assess_uncertain};
use crate::vehicle::SpeedLimits;
use crate::{OwnshipState, Waypoint};

/// Slowest speed [`SequentialPlanner`] turns a vehicle back to its
/// destination at, m/s, when it does not fly forward: a stopped vehicle
/// sets off at this speed.
pub const TURN_BACK_MIN_SPEED_MPS: f64 = 1.0;

/// When the planner goes back from an aiming point to the destination.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Switching {
    /// Re-assess at every step and steer to the current best aiming point, or
    /// to the destination as soon as no obstacle is critical.
    #[default]
    EveryStep,
    /// Hold an obstacle's aiming point (fixed relative to the obstacle) from
    /// the step it is chosen until the ownship reaches it (time to go below
    /// the floor), unless another obstacle becomes critical sooner.
    Latched,
    /// Re-assess at every step, as [`Self::EveryStep`]; but once the avoided
    /// obstacle is no longer critical, hold the velocity (no command) until
    /// the way back is clear: until the velocity turned at the destination
    /// would pass the obstacle's volume by
    /// [`AssessmentOptions::release_margin`], or it recedes. SOR, which
    /// arrives on the cone's edge, then no longer falls out of the cone and
    /// back in. (Steering by velocity has this hysteresis built in, over
    /// every obstacle; there this policy changes nothing.)
    Hysteresis,
}

impl Named for Switching {
    const KIND: &'static str = "switching";
    const ALL: &'static [Self] = &[Self::EveryStep, Self::Latched, Self::Hysteresis];

    fn name(self) -> &'static str {
        match self {
            Self::EveryStep => "every-step",
            Self::Latched => "latched",
            Self::Hysteresis => "hysteresis",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(Switching);

/// How the planner flies to the destination once no obstacle is critical.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Arrival {
    /// The paper's: at constant forward speed, the law commanding only
    /// across the leg (Eq. 24).
    #[default]
    ConstantSpeed,
    /// Slowed down along the leg when the climb or descent left to the
    /// destination would take longer than the forward distance at the
    /// current speed, so that it fits within
    /// [`PlannerOptions::vertical_rate_limits`] (planned at
    /// [`PACED_RATE_SHARE`] of them); the law's time to go is then the
    /// climb's. A multirotor that passed over an intruder late in its leg
    /// otherwise arrives above its destination. Without limits (the double
    /// integrator) it is [`Self::ConstantSpeed`].
    Paced,
}

impl Named for Arrival {
    const KIND: &'static str = "arrival";
    const ALL: &'static [Self] = &[Self::ConstantSpeed, Self::Paced];

    fn name(self) -> &'static str {
        match self {
            Self::ConstantSpeed => "constant-speed",
            Self::Paced => "paced",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(Arrival);

/// The share of a vehicle's climb or descent rate limit that
/// [`Arrival::Paced`] plans on: the rest absorbs the vehicle's response
/// and the law's curved path.
pub const PACED_RATE_SHARE: f64 = 0.8;

/// Options of the sequential planner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerOptions {
    /// The guidance law used towards every waypoint (SPN: PN, SOR: OR).
    pub law: GuidanceLaw,
    /// Guidance options (time-to-go floor).
    pub guidance: GuidanceOptions,
    /// Criticality options.
    pub assessment: AssessmentOptions,
    /// Switching policy.
    pub switching: Switching,
    /// The frame the planner works in ([`crate::frame`]): the world's NED
    /// (the paper's, the default) or one along the leg.
    pub frame: GuidanceFrame,
    /// How aiming points are steered to: the paper's Eq. 24 (the default)
    /// or by turning the velocity ([`crate::steering`]).
    pub steering: Steering,
    /// How the destination is flown to: at constant speed (the paper's) or
    /// paced to the vehicle's climb and descent rates.
    pub arrival: Arrival,
    /// The vehicle's climb and descent rate limits, which
    /// [`Arrival::Paced`] keeps to (the simulator sets them from the
    /// vehicle); `None`: no limits.
    pub vertical_rate_limits: Option<crate::vehicle::VerticalRateLimits>,
    /// The speed [`Steering::Velocity`] avoids at: the cruise speed (the
    /// default) or any within [`Self::speed_limits`].
    pub avoidance_speed: AvoidanceSpeed,
    /// The vehicle's range of speeds, which
    /// [`AvoidanceSpeed::WithinLimits`] keeps to (the simulator sets it
    /// from the vehicle); `None`: no limits.
    pub speed_limits: Option<SpeedLimits>,
}

impl PlannerOptions {
    /// Checks the guidance and assessment options and the rate limits.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.guidance.validate()?;
        if let Some(limits) = self.vertical_rate_limits {
            for rate in [limits.max_climb_rate_mps, limits.max_descent_rate_mps] {
                if !(rate.is_finite() && rate > 0.0) {
                    return Err(PlanError::InvalidVerticalRateLimit(rate));
                }
            }
        }
        if let Some(limits) = self.speed_limits {
            let (min, max) = (limits.min_speed_mps, limits.max_speed_mps);
            // `max` may be +∞: `SpeedLimits::NONE`, no top speed.
            if !(min.is_finite() && min >= 0.0 && max > min) {
                return Err(PlanError::InvalidSpeedLimits { min, max });
            }
        }
        self.assessment
            .validate()
            .map_err(|source| PlanError::Options { source })
    }
}

impl Default for PlannerOptions {
    /// SPN with the paper's settings.
    fn default() -> Self {
        Self {
            law: GuidanceLaw::ProportionalNavigation,
            guidance: GuidanceOptions::default(),
            assessment: AssessmentOptions::default(),
            switching: Switching::default(),
            frame: GuidanceFrame::default(),
            steering: Steering::default(),
            arrival: Arrival::default(),
            vertical_rate_limits: None,
            avoidance_speed: AvoidanceSpeed::default(),
            speed_limits: None,
        }
    }
}

/// What the ownship steers to in a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The destination.
    Destination,
    /// The aiming point of the obstacle with identifier `id`.
    Obstacle {
        /// The obstacle's identifier ([`Obstacle::id`]).
        id: ObstacleId,
        /// How its waypoint was built.
        kind: ThreatKind,
    },
}

/// The output of one guidance step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Commanded acceleration, NED, m/s²; always finite. Under
    /// [`Steering::Waypoint`] it has no component along the planner's x
    /// (north in the world frame, the leg in the leg frame), but for
    /// [`Arrival::Paced`] slowing down; a
    /// [`Steering::Velocity`] turn has none along the velocity.
    pub acceleration_ned_mps2: Vector3<f64>,
    /// What is being steered to.
    pub target: Target,
    /// The waypoint steered to.
    pub waypoint: Waypoint,
    /// Time to go to the waypoint (Eq. 23, before the floor), s; ≤ 0 once the
    /// destination is passed (the command is then zero). Steering by
    /// velocity to an aiming point: the time to reach it along the relative
    /// velocity steered to ([`crate::steering::VelocityCommand`]).
    pub time_to_go_s: f64,
}

/// Errors of a planning step.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The ownship state or destination holds a NaN or an infinity.
    #[error("non-finite ownship state or destination")]
    NonFinite,
    /// An obstacle could not be assessed.
    #[error("obstacle {id}: {source}")]
    Assessment {
        /// The obstacle's identifier.
        id: ObstacleId,
        /// Why.
        source: AssessmentError,
    },
    /// A climb or descent rate limit is not finite and > 0.
    #[error("vertical rate limits must be finite and > 0, got {0} m/s")]
    InvalidVerticalRateLimit(f64),
    /// A speed range that is not `0 ≤ min < max` (`min` finite).
    #[error("speed limits must be 0 <= min < max with a finite min, got {min} and {max} m/s")]
    InvalidSpeedLimits {
        /// The smallest speed, m/s.
        min: f64,
        /// The largest speed, m/s.
        max: f64,
    },
    /// The assessment options are out of their domain.
    #[error("invalid avoidance options: {source}")]
    Options {
        /// Why.
        source: AssessmentError,
    },
    /// The guidance law failed (should not happen for validated inputs).
    #[error(transparent)]
    Guidance(#[from] GuidanceError),
    /// The leg to the destination has no frame (the destination is where
    /// the ownship is).
    #[error(transparent)]
    Frame(#[from] FrameError),
}

/// The aiming point held under [`Switching::Latched`]: fixed relative to
/// the obstacle it was built for, which is found again by its identifier.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Latch {
    id: ObstacleId,
    kind: ThreatKind,
    offset_from_obstacle_m: Vector3<f64>,
}

/// The leg the planner flies under [`GuidanceFrame::Leg`]: its destination
/// and its frame (`None`: the identity).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Leg {
    destination_ned_m: Point3<f64>,
    /// The destination in the leg's frame (once, not every step).
    destination_in_mission_m: Point3<f64>,
    frame: Option<MissionFrame>,
}

/// The sequential (SPN/SOR) planner. Holds the latch of
/// [`Switching::Latched`], the avoided obstacle of [`Switching::Hysteresis`]
/// and, under [`GuidanceFrame::Leg`], the current
/// leg and a buffer of the obstacles in its frame; with
/// [`Switching::EveryStep`] in the world frame it is stateless.
#[derive(Clone, Debug, PartialEq)]
pub struct SequentialPlanner {
    options: PlannerOptions,
    metric_scale: f64,
    latch: Option<Latch>,
    /// The obstacle avoided at the last step, under [`Switching::Hysteresis`].
    held: Option<ObstacleId>,
    /// Whether the return to the destination differs from the paper's
    /// ([`Switching::Hysteresis`] or [`Arrival::Paced`]): one test on the
    /// paper's step instead of two.
    return_options: bool,
    leg: Option<Leg>,
    obstacles_in_mission: Vec<Obstacle>,
    /// The ownship's speed at the first step after a reset, m/s: what
    /// [`Steering::Velocity`] holds.
    cruise_speed_mps: Option<f64>,
    /// Whether an obstacle has been a threat since the last reset
    /// ([`Self::threatened`]).
    threatened: bool,
}

impl SequentialPlanner {
    /// A planner with `options`, checked ([`PlannerOptions::validate`]):
    /// out-of-domain options (say `t_safe_s ≤ 0`, which would make no
    /// obstacle ever critical) are an error, not a planner that silently
    /// never avoids.
    ///
    /// ```
    /// use wellclear_core::planner::{PlanError, PlannerOptions, SequentialPlanner};
    /// assert!(SequentialPlanner::try_new(PlannerOptions::default()).is_ok());
    /// let mut options = PlannerOptions::default();
    /// options.assessment.t_safe_s = 0.0;
    /// assert!(matches!(SequentialPlanner::try_new(options), Err(PlanError::Options { .. })));
    /// ```
    pub fn try_new(options: PlannerOptions) -> Result<Self, PlanError> {
        options.validate()?;
        Ok(Self {
            metric_scale: options.assessment.metric_scale(),
            options,
            latch: None,
            held: None,
            return_options: options.switching == Switching::Hysteresis
                || options.arrival == Arrival::Paced,
            leg: None,
            obstacles_in_mission: Vec::new(),
            cruise_speed_mps: None,
            threatened: false,
        })
    }

    /// The options.
    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }

    /// Forgets any latched aiming point or avoided obstacle and the current
    /// leg.
    pub fn reset(&mut self) {
        self.forget_obstacles();
        self.leg = None;
        self.cruise_speed_mps = None;
    }

    /// Whether an obstacle has been a threat since the last reset: critical
    /// (the most urgent one steered around, or one whose aiming point could
    /// not be flown to), or, under [`Steering::Velocity`], in the way of the
    /// return to the destination. Until one is, every plan is bit for bit the
    /// plan of the same steps with no obstacles at all, and so is the state
    /// plans depend on (latch, avoided obstacle, leg, cruise speed): the
    /// obstacles' assessments are all the planner has done with them. A
    /// mitigated run and an unmitigated one share their steps up to here
    /// (`wellclear_sim::paired`).
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_core::{OwnshipState, assessment::{Obstacle, ObstacleId},
    ///     ellipsoid::SafetyEllipsoid, planner::{PlannerOptions, SequentialPlanner}};
    /// let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
    /// let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0));
    /// let destination = Point3::new(8000.0, 0.0, 0.0);
    /// let safe = SafetyEllipsoid::try_new(Vector3::new(600.0, 600.0, 250.0)).unwrap();
    /// let at = |x: f64, y: f64, vx: f64| {
    ///     Obstacle::exact(ObstacleId(1), Point3::new(x, y, 0.0), Vector3::new(vx, 0.0, 0.0), safe)
    /// };
    /// let alone = planner.clone().plan(&own, &destination, &[]).unwrap();
    /// // 5 km to the side, flying along: no threat, and the plan without it.
    /// assert_eq!(planner.plan(&own, &destination, &[at(2000.0, 5000.0, 32.0)]).unwrap(), alone);
    /// assert!(!planner.threatened());
    /// // Head-on at 4 km: a threat, steered around.
    /// assert_ne!(planner.plan(&own, &destination, &[at(4000.0, 0.0, -40.0)]).unwrap(), alone);
    /// assert!(planner.threatened());
    /// planner.forget_obstacles();
    /// assert!(!planner.threatened());
    /// ```
    pub fn threatened(&self) -> bool {
        self.threatened
    }

    /// Forgets what the obstacles made of the planner: any latched aiming
    /// point, the avoided obstacle, and whether one was a threat. The leg
    /// and the cruise speed stay. Called in a step before which every plan
    /// was the one of no obstacles (the step of the first threat,
    /// [`Self::threatened`], or a later one whose earlier plans were those
    /// of no obstacles, bit for bit), it gives the planner the same steps
    /// with no obstacles would have: its plans go on as that planner's
    /// would.
    pub fn forget_obstacles(&mut self) {
        self.forget();
        self.threatened = false;
    }

    /// The speed [`Steering::Velocity`] holds: the ownship's at the first
    /// step after a reset (`None` before it, or with the paper's steering).
    pub fn cruise_speed_mps(&self) -> Option<f64> {
        self.cruise_speed_mps
    }

    /// The frame of the current leg: `None` in the world frame, before the
    /// first step, or when the leg's frame is the identity.
    pub fn mission_frame(&self) -> Option<&MissionFrame> {
        self.leg.as_ref().and_then(|leg| leg.frame.as_ref())
    }

    /// One guidance step for `ownship` flying to `destination_ned_m` among
    /// `obstacles` (current estimates, in any order; identifiers unique),
    /// all in world NED, as is the plan.
    ///
    /// Under [`GuidanceFrame::Leg`] a destination other than the last one
    /// starts a new leg from where the ownship is (forgetting any latched
    /// aiming point), and the step works in that leg's frame. There, while
    /// the steering is [`Steering::Waypoint`], the uncertainty mode `none`
    /// and no aiming point is latched or held, an obstacle whose straight
    /// relative path keeps clear of its avoided volume over `t_safe` is left
    /// out, neither turned into the frame nor assessed: no test could find
    /// it critical, and the plan is the same to the bit. Does not
    /// allocate, except that the leg frame's buffer of obstacles grows the
    /// first time it is handed more obstacles than ever before.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_core::{OwnshipState, assessment::{Obstacle, ObstacleId},
    ///     ellipsoid::SafetyEllipsoid, planner::{PlannerOptions, SequentialPlanner, Target}};
    /// let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
    /// let own = OwnshipState::new(Point3::new(1000.0, 0.0, 0.0), Vector3::new(32.0, 0.5, 0.5));
    /// let obstacle = Obstacle::exact(
    ///     ObstacleId(7),
    ///     Point3::new(2500.0, 100.0, -100.0),
    ///     Vector3::zeros(),
    ///     SafetyEllipsoid::try_new(Vector3::new(300.0, 250.0, 250.0)).unwrap(),
    /// );
    /// let plan = planner.plan(&own, &Point3::new(8000.0, 250.0, -10.0), &[obstacle]).unwrap();
    /// assert!(matches!(plan.target, Target::Obstacle { id: ObstacleId(7), .. }));
    /// // The aiming point is 1472.0 m ahead: Eq. 23 gives 1472.0 / 32 = 46.0 s.
    /// assert!((plan.waypoint.position_ned_m.x - 2472.046).abs() < 1e-3);
    /// assert!((plan.time_to_go_s - 46.001).abs() < 1e-3);
    /// assert!(plan.acceleration_ned_mps2.iter().all(|a| a.is_finite()));
    ///
    /// // The same geometry flown east along a leg: the same aiming point,
    /// // 2472.046 m along the leg, and the same time to go.
    /// use wellclear_core::frame::GuidanceFrame;
    /// let options = PlannerOptions { frame: GuidanceFrame::Leg, ..Default::default() };
    /// let mut planner = SequentialPlanner::try_new(options).unwrap();
    /// let own = OwnshipState::new(Point3::new(0.0, 1000.0, 0.0), Vector3::new(-0.5, 32.0, 0.5));
    /// let obstacle = Obstacle {
    ///     position_ned_m: Point3::new(-100.0, 2500.0, -100.0),
    ///     ..obstacle
    /// };
    /// let plan = planner.plan(&own, &Point3::new(0.0, 8000.0, 0.0), &[obstacle]).unwrap();
    /// assert!((plan.waypoint.position_ned_m.y - 2472.046).abs() < 1e-3);
    /// assert!((plan.time_to_go_s - 46.001).abs() < 1e-3);
    /// // No acceleration along the leg (east): the forward speed is kept.
    /// assert!(plan.acceleration_ned_mps2.y.abs() < 1e-12);
    /// ```
    #[inline]
    pub fn plan(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        if self.options.frame == GuidanceFrame::Leg {
            return self.plan_along_leg(ownship, destination_ned_m, obstacles);
        }
        self.plan_in_frame(ownship, destination_ned_m, obstacles)
    }

    /// [`Self::plan`] in the leg's frame, or in NED when that frame is the
    /// world's (a leg along +x), bit for bit the world frame's step. Out of
    /// line, so that the world frame's step stays the paper's, inlined.
    #[inline(never)]
    fn plan_along_leg(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        // A NaN destination is never the current one, so its leg is built
        // (and refused) below.
        if !self
            .leg
            .as_ref()
            .is_some_and(|leg| leg.destination_ned_m == *destination_ned_m)
        {
            self.start_leg(ownship, destination_ned_m)?;
        }
        // The frame is borrowed, not copied: a copy held across the step
        // was spilled, and the rotations read it back from the stack.
        let Some(Leg {
            frame: Some(frame),
            destination_in_mission_m,
            ..
        }) = &self.leg
        else {
            return self.plan_in_frame(ownship, destination_ned_m, obstacles);
        };
        rotate_obstacles_in(
            frame,
            ownship,
            obstacles,
            (&self.options, self.metric_scale),
            || self.latch.is_none() && self.held.is_none(),
            &mut self.obstacles_in_mission,
        );
        let ownship_in_mission = frame.ownship_in_mission(ownship);
        let destination_in_mission_m = *destination_in_mission_m;
        let in_mission = std::mem::take(&mut self.obstacles_in_mission);
        let plan =
            self.plan_in_frame_inlined(&ownship_in_mission, &destination_in_mission_m, &in_mission);
        self.obstacles_in_mission = in_mission;
        // The plan in NED, built field by field in the caller's slot: a `?`
        // and the plan rewritten cost 0.8 % more instructions a fixed-wing
        // encounter. The step keeps the leg, and so its frame.
        match (plan, &self.leg) {
            (
                Ok(plan),
                Some(Leg {
                    frame: Some(frame),
                    destination_ned_m,
                    ..
                }),
            ) => Ok(Plan {
                acceleration_ned_mps2: frame.ned_from_mission_vector(&plan.acceleration_ned_mps2),
                target: plan.target,
                // The destination itself is known in NED: exactly, and
                // without the two rotations back of most steps.
                waypoint: if plan.target == Target::Destination
                    && plan.waypoint == Waypoint::fixed(destination_in_mission_m)
                {
                    Waypoint::fixed(*destination_ned_m)
                } else {
                    frame.waypoint_in_ned(&plan.waypoint)
                },
                time_to_go_s: plan.time_to_go_s,
            }),
            (plan, _) => plan,
        }
    }

    /// Starts the leg to `destination_ned_m` from where `ownship` is,
    /// forgetting any latched aiming point.
    fn start_leg(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
    ) -> Result<(), PlanError> {
        if !(ownship.is_finite() && crate::all_finite(&destination_ned_m.coords)) {
            return Err(PlanError::NonFinite);
        }
        let frame = MissionFrame::try_for(
            GuidanceFrame::Leg,
            &ownship.position_ned_m,
            destination_ned_m,
        )?;
        self.forget();
        self.leg = Some(Leg {
            destination_ned_m: *destination_ned_m,
            destination_in_mission_m: frame.map_or(*destination_ned_m, |f| {
                f.mission_from_ned_point(destination_ned_m)
            }),
            frame,
        });
        Ok(())
    }

    /// [`Self::plan`] in the planner's frame, whose x is forward. Not
    /// inlined: [`Self::plan`] is a small dispatch inlined into its caller,
    /// and this is the world frame's step as the paper's method has it.
    #[inline(never)]
    fn plan_in_frame(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        self.plan_in_frame_inlined(ownship, destination_ned_m, obstacles)
    }

    /// [`Self::plan_in_frame`]'s body, inlined into it and into the leg's
    /// step ([`Self::plan_along_leg`]), which would otherwise pay a call
    /// and the plan's return through memory on every step.
    #[inline(always)]
    fn plan_in_frame_inlined(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        if self.options.steering == Steering::Velocity {
            return self.plan_by_velocity(ownship, destination_ned_m, obstacles);
        }
        if !(ownship.is_finite() && crate::all_finite(&destination_ned_m.coords)) {
            return Err(PlanError::NonFinite);
        }
        let forward_speed = ownship.velocity_ned_mps.x;
        if !(forward_speed > 0.0) {
            self.forget();
            return Ok(self.turn_back(ownship, destination_ned_m));
        }
        let destination = Waypoint::fixed(*destination_ned_m);
        let to_destination_m = destination_ned_m - ownship.position_ned_m;
        let to_destination_s =
            time_to_go_s(to_destination_m.x, forward_speed).unwrap_or(f64::NEG_INFINITY);
        if to_destination_s <= 0.0 {
            return Ok(self.passed(destination, to_destination_s));
        }

        let best = self.most_urgent_in_mode(ownship, obstacles, to_destination_s)?;
        let chosen = self.choose(ownship, obstacles, best);
        if let Some((id, kind, waypoint)) = chosen {
            match compute_command(
                &self.options.law,
                ownship,
                &waypoint,
                &self.options.guidance,
            ) {
                Ok(command) => {
                    return Ok(Plan {
                        acceleration_ned_mps2: command.acceleration_ned_mps2,
                        target: Target::Obstacle { id, kind },
                        waypoint,
                        time_to_go_s: command.time_to_go_s,
                    });
                }
                // An aiming point that cannot be flown to by forward motion
                // (behind, or no closing speed): fly to the destination.
                Err(GuidanceError::NotAhead { .. }) => self.forget(),
                Err(e) => return Err(e.into()),
            }
        }
        if self.return_options
            && let Some(plan) =
                self.plan_return(ownship, destination_ned_m, obstacles, to_destination_s)?
        {
            return Ok(plan);
        }
        let (law, guidance) = (&self.options.law, &self.options.guidance);
        // The destination is fixed: its relative velocity is the ownship's,
        // and its time to go the one computed above.
        let command = command_with_time_to_go(
            law,
            &to_destination_m,
            &ownship.velocity_ned_mps,
            to_destination_s,
            guidance,
        )?;
        Ok(Plan {
            acceleration_ned_mps2: command.acceleration_ned_mps2,
            target: Target::Destination,
            waypoint: destination,
            time_to_go_s: command.time_to_go_s,
        })
    }

    /// [`Self::plan_in_frame`] under [`Steering::Velocity`]: the same
    /// assessment and latch, then [`Self::steer_to`] an aiming point or
    /// [`Self::return_by_velocity`]. Its own function, so that the paper's
    /// step stays as it was.
    #[inline(never)]
    fn plan_by_velocity(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        if !(ownship.is_finite() && crate::all_finite(&destination_ned_m.coords)) {
            return Err(PlanError::NonFinite);
        }
        if self.cruise_speed_mps.is_none() {
            self.cruise_speed_mps = Some(ownship.velocity_ned_mps.norm());
        }
        let forward_speed = ownship.velocity_ned_mps.x;
        if !(forward_speed > 0.0) {
            self.forget();
            // Still avoiding while turned away from the leg.
            if let Some(plan) = self.avoid_turned_away(ownship, obstacles)? {
                return Ok(plan);
            }
            return Ok(self.turn_back(ownship, destination_ned_m));
        }
        let destination = Waypoint::fixed(*destination_ned_m);
        let to_destination_m = destination_ned_m - ownship.position_ned_m;
        let to_destination_s =
            time_to_go_s(to_destination_m.x, forward_speed).unwrap_or(f64::NEG_INFINITY);
        if to_destination_s <= 0.0 {
            return Ok(self.passed(destination, to_destination_s));
        }
        let best = self.most_urgent_out_of_line(ownship, obstacles, to_destination_s)?;
        let chosen = self.choose(ownship, obstacles, best);
        if let Some((id, kind, waypoint)) = chosen {
            return self.steer_to(ownship, id, kind, &waypoint);
        }
        self.return_by_velocity(ownship, &destination, obstacles, to_destination_s)
    }

    /// The return to the destination under [`Switching::Hysteresis`] (the
    /// velocity held while the way back is blocked) or [`Arrival::Paced`]:
    /// `None` for the paper's command. One flag guards both on the paper's
    /// step ([`Self::return_options`]).
    #[inline(never)]
    fn plan_return(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
        to_destination_s: f64,
    ) -> Result<Option<Plan>, PlanError> {
        if self.options.switching == Switching::Hysteresis
            && let Some(plan) =
                self.hold_while_blocked(ownship, destination_ned_m, obstacles, to_destination_s)?
        {
            return Ok(Some(plan));
        }
        if self.options.arrival == Arrival::Paced {
            return self.pace_arrival(
                ownship,
                Waypoint::fixed(*destination_ned_m),
                to_destination_s,
            );
        }
        Ok(None)
    }

    /// [`Arrival::Paced`] to `destination`: `None` when the climb or descent
    /// left fits in `to_destination_s` at [`PACED_RATE_SHARE`] of the
    /// vehicle's rate (or there are no limits); otherwise the law's command
    /// with the climb's time to go, and a deceleration along x that brings
    /// the forward speed to the pace within the time-to-go floor (the
    /// vehicle shapes it to its limits). The planner's z is vertical on a
    /// level leg; a climbing leg's frame tilts it by the leg's angle.
    #[inline(never)]
    fn pace_arrival(
        &self,
        ownship: &OwnshipState,
        destination: Waypoint,
        to_destination_s: f64,
    ) -> Result<Option<Plan>, PlanError> {
        let Some(limits) = self.options.vertical_rate_limits else {
            return Ok(None);
        };
        let to_destination_m = destination.position_ned_m - ownship.position_ned_m;
        // z is down: a destination above asks for a climb.
        let rate_mps = if to_destination_m.z < 0.0 {
            limits.max_climb_rate_mps
        } else {
            limits.max_descent_rate_mps
        };
        let vertical_s = to_destination_m.z.abs() / (rate_mps * PACED_RATE_SHARE);
        if !(vertical_s > to_destination_s) {
            return Ok(None);
        }
        let (law, guidance) = (&self.options.law, &self.options.guidance);
        let command = command_with_time_to_go(
            law,
            &to_destination_m,
            &ownship.velocity_ned_mps,
            vertical_s,
            guidance,
        )?;
        let pace_mps = to_destination_m.x / vertical_s;
        let slowing_mps2 = (pace_mps - ownship.velocity_ned_mps.x) / guidance.min_time_to_go_s;
        let acceleration_ned_mps2 = command.acceleration_ned_mps2 + Vector3::x() * slowing_mps2;
        if !crate::all_finite(&acceleration_ned_mps2) {
            return Err(PlanError::NonFinite);
        }
        Ok(Some(Plan {
            acceleration_ned_mps2,
            target: Target::Destination,
            waypoint: destination,
            time_to_go_s: vertical_s,
        }))
    }

    /// Forgets the latched aiming point and the avoided obstacle.
    #[inline(always)]
    fn forget(&mut self) {
        self.latch = None;
        self.held = None;
    }

    /// The plan once the destination is passed (`to_destination_s ≤ 0`): no
    /// command, and no latch.
    #[inline(always)]
    fn passed(&mut self, destination: Waypoint, to_destination_s: f64) -> Plan {
        self.forget();
        Plan {
            acceleration_ned_mps2: Vector3::zeros(),
            target: Target::Destination,
            waypoint: destination,
            time_to_go_s: to_destination_s,
        }
    }

    /// The aiming point steered to: the most urgent threat's, or the one
    /// [`Switching::Latched`] or [`Switching::Hysteresis`] holds.
    #[inline(always)]
    fn choose(
        &mut self,
        ownship: &OwnshipState,
        obstacles: &[Obstacle],
        best: Option<(&Obstacle, Threat)>,
    ) -> Option<(ObstacleId, ThreatKind, Waypoint)> {
        match self.options.switching {
            Switching::EveryStep => {
                best.map(|(obstacle, threat)| (obstacle.id, threat.kind, threat.waypoint))
            }
            Switching::Latched => self.apply_latch(ownship, obstacles, best),
            // Held when none is critical: [`Self::hold_while_blocked`].
            Switching::Hysteresis => best.map(|(obstacle, threat)| {
                self.held = Some(obstacle.id);
                (obstacle.id, threat.kind, threat.waypoint)
            }),
        }
    }

    /// [`Switching::Hysteresis`] when no obstacle is critical: the plan that
    /// holds the velocity while the obstacle avoided at the last step (found
    /// again by its identifier) [`blocks_return`]; `None` once it does not,
    /// or is gone.
    #[inline(never)]
    fn hold_while_blocked(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
        to_destination_s: f64,
    ) -> Result<Option<Plan>, PlanError> {
        let Some(obstacle) = self
            .held
            .and_then(|id| obstacles.iter().find(|o| o.id == id))
        else {
            self.held = None;
            return Ok(None);
        };
        let to_destination_m = destination_ned_m - ownship.position_ned_m;
        let speed_mps = ownship.velocity_ned_mps.norm();
        let returning = OwnshipState::new(
            ownship.position_ned_m,
            to_destination_m * (speed_mps / to_destination_m.norm()),
        );
        let (options, scale) = (&self.options.assessment, self.metric_scale);
        let blocked = blocks_return(&returning, obstacle, to_destination_s, options, scale)
            .map_err(|source| PlanError::Assessment {
                id: obstacle.id,
                source,
            })?;
        if !blocked {
            self.held = None;
            return Ok(None);
        }
        // The point the held velocity flies to at the floor: steering to it
        // by either law asks for nothing.
        let floor_s = self.options.guidance.min_time_to_go_s;
        Ok(Some(Plan {
            acceleration_ned_mps2: Vector3::zeros(),
            target: Target::Obstacle {
                id: obstacle.id,
                kind: ThreatKind::Held,
            },
            waypoint: Waypoint {
                position_ned_m: ownship.position_ned_m + ownship.velocity_ned_mps * floor_s,
                velocity_ned_mps: ownship.velocity_ned_mps,
            },
            time_to_go_s: floor_s,
        }))
    }

    /// [`Steering::Velocity`] back to the destination when no obstacle is
    /// critical: the velocity is turned straight at it, unless that velocity
    /// would make an obstacle critical again; then the current velocity is
    /// held (at the cruise speed, or at its own under
    /// [`AvoidanceSpeed::WithinLimits`]) until the turn back is clear. This is the
    /// hysteresis of the return: without it the ownship turns back into the
    /// collision cone it just left, and rides its edge.
    fn return_by_velocity(
        &mut self,
        ownship: &OwnshipState,
        destination: &Waypoint,
        obstacles: &[Obstacle],
        to_destination_s: f64,
    ) -> Result<Plan, PlanError> {
        let floor_s = self.options.guidance.min_time_to_go_s;
        let speed_mps = self.held_speed_mps();
        let command = steer_by_velocity(ownship, destination, floor_s, speed_mps)?;
        let returning = OwnshipState::new(ownship.position_ned_m, command.velocity_ned_mps);
        let blocked = self.most_urgent_out_of_line(&returning, obstacles, to_destination_s)?;
        let acceleration_ned_mps2 = if blocked.is_some() {
            // Held as it is: at a speed of its own, chosen by the avoidance,
            // or at the cruise speed.
            let held_mps = match self.options.avoidance_speed {
                AvoidanceSpeed::Cruise => speed_mps,
                AvoidanceSpeed::WithinLimits => ownship.velocity_ned_mps.norm(),
            };
            hold_speed(&ownship.velocity_ned_mps, held_mps, floor_s)
        } else {
            command.acceleration_ned_mps2
        };
        Ok(Plan {
            acceleration_ned_mps2,
            target: Target::Destination,
            waypoint: *destination,
            time_to_go_s: to_destination_s,
        })
    }

    /// [`Steering::Velocity`] to `waypoint`, the aiming point of obstacle
    /// `id`.
    fn steer_to(
        &self,
        ownship: &OwnshipState,
        id: ObstacleId,
        kind: ThreatKind,
        waypoint: &Waypoint,
    ) -> Result<Plan, PlanError> {
        let floor_s = self.options.guidance.min_time_to_go_s;
        let command = match self.options.avoidance_speed {
            AvoidanceSpeed::Cruise => {
                steer_by_velocity(ownship, waypoint, floor_s, self.held_speed_mps())?
            }
            AvoidanceSpeed::WithinLimits => steer_by_velocity_within(
                ownship,
                waypoint,
                floor_s,
                self.options
                    .speed_limits
                    .as_ref()
                    .unwrap_or(&SpeedLimits::NONE),
            )?,
        };
        Ok(Plan {
            acceleration_ned_mps2: command.acceleration_ned_mps2,
            target: Target::Obstacle { id, kind },
            waypoint: *waypoint,
            time_to_go_s: command.time_to_go_s,
        })
    }

    /// The speed [`Steering::Velocity`] steers at: the cruise speed, at
    /// least [`TURN_BACK_MIN_SPEED_MPS`].
    fn held_speed_mps(&self) -> f64 {
        self.cruise_speed_mps
            .unwrap_or(0.0)
            .max(TURN_BACK_MIN_SPEED_MPS)
    }

    /// The threat plan of an ownship that does not fly forward, under
    /// [`Steering::Velocity`]: the destination's time to go is undefined,
    /// so every critical obstacle within `t_safe` counts.
    fn avoid_turned_away(
        &mut self,
        ownship: &OwnshipState,
        obstacles: &[Obstacle],
    ) -> Result<Option<Plan>, PlanError> {
        let best = self.most_urgent_out_of_line(ownship, obstacles, f64::INFINITY)?;
        best.map(|(obstacle, threat)| {
            self.steer_to(ownship, obstacle.id, threat.kind, &threat.waypoint)
        })
        .transpose()
    }

    /// The plan of an ownship that does not fly forward (a vehicle with
    /// limits that turned away from its leg, say a fixed-wing's avoidance
    /// turn past 90°): the method's time to go is undefined, so the
    /// velocity is turned towards the destination, keeping its speed (at
    /// least [`TURN_BACK_MIN_SPEED_MPS`]), within the time-to-go floor:
    /// `a = (|v| û − v) / t_floor`. The vehicle shapes it to its limits.
    fn turn_back(&self, ownship: &OwnshipState, destination_ned_m: &Point3<f64>) -> Plan {
        let to_destination_m = destination_ned_m - ownship.position_ned_m;
        let distance_m = to_destination_m.norm();
        let speed_mps = ownship.velocity_ned_mps.norm().max(TURN_BACK_MIN_SPEED_MPS);
        let floor_s = self.options.guidance.min_time_to_go_s;
        let wanted_mps = if distance_m > 0.0 {
            to_destination_m * (speed_mps / distance_m)
        } else {
            Vector3::zeros()
        };
        let acceleration = (wanted_mps - ownship.velocity_ned_mps) / floor_s;
        Plan {
            // Finite inputs and a floor ≥ 10⁻³ s: finite unless the state is
            // near overflow, which the zero command then stands in for.
            acceleration_ned_mps2: if crate::all_finite(&acceleration) {
                acceleration
            } else {
                Vector3::zeros()
            },
            target: Target::Destination,
            waypoint: Waypoint::fixed(*destination_ned_m),
            time_to_go_s: (distance_m / speed_mps).max(floor_s),
        }
    }

    /// [`Self::most_urgent`] with the assessment of the uncertainty mode,
    /// branched on once per call, not per obstacle: the `none` loop is the
    /// paper's, unchanged.
    ///
    /// Marks the planner [`Self::threatened`] when one is found: every
    /// use of the obstacles goes through here.
    #[inline(always)]
    fn most_urgent_in_mode<'a>(
        &mut self,
        ownship: &OwnshipState,
        obstacles: &'a [Obstacle],
        to_destination_s: f64,
    ) -> Result<Option<(&'a Obstacle, Threat)>, PlanError> {
        let best = if self.options.assessment.uncertainty.mode == UncertaintyMode::None {
            self.most_urgent::<true>(ownship, obstacles, to_destination_s)
        } else {
            self.most_urgent::<false>(ownship, obstacles, to_destination_s)
        }?;
        self.threatened |= best.is_some();
        Ok(best)
    }

    /// [`Self::most_urgent_in_mode`] out of line, for the steps off the
    /// paper's path (steering by velocity): a second inlined copy of the
    /// assessment loop made the compiler call the paper's assessment
    /// instead of inlining it, 3 % more instructions per Monte Carlo
    /// encounter.
    #[inline(never)]
    fn most_urgent_out_of_line<'a>(
        &mut self,
        ownship: &OwnshipState,
        obstacles: &'a [Obstacle],
        to_destination_s: f64,
    ) -> Result<Option<(&'a Obstacle, Threat)>, PlanError> {
        self.most_urgent_in_mode(ownship, obstacles, to_destination_s)
    }

    /// The critical obstacle of least time to go (ties: the first), each
    /// obstacle assessed by the paper's test (`NOMINAL`) or the
    /// uncertainty mode's.
    #[inline(always)]
    fn most_urgent<'a, const NOMINAL: bool>(
        &self,
        ownship: &OwnshipState,
        obstacles: &'a [Obstacle],
        to_destination_s: f64,
    ) -> Result<Option<(&'a Obstacle, Threat)>, PlanError> {
        let mut best: Option<(&Obstacle, Threat)> = None;
        for obstacle in obstacles {
            // Direct calls, so that `assess_nominal`'s `inline(always)`
            // holds (through an `impl Fn` the compiler stopped inlining it).
            let (options, scale) = (&self.options.assessment, self.metric_scale);
            let threat = if NOMINAL {
                assess_nominal(ownship, obstacle, to_destination_s, options, scale)
            } else {
                assess_uncertain(ownship, obstacle, to_destination_s, options, scale)
            }
            .map_err(|source| PlanError::Assessment {
                id: obstacle.id,
                source,
            })?;
            if let Some(threat) = threat
                && best.is_none_or(|(_, b)| threat.time_to_go_s < b.time_to_go_s)
            {
                best = Some((obstacle, threat));
            }
        }
        Ok(best)
    }

    /// [`Switching::Latched`]: keep, release or replace the latched point.
    /// The latched obstacle is looked up by its identifier; when it is no
    /// longer among `obstacles` the latch is released.
    fn apply_latch(
        &mut self,
        ownship: &OwnshipState,
        obstacles: &[Obstacle],
        best: Option<(&Obstacle, Threat)>,
    ) -> Option<(ObstacleId, ThreatKind, Waypoint)> {
        let floor = self.options.guidance.min_time_to_go_s;
        let assessment = &self.options.assessment;
        let held = self.latch.and_then(|latch| {
            let obstacle = obstacles.iter().find(|o| o.id == latch.id)?;
            let velocity = assessment.waypoint_velocity(obstacle);
            let waypoint = Waypoint {
                position_ned_m: obstacle.position_ned_m + latch.offset_from_obstacle_m,
                velocity_ned_mps: velocity,
            };
            let offset = waypoint.position_ned_m - ownship.position_ned_m;
            let to_go = time_to_go_s(offset.x, ownship.velocity_ned_mps.x - velocity.x)?;
            (to_go > floor).then_some((latch, waypoint, to_go))
        });
        match (held, best) {
            (Some((latch, waypoint, to_go)), best) => match best {
                Some((obstacle, threat))
                    if obstacle.id != latch.id && threat.time_to_go_s < to_go =>
                {
                    Some(self.latch_threat(obstacle, &threat))
                }
                _ => Some((latch.id, latch.kind, waypoint)),
            },
            (None, Some((obstacle, threat))) => Some(self.latch_threat(obstacle, &threat)),
            (None, None) => {
                self.forget();
                None
            }
        }
    }

    /// Latches `threat`'s aiming point to `obstacle`, and steers to it.
    fn latch_threat(
        &mut self,
        obstacle: &Obstacle,
        threat: &Threat,
    ) -> (ObstacleId, ThreatKind, Waypoint) {
        self.latch = Some(Latch {
            id: obstacle.id,
            kind: threat.kind,
            offset_from_obstacle_m: threat.waypoint.position_ned_m - obstacle.position_ned_m,
        });
        (obstacle.id, threat.kind, threat.waypoint)
    }
}

/// Writes `obstacles` into `frame`'s axes for [`SequentialPlanner::plan_along_leg`],
/// over `in_mission`'s copies of the last step (building them afresh copied
/// every covariance each step). A new slot's copy starts as the obstacle
/// itself; without the covariance's uncertainty mode a slot's covariance is
/// whatever it last held, never read.
///
/// An obstacle out of reach is not rotated, nor kept: no test could find
/// it critical ([`is_out_of_reach`]), and while nothing is latched or held
/// (`nothing_held()`) and the steering is the paper's, the planner reads an
/// obstacle only through those tests (the others read it otherwise: the
/// turned velocity's return, a latch found by its identifier, the
/// covariance).
#[inline(always)]
fn rotate_obstacles_in(
    frame: &MissionFrame,
    ownship: &OwnshipState,
    obstacles: &[Obstacle],
    (options, metric_scale): (&PlannerOptions, f64),
    nothing_held: impl FnOnce() -> bool,
    in_mission: &mut Vec<Obstacle>,
) {
    let with_covariance = options.assessment.uncertainty.mode != UncertaintyMode::None;
    // Asked last, as the cheaper tests rule most steps out first.
    let may_leave_out =
        options.steering == Steering::Waypoint && !with_covariance && nothing_held();
    if may_leave_out {
        let mut kept = 0;
        for obstacle in obstacles {
            if is_out_of_reach_in(frame, ownship, obstacle, options, metric_scale) {
                continue;
            }
            match in_mission.get_mut(kept) {
                Some(copy) => frame.update_obstacle_in_mission(obstacle, with_covariance, copy),
                None => in_mission.push(frame.obstacle_in_mission(obstacle, with_covariance)),
            }
            kept += 1;
        }
        in_mission.truncate(kept);
    } else {
        if in_mission.len() < obstacles.len() {
            in_mission.extend_from_slice(&obstacles[in_mission.len()..]);
        } else {
            in_mission.truncate(obstacles.len());
        }
        for (obstacle, copy) in obstacles.iter().zip(in_mission.iter_mut()) {
            frame.update_obstacle_in_mission(obstacle, with_covariance, copy);
        }
    }
}

/// [`is_out_of_reach`] of `obstacle` for `ownship` on `frame`'s axes,
/// within `t_safe`, without rotating either: the relative state in NED, its
/// mission z alone turned.
#[inline(always)]
fn is_out_of_reach_in(
    frame: &MissionFrame,
    ownship: &OwnshipState,
    obstacle: &Obstacle,
    options: &PlannerOptions,
    metric_scale: f64,
) -> bool {
    let assessment = &options.assessment;
    let (relative_position_m, closing_velocity_mps) = relative_state(ownship, obstacle, assessment);
    let vertical = (
        frame.vertical_of(&relative_position_m),
        frame.vertical_of(&closing_velocity_mps),
    );
    is_out_of_reach(
        &assessment.scaled_metric(&obstacle.safety, metric_scale),
        assessment.t_safe_s,
        &relative_position_m,
        &closing_velocity_mps,
        vertical,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assessment::ThreatTime;
    use crate::ellipsoid::SafetyEllipsoid;

    fn obstacle(position: [f64; 3], safe: [f64; 3]) -> Obstacle {
        with_id(0, position, safe)
    }

    fn with_id(id: u64, position: [f64; 3], safe: [f64; 3]) -> Obstacle {
        Obstacle::exact(
            ObstacleId(id),
            Point3::from(position),
            Vector3::zeros(),
            SafetyEllipsoid::try_new(Vector3::from(safe)).unwrap(),
        )
    }

    #[test]
    fn switching_policies_have_one_name_each() {
        crate::named::tests::check_names::<Switching>();
        assert_eq!("every-step".parse(), Ok(Switching::EveryStep));
    }

    #[test]
    fn no_critical_obstacle_steers_to_the_destination() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.5, 0.5));
        let destination = Point3::new(8000.0, 250.0, -10.0);
        let far = obstacle([2500.0, 5000.0, 0.0], [300.0, 250.0, 250.0]);
        let with = planner.plan(&own, &destination, &[far]).unwrap();
        let without = planner.plan(&own, &destination, &[]).unwrap();
        assert_eq!(with, without);
        assert_eq!(with.target, Target::Destination);
    }

    #[test]
    fn the_critical_obstacle_with_least_time_to_go_wins() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0));
        let destination = Point3::new(8000.0, 0.0, 0.0);
        let near = with_id(1, [1200.0, 20.0, 0.0], [300.0, 250.0, 250.0]);
        let nearer = with_id(2, [900.0, -20.0, 0.0], [200.0, 100.0, 100.0]);
        let plan = planner.plan(&own, &destination, &[near, nearer]).unwrap();
        assert!(matches!(
            plan.target,
            Target::Obstacle {
                id: ObstacleId(2),
                ..
            }
        ));
    }

    #[test]
    fn passed_destination_coasts() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let own = OwnshipState::new(Point3::new(10.0, 3.0, 0.0), Vector3::new(5.0, 0.0, 0.0));
        let plan = planner
            .plan(&own, &Point3::new(10.0, 0.0, 0.0), &[])
            .unwrap();
        assert_eq!(plan.acceleration_ned_mps2, Vector3::zeros());
        assert!(plan.time_to_go_s <= 0.0);
    }

    /// A vehicle that turned away from its leg is turned back, not refused
    /// (regression: a fixed-wing's avoidance turn past 90° stopped a Monte
    /// Carlo run with "forward speed -0.0015 m/s must be > 0").
    #[test]
    fn an_ownship_flying_away_is_turned_back() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let destination = Point3::new(100.0, 0.0, 0.0);
        let obstacle = obstacle([50.0, 0.0, 0.0], [10.0; 3]);
        for velocity in [[-20.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, 0.0]] {
            let own = OwnshipState::new(Point3::origin(), Vector3::from(velocity));
            let plan = planner.plan(&own, &destination, &[obstacle]).unwrap();
            assert_eq!(plan.target, Target::Destination);
            assert!(plan.time_to_go_s > 0.0);
            let speed = own.velocity_ned_mps.norm().max(TURN_BACK_MIN_SPEED_MPS);
            let expected = (Vector3::new(speed, 0.0, 0.0) - own.velocity_ned_mps) / 2.0;
            assert!(
                (plan.acceleration_ned_mps2 - expected).norm() < 1e-12,
                "{velocity:?}"
            );
        }
    }

    /// An intruder overtaking from behind at 60 m/s, 1.5 km back and 50 m
    /// to the side, with the F3442-containing ellipsoid.
    fn overtaking() -> (OwnshipState, Point3<f64>, Obstacle) {
        let own = OwnshipState::new(Point3::origin(), Vector3::new(22.0, 0.0, 0.0));
        let intruder = Obstacle {
            velocity_ned_mps: Vector3::new(60.0, 0.0, 0.0),
            ..obstacle([-1500.0, 50.0, 0.0], [862.1, 862.1, 107.8])
        };
        (own, Point3::new(4400.0, 0.0, 0.0), intruder)
    }

    #[test]
    fn only_velocity_steering_avoids_traffic_from_behind() {
        let (own, destination, intruder) = overtaking();
        // The paper's steering: the aiming point is behind, so it flies on.
        let mut paper = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let plan = paper.plan(&own, &destination, &[intruder]).unwrap();
        assert_eq!(plan.target, Target::Destination);
        let options = PlannerOptions {
            steering: Steering::Velocity,
            ..Default::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        let plan = planner.plan(&own, &destination, &[intruder]).unwrap();
        assert!(matches!(plan.target, Target::Obstacle { .. }));
        // A turn at constant speed: across the velocity, none along it.
        assert!(plan.acceleration_ned_mps2.x.abs() < 1e-12);
        assert!(plan.acceleration_ned_mps2.norm() > 1.0);
        assert!(plan.time_to_go_s > 0.0 && plan.time_to_go_s.is_finite());
        assert_eq!(planner.cruise_speed_mps(), Some(22.0));
    }

    #[test]
    fn velocity_steering_avoids_when_turned_away_and_holds_its_speed() {
        let (own, destination, _) = overtaking();
        let options = PlannerOptions {
            steering: Steering::Velocity,
            ..Default::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        planner.plan(&own, &destination, &[]).unwrap();
        // Flying south, away from the leg, with the intruder closing: still
        // avoided, not turned back blind.
        let away = OwnshipState::new(Point3::origin(), Vector3::new(-20.0, 5.0, 0.0));
        let head_on = Obstacle {
            velocity_ned_mps: Vector3::new(40.0, 0.0, 0.0),
            ..obstacle([-3000.0, 0.0, 0.0], [862.1, 862.1, 107.8])
        };
        let plan = planner.plan(&away, &destination, &[head_on]).unwrap();
        assert!(matches!(plan.target, Target::Obstacle { .. }));
        // Slowed to 11 m/s, nothing critical: back up to the cruise speed
        // along the velocity, (22 − 11)/2 m/s², besides the law's command.
        let slow = OwnshipState::new(Point3::origin(), Vector3::new(11.0, 0.0, 0.0));
        let plan = planner.plan(&slow, &destination, &[]).unwrap();
        assert!((plan.acceleration_ned_mps2.x - 5.5).abs() < 1e-12);
    }

    /// Issue 9 §3, speed changes: within its limits the ownship may change
    /// speed as well as turn, taking the velocity nearest its own; the
    /// speed limits are checked.
    #[test]
    fn velocity_steering_within_the_limits_changes_speed_too() {
        let (own, destination, intruder) = overtaking();
        let limits = SpeedLimits {
            min_speed_mps: 10.0,
            max_speed_mps: 30.0,
        };
        let options = PlannerOptions {
            steering: Steering::Velocity,
            avoidance_speed: AvoidanceSpeed::WithinLimits,
            speed_limits: Some(limits),
            ..Default::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        let plan = planner.plan(&own, &destination, &[intruder]).unwrap();
        assert!(matches!(plan.target, Target::Obstacle { .. }));
        // The same aiming point, steered to by the nearest velocity within
        // 10–30 m/s (the function's own unit tests check "nearest").
        let wanted = crate::steering::steer_by_velocity_within(
            &own,
            &plan.waypoint,
            PlannerOptions::default().guidance.min_time_to_go_s,
            &limits,
        )
        .unwrap();
        assert_eq!(plan.acceleration_ned_mps2, wanted.acceleration_ned_mps2);
        assert!(wanted.velocity_ned_mps.norm() >= 10.0 - 1e-9);
        assert!(wanted.velocity_ned_mps.norm() <= 30.0 + 1e-9);
        // Not the constant-speed turn: the speed changes.
        assert!(
            (wanted.velocity_ned_mps.norm() - 22.0).abs() > 0.1,
            "{wanted:?}"
        );
        // Blocked on the way back, the velocity is held at its own speed
        // (the avoidance chose it), not brought back to the cruise speed.
        let angle = 20f64.to_radians();
        let slow = OwnshipState::new(
            Point3::origin(),
            Vector3::new(15.0 * angle.cos(), -15.0 * angle.sin(), 0.0),
        );
        let ahead = obstacle([1200.0, 0.0, 0.0], [300.0; 3]);
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        planner
            .plan(&own, &Point3::new(6000.0, 0.0, 0.0), &[])
            .unwrap();
        let plan = planner
            .plan(&slow, &Point3::new(6000.0, 0.0, 0.0), &[ahead])
            .unwrap();
        assert_eq!(plan.target, Target::Destination);
        assert!(plan.acceleration_ned_mps2.norm() < 1e-12, "{plan:?}");
        // Limits out of range are refused.
        for (min, max) in [
            (-1.0, 30.0),
            (10.0, 10.0),
            (f64::NAN, 30.0),
            (0.0, f64::NAN),
        ] {
            let options = PlannerOptions {
                speed_limits: Some(SpeedLimits {
                    min_speed_mps: min,
                    max_speed_mps: max,
                }),
                ..options
            };
            assert!(matches!(
                SequentialPlanner::try_new(options),
                Err(PlanError::InvalidSpeedLimits { .. })
            ));
        }
        // No top speed is a range too (the double integrator's).
        let unlimited = PlannerOptions {
            speed_limits: Some(SpeedLimits::NONE),
            ..options
        };
        assert!(SequentialPlanner::try_new(unlimited).is_ok());
    }

    /// Issue 9 §3, return to course: the velocity turns back at the
    /// destination only once that would not point into an obstacle's
    /// collision cone again.
    #[test]
    fn velocity_steering_returns_only_when_the_way_back_is_clear() {
        let options = PlannerOptions {
            steering: Steering::Velocity,
            ..Default::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        // 20° left of a 300 m obstacle 1.2 km ahead, whose cone (1 %
        // inflated) is 14.6° wide: not critical, but the way back is (its
        // closest approach 54.5 s away, within t_safe).
        let angle = 20f64.to_radians();
        let own = OwnshipState::new(
            Point3::origin(),
            Vector3::new(22.0 * angle.cos(), -22.0 * angle.sin(), 0.0),
        );
        let destination = Point3::new(6000.0, 0.0, 0.0);
        let ahead = obstacle([1200.0, 0.0, 0.0], [300.0; 3]);
        let plan = planner.plan(&own, &destination, &[ahead]).unwrap();
        assert_eq!(plan.target, Target::Destination);
        assert!(plan.acceleration_ned_mps2.norm() < 1e-12, "{plan:?}");
        // Without it the ownship turns right, back at the destination.
        let plan = planner.plan(&own, &destination, &[]).unwrap();
        assert!(plan.acceleration_ned_mps2.y > 1.0, "{plan:?}");
    }

    /// Issue 9 §3, hysteresis of the paper's steering: once on the cone's
    /// edge the velocity is held until the way back is clear, instead of
    /// turning back into the cone (SOR's 1 486 target switches in S).
    #[test]
    fn hysteresis_holds_the_velocity_until_the_way_back_is_clear() {
        let options = PlannerOptions {
            law: GuidanceLaw::OptimalRendezvous,
            switching: Switching::Hysteresis,
            ..Default::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        let destination = Point3::new(6000.0, 0.0, 0.0);
        let ahead = obstacle([1200.0, 0.0, 0.0], [300.0; 3]);
        // Dead ahead: critical, avoided.
        let straight = OwnshipState::new(Point3::origin(), Vector3::new(22.0, 0.0, 0.0));
        let plan = planner.plan(&straight, &destination, &[ahead]).unwrap();
        assert_eq!(
            plan.target,
            Target::Obstacle {
                id: ObstacleId(0),
                kind: ThreatKind::HeadOn
            }
        );
        // 20° off, outside the 14.6° cone: no longer critical, but turning
        // back at the destination would be. Held: no command, the waypoint
        // moving with the ownship.
        let angle = 20f64.to_radians();
        let off = OwnshipState::new(
            Point3::origin(),
            Vector3::new(22.0 * angle.cos(), -22.0 * angle.sin(), 0.0),
        );
        let plan = planner.plan(&off, &destination, &[ahead]).unwrap();
        assert_eq!(
            plan.target,
            Target::Obstacle {
                id: ObstacleId(0),
                kind: ThreatKind::Held
            }
        );
        assert_eq!(plan.acceleration_ned_mps2, Vector3::zeros());
        assert_eq!(plan.waypoint.velocity_ned_mps, off.velocity_ned_mps);
        // Every step re-assessed, without hysteresis: back to the destination.
        let mut every_step = SequentialPlanner::try_new(PlannerOptions {
            switching: Switching::EveryStep,
            ..options
        })
        .unwrap();
        every_step.plan(&straight, &destination, &[ahead]).unwrap();
        let plan = every_step.plan(&off, &destination, &[ahead]).unwrap();
        assert_eq!(plan.target, Target::Destination);
        assert!(plan.acceleration_ned_mps2.y > 0.1, "{plan:?}");
        // Abeam of the obstacle the way back is clear: released for good.
        let abeam = OwnshipState::new(
            Point3::new(1200.0, -320.0, 0.0),
            Vector3::new(22.0 * angle.cos(), -22.0 * angle.sin(), 0.0),
        );
        let plan = planner.plan(&abeam, &destination, &[ahead]).unwrap();
        assert_eq!(plan.target, Target::Destination);
        let plan = planner.plan(&off, &destination, &[ahead]).unwrap();
        assert_eq!(plan.target, Target::Destination, "the hold is not revived");
        // A margin keeps it a little longer: with the destination 15.2° to
        // the right of the obstacle, the way back passes 3.8 % outside its
        // volume, within a margin of 0.1.
        let mut margin = SequentialPlanner::try_new(PlannerOptions {
            assessment: AssessmentOptions {
                release_margin: 0.1,
                ..AssessmentOptions::default()
            },
            ..options
        })
        .unwrap();
        let bearing = 15.2f64.to_radians();
        let beside = Point3::new(6000.0 * bearing.cos(), -6000.0 * bearing.sin(), 0.0);
        let passing = 1200.0 * bearing.sin() / 303.0 - 1.0;
        assert!(passing > 0.0 && passing < 0.1, "{passing}");
        for (planner, kept) in [(&mut planner, false), (&mut margin, true)] {
            planner.reset();
            planner.plan(&straight, &beside, &[ahead]).unwrap();
            let target = planner.plan(&off, &beside, &[ahead]).unwrap().target;
            assert_eq!(target != Target::Destination, kept, "{target:?}");
        }
    }

    /// Issue 9 §5: a multirotor 16.5 m above its destination, 77 m short
    /// of it at 10 m/s, cannot descend at 1.5 m/s in the 7.7 s left; paced,
    /// it slows to descend at 80 % of the limit.
    #[test]
    fn paced_arrival_slows_down_for_the_descent_and_only_then() {
        use crate::vehicle::VerticalRateLimits;
        let limits = VerticalRateLimits {
            max_climb_rate_mps: 3.0,
            max_descent_rate_mps: 1.5,
        };
        let paced = PlannerOptions {
            arrival: Arrival::Paced,
            vertical_rate_limits: Some(limits),
            ..Default::default()
        };
        let destination = Point3::new(500.0, 0.0, 0.0);
        let high = OwnshipState::new(
            Point3::new(423.0, -2.0, -16.5),
            Vector3::new(10.0, 0.1, 0.2),
        );
        let plan = SequentialPlanner::try_new(paced)
            .unwrap()
            .plan(&high, &destination, &[])
            .unwrap();
        let descent_s = 16.5 / (1.5 * PACED_RATE_SHARE);
        assert_eq!(plan.target, Target::Destination);
        assert!((plan.time_to_go_s - descent_s).abs() < 1e-12);
        // Towards 77/13.75 = 5.6 m/s within the 2 s floor.
        let pace = 77.0 / descent_s;
        assert!((plan.acceleration_ned_mps2.x - (pace - 10.0) / 2.0).abs() < 1e-12);
        let law = command_with_time_to_go(
            &GuidanceLaw::ProportionalNavigation,
            &(destination - high.position_ned_m),
            &high.velocity_ned_mps,
            descent_s,
            &GuidanceOptions::default(),
        )
        .unwrap();
        assert_eq!(
            plan.acceleration_ned_mps2.yz(),
            law.acceleration_ned_mps2.yz()
        );
        // The paper's plan wherever the descent fits, without limits, or
        // at constant speed.
        let low = OwnshipState::new(Point3::new(423.0, -2.0, -5.0), Vector3::new(10.0, 0.1, 0.2));
        let without = PlannerOptions {
            vertical_rate_limits: None,
            ..paced
        };
        let constant = PlannerOptions {
            arrival: Arrival::ConstantSpeed,
            ..paced
        };
        for (options, own) in [(paced, low), (without, high), (constant, high)] {
            let plan = SequentialPlanner::try_new(options)
                .unwrap()
                .plan(&own, &destination, &[])
                .unwrap();
            let paper = SequentialPlanner::try_new(PlannerOptions::default())
                .unwrap()
                .plan(&own, &destination, &[])
                .unwrap();
            assert_eq!(plan, paper);
        }
        // A climb keeps to the climb rate.
        let below = OwnshipState::new(Point3::new(423.0, 0.0, 30.0), Vector3::new(10.0, 0.0, 0.0));
        let plan = SequentialPlanner::try_new(paced)
            .unwrap()
            .plan(&below, &destination, &[])
            .unwrap();
        assert!((plan.time_to_go_s - 30.0 / (3.0 * PACED_RATE_SHARE)).abs() < 1e-12);
        // Rates out of range are refused.
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let options = PlannerOptions {
                vertical_rate_limits: Some(VerticalRateLimits {
                    max_descent_rate_mps: rate,
                    ..limits
                }),
                ..paced
            };
            assert!(matches!(
                SequentialPlanner::try_new(options),
                Err(PlanError::InvalidVerticalRateLimit(_))
            ));
        }
        crate::named::tests::check_names::<Arrival>();
        assert_eq!("paced".parse(), Ok(Arrival::Paced));
    }

    #[test]
    fn the_entry_time_makes_a_slow_overtaker_critical_in_time() {
        // Closing at 10 m/s from 1.2 km behind: abeam in 120 s (> t_safe),
        // inside the 1 % inflated 862 m ellipsoid in about 33 s.
        let own = OwnshipState::new(Point3::origin(), Vector3::new(22.0, 0.0, 0.0));
        let slow = Obstacle {
            velocity_ned_mps: Vector3::new(32.0, 0.0, 0.0),
            ..obstacle([-1200.0, 30.0, 0.0], [862.1, 862.1, 107.8])
        };
        let destination = Point3::new(4400.0, 0.0, 0.0);
        let steer = |threat_time| {
            let mut options = PlannerOptions {
                steering: Steering::Velocity,
                ..Default::default()
            };
            options.assessment.threat_time = threat_time;
            let mut planner = SequentialPlanner::try_new(options).unwrap();
            planner.plan(&own, &destination, &[slow]).unwrap()
        };
        assert_eq!(
            steer(ThreatTime::ClosestApproach).target,
            Target::Destination
        );
        assert!(matches!(
            steer(ThreatTime::Entry).target,
            Target::Obstacle { .. }
        ));
    }

    #[test]
    fn bad_states_are_errors() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let destination = Point3::new(100.0, 0.0, 0.0);

        let nan = OwnshipState::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::x());
        assert_eq!(
            planner.plan(&nan, &destination, &[]),
            Err(PlanError::NonFinite)
        );
        let own = OwnshipState::new(Point3::origin(), Vector3::x());
        let bad = Obstacle {
            velocity_ned_mps: Vector3::new(f64::INFINITY, 0.0, 0.0),
            ..obstacle([50.0, 0.0, 0.0], [1.0; 3])
        };
        assert!(matches!(
            planner.plan(&own, &destination, &[bad]),
            Err(PlanError::Assessment {
                id: ObstacleId(0),
                ..
            })
        ));
    }

    #[test]
    fn latched_point_is_held_until_reached() {
        let options = PlannerOptions {
            switching: Switching::Latched,
            ..PlannerOptions::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        let destination = Point3::new(8000.0, 0.0, 0.0);
        let o = obstacle([1500.0, 10.0, 0.0], [300.0, 250.0, 250.0]);
        let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0));
        let first = planner.plan(&own, &destination, &[o]).unwrap();
        assert!(matches!(
            first.target,
            Target::Obstacle {
                id: ObstacleId(0),
                ..
            }
        ));
        // Already out of the cone (moving sideways fast): every-step would go
        // home, latched keeps the point.
        let own = OwnshipState::new(Point3::new(100.0, 0.0, 0.0), Vector3::new(32.0, -20.0, 0.0));
        let held = planner.plan(&own, &destination, &[o]).unwrap();
        assert_eq!(held.waypoint, first.waypoint);
        let mut every = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        assert_eq!(
            every.plan(&own, &destination, &[o]).unwrap().target,
            Target::Destination
        );
        // Past the point: released.
        let own = OwnshipState::new(
            Point3::new(first.waypoint.position_ned_m.x + 1.0, -300.0, 0.0),
            Vector3::new(32.0, 0.0, 0.0),
        );
        assert_eq!(
            planner.plan(&own, &destination, &[o]).unwrap().target,
            Target::Destination
        );
    }

    #[test]
    fn try_new_rejects_options_out_of_their_domain() {
        type Mutation = fn(&mut PlannerOptions);
        let cases: [(&str, Mutation); 6] = [
            ("t_safe_s = 0", |o| o.assessment.t_safe_s = 0.0),
            ("t_safe_s < 0", |o| o.assessment.t_safe_s = -60.0),
            ("t_safe_s nan", |o| o.assessment.t_safe_s = f64::NAN),
            ("inflation 1", |o| o.assessment.inflation = 1.0),
            ("escape lead 0", |o| o.assessment.escape_lead_time_s = 0.0),
            ("floor 0", |o| o.guidance.min_time_to_go_s = 0.0),
        ];
        for (what, mutate) in cases {
            let mut options = PlannerOptions::default();
            mutate(&mut options);
            assert!(SequentialPlanner::try_new(options).is_err(), "{what}");
        }
    }

    /// Scenario of the latch tests: `a` is critical from the origin, `b`
    /// never is; the second ownship state has left `a`'s cone, so only a
    /// latch keeps steering to `a`'s point.
    fn latch_case() -> (SequentialPlanner, Obstacle, Obstacle, [OwnshipState; 2]) {
        let options = PlannerOptions {
            switching: Switching::Latched,
            ..PlannerOptions::default()
        };
        let a = with_id(10, [1500.0, 10.0, 0.0], [300.0, 250.0, 250.0]);
        let b = with_id(20, [2500.0, 5000.0, 0.0], [300.0, 250.0, 250.0]);
        let states = [
            OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0)),
            OwnshipState::new(Point3::new(100.0, 0.0, 0.0), Vector3::new(32.0, -20.0, 0.0)),
        ];
        (SequentialPlanner::try_new(options).unwrap(), a, b, states)
    }

    #[test]
    fn a_latched_point_follows_its_obstacle_when_the_slice_is_reordered() {
        let (mut planner, a, b, [start, later]) = latch_case();
        let destination = Point3::new(8000.0, 0.0, 0.0);
        let first = planner.plan(&start, &destination, &[a, b]).unwrap();
        assert!(matches!(first.target, Target::Obstacle { id, .. } if id == a.id));
        let held = planner.plan(&later, &destination, &[b, a]).unwrap();
        assert!(matches!(held.target, Target::Obstacle { id, .. } if id == a.id));
        assert_eq!(held.waypoint, first.waypoint);
    }

    #[test]
    fn a_latched_point_survives_another_obstacle_disappearing() {
        let (mut planner, a, b, [start, later]) = latch_case();
        let destination = Point3::new(8000.0, 0.0, 0.0);
        let first = planner.plan(&start, &destination, &[b, a]).unwrap();
        assert!(matches!(first.target, Target::Obstacle { id, .. } if id == a.id));
        let held = planner.plan(&later, &destination, &[a]).unwrap();
        assert_eq!(held.waypoint, first.waypoint);
        // Its own obstacle gone, the latch is released.
        let released = planner.plan(&later, &destination, &[b]).unwrap();
        assert_eq!(released.target, Target::Destination);
    }

    #[test]
    fn uncertainty_options_pass_through_with_the_latch() {
        use crate::uncertainty::{UncertaintyMode, UncertaintyOptions};
        let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.0, 0.0));
        let destination = Point3::new(8000.0, 0.0, 0.0);
        // Mean miss 290 m, just clear of the 252.5 m inflated semi-axis.
        let exact = with_id(5, [1500.0, 290.0, 0.0], [300.0, 250.0, 250.0]);
        let tracked = Obstacle {
            covariance: nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(
                900.0, 900.0, 900.0, 0.25, 0.25, 0.25,
            )),
            ..exact
        };
        for switching in [Switching::EveryStep, Switching::Latched] {
            let plan = |mode, obstacle: &Obstacle| {
                let mut options = PlannerOptions {
                    switching,
                    ..PlannerOptions::default()
                };
                options.assessment.uncertainty = UncertaintyOptions {
                    mode,
                    ..UncertaintyOptions::default()
                };
                let mut planner = SequentialPlanner::try_new(options).unwrap();
                let first = planner.plan(&own, &destination, &[*obstacle]).unwrap();
                let later = OwnshipState::new(Point3::new(32.0, 0.0, 0.0), own.velocity_ned_mps);
                (
                    first,
                    planner.plan(&later, &destination, &[*obstacle]).unwrap(),
                )
            };
            let none = plan(UncertaintyMode::None, &exact);
            assert_eq!(none.0.target, Target::Destination);
            for mode in [UncertaintyMode::Inflate, UncertaintyMode::Probability] {
                assert_eq!(plan(mode, &exact), none, "{mode}");
                let (first, second) = plan(mode, &tracked);
                assert!(
                    matches!(
                        first.target,
                        Target::Obstacle {
                            id: ObstacleId(5),
                            ..
                        }
                    ),
                    "{mode}"
                );
                assert!(matches!(second.target, Target::Obstacle { .. }), "{mode}");
            }
        }
    }

    /// Rotates NED about the vertical by `angle_rad`.
    fn yaw(angle_rad: f64) -> nalgebra::Rotation3<f64> {
        nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), angle_rad)
    }

    #[test]
    fn a_new_destination_starts_a_new_leg() {
        let options = PlannerOptions {
            frame: GuidanceFrame::Leg,
            switching: Switching::Latched,
            ..PlannerOptions::default()
        };
        let mut planner = SequentialPlanner::try_new(options).unwrap();
        let own = OwnshipState::new(Point3::origin(), Vector3::new(0.0, 20.0, 0.0));
        planner
            .plan(&own, &Point3::new(0.0, 3000.0, 0.0), &[])
            .unwrap();
        let east = *planner.mission_frame().unwrap();
        assert!((east.mission_from_ned_vector(&Vector3::y()) - Vector3::x()).norm() < 1e-12);
        // Further along, the same destination keeps the leg.
        let later = OwnshipState::new(Point3::new(40.0, 500.0, 0.0), own.velocity_ned_mps);
        planner
            .plan(&later, &Point3::new(0.0, 3000.0, 0.0), &[])
            .unwrap();
        assert_eq!(planner.mission_frame(), Some(&east));
        // A new destination: a leg from where the ownship is now.
        let north_east = Point3::new(2540.0, 3000.0, 0.0);
        planner.plan(&later, &north_east, &[]).unwrap();
        let leg = planner.mission_frame().unwrap();
        let along = leg.ned_from_mission_vector(&Vector3::x());
        assert!((along - Vector3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-12);
        // Flying along +x from the origin is the world frame.
        planner.reset();
        let north = OwnshipState::new(Point3::origin(), Vector3::new(20.0, 0.0, 0.0));
        planner
            .plan(&north, &Point3::new(900.0, 0.0, 0.0), &[])
            .unwrap();
        assert_eq!(planner.mission_frame(), None);
        // A leg the ownship is on is refused.
        planner.reset();
        assert!(matches!(
            planner.plan(&north, &Point3::origin(), &[]),
            Err(PlanError::Frame(_))
        ));
    }

    /// The leg's step is its frame's step turned back, bit for bit: the
    /// rotations written out give what rotating the frame's plan with
    /// nalgebra gives, both when flying to the destination (whose waypoint
    /// is the NED destination itself) and when avoiding.
    #[test]
    fn a_leg_plan_is_its_frames_plan_turned_back_bit_for_bit() {
        let options = PlannerOptions {
            frame: GuidanceFrame::Leg,
            ..PlannerOptions::default()
        };
        let destination = Point3::new(2100.0, 5300.0, -140.0);
        let own = OwnshipState::new(
            Point3::new(30.0, 40.0, -100.0),
            Vector3::new(11.0, 27.0, 0.3),
        );
        let obstacle = Obstacle::exact(
            ObstacleId(4),
            Point3::new(600.0, 1400.0, -90.0),
            Vector3::new(-3.0, -10.0, 0.0),
            SafetyEllipsoid::try_new(Vector3::new(300.0, 300.0, 100.0)).unwrap(),
        );
        let bits = |w: &Waypoint, a: &Vector3<f64>| {
            let (p, v) = (&w.position_ned_m, &w.velocity_ned_mps);
            [p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z].map(f64::to_bits)
        };
        for obstacles in [vec![], vec![obstacle]] {
            let mut leg = SequentialPlanner::try_new(options).unwrap();
            let plan = leg.plan(&own, &destination, &obstacles).unwrap();
            let frame = *leg.mission_frame().unwrap();
            let r = frame.mission_from_ned();
            let in_frame: Vec<Obstacle> = obstacles
                .iter()
                .map(|o| Obstacle {
                    position_ned_m: r * o.position_ned_m,
                    velocity_ned_mps: r * o.velocity_ned_mps,
                    ..*o
                })
                .collect();
            let mut alone = SequentialPlanner::try_new(options).unwrap();
            let expected = alone
                .plan_in_frame(
                    &OwnshipState::new(r * own.position_ned_m, r * own.velocity_ned_mps),
                    &(r * destination),
                    &in_frame,
                )
                .unwrap();
            assert_eq!(plan.target, expected.target);
            assert_eq!(plan.time_to_go_s.to_bits(), expected.time_to_go_s.to_bits());
            // The destination's waypoint is the NED destination itself, not
            // its mission-frame copy turned back (which differs by rounding).
            let waypoint = if expected.target == Target::Destination {
                Waypoint::fixed(destination)
            } else {
                Waypoint {
                    position_ned_m: r.inverse_transform_point(&expected.waypoint.position_ned_m),
                    velocity_ned_mps: r
                        .inverse_transform_vector(&expected.waypoint.velocity_ned_mps),
                }
            };
            let turned_back = r.inverse_transform_point(&(r * destination));
            assert_ne!(
                turned_back, destination,
                "the test's destination is one rounding moves"
            );
            let acceleration = r.inverse_transform_vector(&expected.acceleration_ned_mps2);
            assert_eq!(
                bits(&plan.waypoint, &plan.acceleration_ned_mps2),
                bits(&waypoint, &acceleration),
                "{} obstacles",
                obstacles.len()
            );
            let avoiding = matches!(plan.target, Target::Obstacle { .. });
            assert_eq!(avoiding, !obstacles.is_empty());
        }
    }

    /// Obstacles left out among others: the one kept keeps its identifier,
    /// its latch and its rank, and the plans are those of the planner
    /// handed it alone, to the bit, whatever the order.
    #[test]
    fn obstacles_left_out_change_no_plan_among_others() {
        let options = PlannerOptions {
            frame: GuidanceFrame::Leg,
            switching: Switching::Latched,
            ..PlannerOptions::default()
        };
        let destination = Point3::new(0.0, 8000.0, 0.0);
        // Eastbound: a static obstacle 2 km ahead, one 20 km ahead and one
        // 2 km above, both out of reach throughout.
        let near = with_id(7, [30.0, 2000.0, 0.0], [300.0, 300.0, 100.0]);
        let far = with_id(3, [0.0, 20000.0, 0.0], [300.0, 300.0, 100.0]);
        let above = with_id(5, [0.0, 1500.0, -2000.0], [300.0, 300.0, 100.0]);
        let start = OwnshipState::new(Point3::origin(), Vector3::new(0.0, 25.0, 0.0));
        let mut reference = SequentialPlanner::try_new(options).unwrap();
        reference.plan(&start, &destination, &[]).unwrap();
        let frame = *reference.mission_frame().unwrap();
        let scale = options.assessment.metric_scale();
        let out =
            |own: &OwnshipState, o: &Obstacle| is_out_of_reach_in(&frame, own, o, &options, scale);
        let later = OwnshipState::new(Point3::new(0.0, 500.0, 0.0), start.velocity_ned_mps);
        // The near one too at first (2 km against 1.5 km of the 60 s and
        // the 303 m sphere), but not from 500 m on.
        assert!(out(&start, &near) && !out(&later, &near));
        assert!(out(&later, &far) && out(&later, &above));
        for obstacles in [[far, near, above], [near, above, far], [above, far, near]] {
            let mut with_others = SequentialPlanner::try_new(options).unwrap();
            let mut alone = SequentialPlanner::try_new(options).unwrap();
            let mut avoided = 0;
            for step in 0..60 {
                let own = OwnshipState::new(
                    Point3::new(0.0, 25.0 * f64::from(step), 0.0),
                    start.velocity_ned_mps,
                );
                let plan = with_others.plan(&own, &destination, &obstacles).unwrap();
                let expected = alone.plan(&own, &destination, &[near]).unwrap();
                assert_eq!(format!("{plan:?}"), format!("{expected:?}"), "step {step}");
                if let Target::Obstacle { id, .. } = plan.target {
                    assert_eq!(id, ObstacleId(7));
                    avoided += 1;
                }
            }
            // Critical within 60 s from 500 m on, then latched.
            assert!(avoided > 30, "{avoided}");
        }
    }

    /// A leg along north-east, climbing 1 in 20, and the F3442-sized
    /// ellipsoid (610 m across, 76 m high).
    fn climbing_leg() -> MissionFrame {
        MissionFrame::try_along_leg(
            &Point3::new(0.0, 0.0, -100.0),
            &Point3::new(3000.0, 3000.0, -100.0 - 212.1),
        )
        .unwrap()
    }

    fn reach_case(obstacle_ned_m: [f64; 3], obstacle_mps: [f64; 3]) -> bool {
        let own = OwnshipState::new(
            Point3::new(0.0, 0.0, -100.0),
            Vector3::new(15.0, 15.0, -1.0),
        );
        let obstacle = Obstacle::exact(
            ObstacleId(1),
            Point3::from(obstacle_ned_m),
            Vector3::from(obstacle_mps),
            SafetyEllipsoid::try_new(Vector3::new(609.6, 609.6, 76.2)).unwrap(),
        );
        let options = PlannerOptions::default();
        let scale = options.assessment.metric_scale();
        is_out_of_reach_in(&climbing_leg(), &own, &obstacle, &options, scale)
    }

    #[test]
    fn an_obstacle_is_out_of_reach_beyond_the_horizon_or_the_volume_height() {
        // Head-on along the leg at 50 m/s: closing at about 71 m/s, so
        // 60 s of it (4.3 km) and the 616 m sphere, 4.9 km, lie within
        // 6 km but not 4 km.
        let head_on = |range_m: f64| {
            let d = range_m / 2f64.sqrt();
            reach_case([d, d, -100.0], [-35.36, -35.36, 0.0])
        };
        assert!(head_on(6000.0));
        assert!(!head_on(4000.0));
        // 400 m above and 1 km ahead: near, but 350 m above on the
        // climbing leg's axes, which the ownship, climbing with the leg
        // (0.06 m/s along the leg's z), does not close to the volume's
        // 77 m in 60 s.
        assert!(reach_case([707.0, 707.0, -500.0], [0.0, 0.0, 0.0]));
        // The same 100 m above (50 m on the leg's axes) is not.
        assert!(!reach_case([707.0, 707.0, -200.0], [0.0, 0.0, 0.0]));
        // On the volume's top (its inflated half-height above, on a level
        // leg) is critical, and so not out of reach.
        let level =
            MissionFrame::try_along_leg(&Point3::origin(), &Point3::new(0.0, 5000.0, 0.0)).unwrap();
        let own = OwnshipState::new(Point3::origin(), Vector3::new(0.0, 20.0, 0.0));
        let options = PlannerOptions::default();
        let scale = options.assessment.metric_scale();
        let above = |height_m: f64| {
            let obstacle = Obstacle::exact(
                ObstacleId(1),
                Point3::new(0.0, 0.0, -height_m),
                Vector3::new(0.0, 20.0, 0.0),
                SafetyEllipsoid::try_new(Vector3::new(609.6, 609.6, 76.2)).unwrap(),
            );
            is_out_of_reach_in(&level, &own, &obstacle, &options, scale)
        };
        assert!(!above(76.2 * 1.01));
        // Within the margin (10⁻⁸ of the height, against about 10⁻⁶): kept.
        assert!(!above(76.2 * 1.01 * (1.0 + 1e-8)));
        assert!(above(76.2 * 1.0101));
        // Just inside the top the assessment finds it critical (an escape).
        let on_top = Obstacle::exact(
            ObstacleId(1),
            Point3::new(0.0, 0.0, -76.2 * 1.01 * (1.0 - 1e-7)),
            Vector3::new(0.0, 20.0, 0.0),
            SafetyEllipsoid::try_new(Vector3::new(609.6, 609.6, 76.2)).unwrap(),
        );
        let threat = crate::assessment::assess_with_scale(
            &level.ownship_in_mission(&own),
            &level.obstacle_in_mission(&on_top, false),
            250.0,
            &options.assessment,
            scale,
        );
        assert!(matches!(threat, Ok(Some(_))), "{threat:?}");
        // A state that is not finite is left to the assessment to report.
        assert!(!reach_case([f64::INFINITY, 0.0, -500.0], [0.0, 0.0, 0.0]));
        assert!(!reach_case([9000.0, 0.0, -100.0], [f64::NAN, 0.0, 0.0]));
    }

    proptest::proptest! {
        /// The leg frame's plan of a geometry rotated about the vertical is
        /// the rotated plan of the geometry flown north.
        #[test]
        fn the_leg_frame_plan_turns_with_the_geometry(
            angle_deg in -180.0f64..180.0,
            obstacle_x in 500.0f64..3000.0,
            obstacle_yz in proptest::array::uniform2(-300.0f64..300.0),
            obstacle_velocity in proptest::array::uniform3(-30.0f64..30.0),
            lateral in proptest::array::uniform2(-3.0f64..3.0),
            turn_deg in -30.0f64..30.0,
            law in proptest::sample::select(vec![
                GuidanceLaw::ProportionalNavigation,
                GuidanceLaw::OptimalRendezvous,
            ]),
            mode in proptest::sample::select(UncertaintyMode::ALL.to_vec()),
            steering in proptest::sample::select(Steering::ALL.to_vec()),
            threat_time in proptest::sample::select(ThreatTime::ALL.to_vec()),
            switching in proptest::sample::select(Switching::ALL.to_vec()),
            moving_obstacles in proptest::sample::select(
                crate::assessment::MovingObstacleModel::ALL.to_vec()
            ),
            arrival in proptest::sample::select(Arrival::ALL.to_vec()),
            destination_rise_m in -400.0f64..400.0,
        ) {
            let options = PlannerOptions {
                frame: GuidanceFrame::Leg,
                law,
                assessment: AssessmentOptions {
                    uncertainty: crate::uncertainty::UncertaintyOptions {
                        mode,
                        ..Default::default()
                    },
                    threat_time,
                    moving_obstacles,
                    ..AssessmentOptions::default()
                },
                steering,
                switching,
                arrival,
                vertical_rate_limits: Some(crate::vehicle::VerticalRateLimits {
                    max_climb_rate_mps: 3.0,
                    max_descent_rate_mps: 1.5,
                }),
                ..PlannerOptions::default()
            };
            let own = OwnshipState::new(
                Point3::new(0.0, 0.0, -100.0),
                Vector3::new(30.0, lateral[0], lateral[1]),
            );
            let destination = Point3::new(6000.0, 0.0, -100.0 - destination_rise_m);
            let mut covariance = nalgebra::Matrix6::<f64>::identity() * 25.0;
            covariance[(0, 0)] = 400.0;
            covariance[(0, 1)] = 30.0;
            covariance[(1, 0)] = 30.0;
            let obstacle = Obstacle {
                covariance,
                ..Obstacle::exact(
                    ObstacleId(2),
                    Point3::new(obstacle_x, obstacle_yz[0], -100.0 + obstacle_yz[1]),
                    Vector3::from(obstacle_velocity),
                    SafetyEllipsoid::try_new(Vector3::new(300.0, 300.0, 100.0)).unwrap(),
                )
            };
            // Two steps, the second a second later and turned by `turn_deg`:
            // the planner's state (latch, held obstacle, cruise speed) enters.
            let later = OwnshipState::new(
                own.position_ned_m + own.velocity_ned_mps,
                yaw(turn_deg.to_radians()) * own.velocity_ned_mps,
            );
            let fly = |own: &OwnshipState, later: &OwnshipState, destination, obstacle| {
                let mut planner = SequentialPlanner::try_new(options).unwrap();
                let first = planner.plan(own, destination, &[obstacle]);
                let second = planner.plan(later, destination, &[obstacle]);
                first.and(second)
            };
            let north = fly(&own, &later, &destination, obstacle);
            let r = yaw(angle_deg.to_radians());
            let turned_own = OwnshipState::new(r * own.position_ned_m, r * own.velocity_ned_mps);
            let turned_later =
                OwnshipState::new(r * later.position_ned_m, r * later.velocity_ned_mps);
            let turned_obstacle = Obstacle {
                position_ned_m: r * obstacle.position_ned_m,
                velocity_ned_mps: r * obstacle.velocity_ned_mps,
                covariance: {
                    let mut c = nalgebra::Matrix6::zeros();
                    let m = r.matrix();
                    for (i, j) in [(0, 0), (0, 3), (3, 0), (3, 3)] {
                        let block = covariance.fixed_view::<3, 3>(i, j);
                        c.fixed_view_mut::<3, 3>(i, j).copy_from(&(m * block * m.transpose()));
                    }
                    c
                },
                ..obstacle
            };
            let turned = fly(&turned_own, &turned_later, &(r * destination), turned_obstacle);
            match (north, turned) {
                (Ok(north), Ok(turned)) => {
                    proptest::prop_assert_eq!(north.target, turned.target);
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
                    proptest::prop_assert!(close(north.time_to_go_s, turned.time_to_go_s));
                    let a = r * north.acceleration_ned_mps2;
                    proptest::prop_assert!(
                        (a - turned.acceleration_ned_mps2).norm()
                            <= 1e-9 * (1.0 + a.norm()),
                        "{} vs {}", a, turned.acceleration_ned_mps2
                    );
                    let w = r * north.waypoint.position_ned_m;
                    proptest::prop_assert!(
                        (w - turned.waypoint.position_ned_m).norm() <= 1e-9 * (1.0 + w.coords.norm())
                    );
                }
                (north, turned) => proptest::prop_assert_eq!(north.is_err(), turned.is_err()),
            }
        }

        /// Until the planner is threatened its plans are, bit for bit, the
        /// plans of no obstacles; in the step it first is,
        /// `forget_obstacles` gives back the planner of no obstacles, whose
        /// plans go on the same (`wellclear_sim::paired` splits the
        /// unmitigated run off there).
        #[test]
        fn until_threatened_the_plans_are_those_of_no_obstacles(
            obstacle_x in 300.0f64..4000.0,
            obstacle_yz in proptest::array::uniform2(-800.0f64..800.0),
            obstacle_velocity in proptest::array::uniform3(-40.0f64..40.0),
            own_velocity in proptest::array::uniform3(-5.0f64..30.0),
            turn_deg in -60.0f64..60.0,
            mode in proptest::sample::select(UncertaintyMode::ALL.to_vec()),
            steering in proptest::sample::select(Steering::ALL.to_vec()),
            avoidance_speed in proptest::sample::select(AvoidanceSpeed::ALL.to_vec()),
            switching in proptest::sample::select(Switching::ALL.to_vec()),
            arrival in proptest::sample::select(Arrival::ALL.to_vec()),
            frame in proptest::sample::select(GuidanceFrame::ALL.to_vec()),
        ) {
            let options = PlannerOptions {
                frame,
                assessment: AssessmentOptions {
                    uncertainty: crate::uncertainty::UncertaintyOptions {
                        mode,
                        ..Default::default()
                    },
                    ..AssessmentOptions::default()
                },
                steering,
                avoidance_speed,
                switching,
                arrival,
                vertical_rate_limits: Some(crate::vehicle::VerticalRateLimits {
                    max_climb_rate_mps: 3.0,
                    max_descent_rate_mps: 1.5,
                }),
                speed_limits: Some(SpeedLimits { min_speed_mps: 10.0, max_speed_mps: 30.0 }),
                ..PlannerOptions::default()
            };
            let destination = Point3::new(6000.0, 2000.0, -300.0);
            let obstacle = Obstacle {
                covariance: nalgebra::Matrix6::<f64>::identity() * 100.0,
                ..Obstacle::exact(
                    ObstacleId(3),
                    Point3::new(obstacle_x, obstacle_yz[0], obstacle_yz[1]),
                    Vector3::from(obstacle_velocity),
                    SafetyEllipsoid::try_new(Vector3::new(600.0, 600.0, 250.0)).unwrap(),
                )
            };
            // Twelve steps of a second, turning by `turn_deg` each.
            let mut own = OwnshipState::new(Point3::origin(), Vector3::from(own_velocity));
            let mut with = SequentialPlanner::try_new(options).unwrap();
            let mut without = with.clone();
            let bits = |plan: Result<Plan, PlanError>| format!("{plan:?}");
            let mut split = false;
            for _ in 0..12 {
                let alone = bits(without.plan(&own, &destination, &[]));
                if split {
                    proptest::prop_assert_eq!(bits(with.plan(&own, &destination, &[])), alone);
                } else {
                    let planned = bits(with.plan(&own, &destination, &[obstacle]));
                    if with.threatened() {
                        // Back to the state before this step, and this
                        // step again without the obstacle.
                        with.forget_obstacles();
                        proptest::prop_assert!(!with.threatened());
                        proptest::prop_assert_eq!(bits(with.plan(&own, &destination, &[])), alone);
                        split = true;
                    } else {
                        proptest::prop_assert_eq!(planned, alone);
                    }
                }
                own = OwnshipState::new(
                    own.position_ned_m + own.velocity_ned_mps,
                    yaw(turn_deg.to_radians()) * own.velocity_ned_mps,
                );
            }
        }
    }
    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(4000))]

        /// What [`is_out_of_reach_in`] leaves out, no test of the
        /// assessment finds critical, in the leg's frame as the planner
        /// assesses it: whatever the leg, the states, the volume and the
        /// options.
        #[test]
        fn an_obstacle_out_of_reach_is_never_critical(
            leg_deg in proptest::array::uniform2(-180.0f64..180.0),
            climb in -0.3f64..0.3,
            own_p in proptest::array::uniform3(-2e3f64..2e3),
            own_v in proptest::array::uniform3(-40.0f64..40.0),
            offset in proptest::array::uniform3(-8e3f64..8e3),
            vertical_m in -600.0f64..600.0,
            obstacle_v in proptest::array::uniform3(-60.0f64..60.0),
            climb_mps in -8.0f64..8.0,
            safe in proptest::array::uniform2(30.0f64..800.0),
            safe_z in 15.0f64..200.0,
            t_safe_s in 5.0f64..150.0,
            inflation in 0.0f64..0.3,
            to_destination_s in 1.0f64..1e4,
            shape in proptest::sample::select(crate::assessment::AvoidanceShape::ALL.to_vec()),
            moving_obstacles in proptest::sample::select(
                crate::assessment::MovingObstacleModel::ALL.to_vec()
            ),
            threat_time in proptest::sample::select(ThreatTime::ALL.to_vec()),
            maneuver in proptest::bool::ANY,
        ) {
            let (heading, other) = (leg_deg[0].to_radians(), leg_deg[1].to_radians());
            let start = Point3::from(own_p);
            let frame = MissionFrame::try_along_leg(
                &start,
                &(start + Vector3::new(heading.cos(), heading.sin(), -climb) * 5000.0),
            )
            .unwrap();
            let own = OwnshipState::new(start, Vector3::new(own_v[0], own_v[1], own_v[2] / 8.0));
            let position = start
                + Vector3::new(offset[0], offset[1], vertical_m)
                + Vector3::new(other.cos(), other.sin(), 0.0) * offset[2].abs();
            let obstacle = Obstacle::exact(
                ObstacleId(4),
                position,
                Vector3::new(obstacle_v[0], obstacle_v[1], climb_mps),
                SafetyEllipsoid::try_new(Vector3::new(safe[0], safe[1], safe_z)).unwrap(),
            );
            let options = PlannerOptions {
                assessment: AssessmentOptions {
                    t_safe_s,
                    inflation,
                    shape,
                    moving_obstacles,
                    threat_time,
                    safe_time: if maneuver { crate::assessment::SafeTime::Maneuver } else { crate::assessment::SafeTime::Constant },
                    lateral_limits: Some(crate::assessment::LateralLimits {
                        max_acceleration_mps2: 4.0,
                        response_time_s: 0.5,
                    }),
                    ..AssessmentOptions::default()
                },
                ..PlannerOptions::default()
            };
            let scale = options.assessment.metric_scale();
            if is_out_of_reach_in(&frame, &own, &obstacle, &options, scale) {
                let threat = crate::assessment::assess_with_scale(
                    &frame.ownship_in_mission(&own),
                    &frame.obstacle_in_mission(&obstacle, false),
                    to_destination_s,
                    &options.assessment,
                    scale,
                );
                proptest::prop_assert_eq!(threat, Ok(None));
            }
        }
    }
}
