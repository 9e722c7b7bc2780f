//! How the ownship steers to an obstacle's aiming point.
//!
//! The paper steers with Eq. 24: the law's lateral command, with the time to
//! go of Eq. 23 from the forward distance, at constant forward speed
//! ([`Steering::Waypoint`]). That cannot fly to an aiming point behind the
//! ownship (traffic overtaking from behind), and for a crossing intruder
//! whose aiming point lies abeam it gives a time to go of a few seconds and
//! commands far beyond any vehicle's limits.
//!
//! [`Steering::Velocity`] reads the aiming point as a direction instead: the
//! tangent point of Eq. 28 lies on the edge of the collision cone, so the
//! relative path that points at it grazes the (inflated) volume. It turns
//! the ownship's velocity, at constant speed, to the velocity whose motion
//! relative to the obstacle points at the aiming point, recomputed every
//! step. Turning a velocity is what every vehicle can do within its limits
//! (a bank, a climb), whatever the geometry: ahead, abeam or behind.
//!
//! With nothing critical it turns the velocity straight at the destination
//! (so the guidance law, SPN or SOR, no longer enters), but only once that
//! velocity would not make an obstacle critical again; until then it holds
//! the velocity it has ([`crate::planner::SequentialPlanner::plan`]). It
//! holds the speed the ownship had at the first step throughout
//! ([`hold_speed`]).

use nalgebra::Vector3;

use crate::guidance::GuidanceError;
use crate::named::{Named, name_traits};
use crate::vehicle::SpeedLimits;
use crate::{OwnshipState, Waypoint, all_finite};

/// How the planner steers: to an obstacle's aiming point, and back to the
/// destination.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Steering {
    /// The paper's: Eq. 24 towards the aiming point and the destination,
    /// time to go by Eq. 23, no acceleration along the planner's x. Aiming
    /// points behind the ownship are not flown to.
    #[default]
    Waypoint,
    /// Turn the velocity, keeping the speed, towards the velocity whose
    /// relative motion points at the aiming point ([`steer_by_velocity`]),
    /// and straight at the destination once that is clear.
    Velocity,
}

impl Named for Steering {
    const KIND: &'static str = "steering";
    const ALL: &'static [Self] = &[Self::Waypoint, Self::Velocity];

    fn name(self) -> &'static str {
        match self {
            Self::Waypoint => "waypoint",
            Self::Velocity => "velocity",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(Steering);

/// The speed [`Steering::Velocity`] avoids at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AvoidanceSpeed {
    /// The cruise speed (the ownship's at the first step): the velocity is
    /// only turned ([`velocity_towards`]).
    #[default]
    Cruise,
    /// Any speed within the vehicle's limits: of the velocities whose
    /// relative motion points at the aiming point, the one nearest the
    /// current velocity ([`velocity_towards_within`]): a turn, a speed
    /// change or both, whichever changes the velocity least (the quickest
    /// for an acceleration limit alike in every direction, as a
    /// multirotor's). Back on course, the cruise speed again.
    WithinLimits,
}

impl Named for AvoidanceSpeed {
    const KIND: &'static str = "avoidance speed";
    const ALL: &'static [Self] = &[Self::Cruise, Self::WithinLimits];

    fn name(self) -> &'static str {
        match self {
            Self::Cruise => "cruise",
            Self::WithinLimits => "within-limits",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(AvoidanceSpeed);

/// One command of [`steer_by_velocity`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityCommand {
    /// Commanded acceleration, NED, m/s²: finite.
    pub acceleration_ned_mps2: Vector3<f64>,
    /// The velocity steered to, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
    /// Time to the aiming point along the relative velocity steered to, s
    /// (0 at the aiming point; when that velocity does not close on it, at
    /// the speed steered at, or under [`AvoidanceSpeed::WithinLimits`] at
    /// the faster of the wanted and the ownship's speeds, at least 1 m/s):
    /// finite.
    pub time_to_go_s: f64,
}

/// The velocity of magnitude `speed_mps` whose motion relative to a point
/// moving at `waypoint_velocity_ned_mps` runs along the unit `direction`:
/// `v = v_w + s û`, `|v| = speed`, `s > 0`. Of the two such velocities the
/// one nearer `current_ned_mps` (the smaller turn); when none exists (the
/// point is faster than the ownship and the direction out of reach), the
/// velocity across the point's motion, on the direction's side: the
/// quickest way out of its path. Returns it and the relative speed along
/// `direction` it gives (≤ 0 when it does not close on the point).
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::steering::velocity_towards;
/// // A point flying north at 30 m/s; to pass it at 90° to the right the
/// // ownship (50 m/s) flies 36.87° right of north: 30 north + 40 east.
/// let (v, closing) = velocity_towards(
///     &Vector3::new(0.0, 1.0, 0.0), &Vector3::new(30.0, 0.0, 0.0), 50.0,
///     &Vector3::new(50.0, 0.0, 0.0));
/// assert!((v - Vector3::new(30.0, 40.0, 0.0)).norm() < 1e-12);
/// assert!((closing - 40.0).abs() < 1e-12);
/// ```
pub fn velocity_towards(
    direction: &Vector3<f64>,
    waypoint_velocity_ned_mps: &Vector3<f64>,
    speed_mps: f64,
    current_ned_mps: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let w = waypoint_velocity_ned_mps;
    let along = w.dot(direction);
    let discriminant = along * along - w.norm_squared() + speed_mps * speed_mps;
    if discriminant >= 0.0 {
        let root = discriminant.sqrt();
        let best = [-along + root, -along - root]
            .into_iter()
            .filter(|s| *s > 0.0)
            .map(|s| (w + direction * s, s))
            .max_by(|a, b| {
                a.0.dot(current_ned_mps)
                    .total_cmp(&b.0.dot(current_ned_mps))
            });
        if let Some(best) = best {
            return best;
        }
    }
    // Out of reach: across the point's motion, towards the direction's side.
    let w_norm = w.norm();
    let across = if w_norm > 0.0 {
        let w_hat = w / w_norm;
        direction - w_hat * direction.dot(&w_hat)
    } else {
        *direction
    };
    let across_norm = across.norm();
    let velocity = if across_norm > 1e-9 {
        across * (speed_mps / across_norm)
    } else {
        *direction * speed_mps
    };
    (velocity, (velocity - w).dot(direction))
}

/// [`AvoidanceSpeed::WithinLimits`]: of the velocities `v = v_w + s û`
/// (`s ≥ 0`) whose motion relative to a point moving at
/// `waypoint_velocity_ned_mps` runs along the unit `direction`, the one
/// within `limits` nearest `current_ned_mps`. `|v − current|²` is
/// `(s − s*)²` plus a constant, with `s* = (current − v_w)·û`, so it is
/// the `s` of the allowed set (an interval of `|v| ≤ max`, less the
/// interval of `|v| < min`) nearest `s*`. When no velocity within the
/// limits points the relative motion along `direction` (a point too fast),
/// [`velocity_towards`] at the largest speed: the quickest way out of its
/// path. Returns the velocity and the relative speed along `direction`.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::steering::velocity_towards_within;
/// use wellclear_core::vehicle::SpeedLimits;
/// // A point crossing from the right at 8 m/s (flying west); the ownship
/// // flies north at 10 m/s, to move relative to it 45° right of north.
/// let direction = Vector3::new(1.0, 1.0, 0.0).normalize();
/// let w = Vector3::new(0.0, -8.0, 0.0);
/// let current = Vector3::new(10.0, 0.0, 0.0);
/// // A multirotor (0–12 m/s) slows to 9.06 m/s and turns 6.3° right: the
/// // least change. At its cruise speed it would turn 10.5°.
/// let multirotor = SpeedLimits { min_speed_mps: 0.0, max_speed_mps: 12.0 };
/// let (v, closing) = velocity_towards_within(&direction, &w, &multirotor, &current);
/// assert!((v - Vector3::new(9.0, 1.0, 0.0)).norm() < 1e-12);
/// assert!(((v - w) - direction * closing).norm() < 1e-12);
/// // With a 10 m/s minimum speed it keeps 10 m/s: the constant-speed turn.
/// let fixed_wing = SpeedLimits { min_speed_mps: 10.0, max_speed_mps: 30.0 };
/// let (v, _) = velocity_towards_within(&direction, &w, &fixed_wing, &current);
/// assert!((v.norm() - 10.0).abs() < 1e-12);
/// assert!((v.y.atan2(v.x).to_degrees() - 10.5).abs() < 0.1);
/// ```
pub fn velocity_towards_within(
    direction: &Vector3<f64>,
    waypoint_velocity_ned_mps: &Vector3<f64>,
    limits: &SpeedLimits,
    current_ned_mps: &Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let w = waypoint_velocity_ned_mps;
    let along = w.dot(direction);
    let rest = along * along - w.norm_squared();
    // |w + s û|² = s² + 2 a s + |w|² ≤ max²: s within −a ± √(a² − |w|² + max²).
    let upper = rest + limits.max_speed_mps * limits.max_speed_mps;
    if upper >= 0.0 {
        let root = upper.sqrt();
        let (lo, hi) = ((-along - root).max(0.0), -along + root);
        if hi >= lo {
            let wanted_s = (current_ned_mps - w).dot(direction);
            // |w + s û| < min inside −a ± √(a² − |w|² + min²): excluded.
            let lower = rest + limits.min_speed_mps * limits.min_speed_mps;
            let (gap_lo, gap_hi) = if limits.min_speed_mps > 0.0 && lower > 0.0 {
                let root = lower.sqrt();
                (-along - root, -along + root)
            } else {
                (f64::INFINITY, f64::NEG_INFINITY)
            };
            let candidates = [(lo, hi.min(gap_lo)), (lo.max(gap_hi), hi)];
            let best = candidates
                .into_iter()
                .filter(|(a, b)| a <= b)
                .map(|(a, b)| wanted_s.clamp(a, b))
                .min_by(|a, b| (a - wanted_s).abs().total_cmp(&(b - wanted_s).abs()));
            if let Some(s) = best {
                return (w + direction * s, s);
            }
        }
    }
    velocity_towards(direction, w, limits.max_speed_mps, current_ned_mps)
}

/// [`Steering::Velocity`]: turns `ownship`'s velocity towards the velocity
/// of speed `speed_mps` whose motion relative to `waypoint` points at it
/// ([`velocity_towards`]), at the rate that would close the angle in
/// `time_constant_s`: `a = |v| θ / τ` across the velocity, in the plane of
/// the two velocities, plus [`hold_speed`] along it. The vehicle shapes it
/// to its limits.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::{OwnshipState, Waypoint, steering::steer_by_velocity};
/// // An intruder's aiming point 1 km behind and 300 m to the right, the
/// // intruder overtaking at 60 m/s; the ownship flies north at 22 m/s.
/// let own = OwnshipState::new(Point3::origin(), Vector3::new(22.0, 0.0, 0.0));
/// let aim = Waypoint {
///     position_ned_m: Point3::new(-1000.0, 300.0, 0.0),
///     velocity_ned_mps: Vector3::new(60.0, 0.0, 0.0),
/// };
/// let c = steer_by_velocity(&own, &aim, 2.0, 22.0).unwrap();
/// // It turns right (east), at constant speed: no acceleration along north.
/// assert!(c.acceleration_ned_mps2.y > 5.0);
/// assert!(c.acceleration_ned_mps2.x.abs() < 1e-12);
/// assert!((c.velocity_ned_mps.norm() - 22.0).abs() < 1e-9);
/// assert!(c.velocity_ned_mps.y > 0.0 && c.time_to_go_s > 0.0);
/// ```
pub fn steer_by_velocity(
    ownship: &OwnshipState,
    waypoint: &Waypoint,
    time_constant_s: f64,
    speed_mps: f64,
) -> Result<VelocityCommand, GuidanceError> {
    steer_with(ownship, waypoint, time_constant_s, |direction, w, v| {
        let (velocity_ned_mps, closing_mps) = velocity_towards(direction, w, speed_mps, v);
        Wanted {
            velocity_ned_mps,
            closing_mps,
            speed_mps,
            timing_mps: speed_mps,
        }
    })
}

/// [`steer_by_velocity`] at any speed within `limits`
/// ([`AvoidanceSpeed::WithinLimits`], [`velocity_towards_within`]): the
/// acceleration turns the velocity and brings its speed to the wanted
/// velocity's, both in `time_constant_s`.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::{OwnshipState, Waypoint, steering::steer_by_velocity_within};
/// use wellclear_core::vehicle::SpeedLimits;
/// // An intruder crossing from the right at 8 m/s, its aiming point 45°
/// // right of north; the multirotor flies north at 10 m/s.
/// let own = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
/// let aim = Waypoint {
///     position_ned_m: Point3::new(500.0, 500.0, 0.0),
///     velocity_ned_mps: Vector3::new(0.0, -8.0, 0.0),
/// };
/// let limits = SpeedLimits { min_speed_mps: 0.0, max_speed_mps: 12.0 };
/// let c = steer_by_velocity_within(&own, &aim, 2.0, &limits).unwrap();
/// assert!((c.velocity_ned_mps - Vector3::new(9.0, 1.0, 0.0)).norm() < 1e-9);
/// // It brakes (towards 9.06 m/s) as it turns right.
/// assert!(c.acceleration_ned_mps2.x < 0.0 && c.acceleration_ned_mps2.y > 0.0);
/// ```
pub fn steer_by_velocity_within(
    ownship: &OwnshipState,
    waypoint: &Waypoint,
    time_constant_s: f64,
    limits: &SpeedLimits,
) -> Result<VelocityCommand, GuidanceError> {
    steer_with(ownship, waypoint, time_constant_s, |direction, w, v| {
        let (velocity_ned_mps, closing_mps) = velocity_towards_within(direction, w, limits, v);
        let speed_mps = velocity_ned_mps.norm();
        Wanted {
            velocity_ned_mps,
            closing_mps,
            speed_mps,
            // A velocity that does not close (it may be the point's own, or
            // a hover) is timed at the faster of it and the ownship's, and
            // at least 1 m/s: a time to go, not 10¹¹ s.
            timing_mps: speed_mps.max(v.norm()).max(1.0),
        }
    })
}

/// The velocity [`steer_with`] steers to, as its caller chose it.
struct Wanted {
    velocity_ned_mps: Vector3<f64>,
    /// Its speed relative to the waypoint along the direction to it, m/s.
    closing_mps: f64,
    /// The speed to bring the ownship to, m/s.
    speed_mps: f64,
    /// The speed a velocity that does not close is timed at, m/s.
    timing_mps: f64,
}

/// The command of [`steer_by_velocity`] for the velocity `choose` gives
/// from the direction to the waypoint, the waypoint's velocity and the
/// ownship's. Inlined, with the turn: each of its two callers is one
/// function on the velocity-steering step, as before the speed choice was
/// passed in (out of line they cost 1.5 % of a fixed-wing encounter).
#[inline(always)]
fn steer_with(
    ownship: &OwnshipState,
    waypoint: &Waypoint,
    time_constant_s: f64,
    choose: impl Fn(&Vector3<f64>, &Vector3<f64>, &Vector3<f64>) -> Wanted,
) -> Result<VelocityCommand, GuidanceError> {
    let to_waypoint_m = waypoint.position_ned_m - ownship.position_ned_m;
    let v = ownship.velocity_ned_mps;
    if !(all_finite(&to_waypoint_m) && all_finite(&v) && all_finite(&waypoint.velocity_ned_mps)) {
        return Err(GuidanceError::NonFinite);
    }
    let distance_m = to_waypoint_m.norm();
    if !(distance_m > 0.0 && distance_m.is_finite()) {
        return Ok(VelocityCommand {
            acceleration_ned_mps2: Vector3::zeros(),
            velocity_ned_mps: v,
            time_to_go_s: 0.0,
        });
    }
    let direction = to_waypoint_m / distance_m;
    let wanted = choose(&direction, &waypoint.velocity_ned_mps, &v);
    let acceleration = turn_towards(
        &v,
        &wanted.velocity_ned_mps,
        wanted.speed_mps,
        time_constant_s,
    );
    if !all_finite(&acceleration) {
        return Err(GuidanceError::NonFinite);
    }
    Ok(VelocityCommand {
        acceleration_ned_mps2: acceleration,
        velocity_ned_mps: wanted.velocity_ned_mps,
        // Finite: a wanted velocity that does not close on the point (out of
        // reach) is timed at `timing_mps`.
        time_to_go_s: distance_m
            / if wanted.closing_mps > 0.0 {
                wanted.closing_mps
            } else {
                wanted.timing_mps.max(1e-9)
            },
    })
}

/// The acceleration along `velocity` that brings its speed to `speed_mps`
/// in `time_constant_s`, `(speed − |v|)/τ`: what keeps a vehicle whose
/// turns or climbs cost it speed (a limited climb rate, a bank) at its
/// cruise speed. Zero for a stopped ownship, which
/// [`steer_by_velocity`] sets off directly.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::steering::hold_speed;
/// let a = hold_speed(&Vector3::new(6.0, 8.0, 0.0), 12.0, 2.0);
/// assert!((a - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-12);
/// ```
pub fn hold_speed(velocity: &Vector3<f64>, speed_mps: f64, time_constant_s: f64) -> Vector3<f64> {
    let current_speed_mps = velocity.norm();
    if current_speed_mps < 1e-9 {
        return Vector3::zeros();
    }
    velocity * ((speed_mps - current_speed_mps) / (time_constant_s * current_speed_mps))
}

/// The acceleration that turns `velocity` towards `wanted` at `θ/τ` and
/// brings its speed to `speed_mps` in `τ` ([`hold_speed`]).
#[inline(always)]
fn turn_towards(
    velocity: &Vector3<f64>,
    wanted: &Vector3<f64>,
    speed_mps: f64,
    time_constant_s: f64,
) -> Vector3<f64> {
    let current_speed_mps = velocity.norm();
    if current_speed_mps < 1e-9 {
        return (wanted - velocity) / time_constant_s;
    }
    let forward = velocity / current_speed_mps;
    let across = wanted - forward * wanted.dot(&forward);
    let across_norm = across.norm();
    let angle_rad = across_norm.atan2(wanted.dot(&forward));
    let turn = if across_norm > 1e-12 * speed_mps {
        across * (current_speed_mps * angle_rad / (time_constant_s * across_norm))
    } else if wanted.dot(&forward) < 0.0 {
        // Straight back: turn right in the horizontal, or north if vertical.
        let right = Vector3::new(-forward.y, forward.x, 0.0);
        let right = if right.norm() > 1e-9 {
            right.normalize()
        } else {
            Vector3::new(1.0, 0.0, 0.0)
        };
        right * (current_speed_mps * std::f64::consts::PI / time_constant_s)
    } else {
        Vector3::zeros()
    };
    turn + hold_speed(velocity, speed_mps, time_constant_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use proptest::prelude::*;

    #[test]
    fn steering_has_one_name_each() {
        crate::named::tests::check_names::<Steering>();
        assert_eq!("velocity".parse(), Ok(Steering::Velocity));
        crate::named::tests::check_names::<AvoidanceSpeed>();
        assert_eq!("within-limits".parse(), Ok(AvoidanceSpeed::WithinLimits));
    }

    const MULTIROTOR: SpeedLimits = SpeedLimits {
        min_speed_mps: 0.0,
        max_speed_mps: 12.0,
    };

    /// A point too fast for any speed within the limits is left across
    /// its motion at the largest speed, as [`velocity_towards`] does.
    #[test]
    fn a_point_out_of_reach_within_the_limits_is_left_at_the_top_speed() {
        let direction = Vector3::new(-0.6, 0.8, 0.0);
        let w = Vector3::new(100.0, 0.0, 0.0);
        let current = Vector3::new(10.0, 0.0, 0.0);
        let got = velocity_towards_within(&direction, &w, &MULTIROTOR, &current);
        assert_eq!(got, velocity_towards(&direction, &w, 12.0, &current));
        assert!((got.0 - Vector3::new(0.0, 12.0, 0.0)).norm() < 1e-9);
    }

    /// A static aiming point dead ahead: the current velocity already
    /// points at it, so nothing changes, at any speed within the limits.
    #[test]
    fn a_velocity_that_already_points_there_is_kept() {
        let direction = Vector3::new(1.0, 0.0, 0.0);
        let current = Vector3::new(7.0, 0.0, 0.0);
        let (v, closing) =
            velocity_towards_within(&direction, &Vector3::zeros(), &MULTIROTOR, &current);
        assert_eq!((v, closing), (current, 7.0));
        // Without limits (the double integrator's) too.
        let (v, _) =
            velocity_towards_within(&direction, &Vector3::zeros(), &SpeedLimits::NONE, &current);
        assert_eq!(v, current);
    }

    /// With no minimum speed a hover can be chosen exactly: a point coming
    /// straight down the direction at the ownship's speed, the ownship
    /// stopped, needs no change at all (regression: rounding once cut a
    /// gap of about 10⁻⁷ |w| around the hover).
    #[test]
    fn a_hover_is_reachable_without_a_minimum_speed() {
        for (x, y, z) in [
            (1.0, 2.0, 3.0),
            (0.3, -0.7, 0.1),
            (-2.0, 0.5, 1.5),
            (0.6, 0.8, 0.0),
        ] {
            let direction = Vector3::new(x, y, z).normalize();
            let w = direction * -5.0;
            let (v, _) = velocity_towards_within(&direction, &w, &MULTIROTOR, &Vector3::zeros());
            assert!(v.norm() < 1e-12, "{direction}: {v}");
        }
    }

    /// Slowing below a fixed-wing's minimum speed is refused: the nearest
    /// velocity at or above it, the constant-speed turn at the minimum.
    #[test]
    fn the_minimum_speed_is_kept() {
        let direction = Vector3::new(1.0, 1.0, 0.0).normalize();
        let w = Vector3::new(0.0, -8.0, 0.0);
        let limits = SpeedLimits {
            min_speed_mps: 10.0,
            max_speed_mps: 30.0,
        };
        let current = Vector3::new(10.0, 0.0, 0.0);
        let (v, _) = velocity_towards_within(&direction, &w, &limits, &current);
        let (at_min, _) = velocity_towards(&direction, &w, 10.0, &current);
        assert!((v - at_min).norm() < 1e-9, "{v} {at_min}");
    }

    proptest! {
        /// Within the limits the wanted velocity moves relative to the
        /// point along the direction, or is the fallback at the top speed;
        /// it is never farther from the current velocity than any other
        /// such velocity within the limits (checked against a fine sweep).
        #[test]
        fn the_velocity_within_the_limits_is_the_nearest_allowed(
            d in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
            w in (-40.0f64..40.0, -40.0f64..40.0, -5.0f64..5.0),
            c in (-30.0f64..30.0, -30.0f64..30.0, -5.0f64..5.0),
            min in 0.0f64..15.0,
            span in 1.0f64..30.0,
        ) {
            let direction = Vector3::new(d.0, d.1, d.2);
            prop_assume!(direction.norm() > 1e-3);
            let direction = direction.normalize();
            let (w, current) = (Vector3::new(w.0, w.1, w.2), Vector3::new(c.0, c.1, c.2));
            let limits = SpeedLimits { min_speed_mps: min, max_speed_mps: min + span };
            let (v, closing) = velocity_towards_within(&direction, &w, &limits, &current);
            prop_assert!(all_finite(&v) && closing.is_finite());
            let tolerance = 1e-9 * (1.0 + w.norm() + limits.max_speed_mps);
            let allowed = |v: &Vector3<f64>| {
                v.norm() >= min - tolerance && v.norm() <= limits.max_speed_mps + tolerance
            };
            let along = ((v - w) - direction * closing).norm() < 1e-7 * (1.0 + w.norm());
            if along && closing >= 0.0 && allowed(&v) {
                let distance = (v - current).norm();
                for k in 0..=4000 {
                    let s = f64::from(k) * 0.025;
                    let other = w + direction * s;
                    if allowed(&other) {
                        prop_assert!(distance <= (other - current).norm() + 1e-6);
                    }
                }
            } else {
                // Out of reach: the fallback at the top speed.
                prop_assert_eq!(
                    (v, closing),
                    velocity_towards(&direction, &w, limits.max_speed_mps, &current)
                );
            }
        }
    }

    #[test]
    fn a_static_aiming_point_ahead_is_flown_at() {
        let own = OwnshipState::new(Point3::origin(), Vector3::new(30.0, 0.0, 0.0));
        let aim = Waypoint::fixed(Point3::new(1000.0, 0.0, 0.0));
        let c = steer_by_velocity(&own, &aim, 2.0, 30.0).unwrap();
        assert_eq!(c.acceleration_ned_mps2, Vector3::zeros());
        assert!((c.time_to_go_s - 1000.0 / 30.0).abs() < 1e-9);
    }

    #[test]
    fn a_point_out_of_reach_is_left_across_its_motion() {
        // A 100 m/s intruder overtaking; the direction asks for a relative
        // velocity the 20 m/s ownship cannot give: fly across, to the right.
        let (v, _) = velocity_towards(
            &Vector3::new(-0.6, 0.8, 0.0),
            &Vector3::new(100.0, 0.0, 0.0),
            20.0,
            &Vector3::new(20.0, 0.0, 0.0),
        );
        assert!((v - Vector3::new(0.0, 20.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn a_stopped_ownship_sets_off_towards_the_wanted_velocity() {
        let own = OwnshipState::new(Point3::origin(), Vector3::zeros());
        let aim = Waypoint::fixed(Point3::new(0.0, 100.0, 0.0));
        let c = steer_by_velocity(&own, &aim, 2.0, 1.0).unwrap();
        assert!((c.acceleration_ned_mps2 - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
    }

    proptest! {
        /// The wanted velocity has the ownship's speed and, when it is
        /// reachable, moves relative to the point along the direction.
        #[test]
        fn the_wanted_velocity_keeps_the_speed_and_points_the_relative_motion(
            d in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
            w in (-80.0f64..80.0, -80.0f64..80.0, -10.0f64..10.0),
            speed in 1.0f64..60.0,
        ) {
            let direction = Vector3::new(d.0, d.1, d.2);
            prop_assume!(direction.norm() > 1e-3);
            let direction = direction.normalize();
            let w = Vector3::new(w.0, w.1, w.2);
            let (v, closing) = velocity_towards(&direction, &w, speed, &Vector3::new(speed, 0.0, 0.0));
            prop_assert!((v.norm() - speed).abs() < 1e-9 * speed.max(1.0));
            if closing > 0.0 && w.norm() <= speed {
                let relative = v - w;
                prop_assert!((relative - direction * closing).norm() < 1e-7 * (1.0 + w.norm()));
            }
        }

        /// Whatever the geometry, the planner steering by velocity gives a
        /// finite plan (acceleration, waypoint, time to go).
        #[test]
        fn the_planner_steering_by_velocity_is_finite(
            p in (-5e3f64..5e3, -5e3f64..5e3, -5e2f64..5e2),
            v in (-40.0f64..40.0, -40.0f64..40.0, -5.0f64..5.0),
            w in (-150.0f64..150.0, -150.0f64..150.0, -10.0f64..10.0),
            entry in proptest::bool::ANY,
            within in proptest::bool::ANY,
        ) {
            use crate::assessment::{Obstacle, ObstacleId, ThreatTime};
            use crate::planner::{PlannerOptions, SequentialPlanner};
            let mut options = PlannerOptions { steering: Steering::Velocity, ..Default::default() };
            if entry {
                options.assessment.threat_time = ThreatTime::Entry;
            }
            if within {
                options.avoidance_speed = AvoidanceSpeed::WithinLimits;
                options.speed_limits = Some(MULTIROTOR);
            }
            let mut planner = SequentialPlanner::try_new(options).unwrap();
            let own = OwnshipState::new(Point3::origin(), Vector3::new(v.0, v.1, v.2));
            let obstacle = Obstacle::exact(
                ObstacleId(1),
                Point3::new(p.0, p.1, p.2),
                Vector3::new(w.0, w.1, w.2),
                crate::ellipsoid::SafetyEllipsoid::try_new(Vector3::new(862.1, 862.1, 107.8)).unwrap(),
            );
            let plan = planner.plan(&own, &Point3::new(6000.0, 0.0, 0.0), &[obstacle]).unwrap();
            prop_assert!(all_finite(&plan.acceleration_ned_mps2));
            prop_assert!(all_finite(&plan.waypoint.position_ned_m.coords));
            prop_assert!(plan.time_to_go_s.is_finite());
        }

        /// At the speed it holds, the command turns, it does not brake or
        /// push: no component along the velocity; always finite.
        #[test]
        fn the_command_is_a_finite_turn(
            p in (-5e3f64..5e3, -5e3f64..5e3, -5e2f64..5e2),
            v in (-40.0f64..40.0, -40.0f64..40.0, -5.0f64..5.0),
            w in (-80.0f64..80.0, -80.0f64..80.0, -10.0f64..10.0),
        ) {
            let own = OwnshipState::new(Point3::origin(), Vector3::new(v.0, v.1, v.2));
            let aim = Waypoint {
                position_ned_m: Point3::new(p.0, p.1, p.2),
                velocity_ned_mps: Vector3::new(w.0, w.1, w.2),
            };
            let speed = own.velocity_ned_mps.norm();
            let c = steer_by_velocity(&own, &aim, 2.0, speed.max(1.0)).unwrap();
            prop_assert!(all_finite(&c.acceleration_ned_mps2));
            if speed >= 1.0 {
                let along = c.acceleration_ned_mps2.dot(&own.velocity_ned_mps) / speed;
                prop_assert!(along.abs() < 1e-9 * (1.0 + c.acceleration_ned_mps2.norm()));
            }
        }
    }
}
