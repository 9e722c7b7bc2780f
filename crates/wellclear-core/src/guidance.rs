//! Optimal waypoint guidance (paper §2).
//!
//! The ownship is a double integrator in each axis (Eq. 1, Eq. 22). Minimising
//! the cost of Eq. 2 — terminal weights `m` on position and `n` on velocity plus
//! the control effort — gives linear state feedback `u = −K_p p − K_v v`
//! (Eq. 17) with time-varying gains (Eqs. 18–19). Its two limits are
//! proportional navigation (PN, Eq. 20) and optimal rendezvous (OR, Eq. 21).
//!
//! In 3D (§2.3) the forward speed is constant and uncontrolled, the time to go
//! comes from the forward distance (Eq. 23), and only the lateral and vertical
//! accelerations are commanded (Eq. 24).

use nalgebra::Vector3;

use crate::named::ParseNameError;
use crate::{OwnshipState, Waypoint};

/// Errors of the guidance law.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    /// A terminal weight is out of its domain (`m` in (0, ∞], `n` in [0, ∞]).
    #[error("terminal weight {name} = {value} is out of range ({expected})")]
    InvalidWeight {
        /// `"m"` or `"n"`.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The accepted range, in words.
        expected: &'static str,
    },
    /// The minimum time to go must be finite and strictly positive.
    #[error("minimum time to go must be finite and > 0, got {0} s")]
    InvalidMinimumTimeToGo(f64),
    /// A state or waypoint holds a NaN or an infinity.
    #[error("non-finite ownship state or waypoint")]
    NonFinite,
    /// The waypoint is not ahead: there is no positive forward closing speed,
    /// or the ownship has already passed it in x (Eq. 23 gives `t_go ≤ 0`).
    #[error("waypoint is not ahead of the ownship (time to go {time_to_go_s} s)")]
    NotAhead {
        /// The raw time to go of Eq. 23; `−∞` when there is no closing speed.
        time_to_go_s: f64,
    },
}

/// The terminal weights `m` (position) and `n` (velocity) of Eq. 2.
///
/// `m = ∞` and `n = 0` give PN; `m = n = ∞` give OR.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerminalWeights {
    m: f64,
    n: f64,
}

impl TerminalWeights {
    /// Validated weights: `m` in (0, ∞] and `n` in [0, ∞] (infinities allowed:
    /// they are the exact limits of Eqs. 20–21).
    pub fn try_new(m: f64, n: f64) -> Result<Self, GuidanceError> {
        if m.is_nan() || m <= 0.0 {
            return Err(GuidanceError::InvalidWeight {
                name: "m",
                value: m,
                expected: "0 < m <= inf",
            });
        }
        if n.is_nan() || n < 0.0 {
            return Err(GuidanceError::InvalidWeight {
                name: "n",
                value: n,
                expected: "0 <= n <= inf",
            });
        }
        Ok(Self { m, n })
    }

    /// Terminal position weight `m`.
    pub fn m(&self) -> f64 {
        self.m
    }

    /// Terminal velocity weight `n`.
    pub fn n(&self) -> f64 {
        self.n
    }
}

/// Feedback gains of Eq. 17: `u = −K_p p − K_v v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// `K_p`, in 1/s².
    pub position_per_s2: f64,
    /// `K_v`, in 1/s.
    pub velocity_per_s: f64,
}

/// A guidance law: the general optimal law or one of its limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GuidanceLaw {
    /// Proportional navigation, Eq. 20: intercept, `K_p = 3/t_go²`, `K_v = 3/t_go`.
    ProportionalNavigation,
    /// Optimal rendezvous, Eq. 21: `K_p = 6/t_go²`, `K_v = 4/t_go`.
    OptimalRendezvous,
    /// The general law of Eqs. 18–19 with finite or infinite weights.
    Optimal(TerminalWeights),
}

impl GuidanceLaw {
    /// The law's gains at `time_to_go_s` (> 0).
    ///
    /// ```
    /// use wellclear_core::guidance::GuidanceLaw;
    /// let g = GuidanceLaw::ProportionalNavigation.gains(10.0);
    /// assert_eq!((g.position_per_s2, g.velocity_per_s), (0.03, 0.3));
    /// let g = GuidanceLaw::OptimalRendezvous.gains(2.0);
    /// assert_eq!((g.position_per_s2, g.velocity_per_s), (1.5, 2.0));
    /// ```
    pub fn gains(&self, time_to_go_s: f64) -> Gains {
        let t = time_to_go_s;
        match self {
            Self::ProportionalNavigation => Gains {
                position_per_s2: 3.0 / (t * t),
                velocity_per_s: 3.0 / t,
            },
            Self::OptimalRendezvous => Gains {
                position_per_s2: 6.0 / (t * t),
                velocity_per_s: 4.0 / t,
            },
            Self::Optimal(weights) => optimal_gains(*weights, t),
        }
    }
}

/// `spn`, `sor` or `optimal(m=…, n=…)`, the weights in Rust's shortest
/// round-trip form (`inf` for infinity, exponent notation outside
/// [10⁻⁵, 10¹⁶) so that `m = 1e300` is not 301 digits): the name files,
/// reports and the command line use.
///
/// ```
/// use wellclear_core::guidance::{GuidanceLaw, TerminalWeights};
/// let law = |m, n| GuidanceLaw::Optimal(TerminalWeights::try_new(m, n).unwrap());
/// assert_eq!(law(1e300, 2.5e-9).to_string(), "optimal(m=1e300, n=2.5e-9)");
/// assert_eq!(law(1000.0, 0.0).to_string(), "optimal(m=1000, n=0)");
/// ```
impl std::fmt::Display for GuidanceLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ProportionalNavigation => f.write_str("spn"),
            Self::OptimalRendezvous => f.write_str("sor"),
            Self::Optimal(w) => {
                f.write_str("optimal(m=")?;
                write_weight(f, w.m)?;
                f.write_str(", n=")?;
                write_weight(f, w.n)?;
                f.write_str(")")
            }
        }
    }
}

/// One terminal weight, shortest round-trip digits; exponent notation for
/// very large or small magnitudes, where plain decimals run to hundreds of
/// digits.
fn write_weight(f: &mut std::fmt::Formatter<'_>, weight: f64) -> std::fmt::Result {
    let magnitude = weight.abs();
    if weight.is_finite() && weight != 0.0 && !(1e-5..1e16).contains(&magnitude) {
        write!(f, "{weight:e}")
    } else {
        write!(f, "{weight}")
    }
}

/// Parses what `Display` prints (spaces after the comma optional), so every
/// law round-trips exactly.
///
/// ```
/// use wellclear_core::guidance::{GuidanceLaw, TerminalWeights};
/// assert_eq!("sor".parse(), Ok(GuidanceLaw::OptimalRendezvous));
/// let law: GuidanceLaw = "optimal(m=inf, n=0.5)".parse().unwrap();
/// assert_eq!(law, GuidanceLaw::Optimal(TerminalWeights::try_new(f64::INFINITY, 0.5).unwrap()));
/// assert_eq!(law.to_string(), "optimal(m=inf, n=0.5)");
/// assert!("optimal(m=-1, n=0)".parse::<GuidanceLaw>().is_err());
/// ```
impl std::str::FromStr for GuidanceLaw {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let error = |reason: String| ParseNameError {
            kind: "guidance law",
            value: text.to_owned(),
            reason,
        };
        match text {
            "spn" => return Ok(Self::ProportionalNavigation),
            "sor" => return Ok(Self::OptimalRendezvous),
            _ => {}
        }
        let weights = text
            .strip_prefix("optimal(")
            .and_then(|rest| rest.strip_suffix(')'))
            .and_then(|inner| inner.split_once(','))
            .and_then(|(m, n)| {
                let m = m.trim().strip_prefix("m=")?.parse::<f64>().ok()?;
                let n = n.trim().strip_prefix("n=")?.parse::<f64>().ok()?;
                Some((m, n))
            })
            .ok_or_else(|| error(format!("expected {}", Self::FORMS)))?;
        TerminalWeights::try_new(weights.0, weights.1)
            .map(Self::Optimal)
            .map_err(|e| error(e.to_string()))
    }
}

impl GuidanceLaw {
    /// The accepted forms, in words, for messages and help.
    pub const FORMS: &'static str = "spn, sor or optimal(m=M, n=N)";
}

#[cfg(feature = "serde")]
impl serde::Serialize for GuidanceLaw {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for GuidanceLaw {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        crate::named::deserialize_from_str(deserializer)
    }
}

/// `G(q)` of Eq. 15: `(q³/3 + 1/m)(q + 1/n) − q⁴/4 = 1/(mn) + q/m + q³/(3n) + q⁴/12`.
///
/// The paper's expanded form prints `− q⁴/12`; expanding the product gives
/// `+ q⁴/12`, and only `+` reproduces the OR limit of Eq. 21. Infinite when
/// `n = 0`: the gains then use the limit directly (see [`optimal_gains`]).
///
/// ```
/// use wellclear_core::guidance::{g_function, TerminalWeights};
/// let w = TerminalWeights::try_new(2.0, 4.0).unwrap();
/// // (8/3 + 1/2)(2 + 1/4) − 16/4 = 3.125
/// assert!((g_function(2.0, w) - 3.125).abs() < 1e-12);
/// ```
pub fn g_function(q: f64, weights: TerminalWeights) -> f64 {
    let inv_m = 1.0 / weights.m;
    let inv_n = 1.0 / weights.n;
    inv_m * inv_n + q * inv_m + q.powi(3) * inv_n / 3.0 + q.powi(4) / 12.0
}

/// General optimal gains `K_p`, `K_v` of Eqs. 18–19 at `time_to_go_s`.
///
/// Evaluated in a form that stays finite for every weight in the domain of
/// [`TerminalWeights`]: numerator and `G` are multiplied by `n` when `n < 1`
/// (so `n = 0` is exact PN with finite `m`), and written in `1/n` otherwise
/// (so `n = ∞` is exact). `1/m = 0` when `m = ∞`.
///
/// ```
/// use wellclear_core::guidance::{optimal_gains, TerminalWeights};
/// // m = ∞, n = 0 is PN exactly (Eq. 20): K_p = 3/t², K_v = 3/t.
/// let pn = TerminalWeights::try_new(f64::INFINITY, 0.0).unwrap();
/// let g = optimal_gains(pn, 2.0);
/// assert!((g.position_per_s2 - 0.75).abs() < 1e-15 && (g.velocity_per_s - 1.5).abs() < 1e-15);
/// // m = n = ∞ is OR exactly (Eq. 21): K_p = 6/t², K_v = 4/t.
/// let or = TerminalWeights::try_new(f64::INFINITY, f64::INFINITY).unwrap();
/// let g = optimal_gains(or, 2.0);
/// assert!((g.position_per_s2 - 1.5).abs() < 1e-15 && (g.velocity_per_s - 2.0).abs() < 1e-15);
/// ```
pub fn optimal_gains(weights: TerminalWeights, time_to_go_s: f64) -> Gains {
    let t = time_to_go_s;
    let inv_m = 1.0 / weights.m;
    let n = weights.n;
    let (t2, t3, t4) = (t * t, t * t * t, t * t * t * t);
    if n < 1.0 {
        // n·G(t), n·(t/n + t²/2), n·(1/m + t²/n + t³/3)
        let g = inv_m * (1.0 + n * t) + t3 / 3.0 + n * t4 / 12.0;
        Gains {
            position_per_s2: (t + n * t2 / 2.0) / g,
            velocity_per_s: (n * inv_m + t2 + n * t3 / 3.0) / g,
        }
    } else {
        let inv_n = 1.0 / n;
        let g = inv_m * inv_n + inv_m * t + inv_n * t3 / 3.0 + t4 / 12.0;
        Gains {
            position_per_s2: (t * inv_n + t2 / 2.0) / g,
            velocity_per_s: (inv_m + t2 * inv_n + t3 / 3.0) / g,
        }
    }
}

/// Options of the guidance step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceOptions {
    /// Floor on the time to go in the gains, in s. PN and OR gains grow as
    /// `1/t_go²`; under the floor they are bounded by their value at the floor
    /// ([`floored_gains`]), so the command stays finite and the discrete loop
    /// stable.
    pub min_time_to_go_s: f64,
}

impl GuidanceOptions {
    /// Default floor on the time to go, in s; chosen by the sweep reported in
    /// the README ("Time-to-go floor").
    pub const DEFAULT_MIN_TIME_TO_GO_S: f64 = 2.0;

    /// Validated options.
    pub fn try_new(min_time_to_go_s: f64) -> Result<Self, GuidanceError> {
        let options = Self { min_time_to_go_s };
        options.validate()?;
        Ok(options)
    }

    /// Checks the floor's domain (finite, > 0).
    pub fn validate(&self) -> Result<(), GuidanceError> {
        if self.min_time_to_go_s.is_finite() && self.min_time_to_go_s > 0.0 {
            Ok(())
        } else {
            Err(GuidanceError::InvalidMinimumTimeToGo(self.min_time_to_go_s))
        }
    }
}

impl Default for GuidanceOptions {
    fn default() -> Self {
        Self {
            min_time_to_go_s: Self::DEFAULT_MIN_TIME_TO_GO_S,
        }
    }
}

/// Time to go to a waypoint, Eq. 23 written in the waypoint's frame:
/// `t_go = (x_W − x_A) / (v_x,A − v_x,W)`.
///
/// For a static waypoint this is exactly Eq. 23. For a waypoint that moves with
/// an obstacle the denominator is the forward closing speed. Returns `None`
/// when there is no positive closing speed.
///
/// ```
/// use wellclear_core::guidance::time_to_go_s;
/// assert_eq!(time_to_go_s(8000.0, 32.0), Some(250.0));
/// assert_eq!(time_to_go_s(100.0, 0.0), None);
/// ```
pub fn time_to_go_s(forward_distance_m: f64, closing_speed_mps: f64) -> Option<f64> {
    if closing_speed_mps > 0.0 && closing_speed_mps.is_finite() {
        let t = forward_distance_m / closing_speed_mps;
        t.is_finite().then_some(t)
    } else {
        None
    }
}

/// The gains of `law` at `time_to_go_s`, bounded below the floor.
///
/// Above `floor_s` these are the law's gains. Below it both gains are scaled
/// by one common factor `λ = min(1, K_p(f)/K_p(t), K_v(f)/K_v(t))`, so neither
/// exceeds its value at the floor while their ratio — and so the point the law
/// aims at, e.g. PN's zero-effort miss `p − v t_go` — is kept. On a collision
/// course with the waypoint the command therefore stays zero to the end,
/// instead of braking the lateral velocity as a plain `max(t_go, f)` would.
///
/// ```
/// use wellclear_core::guidance::{floored_gains, GuidanceLaw};
/// // PN at t = 0.5 s with a 1 s floor: K_p = 3/f², K_v = 3 t/f².
/// let g = floored_gains(&GuidanceLaw::ProportionalNavigation, 0.5, 1.0);
/// assert_eq!((g.position_per_s2, g.velocity_per_s), (3.0, 1.5));
/// ```
pub fn floored_gains(law: &GuidanceLaw, time_to_go_s: f64, floor_s: f64) -> Gains {
    if time_to_go_s >= floor_s {
        return law.gains(time_to_go_s);
    }
    let at_floor = law.gains(floor_s);
    let raw = law.gains(time_to_go_s);
    let scale = 1f64
        .min(at_floor.position_per_s2 / raw.position_per_s2)
        .min(at_floor.velocity_per_s / raw.velocity_per_s);
    Gains {
        position_per_s2: raw.position_per_s2 * scale,
        velocity_per_s: raw.velocity_per_s * scale,
    }
}

/// One guidance command, Eq. 24.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceCommand {
    /// Commanded acceleration, NED, m/s². The x component is always 0.
    pub acceleration_ned_mps2: Vector3<f64>,
    /// Time to go to the waypoint by Eq. 23, before the floor, in s.
    pub time_to_go_s: f64,
    /// The gains used ([`floored_gains`]).
    pub gains: Gains,
}

/// The 3D command of Eq. 24 that steers the ownship to `waypoint`:
/// `u = K_p [0, y_W − y_A, z_W − z_A] + K_v [0, −(v_y,A − v_y,W), −(v_z,A − v_z,W)]`.
///
/// The gains come from [`floored_gains`] with `t_go` from [`time_to_go_s`]
/// and the floor `options.min_time_to_go_s`. Errors when an input is non-finite or the
/// waypoint is not ahead (`t_go ≤ 0` or no closing speed); the command is then
/// never emitted, so it is always finite.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use wellclear_core::{guidance::*, OwnshipState, Waypoint};
/// let own = OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.5, 0.5));
/// let dest = Waypoint::fixed(Point3::new(8000.0, 250.0, -10.0));
/// let c = compute_command(&GuidanceLaw::ProportionalNavigation, &own, &dest,
///                         &GuidanceOptions::default()).unwrap();
/// assert_eq!(c.time_to_go_s, 250.0);
/// // u_y = 3/250² · 250 − 3/250 · 0.5 = 0.006 m/s²
/// assert!((c.acceleration_ned_mps2.y - 0.006).abs() < 1e-15);
/// assert_eq!(c.acceleration_ned_mps2.x, 0.0);
/// ```
pub fn compute_command(
    law: &GuidanceLaw,
    ownship: &OwnshipState,
    waypoint: &Waypoint,
    options: &GuidanceOptions,
) -> Result<GuidanceCommand, GuidanceError> {
    let relative_position_m = waypoint.position_ned_m - ownship.position_ned_m;
    let closing_velocity_mps = ownship.velocity_ned_mps - waypoint.velocity_ned_mps;
    let not_finite = || {
        !(relative_position_m.iter().all(|c| c.is_finite())
            && closing_velocity_mps.iter().all(|c| c.is_finite()))
    };
    // Inputs are only diagnosed on failure; the output is always checked.
    let Some(time_to_go_s) = time_to_go_s(relative_position_m.x, closing_velocity_mps.x) else {
        return Err(if not_finite() {
            GuidanceError::NonFinite
        } else {
            GuidanceError::NotAhead {
                time_to_go_s: f64::NEG_INFINITY,
            }
        });
    };
    if time_to_go_s <= 0.0 {
        return Err(GuidanceError::NotAhead { time_to_go_s });
    }
    command_with_time_to_go(
        law,
        &relative_position_m,
        &closing_velocity_mps,
        time_to_go_s,
        options,
    )
}

/// Eq. 24 given `time_to_go_s` (> 0, from [`time_to_go_s`] on the same
/// relative position and closing velocity), for callers that already hold
/// it. `relative_position_m` is the waypoint's position relative to the
/// ownship, `closing_velocity_mps` the ownship's velocity minus the
/// waypoint's.
#[inline]
pub(crate) fn command_with_time_to_go(
    law: &GuidanceLaw,
    relative_position_m: &Vector3<f64>,
    closing_velocity_mps: &Vector3<f64>,
    time_to_go_s: f64,
    options: &GuidanceOptions,
) -> Result<GuidanceCommand, GuidanceError> {
    let gains = floored_gains(law, time_to_go_s, options.min_time_to_go_s);
    let kp = gains.position_per_s2;
    let kv = gains.velocity_per_s;
    let acceleration_ned_mps2 = Vector3::new(
        0.0,
        kp * relative_position_m.y - kv * closing_velocity_mps.y,
        kp * relative_position_m.z - kv * closing_velocity_mps.z,
    );
    if !crate::all_finite(&acceleration_ned_mps2) {
        return Err(GuidanceError::NonFinite);
    }
    Ok(GuidanceCommand {
        acceleration_ned_mps2,
        time_to_go_s,
        gains,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2, Point3};
    use proptest::prelude::*;

    fn weights(m: f64, n: f64) -> TerminalWeights {
        TerminalWeights::try_new(m, n).unwrap()
    }

    #[test]
    fn general_gains_converge_to_pn_as_m_grows_and_n_shrinks() {
        for t in [0.5, 3.0, 60.0, 250.0] {
            let pn = GuidanceLaw::ProportionalNavigation.gains(t);
            let mut previous_error = f64::INFINITY;
            for k in [2, 4, 6, 8, 10, 12] {
                let big = 10f64.powi(k);
                let g = optimal_gains(weights(big, 1.0 / big), t);
                let error = ((g.position_per_s2 - pn.position_per_s2) / pn.position_per_s2)
                    .abs()
                    .max(((g.velocity_per_s - pn.velocity_per_s) / pn.velocity_per_s).abs());
                assert!(error < previous_error, "t={t} k={k}: not converging");
                previous_error = error;
            }
            assert!(previous_error < 1e-6, "t={t}: error {previous_error}");
        }
    }

    #[test]
    fn general_gains_converge_to_or_as_m_and_n_grow() {
        for t in [0.5, 3.0, 60.0, 250.0] {
            let or = GuidanceLaw::OptimalRendezvous.gains(t);
            let mut previous_error = f64::INFINITY;
            for k in [2, 4, 6, 8, 10, 12] {
                let big = 10f64.powi(k);
                let g = optimal_gains(weights(big, big), t);
                let error = ((g.position_per_s2 - or.position_per_s2) / or.position_per_s2)
                    .abs()
                    .max(((g.velocity_per_s - or.velocity_per_s) / or.velocity_per_s).abs());
                assert!(error < previous_error, "t={t} k={k}: not converging");
                previous_error = error;
            }
            assert!(previous_error < 1e-6, "t={t}: error {previous_error}");
        }
    }

    #[test]
    fn gains_match_eq_18_19_literally() {
        // Eqs. 18–19 with G of Eq. 15, evaluated as printed.
        let (m, n, t) = (0.7, 2.5, 4.0);
        let w = weights(m, n);
        let g = g_function(t, w);
        let kp = (t / n + t * t / 2.0) / g;
        let kv = (1.0 / m + t * t / n + t.powi(3) / 3.0) / g;
        let gains = optimal_gains(w, t);
        assert_relative_eq!(gains.position_per_s2, kp, max_relative = 1e-14);
        assert_relative_eq!(gains.velocity_per_s, kv, max_relative = 1e-14);
        // Both evaluation branches agree at n = 1.
        let a = optimal_gains(weights(m, 1.0 - 1e-15), t);
        let b = optimal_gains(weights(m, 1.0), t);
        assert_relative_eq!(a.position_per_s2, b.position_per_s2, max_relative = 1e-12);
    }

    #[test]
    fn law_names_are_parsed_strictly() {
        assert_eq!(
            GuidanceLaw::Optimal(weights(3.0, 0.5)).to_string(),
            "optimal(m=3, n=0.5)"
        );
        assert_eq!(
            "optimal(m=3,n=0.5)".parse(),
            Ok(GuidanceLaw::Optimal(weights(3.0, 0.5)))
        );
        for bad in [
            "",
            "SPN",
            "spn ",
            "pn",
            "optimal",
            "optimal()",
            "optimal(m=1)",
            "optimal(n=1, m=1)",
            "optimal(m=x, n=1)",
            "optimal(m=1, n=1",
            "optimal(m=nan, n=1)",
        ] {
            let e = bad.parse::<GuidanceLaw>().unwrap_err();
            assert_eq!(e.kind, "guidance law", "{bad:?}");
        }
        let e = "optimal(m=0, n=1)".parse::<GuidanceLaw>().unwrap_err();
        assert!(e.reason.contains("terminal weight m = 0"), "{e}");
        let e = "rendezvous".parse::<GuidanceLaw>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid guidance law \"rendezvous\": expected spn, sor or optimal(m=M, n=N)"
        );
    }

    #[test]
    fn weights_outside_domain_are_rejected() {
        assert!(TerminalWeights::try_new(0.0, 1.0).is_err());
        assert!(TerminalWeights::try_new(f64::NAN, 1.0).is_err());
        assert!(TerminalWeights::try_new(1.0, -1.0).is_err());
        assert!(TerminalWeights::try_new(1.0, f64::NAN).is_err());
        assert!(TerminalWeights::try_new(f64::INFINITY, 0.0).is_ok());
        assert!(GuidanceOptions::try_new(0.0).is_err());
        assert!(GuidanceOptions::try_new(f64::NAN).is_err());
    }

    /// Integrates the Riccati equation of the LQ problem of Eq. 2 backwards
    /// from `S(t_f) = diag(m, n)`; the optimal feedback is `K = Bᵀ S`, so
    /// `K_p = S₁₂`, `K_v = S₂₂`. This checks Eqs. 15–19 independently of the
    /// paper's algebra.
    fn riccati_gains(m: f64, n: f64, t_go: f64) -> (f64, f64) {
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let bbt = Matrix2::new(0.0, 0.0, 0.0, 1.0);
        // dS/dτ (τ = time to go) = AᵀS + SA − S B Bᵀ S
        let f = |s: &Matrix2<f64>| a.transpose() * s + s * a - s * bbt * s;
        let steps = 20_000;
        let h = t_go / steps as f64;
        let mut s = Matrix2::new(m, 0.0, 0.0, n);
        for _ in 0..steps {
            let k1 = f(&s);
            let k2 = f(&(s + k1 * (h / 2.0)));
            let k3 = f(&(s + k2 * (h / 2.0)));
            let k4 = f(&(s + k3 * h));
            s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        (s[(0, 1)], s[(1, 1)])
    }

    #[test]
    fn gains_solve_the_riccati_equation() {
        for (m, n, t) in [
            (1.0, 1.0, 2.0),
            (5.0, 0.1, 3.0),
            (0.3, 4.0, 1.5),
            (2.0, 0.0, 2.0),
        ] {
            let (kp, kv) = riccati_gains(m, n, t);
            let g = optimal_gains(weights(m, n), t);
            assert_relative_eq!(g.position_per_s2, kp, max_relative = 1e-8);
            assert_relative_eq!(g.velocity_per_s, kv, max_relative = 1e-8);
        }
    }

    #[test]
    fn command_zero_on_the_collision_course_to_a_fixed_waypoint() {
        let own = OwnshipState::new(Point3::new(0.0, 0.0, 0.0), Vector3::new(30.0, 3.0, -1.5));
        let wp = Waypoint::fixed(Point3::new(300.0, 30.0, -15.0));
        let c = compute_command(
            &GuidanceLaw::ProportionalNavigation,
            &own,
            &wp,
            &GuidanceOptions::default(),
        )
        .unwrap();
        assert_relative_eq!(c.acceleration_ned_mps2.norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn command_uses_the_floor_near_the_waypoint() {
        let own = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
        let wp = Waypoint::fixed(Point3::new(0.01, 1.0, 0.0));
        let options = GuidanceOptions::try_new(0.5).unwrap();
        let c = compute_command(&GuidanceLaw::ProportionalNavigation, &own, &wp, &options).unwrap();
        assert_relative_eq!(c.time_to_go_s, 0.001, max_relative = 1e-12);
        assert_relative_eq!(c.gains.position_per_s2, 12.0, max_relative = 1e-12);
        assert_relative_eq!(c.gains.velocity_per_s, 0.012, max_relative = 1e-9);
        assert_relative_eq!(c.acceleration_ned_mps2.y, 12.0, max_relative = 1e-12);
    }

    #[test]
    fn command_rejects_waypoints_behind_and_non_finite_states() {
        let law = GuidanceLaw::ProportionalNavigation;
        let options = GuidanceOptions::default();
        let own = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
        let behind = Waypoint::fixed(Point3::new(-5.0, 0.0, 0.0));
        assert!(matches!(
            compute_command(&law, &own, &behind, &options),
            Err(GuidanceError::NotAhead { .. })
        ));
        let receding = Waypoint {
            position_ned_m: Point3::new(50.0, 0.0, 0.0),
            velocity_ned_mps: Vector3::new(20.0, 0.0, 0.0),
        };
        assert!(matches!(
            compute_command(&law, &own, &receding, &options),
            Err(GuidanceError::NotAhead { .. })
        ));
        let nan = Waypoint::fixed(Point3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(
            compute_command(&law, &own, &nan, &options),
            Err(GuidanceError::NonFinite)
        );
    }

    proptest! {
        #[test]
        fn optimal_gains_are_finite_and_positive(
            log_m in -6.0f64..12.0, log_n in -6.0f64..12.0, t in 1e-3f64..1e4,
        ) {
            for (m, n) in [
                (10f64.powf(log_m), 10f64.powf(log_n)),
                (f64::INFINITY, 10f64.powf(log_n)),
                (10f64.powf(log_m), 0.0),
                (10f64.powf(log_m), f64::INFINITY),
            ] {
                let g = optimal_gains(weights(m, n), t);
                prop_assert!(g.position_per_s2.is_finite() && g.position_per_s2 > 0.0);
                prop_assert!(g.velocity_per_s.is_finite() && g.velocity_per_s > 0.0);
            }
        }

        #[test]
        fn every_law_round_trips_through_its_name(
            log_m in -300.0f64..300.0, log_n in -300.0f64..300.0,
            m_inf in any::<bool>(), n_special in 0u8..4,
        ) {
            let m = if m_inf { f64::INFINITY } else { 10f64.powf(log_m) };
            let n = match n_special {
                0 => 0.0,
                1 => f64::INFINITY,
                _ => 10f64.powf(log_n),
            };
            for law in [
                GuidanceLaw::ProportionalNavigation,
                GuidanceLaw::OptimalRendezvous,
                GuidanceLaw::Optimal(weights(m, n)),
            ] {
                let text = law.to_string();
                // Exponent notation keeps extreme weights short.
                prop_assert!(text.len() <= 64, "{}", text);
                let back: GuidanceLaw = text.parse().unwrap();
                prop_assert_eq!(back, law, "{}", text);
                if let (GuidanceLaw::Optimal(a), GuidanceLaw::Optimal(b)) = (back, law) {
                    prop_assert_eq!(a.m().to_bits(), b.m().to_bits());
                    prop_assert_eq!(a.n().to_bits(), b.n().to_bits());
                }
            }
        }

        #[test]
        fn command_is_always_finite(
            x in -1e5f64..1e5, y in -1e5f64..1e5, z in -1e5f64..1e5,
            vx in -100f64..100.0, vy in -100f64..100.0, vz in -100f64..100.0,
            floor in 1e-3f64..10.0,
        ) {
            let own = OwnshipState::new(Point3::origin(), Vector3::new(vx, vy, vz));
            let wp = Waypoint::fixed(Point3::new(x, y, z));
            let options = GuidanceOptions::try_new(floor).unwrap();
            for law in [GuidanceLaw::ProportionalNavigation, GuidanceLaw::OptimalRendezvous,
                        GuidanceLaw::Optimal(weights(3.0, 0.5))] {
                if let Ok(c) = compute_command(&law, &own, &wp, &options) {
                    prop_assert!(c.acceleration_ned_mps2.iter().all(|a| a.is_finite()));
                    prop_assert!(c.time_to_go_s > 0.0);
                }
            }
        }
    }
}
