//! The wind the ownship flies in: a constant mean plus gusts, each axis a
//! first-order Gauss–Markov process (the Dryden model's low-frequency
//! form: correlation time `L / V` for a gust length `L` flown through at
//! airspeed `V`), seeded. The vehicle models fly through this air
//! ([`wellclear_core::vehicle`]); separations are measured over ground.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The wind's stream of the run's seed: the sensors' streams are
/// `(sensor << 32) | target` with fewer than 2³¹ sensors, so this one is
/// never theirs.
pub const WIND_STREAM: u64 = u64::MAX;

/// Slowest airspeed the gusts' correlation time is computed at, m/s (a
/// hovering multirotor would otherwise see a frozen gust).
const MIN_GUST_AIRSPEED_MPS: f64 = 1.0;

/// A scenario's wind. In files (a scenario's `[wind]`, the Monte Carlo's
/// `wind`): `velocity_mps` (the mean, exactly three numbers),
/// `gust_sigma_mps` and `gust_length_m`, each defaulting to still air.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindConfig {
    /// Mean wind, NED, m/s (the velocity of the air over ground).
    #[serde(rename = "velocity_mps", with = "vector_as_array")]
    pub mean_ned_mps: Vector3<f64>,
    /// Standard deviation of the gusts on each axis, m/s (0: none).
    pub gust_sigma_mps: f64,
    /// Gust length scale `L`, m. Default 533.4 m (1750 ft, MIL-F-8785C's
    /// scale above 2000 ft).
    pub gust_length_m: f64,
}

impl Default for WindConfig {
    /// Still air.
    fn default() -> Self {
        Self {
            mean_ned_mps: Vector3::zeros(),
            gust_sigma_mps: 0.0,
            gust_length_m: 533.4,
        }
    }
}

impl WindConfig {
    /// No wind at all: the simulator then flies the paper's still air.
    pub fn is_still(&self) -> bool {
        self.mean_ned_mps == Vector3::zeros() && self.gust_sigma_mps == 0.0
    }
}

/// A vector as the array of its three components, read with its length
/// checked ([`wellclear_core::exact_array`]).
mod vector_as_array {
    use nalgebra::Vector3;

    pub(super) fn serialize<S: serde::Serializer>(
        vector: &Vector3<f64>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&[vector.x, vector.y, vector.z], serializer)
    }

    pub(super) fn deserialize<'de, D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Vector3<f64>, D::Error> {
        wellclear_core::exact_array::deserialize::<D, f64, 3>(deserializer).map(Vector3::from)
    }
}

/// The wind of a run in progress.
#[derive(Clone, Debug)]
pub(crate) struct Wind {
    config: WindConfig,
    gust_ned_mps: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Wind {
    /// The wind of `config` at t = 0, its gust drawn from the process's
    /// stationary distribution, with stream [`WIND_STREAM`] of `seed`.
    pub(crate) fn new(config: WindConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(WIND_STREAM);
        let mut wind = Self {
            config,
            gust_ned_mps: Vector3::zeros(),
            rng,
        };
        let sigma = config.gust_sigma_mps;
        if sigma > 0.0 {
            wind.gust_ned_mps = wind.normal3() * sigma;
        }
        wind
    }

    fn normal3(&mut self) -> Vector3<f64> {
        let mut draw = || -> f64 { StandardNormal.sample(&mut self.rng) };
        Vector3::new(draw(), draw(), draw())
    }

    /// The air's velocity over ground now, NED, m/s.
    pub(crate) fn now_ned_mps(&self) -> Vector3<f64> {
        self.config.mean_ned_mps + self.gust_ned_mps
    }

    /// Advances the gusts by `dt_s` for an aircraft at `airspeed_mps`
    /// (exact discretisation: `g ← a g + σ √(1 − a²) n`, `a = e^(−dt V / L)`).
    pub(crate) fn advance(&mut self, airspeed_mps: f64, dt_s: f64) {
        let sigma = self.config.gust_sigma_mps;
        if sigma == 0.0 {
            return;
        }
        let speed = airspeed_mps.max(MIN_GUST_AIRSPEED_MPS);
        let a = (-dt_s * speed / self.config.gust_length_m).exp();
        let n = self.normal3();
        self.gust_ned_mps = self.gust_ned_mps * a + n * (sigma * (1.0 - a * a).sqrt());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gusty() -> WindConfig {
        WindConfig {
            mean_ned_mps: Vector3::new(3.0, -4.0, 0.0),
            gust_sigma_mps: 2.0,
            gust_length_m: 200.0,
        }
    }

    #[test]
    fn gusts_have_their_sigma_and_correlation_time() {
        let mut wind = Wind::new(gusty(), 11);
        let (dt, speed) = (0.1, 20.0);
        // Correlation time L / V = 10 s: samples 1 s (10 steps) apart
        // correlate by e^(−0.1) = 0.905.
        let steps = 400_000;
        let mut last = [0.0; 10];
        let (mut sum2, mut lag) = (0.0, 0.0);
        for k in 0..steps {
            wind.advance(speed, dt);
            let g = wind.now_ned_mps().y + 4.0;
            sum2 += g * g;
            if k >= 10 {
                lag += g * last[k % 10];
            }
            last[k % 10] = g;
        }
        let sigma = (sum2 / steps as f64).sqrt();
        assert!((sigma - 2.0).abs() < 0.1, "{sigma}");
        let correlation = lag / sum2;
        assert!(
            (correlation - (-0.1f64).exp()).abs() < 0.02,
            "{correlation}"
        );
    }

    #[test]
    fn the_same_seed_blows_the_same_gusts() {
        let (mut a, mut b, mut c) = (
            Wind::new(gusty(), 5),
            Wind::new(gusty(), 5),
            Wind::new(gusty(), 6),
        );
        for _ in 0..100 {
            a.advance(15.0, 0.05);
            b.advance(15.0, 0.05);
            c.advance(15.0, 0.05);
        }
        assert_eq!(a.now_ned_mps(), b.now_ned_mps());
        assert_ne!(a.now_ned_mps(), c.now_ned_mps());
    }

    #[test]
    fn a_mean_wind_without_gusts_is_constant() {
        let config = WindConfig {
            gust_sigma_mps: 0.0,
            ..gusty()
        };
        assert!(!config.is_still() && WindConfig::default().is_still());
        let mut wind = Wind::new(config, 1);
        wind.advance(10.0, 1.0);
        assert_eq!(wind.now_ned_mps(), Vector3::new(3.0, -4.0, 0.0));
    }
}
