//! A fixed-wing aircraft: coordinated turns through a lagged bank angle,
//! airspeed and flight-path angle with first-order responses, inside speed,
//! bank and climb/descent-rate limits.
//!
//! A commanded acceleration is split along the air velocity's direction
//! `t̂`, the horizontal normal `l̂` (right) and the vertical normal `n̂` (up):
//!
//! - bank command `φ_c = atan(a·l̂ / g)`, within `±max_bank`; the bank
//!   follows with `bank_response_time_s`; the course turns at
//!   `χ̇ = g tan φ / V` (coordinated, no sideslip);
//! - speed command `V_c = V + (a·t̂) τ_V`, within
//!   `[min_speed, max_speed]`; the airspeed follows with
//!   `speed_response_time_s` (`τ_V`), so `V̇` starts at `a·t̂`;
//! - climb-rate command `ḣ_c = ḣ + (a·n̂) cos γ τ_γ`, within the climb
//!   and descent limits; the climb rate `ḣ = V sin γ` follows with
//!   `flight_path_response_time_s` (`τ_γ`), which is the flight-path
//!   angle's first-order response at constant airspeed (and carries the
//!   path angle, `γ = asin(ḣ / V)`, without an `asin` per step).
//!
//! A lateral demand beyond `g tan(max_bank)` scales the whole command down
//! (the avoidance's direction kept); the responses approach their limited
//! commands and never pass them, so nothing winds up.

use nalgebra::{Point3, Vector3};

use super::{
    Decay, ENVELOPE_MARGIN, STANDARD_GRAVITY_MPS2, VehicleError, check_positive,
    check_vertical_rate,
};
use crate::OwnshipState;

/// Below this magnitude `atan x`, `tan x` and `sin x` round to `x` itself
/// and `cos x` to 1 (their next terms, `x³/3`, `x³/6` and `x²/2`, are
/// below half an ulp), which is what libm returns: straight flight, whose
/// bank and turn are this small, skips the three calls bit for bit.
const SMALL_ANGLE_RAD: f64 = 7.450_580_596_923_828e-9; // 2⁻²⁷

/// `x.atan()`, bit for bit, without the call for a small `x`.
#[inline]
fn atan_of_small(x: f64) -> f64 {
    if x.abs() < SMALL_ANGLE_RAD {
        x
    } else {
        x.atan()
    }
}

/// `x.tan()`, bit for bit, without the call for a small `x`.
#[inline]
fn tan_of_small(x: f64) -> f64 {
    if x.abs() < SMALL_ANGLE_RAD {
        x
    } else {
        x.tan()
    }
}

/// `x.sin_cos()`, bit for bit, without the call for a small `x`.
#[inline]
fn sin_cos_of_small(x: f64) -> (f64, f64) {
    if x.abs() < SMALL_ANGLE_RAD {
        (x, 1.0)
    } else {
        x.sin_cos()
    }
}

/// A fixed-wing aircraft's limits and responses. Defaults: ArduPilot's
/// simulated plane (`Tools/autotest/default_params/plane.parm`: cruise
/// 22 m/s, airspeed 10–30 m/s, roll limit 65°, roll time constant 0.5 s)
/// with ArduPilot's TECS defaults (`libraries/AP_TECS/AP_TECS.cpp`: climb
/// 5 m/s, sink 5 m/s, time constant 5 s) and its pitch controller's time
/// constant (`PTCH2SRV_TCONST`, 0.5 s), a small fixed-wing UAV.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct FixedWingConfig {
    /// Largest bank angle, degrees, in (0, 90). Default 65.
    pub max_bank_deg: f64,
    /// Smallest airspeed, m/s. Default 10.
    pub min_speed_mps: f64,
    /// Largest airspeed, m/s. Default 30.
    pub max_speed_mps: f64,
    /// Time constant of the airspeed's response, s. Default 5.
    pub speed_response_time_s: f64,
    /// Largest climb rate, m/s. Default 5.
    pub max_climb_rate_mps: f64,
    /// Largest descent rate, m/s. Default 5.
    pub max_descent_rate_mps: f64,
    /// Time constant of the bank angle's response, s. Default 0.5.
    pub bank_response_time_s: f64,
    /// Time constant of the flight-path angle's response, s. Default 0.5.
    pub flight_path_response_time_s: f64,
}

impl Default for FixedWingConfig {
    fn default() -> Self {
        Self {
            max_bank_deg: 65.0,
            min_speed_mps: 10.0,
            max_speed_mps: 30.0,
            speed_response_time_s: 5.0,
            max_climb_rate_mps: 5.0,
            max_descent_rate_mps: 5.0,
            bank_response_time_s: 0.5,
            flight_path_response_time_s: 0.5,
        }
    }
}

impl FixedWingConfig {
    /// The first setting out of its range: every one finite and positive,
    /// the bank below 90°, the minimum speed below the maximum, and climb
    /// and descent rates below the minimum speed (a flight path of ±90°).
    pub fn validate(&self) -> Result<(), VehicleError> {
        check_positive("max_bank_deg", self.max_bank_deg)?;
        if self.max_bank_deg >= 90.0 {
            return Err(VehicleError::Setting {
                key: "max_bank_deg",
                value: self.max_bank_deg,
                reason: "must be in (0, 90)",
            });
        }
        check_positive("min_speed_mps", self.min_speed_mps)?;
        check_positive("max_speed_mps", self.max_speed_mps)?;
        if self.min_speed_mps >= self.max_speed_mps {
            return Err(VehicleError::Setting {
                key: "min_speed_mps",
                value: self.min_speed_mps,
                reason: "must be below max_speed_mps",
            });
        }
        check_positive("speed_response_time_s", self.speed_response_time_s)?;
        for (key, rate) in [
            ("max_climb_rate_mps", self.max_climb_rate_mps),
            ("max_descent_rate_mps", self.max_descent_rate_mps),
        ] {
            check_positive(key, rate)?;
            if rate >= self.min_speed_mps {
                return Err(VehicleError::Setting {
                    key,
                    value: rate,
                    reason: "must be below min_speed_mps",
                });
            }
        }
        check_positive("bank_response_time_s", self.bank_response_time_s)?;
        check_positive(
            "flight_path_response_time_s",
            self.flight_path_response_time_s,
        )
    }

    /// The largest lateral acceleration, `g tan(max_bank)`, m/s².
    ///
    /// ```
    /// # use wellclear_core::vehicle::FixedWingConfig;
    /// let c = FixedWingConfig { max_bank_deg: 45.0, ..Default::default() };
    /// assert!((c.max_lateral_acceleration_mps2() - 9.806_65).abs() < 1e-12);
    /// ```
    pub fn max_lateral_acceleration_mps2(&self) -> f64 {
        STANDARD_GRAVITY_MPS2 * self.max_bank_deg.to_radians().tan()
    }
}

/// A fixed-wing aircraft flying (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedWing {
    config: FixedWingConfig,
    max_bank_rad: f64,
    position_ned_m: Point3<f64>,
    airspeed_mps: f64,
    /// Course through the air as a unit vector (cos χ, sin χ), χ from north
    /// towards east: turned by a rotation each step, no angle to wrap.
    course: (f64, f64),
    /// Climb rate through the air, `V sin γ`, m/s, positive up.
    climb_rate_mps: f64,
    bank_rad: f64,
    /// `g tan(max_bank)`, m/s².
    max_lateral_mps2: f64,
    /// The air velocity of the state above (kept: the trapezoidal position
    /// step needs the start's, and the planner asks for it every step).
    air_velocity_ned_mps: Vector3<f64>,
    decay_speed: Decay,
    decay_bank: Decay,
    decay_flight_path: Decay,
}

impl FixedWing {
    /// The aircraft of `config` in `state` (ground velocity) with wings
    /// level, in `wind_ned_mps`; errors for an airspeed or climb rate
    /// outside the limits (to 1e-9 relative).
    pub fn try_new(
        config: FixedWingConfig,
        state: &OwnshipState,
        wind_ned_mps: &Vector3<f64>,
    ) -> Result<Self, VehicleError> {
        config.validate()?;
        let air = state.velocity_ned_mps - wind_ned_mps;
        let speed = air.norm();
        let margin = ENVELOPE_MARGIN;
        if !(speed >= config.min_speed_mps * (1.0 - margin)
            && speed <= config.max_speed_mps * (1.0 + margin))
        {
            return Err(VehicleError::Envelope {
                quantity: "airspeed (m/s)",
                value: speed,
                reason: "outside [min_speed_mps, max_speed_mps]",
            });
        }
        let climb = -air.z;
        check_vertical_rate(
            climb,
            config.max_climb_rate_mps,
            config.max_descent_rate_mps,
        )?;
        let airspeed_mps = speed.clamp(config.min_speed_mps, config.max_speed_mps);
        Ok(Self {
            config,
            max_bank_rad: config.max_bank_deg.to_radians(),
            position_ned_m: state.position_ned_m,
            airspeed_mps,
            course: course_of(&air),
            climb_rate_mps: climb,
            bank_rad: 0.0,
            max_lateral_mps2: config.max_lateral_acceleration_mps2(),
            air_velocity_ned_mps: air,
            decay_speed: Decay::new(),
            decay_bank: Decay::new(),
            decay_flight_path: Decay::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &FixedWingConfig {
        &self.config
    }

    /// Airspeed, m/s.
    pub fn airspeed_mps(&self) -> f64 {
        self.airspeed_mps
    }

    /// Bank angle, rad (positive right wing down: turning right).
    pub fn bank_rad(&self) -> f64 {
        self.bank_rad
    }

    /// One step of `dt_s` under the commanded `acceleration` (module docs):
    /// the responses are exact for commands held over the step, the course
    /// turns at the step's mean bank and speed, and the position moves by
    /// the mean of the start's and the end's air velocity plus the wind.
    /// Returns the acceleration flown, `Δv / dt_s`, m/s².
    pub fn step(
        &mut self,
        acceleration: &Vector3<f64>,
        wind_ned_mps: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let c = &self.config;
        let (cos_course, sin_course) = self.course;
        let speed0 = self.airspeed_mps;
        let sin_path = self.climb_rate_mps / speed0;
        let cos_path = (1.0 - sin_path * sin_path).sqrt();
        let along = Vector3::new(cos_path * cos_course, cos_path * sin_course, -sin_path);
        let right = Vector3::new(-sin_course, cos_course, 0.0);
        let up = Vector3::new(-sin_path * cos_course, -sin_path * sin_course, -cos_path);
        let (mut a_along, mut a_right, mut a_up) = (
            acceleration.dot(&along),
            acceleration.dot(&right),
            acceleration.dot(&up),
        );
        if a_right.abs() > self.max_lateral_mps2 {
            let scale = self.max_lateral_mps2 / a_right.abs();
            (a_along, a_right, a_up) = (a_along * scale, a_right * scale, a_up * scale);
        }

        let speed_command =
            (speed0 + a_along * c.speed_response_time_s).clamp(c.min_speed_mps, c.max_speed_mps);
        let (decay, _) = self.decay_speed.factors(dt_s, c.speed_response_time_s);
        let speed1 = speed_command + (speed0 - speed_command) * decay;

        let bank0 = self.bank_rad;
        let bank_command = atan_of_small(a_right / STANDARD_GRAVITY_MPS2)
            .clamp(-self.max_bank_rad, self.max_bank_rad);
        let (decay, _) = self.decay_bank.factors(dt_s, c.bank_response_time_s);
        let bank1 = bank_command + (bank0 - bank_command) * decay;

        let climb_command = (self.climb_rate_mps + a_up * cos_path * c.flight_path_response_time_s)
            .clamp(-c.max_descent_rate_mps, c.max_climb_rate_mps);
        let (decay, _) = self
            .decay_flight_path
            .factors(dt_s, c.flight_path_response_time_s);
        // Within the limits, which are below the minimum speed: |ḣ| < V.
        let climb1 = climb_command + (self.climb_rate_mps - climb_command) * decay;

        // The course turns at the step's mean bank and speed, by a rotation
        // of its unit vector (normalised, so rounding does not drift).
        let turn_rad = STANDARD_GRAVITY_MPS2 * tan_of_small(0.5 * (bank0 + bank1))
            / (0.5 * (speed0 + speed1))
            * dt_s;
        let (sin_turn, cos_turn) = sin_cos_of_small(turn_rad);
        let cos1 = cos_course * cos_turn - sin_course * sin_turn;
        let sin1 = sin_course * cos_turn + cos_course * sin_turn;
        let norm = (cos1 * cos1 + sin1 * sin1).sqrt();
        let (cos1, sin1) = (cos1 / norm, sin1 / norm);
        let horizontal1 = (speed1 * speed1 - climb1 * climb1).sqrt();
        let air1 = Vector3::new(horizontal1 * cos1, horizontal1 * sin1, -climb1);
        self.position_ned_m += ((self.air_velocity_ned_mps + air1) * 0.5 + wind_ned_mps) * dt_s;
        self.airspeed_mps = speed1;
        self.bank_rad = bank1;
        self.climb_rate_mps = climb1;
        self.course = (cos1, sin1);
        let flown = (air1 - self.air_velocity_ned_mps) / dt_s;
        self.air_velocity_ned_mps = air1;
        flown
    }

    /// Course through the air, rad from north towards east, in [−π, π].
    pub fn course_rad(&self) -> f64 {
        self.course.1.atan2(self.course.0)
    }

    /// Position and ground velocity in `wind_ned_mps`.
    pub fn ownship(&self, wind_ned_mps: &Vector3<f64>) -> OwnshipState {
        OwnshipState::new(
            self.position_ned_m,
            self.air_velocity_ned_mps + wind_ned_mps,
        )
    }
}

/// The unit vector (cos χ, sin χ) of the horizontal course of `velocity`
/// (north for a vertical or zero one).
fn course_of(velocity: &Vector3<f64>) -> (f64, f64) {
    let horizontal = velocity.x.hypot(velocity.y);
    if horizontal > 0.0 {
        (velocity.x / horizontal, velocity.y / horizontal)
    } else {
        (1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn cruising(speed_mps: f64) -> FixedWing {
        let state = OwnshipState::new(Point3::origin(), Vector3::new(speed_mps, 0.0, 0.0));
        FixedWing::try_new(FixedWingConfig::default(), &state, &Vector3::zeros()).unwrap()
    }

    /// The small-angle shortcuts give libm's values bit for bit, on every
    /// scale below the threshold and just above it (where they call libm).
    #[test]
    fn small_angle_shortcuts_are_libm_bit_for_bit() {
        let mut x = SMALL_ANGLE_RAD * 4.0;
        while x > 1e-300 {
            for v in [x, -x, x.next_down(), -x.next_down()] {
                assert_eq!(atan_of_small(v).to_bits(), v.atan().to_bits(), "{v:e}");
                assert_eq!(tan_of_small(v).to_bits(), v.tan().to_bits(), "{v:e}");
                let (s, c) = sin_cos_of_small(v);
                let (s0, c0) = v.sin_cos();
                assert_eq!(
                    (s.to_bits(), c.to_bits()),
                    (s0.to_bits(), c0.to_bits()),
                    "{v:e}"
                );
            }
            x *= 0.9;
        }
        assert_eq!(SMALL_ANGLE_RAD, 2f64.powi(-27));
    }

    /// A held lateral command gives the coordinated turn of its bank: the
    /// radius `V² / (g tan φ)`.
    #[test]
    fn a_steady_turn_has_the_radius_of_its_bank() {
        let mut v = cruising(22.0);
        let still = Vector3::zeros();
        let bank = 30f64.to_radians();
        let a = STANDARD_GRAVITY_MPS2 * bank.tan();
        // Settle the bank (40 time constants), then fly a full circle.
        for _ in 0..2000 {
            let right = Vector3::new(-v.course.1, v.course.0, 0.0);
            v.step(&(right * a), &still, 0.01);
        }
        assert!((v.bank_rad - bank).abs() < 1e-9);
        let radius = 22.0 * 22.0 / a;
        let period = std::f64::consts::TAU * radius / 22.0;
        let start = v.ownship(&still).position_ned_m;
        let steps = (period / 0.01).round() as usize;
        let mut farthest: f64 = 0.0;
        for _ in 0..steps {
            let right = Vector3::new(-v.course.1, v.course.0, 0.0);
            v.step(&(right * a), &still, 0.01);
            farthest = farthest.max((v.ownship(&still).position_ned_m - start).norm());
        }
        assert!(
            (farthest - 2.0 * radius).abs() < 0.01 * radius,
            "{farthest} vs {}",
            2.0 * radius
        );
        assert!((v.ownship(&still).position_ned_m - start).norm() < 0.02 * radius);
    }

    #[test]
    fn speed_follows_its_command_and_stays_in_range() {
        let mut v = cruising(22.0);
        let still = Vector3::zeros();
        // 1 m/s² forward: V̇ starts at the command.
        v.step(&Vector3::new(1.0, 0.0, 0.0), &still, 0.01);
        assert!(((v.airspeed_mps - 22.0) / 0.01 - 1.0).abs() < 0.01);
        for _ in 0..10_000 {
            v.step(&Vector3::new(50.0, 0.0, 0.0), &still, 0.1);
        }
        assert!(v.airspeed_mps <= 30.0 && v.airspeed_mps > 29.9);
        for _ in 0..10_000 {
            v.step(&Vector3::new(-50.0, 0.0, 0.0), &still, 0.1);
        }
        assert!(v.airspeed_mps >= 10.0 && v.airspeed_mps < 10.1);
    }

    #[test]
    fn climb_and_descent_are_limited() {
        let mut v = cruising(22.0);
        let still = Vector3::zeros();
        for _ in 0..300 {
            v.step(&Vector3::new(0.0, 0.0, -30.0), &still, 0.1);
        }
        let climb = -v.ownship(&still).velocity_ned_mps.z;
        assert!((climb - 5.0).abs() < 1e-9, "{climb}");
        for _ in 0..300 {
            v.step(&Vector3::new(0.0, 0.0, 30.0), &still, 0.1);
        }
        let descent = v.ownship(&still).velocity_ned_mps.z;
        assert!((descent - 5.0).abs() < 1e-9, "{descent}");
    }

    #[test]
    fn settings_and_initial_states_are_checked() {
        let c = FixedWingConfig::default();
        for (bad, message) in [
            (
                FixedWingConfig {
                    max_bank_deg: 90.0,
                    ..c
                },
                "max_bank_deg = 90: must be in (0, 90)",
            ),
            (
                FixedWingConfig {
                    min_speed_mps: 30.0,
                    ..c
                },
                "min_speed_mps = 30: must be below max_speed_mps",
            ),
            (
                FixedWingConfig {
                    max_climb_rate_mps: 12.0,
                    ..c
                },
                "max_climb_rate_mps = 12: must be below min_speed_mps",
            ),
            (
                FixedWingConfig {
                    bank_response_time_s: f64::NAN,
                    ..c
                },
                "bank_response_time_s = NaN: must be finite and > 0",
            ),
        ] {
            assert_eq!(bad.validate().unwrap_err().to_string(), message);
        }
        let still = Vector3::zeros();
        for (velocity, quantity) in [
            ([5.0, 0.0, 0.0], "airspeed (m/s)"),
            ([31.0, 0.0, 0.0], "airspeed (m/s)"),
            ([20.0, 0.0, -6.0], "climb rate (m/s)"),
            ([20.0, 0.0, 6.0], "descent rate (m/s)"),
        ] {
            let state = OwnshipState::new(Point3::origin(), Vector3::from(velocity));
            match FixedWing::try_new(c, &state, &still) {
                Err(VehicleError::Envelope { quantity: q, .. }) => assert_eq!(q, quantity),
                other => panic!("{velocity:?}: {other:?}"),
            }
        }
        // Through the air: 35 m/s over ground into a 10 m/s tailwind is 25.
        let state = OwnshipState::new(Point3::origin(), Vector3::new(35.0, 0.0, 0.0));
        assert!(FixedWing::try_new(c, &state, &Vector3::new(10.0, 0.0, 0.0)).is_ok());
    }

    proptest! {
        /// Whatever the commands: the bank, airspeed and climb rate stay in
        /// their limits, and the acceleration flown normal to the path in
        /// the horizontal plane (the turn) within `g tan(max_bank)`.
        #[test]
        fn limits_are_never_exceeded(
            heading in -3.2f64..3.2,
            commands in proptest::collection::vec(
                (-1e3f64..1e3, -1e3f64..1e3, -1e3f64..1e3, 0.001f64..0.5), 1..80),
        ) {
            let still = Vector3::zeros();
            let c = FixedWingConfig::default();
            let start = OwnshipState::new(
                Point3::origin(),
                Vector3::new(20.0 * heading.cos(), 20.0 * heading.sin(), 0.0),
            );
            let mut v = FixedWing::try_new(c, &start, &still).unwrap();
            let tolerance = 1e-9;
            for (x, y, z, dt) in commands {
                let speed0 = v.airspeed_mps;
                let course0 = v.course_rad();
                v.step(&Vector3::new(x, y, z), &still, dt);
                let s = v.ownship(&still);
                prop_assert!(s.is_finite());
                prop_assert!(v.bank_rad.abs() <= c.max_bank_deg.to_radians() * (1.0 + tolerance));
                prop_assert!(v.airspeed_mps >= c.min_speed_mps * (1.0 - tolerance));
                prop_assert!(v.airspeed_mps <= c.max_speed_mps * (1.0 + tolerance));
                prop_assert!(-s.velocity_ned_mps.z <= c.max_climb_rate_mps * (1.0 + tolerance));
                prop_assert!(s.velocity_ned_mps.z <= c.max_descent_rate_mps * (1.0 + tolerance));
                prop_assert!((s.velocity_ned_mps.norm() - v.airspeed_mps).abs() < 1e-9);
                // The turn: V χ̇ at the step's mean speed.
                let mut turn = v.course_rad() - course0;
                if turn > std::f64::consts::PI { turn -= std::f64::consts::TAU; }
                if turn < -std::f64::consts::PI { turn += std::f64::consts::TAU; }
                let lateral = 0.5 * (speed0 + v.airspeed_mps) * turn.abs() / dt;
                prop_assert!(lateral <= c.max_lateral_acceleration_mps2() * (1.0 + tolerance));
            }
        }
    }
}
