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
//!
//! **How a step is computed.** The turn needs only `tan φ`, so the bank is
//! carried as its tangent. The first-order response is the bank angle's
//! (`φ₁ = φ₀ + r (φ_c − φ₀)`, `r = 1 − e^(−dt/τ)`), taken through the
//! tangent addition formulas: with `u = tan(φ_c − φ₀) = (tan φ_c − tan φ₀)
//! / (1 + tan φ_c tan φ₀)`, the half-step's turn of the bank has the
//! tangent `e = tan((r/2) atan u)`, and `tan φ̄` of the step's mean bank
//! and `tan φ₁` of its end follow from `tan φ₀` and `e`. Once a bank is
//! held `u` is small (below 1/16), and there a series of `tan((r/2) atan
//! u)` in `u`, and one of `sin` and `cos` for the course's turn, give them
//! to within an ulp or two of libm without its calls (and without the
//! latency of a call, which a step of the course waits for); larger
//! angles call libm. The model is the one above; only rounding differs
//! from evaluating it with libm throughout (a property test compares them).

use nalgebra::{Point3, Vector3};

use super::{
    ENVELOPE_MARGIN, STANDARD_GRAVITY_MPS2, VehicleError, check_positive, check_vertical_rate,
};
use crate::OwnshipState;

/// Below this magnitude (rad, or a tangent) the series below are used;
/// their first omitted terms are then below 1e-17 relative.
const SERIES_LIMIT: f64 = 0.0625; // 1/16

/// `c₀ + c₁ s + c₂ s² + c₃ s³` by Estrin's scheme (two independent halves:
/// shorter latency than Horner's, which the course's step waits for).
#[inline(always)]
fn cubic(s: f64, c: [f64; 4]) -> f64 {
    (c[0] + c[1] * s) + (s * s) * (c[2] + c[3] * s)
}

/// Below this magnitude the short forms of the series are used (their
/// first omitted terms below 3e-17 relative): a held bank or a steady
/// turn, where the step waits for them.
const SHORT_SERIES_LIMIT: f64 = 2.441_406_25e-4; // 2⁻¹²

/// `(sin x, cos x)`: the series to `x⁹` and `x⁸` for `|x| ≤ 1/16` (first
/// omitted terms below 1e-19), to `x³` and `x⁴` below 2⁻¹², libm beyond.
#[inline]
fn sin_cos_of_small(x: f64) -> (f64, f64) {
    let x2 = x * x;
    if x.abs() <= SHORT_SERIES_LIMIT {
        // Grouped for the shortest chain of dependent operations.
        let sin = x - (x * (1.0 / 6.0)) * x2;
        let cos = (1.0 - 0.5 * x2) + (x2 * x2) * (1.0 / 24.0);
        return (sin, cos);
    }
    if x.abs() > SERIES_LIMIT {
        return x.sin_cos();
    }
    let sin = x
        + (x * x2)
            * cubic(
                x2,
                [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0],
            );
    let cos = 1.0 + x2 * cubic(x2, [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0]);
    (sin, cos)
}

/// What a step of `dt_s` needs of the responses, kept for the last step
/// length (the simulation's step is constant, and `exp` would be a third
/// of a step): the decays `e^(−dt/τ)` of the airspeed and the climb rate,
/// and for the bank (module docs) `k = r/2`, half the share
/// `r = 1 − e^(−dt/τ)` of the way to the command covered, with the series
/// of `tan(k atan u)`, which takes the tangent of the angle to the command
/// to the tangent of the half-step's turn of the bank.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StepFactors {
    dt_s: f64,
    inverse_dt: f64,
    speed_decay: f64,
    climb_decay: f64,
    /// `k = r / 2`.
    half_rise: f64,
    /// `a₁, a₃, …, a₁₃` of `tan(k atan u) = Σ aₙ uⁿ` (odd n).
    series: [f64; 7],
}

impl StepFactors {
    const fn new() -> Self {
        Self {
            dt_s: 0.0,
            inverse_dt: 0.0,
            speed_decay: 1.0,
            climb_decay: 1.0,
            half_rise: 0.0,
            series: [0.0; 7],
        }
    }

    /// Recomputed when `dt_s` changed. The series' coefficients solve
    /// `(1 + u²) y′ = k (1 + y²)`, which `y = tan(k atan u)` satisfies:
    /// `(m+1) a_{m+1} = k (δ_{m0} + Σ_{i+j=m} aᵢ aⱼ) − (m−1) a_{m−1}`.
    #[inline]
    fn update(&mut self, dt_s: f64, config: &FixedWingConfig) {
        if dt_s != self.dt_s {
            self.dt_s = dt_s;
            self.inverse_dt = 1.0 / dt_s;
            self.speed_decay = (-dt_s / config.speed_response_time_s).exp();
            self.climb_decay = (-dt_s / config.flight_path_response_time_s).exp();
            // `exp_m1` keeps r exact for steps far shorter than τ.
            let k = -0.5 * (-dt_s / config.bank_response_time_s).exp_m1();
            self.half_rise = k;
            // By odd power: odd[j] is the coefficient of u^(2j+1).
            let mut odd = [0.0; 7];
            odd[0] = k;
            for j in 1..odd.len() {
                let m = 2 * j; // the even power matched
                let product: f64 = (0..j).map(|i| odd[i] * odd[j - 1 - i]).sum();
                odd[j] = (k * product - (m - 1) as f64 * odd[j - 1]) / (m + 1) as f64;
            }
            self.series = odd;
        }
    }

    /// `tan(k atan u)` for `|u| ≤ 1/16` (first omitted term below 1e-18
    /// relative), to `u⁵` below 2⁻¹².
    #[inline(always)]
    fn tan_of_share(&self, u: f64) -> f64 {
        let a = &self.series;
        let u2 = u * u;
        if u.abs() <= SHORT_SERIES_LIMIT {
            // Grouped for the shortest chain of dependent operations.
            return a[0] * u + (u * u2) * (a[1] + a[2] * u2);
        }
        let u8 = (u2 * u2) * (u2 * u2);
        let low = cubic(u2, [a[0], a[1], a[2], a[3]]);
        let high = (a[4] + a[5] * u2) + (u2 * u2) * a[6];
        u * (low + u8 * high)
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
    position_ned_m: Point3<f64>,
    airspeed_mps: f64,
    /// Course through the air as a unit vector (cos χ, sin χ), χ from north
    /// towards east: turned by a rotation each step, no angle to wrap.
    course: (f64, f64),
    /// Climb rate through the air, `V sin γ`, m/s, positive up.
    climb_rate_mps: f64,
    /// Horizontal airspeed, `V cos γ`, m/s (kept: the step's frame needs
    /// `cos γ`, which would otherwise cost a square root).
    horizontal_airspeed_mps: f64,
    /// `tan φ` of the bank angle φ (all the turn needs; see the module docs).
    tan_bank: f64,
    /// `tan(max_bank)`.
    max_tan_bank: f64,
    /// `g tan(max_bank)`, m/s².
    max_lateral_mps2: f64,
    /// The air velocity of the state above (kept: the trapezoidal position
    /// step needs the start's, and the planner asks for it every step).
    air_velocity_ned_mps: Vector3<f64>,
    factors: StepFactors,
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
        let max_lateral_mps2 = config.max_lateral_acceleration_mps2();
        Ok(Self {
            config,
            position_ned_m: state.position_ned_m,
            airspeed_mps,
            course: course_of(&air),
            climb_rate_mps: climb,
            // Below the minimum speed (validated), so positive.
            horizontal_airspeed_mps: (airspeed_mps * airspeed_mps - climb * climb).sqrt(),
            tan_bank: 0.0,
            max_tan_bank: max_lateral_mps2 / STANDARD_GRAVITY_MPS2,
            max_lateral_mps2,
            air_velocity_ned_mps: air,
            factors: StepFactors::new(),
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
        self.tan_bank.atan()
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
        let inverse_speed0 = 1.0 / speed0;
        let sin_path = self.climb_rate_mps * inverse_speed0;
        let cos_path = self.horizontal_airspeed_mps * inverse_speed0;
        // Along t̂, l̂ and n̂ (module docs), through the horizontal component
        // along the course.
        let a_course = acceleration.x * cos_course + acceleration.y * sin_course;
        let (mut a_along, mut a_right, mut a_up) = (
            cos_path * a_course - sin_path * acceleration.z,
            acceleration.y * cos_course - acceleration.x * sin_course,
            -sin_path * a_course - cos_path * acceleration.z,
        );
        if a_right.abs() > self.max_lateral_mps2 {
            let scale = self.max_lateral_mps2 / a_right.abs();
            (a_along, a_right, a_up) = (a_along * scale, a_right * scale, a_up * scale);
        }

        self.factors.update(dt_s, c);
        let factors = &self.factors;
        let speed_command = within(
            speed0 + a_along * c.speed_response_time_s,
            c.min_speed_mps,
            c.max_speed_mps,
        );
        let speed1 = speed_command + (speed0 - speed_command) * factors.speed_decay;

        let (tan_turn, tan1) = self.lag_bank(a_right * (1.0 / STANDARD_GRAVITY_MPS2), factors);

        let climb_command = within(
            self.climb_rate_mps + a_up * cos_path * c.flight_path_response_time_s,
            -c.max_descent_rate_mps,
            c.max_climb_rate_mps,
        );
        // Within the limits, which are below the minimum speed: |ḣ| < V.
        let climb1 = climb_command + (self.climb_rate_mps - climb_command) * factors.climb_decay;

        // The course turns at the step's mean bank and speed, by a rotation
        // of its unit vector. The rotation also brings the vector's length
        // back to 1, by one Newton step of `1/√n` about 1 (exact to
        // rounding, and computed from the start, off the step's chain).
        let turn_rad =
            (2.0 * STANDARD_GRAVITY_MPS2 * dt_s) * tan_turn.0 / ((speed0 + speed1) * tan_turn.1);
        let rescale = 1.5 - 0.5 * (cos_course * cos_course + sin_course * sin_course);
        let (cos0, sin0) = (cos_course * rescale, sin_course * rescale);
        let (sin_turn, cos_turn) = sin_cos_of_small(turn_rad);
        let cos1 = cos0 * cos_turn - sin0 * sin_turn;
        let sin1 = sin0 * cos_turn + cos0 * sin_turn;
        let horizontal1 = (speed1 * speed1 - climb1 * climb1).sqrt();
        let air1 = Vector3::new(horizontal1 * cos1, horizontal1 * sin1, -climb1);
        self.position_ned_m += ((self.air_velocity_ned_mps + air1) * 0.5 + wind_ned_mps) * dt_s;
        self.airspeed_mps = speed1;
        self.tan_bank = tan1;
        self.climb_rate_mps = climb1;
        self.horizontal_airspeed_mps = horizontal1;
        self.course = (cos1, sin1);
        let flown = (air1 - self.air_velocity_ned_mps) * factors.inverse_dt;
        self.air_velocity_ned_mps = air1;
        flown
    }

    /// The bank's first-order response to the command `tan φ_c =
    /// tan_command` (limited to `±tan(max_bank)`) over `dt_s`, in tangents
    /// (module docs): the step's mean bank `φ̄ = φ₀ + r Δ / 2`, as the
    /// numerator and denominator of `tan φ̄` (so that the turn divides
    /// once), and `tan φ₁` of its end `φ₁ = φ₀ + r Δ`, with `Δ = φ_c − φ₀`
    /// and `r = 1 − e^(−dt/τ)`.
    #[inline(always)]
    fn lag_bank(&self, tan_command: f64, factors: &StepFactors) -> ((f64, f64), f64) {
        let command = within(tan_command, -self.max_tan_bank, self.max_tan_bank);
        let t0 = self.tan_bank;
        // tan Δ = (tan φ_c − tan φ₀) / (1 + tan φ_c tan φ₀), for |Δ| < 90°;
        // e = tan x, x = r Δ / 2.
        let numerator = command - t0;
        let denominator = 1.0 + command * t0;
        let e = if numerator.abs() <= SERIES_LIMIT * denominator {
            factors.tan_of_share(numerator / denominator)
        } else {
            let delta_rad = if denominator > 0.0 {
                (numerator / denominator).atan()
            } else {
                command.atan() - t0.atan()
            };
            (factors.half_rise * delta_rad).tan()
        };
        // tan(φ₀ + x) = (tan φ₀ + tan x) / (1 − tan φ₀ tan x), and the end's
        // tan 2x = 2 tan x / (1 − tan² x).
        let one_minus_e2 = 1.0 - e * e;
        let tan1 = (t0 * one_minus_e2 + 2.0 * e) / (one_minus_e2 - 2.0 * t0 * e);
        ((t0 + e, 1.0 - t0 * e), tan1)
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

/// `x` limited to `[low, high]` (`low ≤ high`, both finite; a NaN `x`
/// stays NaN, as with `clamp`), without `clamp`'s check of the bounds.
#[inline(always)]
fn within(x: f64, low: f64, high: f64) -> f64 {
    if x < low {
        low
    } else if x > high {
        high
    } else {
        x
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

    /// The series are libm's values to within 2 ulp wherever they are used
    /// (on every scale up to the limit), and libm's own beyond it.
    #[test]
    fn series_are_libm_to_two_ulp() {
        let within = |series: f64, libm: f64, what: &str, x: f64| {
            let ulp = libm.abs().max(f64::MIN_POSITIVE) * f64::EPSILON;
            assert!(
                (series - libm).abs() <= 2.0 * ulp,
                "{what}({x:e}): {series:e} vs {libm:e}"
            );
        };
        let lags = [(1.0 / 75.0, 0.5), (0.5, 0.5), (0.01, 0.05), (1e-4, 3.0)].map(|(dt, tau)| {
            let config = FixedWingConfig {
                bank_response_time_s: tau,
                ..Default::default()
            };
            let mut lag = StepFactors::new();
            lag.update(dt, &config);
            lag
        });
        let mut x = SERIES_LIMIT;
        while x > 1e-300 {
            for v in [x, -x, x * 0.999_999_7, -x * 0.700_000_3] {
                let (s, c) = sin_cos_of_small(v);
                within(s, v.sin(), "sin", v);
                within(c, v.cos(), "cos", v);
                for lag in &lags {
                    let exact = (lag.half_rise * v.atan()).tan();
                    within(lag.tan_of_share(v), exact, "tan(k atan)", v);
                }
            }
            x *= 0.97;
        }
        for v in [SERIES_LIMIT.next_up(), 0.3, -1.2, 2.5] {
            assert_eq!(sin_cos_of_small(v), v.sin_cos());
        }
        // A new step length recomputes the series.
        let mut lag = lags[0];
        lag.update(0.5, &FixedWingConfig::default());
        assert_eq!(lag, lags[1]);
    }

    /// The model of the module docs evaluated as it reads, with libm
    /// throughout: the bank angle lagged, its tangent taken.
    struct Reference {
        position_ned_m: Point3<f64>,
        speed_mps: f64,
        course_rad: f64,
        climb_rate_mps: f64,
        bank_rad: f64,
        air_velocity_ned_mps: Vector3<f64>,
    }

    impl Reference {
        fn step(&mut self, c: &FixedWingConfig, a: &Vector3<f64>, wind: &Vector3<f64>, dt: f64) {
            let g = STANDARD_GRAVITY_MPS2;
            let (sin_course, cos_course) = self.course_rad.sin_cos();
            let sin_path = self.climb_rate_mps / self.speed_mps;
            let cos_path = (1.0 - sin_path * sin_path).sqrt();
            let along = Vector3::new(cos_path * cos_course, cos_path * sin_course, -sin_path);
            let right = Vector3::new(-sin_course, cos_course, 0.0);
            let up = Vector3::new(-sin_path * cos_course, -sin_path * sin_course, -cos_path);
            let (mut a_along, mut a_right, mut a_up) = (a.dot(&along), a.dot(&right), a.dot(&up));
            let max_lateral = c.max_lateral_acceleration_mps2();
            if a_right.abs() > max_lateral {
                let scale = max_lateral / a_right.abs();
                (a_along, a_right, a_up) = (a_along * scale, a_right * scale, a_up * scale);
            }
            let lag = |from: f64, to: f64, tau: f64| to + (from - to) * (-dt / tau).exp();
            let speed_command = (self.speed_mps + a_along * c.speed_response_time_s)
                .clamp(c.min_speed_mps, c.max_speed_mps);
            let speed1 = lag(self.speed_mps, speed_command, c.speed_response_time_s);
            let max_bank = c.max_bank_deg.to_radians();
            let bank_command = (a_right / g).atan().clamp(-max_bank, max_bank);
            let bank1 = lag(self.bank_rad, bank_command, c.bank_response_time_s);
            let climb_command = (self.climb_rate_mps
                + a_up * cos_path * c.flight_path_response_time_s)
                .clamp(-c.max_descent_rate_mps, c.max_climb_rate_mps);
            let climb1 = lag(
                self.climb_rate_mps,
                climb_command,
                c.flight_path_response_time_s,
            );
            self.course_rad +=
                g * (0.5 * (self.bank_rad + bank1)).tan() / (0.5 * (self.speed_mps + speed1)) * dt;
            let horizontal1 = (speed1 * speed1 - climb1 * climb1).sqrt();
            let (sin1, cos1) = self.course_rad.sin_cos();
            let air1 = Vector3::new(horizontal1 * cos1, horizontal1 * sin1, -climb1);
            self.position_ned_m += ((self.air_velocity_ned_mps + air1) * 0.5 + wind) * dt;
            (self.speed_mps, self.bank_rad, self.climb_rate_mps) = (speed1, bank1, climb1);
            self.air_velocity_ned_mps = air1;
        }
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
        assert!((v.bank_rad() - bank).abs() < 1e-9);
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
        /// The step is the model of the module docs: within rounding of the
        /// reference evaluated with libm throughout, over turns, climbs,
        /// bank reversals and saturated commands, in a wind.
        #[test]
        fn steps_are_the_model_evaluated_with_libm(
            heading in -3.2f64..3.2,
            speed in 12.0f64..28.0,
            commands in proptest::collection::vec(
                (-40f64..40.0, -40f64..40.0, -10f64..10.0, 1usize..40), 1..12),
            dt in prop_oneof![Just(1.0 / 75.0), 0.002f64..0.2],
        ) {
            let c = FixedWingConfig::default();
            let wind = Vector3::new(3.0, -2.0, 0.5);
            let ground = Vector3::new(speed * heading.cos(), speed * heading.sin(), 0.0) + wind;
            let start = OwnshipState::new(Point3::new(10.0, -20.0, -100.0), ground);
            let mut v = FixedWing::try_new(c, &start, &wind).unwrap();
            let mut reference = Reference {
                position_ned_m: start.position_ned_m,
                speed_mps: v.airspeed_mps,
                course_rad: v.course_rad(),
                climb_rate_mps: 0.0,
                bank_rad: 0.0,
                air_velocity_ned_mps: ground - wind,
            };
            for (x, y, z, steps) in commands {
                let a = Vector3::new(x, y, z);
                for _ in 0..steps {
                    v.step(&a, &wind, dt);
                    reference.step(&c, &a, &wind, dt);
                }
                let s = v.ownship(&wind);
                let gap = (s.position_ned_m - reference.position_ned_m).norm();
                prop_assert!(gap < 1e-9 * (1.0 + reference.position_ned_m.coords.norm()), "{gap:e} m");
                let gap = (s.velocity_ned_mps - wind - reference.air_velocity_ned_mps).norm();
                prop_assert!(gap < 1e-9, "{gap:e} m/s");
                prop_assert!((v.bank_rad() - reference.bank_rad).abs() < 1e-10);
            }
        }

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
                prop_assert!(v.bank_rad().abs() <= c.max_bank_deg.to_radians() * (1.0 + tolerance));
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
