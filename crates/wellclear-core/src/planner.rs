//! Sequential guidance, SPN and SOR (paper §3.1).
//!
//! Each guidance step:
//! 1. assesses every obstacle ([`assess_obstacle`](crate::assessment::assess_obstacle));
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
};
use crate::guidance::{
    GuidanceError, GuidanceLaw, GuidanceOptions, command_with_time_to_go, compute_command,
    time_to_go_s,
};
use crate::named::{Named, name_traits};
use crate::uncertainty::{UncertaintyMode, assess_uncertain};
use crate::{OwnshipState, Waypoint};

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
}

impl Named for Switching {
    const KIND: &'static str = "switching";
    const ALL: &'static [Self] = &[Self::EveryStep, Self::Latched];

    fn name(self) -> &'static str {
        match self {
            Self::EveryStep => "every-step",
            Self::Latched => "latched",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(Switching);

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
}

impl PlannerOptions {
    /// Checks the guidance and assessment options.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.guidance.validate()?;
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
    /// Commanded acceleration, NED, m/s²; always finite, x component 0.
    pub acceleration_ned_mps2: Vector3<f64>,
    /// What is being steered to.
    pub target: Target,
    /// The waypoint steered to.
    pub waypoint: Waypoint,
    /// Time to go to the waypoint (Eq. 23, before the floor), s; ≤ 0 once the
    /// destination is passed (the command is then zero).
    pub time_to_go_s: f64,
}

/// Errors of a planning step.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The ownship state or destination holds a NaN or an infinity.
    #[error("non-finite ownship state or destination")]
    NonFinite,
    /// The forward speed must be positive: the method flies forward (§2.3).
    #[error("forward speed {0} m/s must be > 0")]
    ForwardSpeedNotPositive(f64),
    /// An obstacle could not be assessed.
    #[error("obstacle {id}: {source}")]
    Assessment {
        /// The obstacle's identifier.
        id: ObstacleId,
        /// Why.
        source: AssessmentError,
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
}

/// The aiming point held under [`Switching::Latched`]: fixed relative to
/// the obstacle it was built for, which is found again by its identifier.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Latch {
    id: ObstacleId,
    kind: ThreatKind,
    offset_from_obstacle_m: Vector3<f64>,
}

/// The sequential (SPN/SOR) planner. Holds only the latch of
/// [`Switching::Latched`]; with [`Switching::EveryStep`] it is stateless.
#[derive(Clone, Debug, PartialEq)]
pub struct SequentialPlanner {
    options: PlannerOptions,
    metric_scale: f64,
    latch: Option<Latch>,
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
        })
    }

    /// The options.
    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }

    /// Forgets any latched aiming point.
    pub fn reset(&mut self) {
        self.latch = None;
    }

    /// One guidance step for `ownship` flying to `destination_ned_m` among
    /// `obstacles` (current estimates, in any order; identifiers unique).
    /// Does not allocate.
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
    /// ```
    pub fn plan(
        &mut self,
        ownship: &OwnshipState,
        destination_ned_m: &Point3<f64>,
        obstacles: &[Obstacle],
    ) -> Result<Plan, PlanError> {
        if !(ownship.is_finite() && crate::all_finite(&destination_ned_m.coords)) {
            return Err(PlanError::NonFinite);
        }
        let forward_speed = ownship.velocity_ned_mps.x;
        if !(forward_speed > 0.0) {
            return Err(PlanError::ForwardSpeedNotPositive(forward_speed));
        }
        let destination = Waypoint::fixed(*destination_ned_m);
        let to_destination_m = destination_ned_m - ownship.position_ned_m;
        let to_destination_s =
            time_to_go_s(to_destination_m.x, forward_speed).unwrap_or(f64::NEG_INFINITY);
        if to_destination_s <= 0.0 {
            self.latch = None;
            return Ok(Plan {
                acceleration_ned_mps2: Vector3::zeros(),
                target: Target::Destination,
                waypoint: destination,
                time_to_go_s: to_destination_s,
            });
        }

        // The uncertainty mode is branched on once per step, not per obstacle:
        // the `none` loop is the paper's, unchanged.
        let best = if self.options.assessment.uncertainty.mode == UncertaintyMode::None {
            self.most_urgent(ownship, obstacles, to_destination_s, assess_nominal)?
        } else {
            self.most_urgent(ownship, obstacles, to_destination_s, assess_uncertain)?
        };

        let mut chosen = best.map(|(obstacle, threat)| (obstacle.id, threat.kind, threat.waypoint));
        if self.options.switching == Switching::Latched {
            chosen = self.apply_latch(ownship, obstacles, best);
        }
        let (law, guidance) = (&self.options.law, &self.options.guidance);

        if let Some((id, kind, waypoint)) = chosen {
            match compute_command(law, ownship, &waypoint, guidance) {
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
                Err(GuidanceError::NotAhead { .. }) => self.latch = None,
                Err(e) => return Err(e.into()),
            }
        }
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

    /// The critical obstacle of least time to go (ties: the first), each
    /// obstacle assessed by `assess` (a function item, so it is inlined).
    #[inline(always)]
    fn most_urgent<'a>(
        &self,
        ownship: &OwnshipState,
        obstacles: &'a [Obstacle],
        to_destination_s: f64,
        assess: impl Fn(
            &OwnshipState,
            &Obstacle,
            f64,
            &AssessmentOptions,
            f64,
        ) -> Result<Option<Threat>, AssessmentError>,
    ) -> Result<Option<(&'a Obstacle, Threat)>, PlanError> {
        let mut best: Option<(&Obstacle, Threat)> = None;
        for obstacle in obstacles {
            let threat = assess(
                ownship,
                obstacle,
                to_destination_s,
                &self.options.assessment,
                self.metric_scale,
            )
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
                self.latch = None;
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

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn bad_states_are_errors() {
        let mut planner = SequentialPlanner::try_new(PlannerOptions::default()).unwrap();
        let destination = Point3::new(100.0, 0.0, 0.0);
        let backwards = OwnshipState::new(Point3::origin(), Vector3::new(-1.0, 0.0, 0.0));
        assert_eq!(
            planner.plan(&backwards, &destination, &[]),
            Err(PlanError::ForwardSpeedNotPositive(-1.0))
        );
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
}
