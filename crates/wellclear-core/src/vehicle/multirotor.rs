//! A multirotor: a point mass whose acceleration follows the command with a
//! first-order lag, inside acceleration, horizontal-speed and
//! climb/descent-rate limits.

use nalgebra::{Point3, Vector3};

use super::{Decay, ENVELOPE_MARGIN, VehicleError, check_positive, check_vertical_rate};
use crate::OwnshipState;

/// A multirotor's limits and response. Defaults: PX4's multicopter
/// position-controller defaults (`src/modules/mc_pos_control`, parameter
/// files `multicopter_*_params.yaml`), a typical quadcopter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct MultirotorConfig {
    /// Time constant of the acceleration's response to a command, s.
    /// Default 0.67 s: `(1 + D)/P` of PX4's horizontal velocity loop
    /// (`MPC_XY_VEL_P_ACC` = 1.8, `MPC_XY_VEL_D_ACC` = 0.2).
    pub response_time_s: f64,
    /// Largest horizontal acceleration, m/s². Default 5 (`MPC_ACC_HOR_MAX`).
    pub max_horizontal_acceleration_mps2: f64,
    /// Largest vertical acceleration, up or down, m/s². Default 3
    /// (`MPC_ACC_DOWN_MAX`; `MPC_ACC_UP_MAX` is 4: the smaller of the two).
    pub max_vertical_acceleration_mps2: f64,
    /// Largest horizontal speed through the air, m/s. Default 12
    /// (`MPC_XY_VEL_MAX`).
    pub max_speed_mps: f64,
    /// Largest climb rate, m/s. Default 3 (`MPC_Z_VEL_MAX_UP`).
    pub max_climb_rate_mps: f64,
    /// Largest descent rate, m/s. Default 1.5 (`MPC_Z_VEL_MAX_DN`).
    pub max_descent_rate_mps: f64,
}

impl Default for MultirotorConfig {
    fn default() -> Self {
        Self {
            response_time_s: 0.67,
            max_horizontal_acceleration_mps2: 5.0,
            max_vertical_acceleration_mps2: 3.0,
            max_speed_mps: 12.0,
            max_climb_rate_mps: 3.0,
            max_descent_rate_mps: 1.5,
        }
    }
}

impl MultirotorConfig {
    /// The first setting that is not finite and positive.
    pub fn validate(&self) -> Result<(), VehicleError> {
        check_positive("response_time_s", self.response_time_s)?;
        check_positive(
            "max_horizontal_acceleration_mps2",
            self.max_horizontal_acceleration_mps2,
        )?;
        check_positive(
            "max_vertical_acceleration_mps2",
            self.max_vertical_acceleration_mps2,
        )?;
        check_positive("max_speed_mps", self.max_speed_mps)?;
        check_positive("max_climb_rate_mps", self.max_climb_rate_mps)?;
        check_positive("max_descent_rate_mps", self.max_descent_rate_mps)
    }

    /// `acceleration` scaled down as a whole (its direction kept) until
    /// its horizontal and vertical parts are inside the limits.
    ///
    /// ```
    /// # use nalgebra::Vector3;
    /// # use wellclear_core::vehicle::MultirotorConfig;
    /// let limits = MultirotorConfig::default(); // 5 m/s² horizontal, 3 vertical
    /// let a = limits.shape(&Vector3::new(0.0, 10.0, -3.0));
    /// assert_eq!(a, Vector3::new(0.0, 5.0, -1.5));
    /// ```
    #[inline]
    pub fn shape(&self, acceleration: &Vector3<f64>) -> Vector3<f64> {
        // Not `hypot` (a third of a step): an overflowing square gives a
        // scale of zero, no command, which is what such a number deserves.
        let horizontal = (acceleration.x * acceleration.x + acceleration.y * acceleration.y).sqrt();
        let vertical = acceleration.z.abs();
        let mut scale: f64 = 1.0;
        if horizontal > self.max_horizontal_acceleration_mps2 {
            scale = self.max_horizontal_acceleration_mps2 / horizontal;
        }
        if vertical * scale > self.max_vertical_acceleration_mps2 {
            scale = self.max_vertical_acceleration_mps2 / vertical;
        }
        acceleration * scale
    }
}

/// A multirotor flying (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multirotor {
    config: MultirotorConfig,
    position_ned_m: Point3<f64>,
    air_velocity_ned_mps: Vector3<f64>,
    /// The acceleration the lag has reached, m/s².
    acceleration_ned_mps2: Vector3<f64>,
    decay: Decay,
}

impl Multirotor {
    /// The multirotor of `config` in `state` (ground velocity, no
    /// acceleration yet) and `wind_ned_mps`; errors for a state outside the
    /// speed and climb limits (to 1e-9 relative).
    pub fn try_new(
        config: MultirotorConfig,
        state: &OwnshipState,
        wind_ned_mps: &Vector3<f64>,
    ) -> Result<Self, VehicleError> {
        config.validate()?;
        let air = state.velocity_ned_mps - wind_ned_mps;
        let margin = 1.0 + ENVELOPE_MARGIN;
        let horizontal = air.x.hypot(air.y);
        if horizontal > config.max_speed_mps * margin {
            return Err(VehicleError::Envelope {
                quantity: "horizontal airspeed (m/s)",
                value: horizontal,
                reason: "above max_speed_mps",
            });
        }
        check_vertical_rate(
            -air.z,
            config.max_climb_rate_mps,
            config.max_descent_rate_mps,
        )?;
        Ok(Self {
            config,
            position_ned_m: state.position_ned_m,
            air_velocity_ned_mps: air,
            acceleration_ned_mps2: Vector3::zeros(),
            decay: Decay::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &MultirotorConfig {
        &self.config
    }

    /// One step of `dt_s` under the commanded `acceleration`, shaped to the
    /// limits ([`MultirotorConfig::shape`]); the lag is exact for a command
    /// held over the step, the velocity is kept inside the speed and
    /// climb/descent limits (clamped, and the lagged acceleration's part
    /// pushing past a clamped limit dropped, so it does not wind up).
    /// Returns the acceleration flown, `Δv / dt_s`, m/s².
    pub fn step(
        &mut self,
        acceleration: &Vector3<f64>,
        wind_ned_mps: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let c = &self.config;
        let commanded = c.shape(acceleration);
        let (decay, mean_fraction) = self.decay.factors(dt_s, c.response_time_s);
        let start = self.acceleration_ned_mps2;
        // a(t) = a_c + (a₀ − a_c) e^(−t/τ): its mean over the step, and its
        // end.
        let mean = commanded + (start - commanded) * mean_fraction;
        let mut end = commanded + (start - commanded) * decay;
        let v0 = self.air_velocity_ned_mps;
        let mut v1 = v0 + mean * dt_s;
        // The speed limits, as projections (which never lengthen the
        // velocity's change, so the acceleration flown stays in its limits).
        let horizontal = (v1.x * v1.x + v1.y * v1.y).sqrt();
        if horizontal > c.max_speed_mps {
            let scale = c.max_speed_mps / horizontal;
            v1.x *= scale;
            v1.y *= scale;
            let outward = (end.x * v1.x + end.y * v1.y) / c.max_speed_mps;
            if outward > 0.0 {
                end.x -= outward * v1.x / c.max_speed_mps;
                end.y -= outward * v1.y / c.max_speed_mps;
            }
        }
        if v1.z < -c.max_climb_rate_mps {
            v1.z = -c.max_climb_rate_mps;
            end.z = end.z.max(0.0);
        } else if v1.z > c.max_descent_rate_mps {
            v1.z = c.max_descent_rate_mps;
            end.z = end.z.min(0.0);
        }
        self.position_ned_m += ((v0 + v1) * 0.5 + wind_ned_mps) * dt_s;
        self.air_velocity_ned_mps = v1;
        self.acceleration_ned_mps2 = end;
        (v1 - v0) / dt_s
    }

    /// Position and ground velocity in `wind_ned_mps`.
    pub fn ownship(&self, wind_ned_mps: &Vector3<f64>) -> OwnshipState {
        OwnshipState::new(
            self.position_ned_m,
            self.air_velocity_ned_mps + wind_ned_mps,
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn hovering() -> Multirotor {
        let state = OwnshipState::new(Point3::origin(), Vector3::zeros());
        Multirotor::try_new(MultirotorConfig::default(), &state, &Vector3::zeros()).unwrap()
    }

    #[test]
    fn the_acceleration_follows_the_command_with_its_time_constant() {
        let mut v = hovering();
        let still = Vector3::zeros();
        let command = Vector3::new(2.0, 0.0, 0.0);
        // One time constant in 67 steps of 10 ms: 1 − 1/e of the command.
        for _ in 0..67 {
            v.step(&command, &still, 0.01);
        }
        let reached = v.acceleration_ned_mps2.x / 2.0;
        assert!(
            (reached - (1.0 - (-1.0f64).exp())).abs() < 1e-9,
            "{reached}"
        );
        // The velocity is the integral of the lagged acceleration:
        // a_c (t − τ (1 − e^(−t/τ))).
        let t = 0.67;
        let expected = 2.0 * (t - 0.67 * (1.0 - (-1.0f64).exp()));
        assert!((v.air_velocity_ned_mps.x - expected).abs() < 1e-9);
    }

    #[test]
    fn speed_limits_hold_and_do_not_wind_up() {
        let mut v = hovering();
        let still = Vector3::zeros();
        for _ in 0..200 {
            v.step(&Vector3::new(10.0, 10.0, -10.0), &still, 0.1);
        }
        let s = v.ownship(&still).velocity_ned_mps;
        assert!((s.x.hypot(s.y) - 12.0).abs() < 1e-9);
        assert!((s.z + 3.0).abs() < 1e-12);
        // Wound up, reversing would first have to unwind the pushed-past
        // acceleration and would stay at the limits for several steps:
        // without wind-up it slows down at once, by the lag's first step
        // (the mean of the lag over 0.1 s is 7 % of the command: of
        // (−3, −3, 3) m/s², shaped, 0.03 m/s horizontally, 0.02 vertically).
        v.step(&Vector3::new(-10.0, -10.0, 10.0), &still, 0.1);
        let after = v.ownship(&still).velocity_ned_mps;
        assert!(after.x.hypot(after.y) < 12.0 - 0.025, "{after}");
        assert!(after.z > -3.0 + 0.015, "{after}");
    }

    #[test]
    fn an_initial_state_outside_the_envelope_is_refused() {
        let config = MultirotorConfig::default();
        let still = Vector3::zeros();
        for (velocity, quantity) in [
            ([13.0, 0.0, 0.0], "horizontal airspeed (m/s)"),
            ([0.0, 0.0, -3.5], "climb rate (m/s)"),
            ([0.0, 0.0, 2.0], "descent rate (m/s)"),
        ] {
            let state = OwnshipState::new(Point3::origin(), Vector3::from(velocity));
            match Multirotor::try_new(config, &state, &still) {
                Err(VehicleError::Envelope { quantity: q, .. }) => assert_eq!(q, quantity),
                other => panic!("{velocity:?}: {other:?}"),
            }
        }
        let bad = MultirotorConfig {
            response_time_s: 0.0,
            ..config
        };
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "response_time_s = 0: must be finite and > 0"
        );
    }

    proptest! {
        /// Whatever the commands, the acceleration flown (the change of
        /// velocity over the step) and the velocity stay inside the limits.
        #[test]
        fn limits_are_never_exceeded(
            commands in proptest::collection::vec(
                (-1e4f64..1e4, -1e4f64..1e4, -1e4f64..1e4, 0.001f64..1.0), 1..60),
        ) {
            let mut v = hovering();
            let c = *v.config();
            let still = Vector3::zeros();
            for (x, y, z, dt) in commands {
                let before = v.ownship(&still).velocity_ned_mps;
                v.step(&Vector3::new(x, y, z), &still, dt);
                let after = v.ownship(&still).velocity_ned_mps;
                let flown = (after - before) / dt;
                let tolerance = 1e-9;
                prop_assert!(flown.x.hypot(flown.y) <= c.max_horizontal_acceleration_mps2 * (1.0 + tolerance));
                prop_assert!(flown.z.abs() <= c.max_vertical_acceleration_mps2 * (1.0 + tolerance));
                prop_assert!(after.x.hypot(after.y) <= c.max_speed_mps * (1.0 + tolerance));
                prop_assert!(-after.z <= c.max_climb_rate_mps * (1.0 + tolerance));
                prop_assert!(after.z <= c.max_descent_rate_mps * (1.0 + tolerance));
            }
        }
    }
}
