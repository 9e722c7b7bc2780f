//! The ownship's flight dynamics: how a guidance command becomes motion.
//!
//! Three models, named by [`VehicleModel`]:
//!
//! - [`VehicleModel::DoubleIntegrator`]: the paper's unbounded point mass
//!   (`p̈ = u`), integrated exactly for a command held over the step;
//! - [`VehicleModel::Multirotor`]: a point mass whose acceleration follows
//!   the command with a first-order lag, inside acceleration, speed and
//!   climb/descent-rate limits ([`MultirotorConfig`]);
//! - [`VehicleModel::FixedWing`]: coordinated turns through a lagged bank
//!   angle (lateral acceleration `g tan φ`), airspeed and flight-path angle
//!   with first-order responses, inside speed and climb/descent-rate limits
//!   ([`FixedWingConfig`]).
//!
//! Every model flies through the air: it holds its velocity relative to the
//! air mass, and its ground velocity is that plus the wind at the step (an
//! argument: the wind model, with its random gusts, lives above the core).
//! Positions are world NED over ground, m.
//!
//! Commands are shaped to the limits by scaling the whole commanded
//! acceleration, so that a saturated command keeps the avoidance's
//! direction, and a state at a limit does not wind up (the multirotor's
//! lagged acceleration loses its component pushing past a speed limit; the
//! fixed-wing's commands are limits on bank, speed and climb rate, which
//! its first-order responses approach and never pass).

mod fixed_wing;
mod multirotor;

pub use fixed_wing::{FixedWing, FixedWingConfig};
pub use multirotor::{Multirotor, MultirotorConfig};

use nalgebra::{Point3, Vector3};

use crate::assessment::LateralLimits;
use crate::named::{Named, name_traits};
use crate::{OwnshipState, all_finite};

/// Standard gravity, m/s² (the fixed-wing's turn: `a_lat = g tan φ`).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// Which flight dynamics the ownship has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VehicleModel {
    /// The paper's unbounded double integrator.
    #[default]
    DoubleIntegrator,
    /// A multirotor: lagged acceleration inside its limits.
    Multirotor,
    /// A fixed-wing aircraft: coordinated turns, speed and climb limits.
    FixedWing,
}

impl Named for VehicleModel {
    const KIND: &'static str = "vehicle model";
    const ALL: &'static [Self] = &[Self::DoubleIntegrator, Self::Multirotor, Self::FixedWing];

    fn name(self) -> &'static str {
        match self {
            Self::DoubleIntegrator => "double-integrator",
            Self::Multirotor => "multirotor",
            Self::FixedWing => "fixed-wing",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(VehicleModel);

/// What the guidance asks of the vehicle for the next step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VehicleCommand {
    /// An acceleration over ground, world NED, m/s² (the planner's output).
    Acceleration(Vector3<f64>),
    /// A velocity over ground, world NED, m/s, reached with the vehicle's
    /// response (an autopilot's velocity set-point). The double integrator
    /// takes it as the acceleration that reaches it within one step.
    Velocity(Vector3<f64>),
}

/// A vehicle setting that no vehicle can have, or a state outside the
/// vehicle's envelope. `key` is the setting's name in a scenario's
/// `[vehicle]` table.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum VehicleError {
    /// A setting outside its range.
    #[error("{key} = {value}: {reason}")]
    Setting {
        /// The setting.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The initial state cannot be flown by the vehicle.
    #[error("initial {quantity} {value} is outside the vehicle's envelope: {reason}")]
    Envelope {
        /// What is out (`"airspeed (m/s)"`).
        quantity: &'static str,
        /// Its value.
        value: f64,
        /// The limit it breaks.
        reason: &'static str,
    },
}

/// Relative margin of the envelope checks of an initial state: a state
/// exactly on a limit, rounded, is inside.
pub(crate) const ENVELOPE_MARGIN: f64 = 1e-9;

/// The initial climb rate (m/s, up positive) within the climb and descent
/// limits (to [`ENVELOPE_MARGIN`]).
pub(crate) fn check_vertical_rate(
    climb_rate_mps: f64,
    max_climb_rate_mps: f64,
    max_descent_rate_mps: f64,
) -> Result<(), VehicleError> {
    if climb_rate_mps > max_climb_rate_mps * (1.0 + ENVELOPE_MARGIN) {
        return Err(VehicleError::Envelope {
            quantity: "climb rate (m/s)",
            value: climb_rate_mps,
            reason: "above max_climb_rate_mps",
        });
    }
    if -climb_rate_mps > max_descent_rate_mps * (1.0 + ENVELOPE_MARGIN) {
        return Err(VehicleError::Envelope {
            quantity: "descent rate (m/s)",
            value: -climb_rate_mps,
            reason: "above max_descent_rate_mps",
        });
    }
    Ok(())
}

/// `Ok` when `value` is finite and positive.
pub(crate) fn check_positive(key: &'static str, value: f64) -> Result<(), VehicleError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(VehicleError::Setting {
            key,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// `e^(−dt/τ)` for a first-order response, and the mean over the step of
/// `e^(−t/τ)`, `τ/dt (1 − e^(−dt/τ))`, kept for the last step length (the
/// simulation's step is constant, and `exp` would be a third of a step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Decay {
    dt_s: f64,
    factor: f64,
    mean: f64,
}

impl Decay {
    pub(crate) const fn new() -> Self {
        Self {
            dt_s: 0.0,
            factor: 1.0,
            mean: 1.0,
        }
    }

    /// `(e^(−dt/τ), τ/dt (1 − e^(−dt/τ)))`, recomputed when `dt_s` changed.
    #[inline]
    pub(crate) fn factors(&mut self, dt_s: f64, time_constant_s: f64) -> (f64, f64) {
        if dt_s != self.dt_s {
            self.dt_s = dt_s;
            // `exp_m1` keeps the mean exact for steps far shorter than τ.
            let m1 = (-dt_s / time_constant_s).exp_m1();
            self.factor = 1.0 + m1;
            self.mean = -m1 * time_constant_s / dt_s;
        }
        (self.factor, self.mean)
    }
}

/// The paper's point mass, `p̈ = u`, without limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleIntegrator {
    position_ned_m: Point3<f64>,
    air_velocity_ned_mps: Vector3<f64>,
}

impl DoubleIntegrator {
    /// The vehicle in `state` (ground velocity) with `wind_ned_mps`.
    pub fn new(state: &OwnshipState, wind_ned_mps: &Vector3<f64>) -> Self {
        Self {
            position_ned_m: state.position_ned_m,
            air_velocity_ned_mps: state.velocity_ned_mps - wind_ned_mps,
        }
    }

    /// One step of `dt_s` under `acceleration` (exact for a constant
    /// acceleration and wind: `p + v dt + u dt²/2`, `v + u dt`); the
    /// acceleration flown is `acceleration` itself.
    ///
    /// ```
    /// # use nalgebra::{Point3, Vector3};
    /// # use wellclear_core::OwnshipState;
    /// # use wellclear_core::vehicle::DoubleIntegrator;
    /// let still = Vector3::zeros();
    /// let start = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
    /// let mut v = DoubleIntegrator::new(&start, &still);
    /// v.step(&Vector3::new(0.0, 2.0, 0.0), &still, 1.0);
    /// assert_eq!(v.ownship(&still).position_ned_m, Point3::new(10.0, 1.0, 0.0));
    /// assert_eq!(v.ownship(&still).velocity_ned_mps, Vector3::new(10.0, 2.0, 0.0));
    /// ```
    #[inline]
    pub fn step(&mut self, acceleration: &Vector3<f64>, wind_ned_mps: &Vector3<f64>, dt_s: f64) {
        let ground = self.air_velocity_ned_mps + wind_ned_mps;
        // Summed left to right, as the simulator always has: the paper's
        // reproduction depends on the last bit.
        self.position_ned_m =
            self.position_ned_m + ground * dt_s + acceleration * (0.5 * dt_s * dt_s);
        self.air_velocity_ned_mps += acceleration * dt_s;
    }

    /// Position and ground velocity in `wind_ned_mps`.
    pub fn ownship(&self, wind_ned_mps: &Vector3<f64>) -> OwnshipState {
        OwnshipState::new(
            self.position_ned_m,
            self.air_velocity_ned_mps + wind_ned_mps,
        )
    }

    /// [`Self::step`] in still air, and the state it reaches (the paper's
    /// flight, whose Monte Carlo counts every instruction of a step: no
    /// wind to add).
    #[inline]
    pub fn step_in_still_air(&mut self, acceleration: &Vector3<f64>, dt_s: f64) -> OwnshipState {
        self.position_ned_m = self.position_ned_m
            + self.air_velocity_ned_mps * dt_s
            + acceleration * (0.5 * dt_s * dt_s);
        self.air_velocity_ned_mps += acceleration * dt_s;
        OwnshipState::new(self.position_ned_m, self.air_velocity_ned_mps)
    }
}

/// The settings of a vehicle, one variant per [`VehicleModel`]. With the
/// `serde` feature: a table of `model` (the model's name) and that model's
/// settings, each defaulted, a key of another model refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum VehicleConfig {
    /// [`DoubleIntegrator`] (no settings).
    DoubleIntegrator,
    /// [`MultirotorConfig`].
    Multirotor(MultirotorConfig),
    /// [`FixedWingConfig`].
    FixedWing(FixedWingConfig),
}

impl VehicleConfig {
    /// The model's default settings.
    pub fn default_of(model: VehicleModel) -> Self {
        match model {
            VehicleModel::DoubleIntegrator => Self::DoubleIntegrator,
            VehicleModel::Multirotor => Self::Multirotor(MultirotorConfig::default()),
            VehicleModel::FixedWing => Self::FixedWing(FixedWingConfig::default()),
        }
    }

    /// Which model these settings are for.
    pub fn model(&self) -> VehicleModel {
        match self {
            Self::DoubleIntegrator => VehicleModel::DoubleIntegrator,
            Self::Multirotor(_) => VehicleModel::Multirotor,
            Self::FixedWing(_) => VehicleModel::FixedWing,
        }
    }

    /// The climb and descent rate limits, `None` for the double integrator
    /// (which has none).
    ///
    /// ```
    /// # use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
    /// let rates = VehicleConfig::default_of(VehicleModel::Multirotor)
    ///     .vertical_rate_limits()
    ///     .unwrap();
    /// assert_eq!((rates.max_climb_rate_mps, rates.max_descent_rate_mps), (3.0, 1.5));
    /// assert!(VehicleConfig::DoubleIntegrator.vertical_rate_limits().is_none());
    /// ```
    pub fn vertical_rate_limits(&self) -> Option<VerticalRateLimits> {
        match self {
            Self::DoubleIntegrator => None,
            Self::Multirotor(c) => Some(VerticalRateLimits {
                max_climb_rate_mps: c.max_climb_rate_mps,
                max_descent_rate_mps: c.max_descent_rate_mps,
            }),
            Self::FixedWing(c) => Some(VerticalRateLimits {
                max_climb_rate_mps: c.max_climb_rate_mps,
                max_descent_rate_mps: c.max_descent_rate_mps,
            }),
        }
    }

    /// The largest horizontal acceleration across the path and its
    /// response time, `None` for the double integrator (which has no
    /// limits): what [`SafeTime::Maneuver`](crate::assessment::SafeTime::Maneuver)
    /// times the maneuver with. A fixed-wing turns through its bank, so its
    /// limit is `g tan(max_bank)` reached with the bank's response.
    ///
    /// ```
    /// # use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
    /// let fixed_wing = VehicleConfig::default_of(VehicleModel::FixedWing).lateral_limits().unwrap();
    /// assert!((fixed_wing.max_acceleration_mps2 - 21.030).abs() < 1e-3); // 65° bank
    /// assert_eq!(fixed_wing.response_time_s, 0.5);
    /// let multirotor = VehicleConfig::default_of(VehicleModel::Multirotor).lateral_limits().unwrap();
    /// assert_eq!(multirotor.max_acceleration_mps2, 5.0);
    /// assert!(VehicleConfig::DoubleIntegrator.lateral_limits().is_none());
    /// ```
    pub fn lateral_limits(&self) -> Option<LateralLimits> {
        match self {
            Self::DoubleIntegrator => None,
            Self::Multirotor(c) => Some(LateralLimits {
                max_acceleration_mps2: c.max_horizontal_acceleration_mps2,
                response_time_s: c.response_time_s,
            }),
            Self::FixedWing(c) => Some(LateralLimits {
                max_acceleration_mps2: c.max_lateral_acceleration_mps2(),
                response_time_s: c.bank_response_time_s,
            }),
        }
    }

    /// The range of speeds, `None` for the double integrator (which has no
    /// limits): a multirotor from hovering to its top horizontal speed
    /// (taken for the whole velocity: conservative when it climbs), a
    /// fixed-wing between its minimum and maximum airspeeds.
    ///
    /// ```
    /// # use wellclear_core::vehicle::{VehicleConfig, VehicleModel};
    /// let fixed_wing = VehicleConfig::default_of(VehicleModel::FixedWing).speed_limits().unwrap();
    /// assert_eq!((fixed_wing.min_speed_mps, fixed_wing.max_speed_mps), (10.0, 30.0));
    /// let multirotor = VehicleConfig::default_of(VehicleModel::Multirotor).speed_limits().unwrap();
    /// assert_eq!((multirotor.min_speed_mps, multirotor.max_speed_mps), (0.0, 12.0));
    /// assert!(VehicleConfig::DoubleIntegrator.speed_limits().is_none());
    /// ```
    pub fn speed_limits(&self) -> Option<SpeedLimits> {
        match self {
            Self::DoubleIntegrator => None,
            Self::Multirotor(c) => Some(SpeedLimits {
                min_speed_mps: 0.0,
                max_speed_mps: c.max_speed_mps,
            }),
            Self::FixedWing(c) => Some(SpeedLimits {
                min_speed_mps: c.min_speed_mps,
                max_speed_mps: c.max_speed_mps,
            }),
        }
    }

    /// The first setting out of its range, if any.
    pub fn validate(&self) -> Result<(), VehicleError> {
        match self {
            Self::DoubleIntegrator => Ok(()),
            Self::Multirotor(c) => c.validate(),
            Self::FixedWing(c) => c.validate(),
        }
    }
}

/// A vehicle's range of speeds through the air, m/s (`0 ≤ min < max`):
/// what [`AvoidanceSpeed::WithinLimits`](crate::steering::AvoidanceSpeed::WithinLimits)
/// chooses its speed in (over ground: exact in still air).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedLimits {
    /// Smallest speed, m/s (0 for a vehicle that can hover).
    pub min_speed_mps: f64,
    /// Largest speed, m/s.
    pub max_speed_mps: f64,
}

impl SpeedLimits {
    /// No limits at all (the double integrator's): `[0, ∞)`.
    pub const NONE: Self = Self {
        min_speed_mps: 0.0,
        max_speed_mps: f64::INFINITY,
    };
}

/// A vehicle's largest climb and descent rates, m/s (both > 0): what
/// [`Arrival::Paced`](crate::planner::Arrival::Paced) keeps to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerticalRateLimits {
    /// Largest climb rate, m/s.
    pub max_climb_rate_mps: f64,
    /// Largest descent rate, m/s.
    pub max_descent_rate_mps: f64,
}

/// A vehicle of any model, flying.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Vehicle {
    /// [`DoubleIntegrator`].
    DoubleIntegrator(DoubleIntegrator),
    /// [`Multirotor`].
    Multirotor(Multirotor),
    /// [`FixedWing`].
    FixedWing(FixedWing),
}

impl Vehicle {
    /// The vehicle of `config` in `state` (ground velocity) and
    /// `wind_ned_mps`; errors for invalid settings, a non-finite state or a
    /// state outside the envelope.
    pub fn try_new(
        config: &VehicleConfig,
        state: &OwnshipState,
        wind_ned_mps: &Vector3<f64>,
    ) -> Result<Self, VehicleError> {
        config.validate()?;
        if !(state.is_finite() && all_finite(wind_ned_mps)) {
            return Err(VehicleError::Envelope {
                quantity: "state",
                value: f64::NAN,
                reason: "not finite",
            });
        }
        Ok(match config {
            VehicleConfig::DoubleIntegrator => {
                Self::DoubleIntegrator(DoubleIntegrator::new(state, wind_ned_mps))
            }
            VehicleConfig::Multirotor(c) => {
                Self::Multirotor(Multirotor::try_new(*c, state, wind_ned_mps)?)
            }
            VehicleConfig::FixedWing(c) => {
                Self::FixedWing(FixedWing::try_new(*c, state, wind_ned_mps)?)
            }
        })
    }

    /// One step of `dt_s` (> 0) under `command` in `wind_ned_mps` (held over
    /// the step); returns the acceleration flown, m/s²: the command itself
    /// for the double integrator, which flies it exactly, the change of the
    /// air velocity over the step divided by `dt_s` for the others. A
    /// non-finite command is flown as no command (zero acceleration, or the
    /// current velocity), so nothing non-finite enters the state.
    // Inlined into the simulator's step, which LTO had left calling it
    // (0.8 % of a fixed-wing encounter's instructions, 0.7 % of a
    // multirotor's).
    #[inline(always)]
    pub fn step(
        &mut self,
        command: &VehicleCommand,
        wind_ned_mps: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let acceleration = match command {
            VehicleCommand::Acceleration(a) if all_finite(a) => *a,
            VehicleCommand::Velocity(v) if all_finite(v) => {
                let ground_velocity = self.ownship(wind_ned_mps).velocity_ned_mps;
                (v - ground_velocity) / self.velocity_response_time_s(dt_s)
            }
            _ => Vector3::zeros(),
        };
        match self {
            Self::DoubleIntegrator(v) => {
                v.step(&acceleration, wind_ned_mps, dt_s);
                acceleration
            }
            Self::Multirotor(v) => v.step(&acceleration, wind_ned_mps, dt_s),
            Self::FixedWing(v) => v.step(&acceleration, wind_ned_mps, dt_s),
        }
    }

    /// The time a velocity command is reached in: the model's response time
    /// (the fixed-wing's speed response), one step for the double
    /// integrator.
    fn velocity_response_time_s(&self, dt_s: f64) -> f64 {
        match self {
            Self::DoubleIntegrator(_) => dt_s,
            Self::Multirotor(v) => v.config().response_time_s,
            Self::FixedWing(v) => v.config().speed_response_time_s,
        }
    }

    /// Position and ground velocity in `wind_ned_mps`: what the planner and
    /// the monitor see.
    #[inline]
    pub fn ownship(&self, wind_ned_mps: &Vector3<f64>) -> OwnshipState {
        match self {
            Self::DoubleIntegrator(v) => v.ownship(wind_ned_mps),
            Self::Multirotor(v) => v.ownship(wind_ned_mps),
            Self::FixedWing(v) => v.ownship(wind_ned_mps),
        }
    }

    /// The model.
    pub fn model(&self) -> VehicleModel {
        match self {
            Self::DoubleIntegrator(_) => VehicleModel::DoubleIntegrator,
            Self::Multirotor(_) => VehicleModel::Multirotor,
            Self::FixedWing(_) => VehicleModel::FixedWing,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[cfg(feature = "serde")]
    #[test]
    fn settings_read_as_a_table_of_model_and_keys() {
        let read = |text: &str| serde_json::from_str::<VehicleConfig>(text);
        let fixed_wing = read(r#"{"model": "fixed-wing", "max_bank_deg": 45.0}"#).unwrap();
        assert_eq!(
            fixed_wing,
            VehicleConfig::FixedWing(FixedWingConfig {
                max_bank_deg: 45.0,
                ..FixedWingConfig::default()
            })
        );
        assert_eq!(
            read(r#"{"model": "double-integrator"}"#).unwrap(),
            VehicleConfig::DoubleIntegrator
        );
        let error = read(r#"{"model": "multirotor", "max_bank_deg": 45.0}"#).unwrap_err();
        assert!(
            error.to_string().contains("unknown field `max_bank_deg`"),
            "{error}"
        );
        assert!(read(r#"{"model": "blimp"}"#).is_err());
        for model in VehicleModel::ALL {
            let config = VehicleConfig::default_of(*model);
            let text = serde_json::to_string(&config).unwrap();
            assert!(text.contains(&format!("\"model\":\"{model}\"")), "{text}");
            assert_eq!(read(&text).unwrap(), config);
        }
    }

    #[test]
    fn models_have_one_name_each() {
        for model in VehicleModel::ALL {
            assert_eq!(model.to_string().parse::<VehicleModel>(), Ok(*model));
            assert_eq!(VehicleConfig::default_of(*model).model(), *model);
        }
        let e = "helicopter".parse::<VehicleModel>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid vehicle model \"helicopter\": expected double-integrator, multirotor or fixed-wing"
        );
    }

    /// The double integrator is the simulator's exact propagation, bit for
    /// bit, in still air (what keeps the paper's reproduction unchanged).
    #[test]
    fn double_integrator_is_the_exact_propagation() {
        let start = OwnshipState::new(Point3::new(1.0, 2.0, 3.0), Vector3::new(32.0, 0.5, 0.5));
        let still = Vector3::zeros();
        let mut v = DoubleIntegrator::new(&start, &still);
        let u = Vector3::new(0.0, 2.0, -4.0);
        let dt = 1.0 / 15.0;
        v.step(&u, &still, dt);
        let expected_p = start.position_ned_m + start.velocity_ned_mps * dt + u * (0.5 * dt * dt);
        let expected_v = start.velocity_ned_mps + u * dt;
        assert_eq!(v.ownship(&still), OwnshipState::new(expected_p, expected_v));
    }

    /// An airspeed every model's default envelope holds, m/s.
    fn cruise_mps(model: VehicleModel) -> f64 {
        match model {
            VehicleModel::Multirotor => 10.0,
            _ => 15.0,
        }
    }

    #[test]
    fn the_still_air_step_is_the_step_without_wind() {
        let start = OwnshipState::new(Point3::new(1.0, 2.0, 3.0), Vector3::new(32.0, -0.5, 0.5));
        let still = Vector3::zeros();
        let (mut a, mut b) = (
            DoubleIntegrator::new(&start, &still),
            DoubleIntegrator::new(&start, &still),
        );
        for k in 0..100 {
            let u = Vector3::new(0.0, (k as f64).sin(), -(k as f64).cos());
            a.step(&u, &still, 1.0 / 75.0);
            let reached = b.step_in_still_air(&u, 1.0 / 75.0);
            assert_eq!(a.ownship(&still), reached);
        }
    }

    #[test]
    fn wind_carries_every_model_over_ground() {
        let wind = Vector3::new(0.0, 5.0, 0.0);
        for model in VehicleModel::ALL {
            let speed = cruise_mps(*model);
            // Ground velocity: the airspeed north plus the wind.
            let start = OwnshipState::new(Point3::origin(), Vector3::new(speed, 5.0, 0.0));
            let mut v =
                Vehicle::try_new(&VehicleConfig::default_of(*model), &start, &wind).unwrap();
            for _ in 0..100 {
                v.step(&VehicleCommand::Acceleration(Vector3::zeros()), &wind, 0.1);
            }
            let s = v.ownship(&wind);
            let expected = Point3::new(10.0 * speed, 50.0, 0.0);
            assert!(
                (s.position_ned_m - expected).amax() < 1e-9,
                "{model}: {s:?}"
            );
            assert!(
                (s.velocity_ned_mps - Vector3::new(speed, 5.0, 0.0)).amax() < 1e-12,
                "{model}"
            );
        }
    }

    #[test]
    fn non_finite_commands_are_flown_as_none() {
        let still = Vector3::zeros();
        for model in VehicleModel::ALL {
            let start =
                OwnshipState::new(Point3::origin(), Vector3::new(cruise_mps(*model), 0.0, 0.0));
            let mut v =
                Vehicle::try_new(&VehicleConfig::default_of(*model), &start, &still).unwrap();
            v.step(
                &VehicleCommand::Acceleration(Vector3::new(f64::NAN, 0.0, 1.0)),
                &still,
                0.1,
            );
            v.step(
                &VehicleCommand::Velocity(Vector3::new(0.0, f64::INFINITY, 0.0)),
                &still,
                0.1,
            );
            let s = v.ownship(&still);
            assert!(s.is_finite(), "{model}");
            assert!(
                (s.velocity_ned_mps - start.velocity_ned_mps).amax() < 1e-12,
                "{model}"
            );
        }
    }

    #[test]
    fn a_velocity_command_is_reached() {
        let still = Vector3::zeros();
        for model in VehicleModel::ALL {
            let speed = cruise_mps(*model);
            let start = OwnshipState::new(Point3::origin(), Vector3::new(speed, 0.0, 0.0));
            // A quarter turn to the right, slower, climbing 1 m/s.
            let target = Vector3::new(0.3 * speed, 0.9 * speed, -1.0);
            let mut v =
                Vehicle::try_new(&VehicleConfig::default_of(*model), &start, &still).unwrap();
            for _ in 0..600 {
                v.step(&VehicleCommand::Velocity(target), &still, 0.1);
            }
            let reached = v.ownship(&still).velocity_ned_mps;
            assert!((reached - target).amax() < 0.05, "{model}: {reached}");
        }
    }
}
