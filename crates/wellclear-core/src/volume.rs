//! Standard well-clear volumes and near mid-air collisions, as instantaneous
//! tests on a relative state and as conflict intervals over a lookahead for
//! straight-line (constant-velocity) projection.
//!
//! - **NMAC**: horizontal distance < 500 ft (152.4 m) and vertical distance
//!   < 100 ft (30.48 m).
//! - **ASTM F3442** sUAS well clear: a cylinder, horizontal < 2000 ft
//!   (609.6 m) and vertical < 250 ft (76.2 m).
//! - **DO-365 DWC**, Phase I, no sensor-uncertainty mitigation:
//!   DTHR = 4000 ft (1219.2 m), ZTHR = 450 ft (137.16 m), TTHR = 35 s,
//!   TCOA = 0, with the modified tau
//!   `τ_mod = (DTHR² − ‖s‖²) / (s·v)` for converging `s·v < 0`.
//!
//! `s`, `v` are the horizontal (north, east) relative position and velocity
//! of the intruder with respect to the ownship (intruder − ownship for both,
//! the crate's convention); `s_z`, `v_z` the vertical ones. Conflict
//! intervals are computed in closed form from quadratics: each volume's
//! horizontal and vertical violation sets along a straight line are single
//! intervals, and the conflict is their intersection with `[0, lookahead]`.

use nalgebra::{Vector2, Vector3};

use crate::enum_map::EnumMap;
use crate::named::{Named, name_traits};

/// Feet to metres.
pub const FT_M: f64 = 0.3048;

/// Errors of the well-clear queries.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum VolumeError {
    /// The relative state holds a NaN or an infinity.
    #[error("non-finite relative state")]
    NonFinite,
    /// The lookahead must be finite and ≥ 0.
    #[error("lookahead {0} s must be finite and >= 0")]
    InvalidLookahead(f64),
}

/// The relative state of an intruder with respect to the ownship, NED.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativeState {
    /// Intruder position minus ownship position, NED, m.
    pub position_ned_m: Vector3<f64>,
    /// Intruder velocity minus ownship velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
}

impl RelativeState {
    /// The relative state of `intruder` seen from `ownship` (positions in m,
    /// velocities in m/s, NED).
    #[inline]
    pub fn between(
        ownship_position_ned_m: &Vector3<f64>,
        ownship_velocity_ned_mps: &Vector3<f64>,
        intruder_position_ned_m: &Vector3<f64>,
        intruder_velocity_ned_mps: &Vector3<f64>,
    ) -> Self {
        Self {
            position_ned_m: intruder_position_ned_m - ownship_position_ned_m,
            velocity_ned_mps: intruder_velocity_ned_mps - ownship_velocity_ned_mps,
        }
    }

    /// Horizontal relative position `s`, m.
    #[inline]
    pub fn horizontal_position_m(&self) -> Vector2<f64> {
        Vector2::new(self.position_ned_m.x, self.position_ned_m.y)
    }

    /// Horizontal relative velocity `v`, m/s.
    #[inline]
    pub fn horizontal_velocity_mps(&self) -> Vector2<f64> {
        Vector2::new(self.velocity_ned_mps.x, self.velocity_ned_mps.y)
    }

    /// The state projected `dt_s` ahead at constant velocity.
    pub fn projected(&self, dt_s: f64) -> Self {
        Self {
            position_ned_m: self.position_ned_m + self.velocity_ned_mps * dt_s,
            velocity_ned_mps: self.velocity_ned_mps,
        }
    }

    /// Horizontal distance, m.
    #[inline]
    pub fn horizontal_distance_m(&self) -> f64 {
        self.horizontal_position_m().norm()
    }

    /// Vertical distance, m.
    #[inline]
    pub fn vertical_distance_m(&self) -> f64 {
        self.position_ned_m.z.abs()
    }

    fn is_finite(&self) -> bool {
        self.position_ned_m.iter().all(|c| c.is_finite())
            && self.velocity_ned_mps.iter().all(|c| c.is_finite())
    }
}

/// A cylinder: violated when the horizontal distance is below `radius_m` and
/// the vertical distance below `half_height_m` (both strict).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Horizontal radius, m.
    pub radius_m: f64,
    /// Vertical half-height, m.
    pub half_height_m: f64,
}

impl Cylinder {
    /// NMAC: 500 ft horizontal, 100 ft vertical.
    pub const NMAC: Self = Self {
        radius_m: 500.0 * FT_M,
        half_height_m: 100.0 * FT_M,
    };
    /// ASTM F3442 sUAS well clear: 2000 ft horizontal, 250 ft vertical.
    pub const ASTM_F3442: Self = Self {
        radius_m: 2000.0 * FT_M,
        half_height_m: 250.0 * FT_M,
    };
}

/// DO-365 DWC thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Do365Thresholds {
    /// Horizontal distance threshold DTHR, m.
    pub dthr_m: f64,
    /// Vertical distance threshold ZTHR, m.
    pub zthr_m: f64,
    /// Modified-tau threshold TTHR, s.
    pub tthr_s: f64,
    /// Time to co-altitude threshold TCOA, s.
    pub tcoa_s: f64,
}

impl Do365Thresholds {
    /// Phase I, no sensor-uncertainty mitigation: 4000 ft, 450 ft, 35 s, 0 s.
    pub const PHASE_1: Self = Self {
        dthr_m: 4000.0 * FT_M,
        zthr_m: 450.0 * FT_M,
        tthr_s: 35.0,
        tcoa_s: 0.0,
    };
}

impl Default for Do365Thresholds {
    fn default() -> Self {
        Self::PHASE_1
    }
}

/// A well-clear volume (or the NMAC volume).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Volume {
    /// A plain cylinder (NMAC, ASTM F3442).
    Cylinder(Cylinder),
    /// The DO-365 DWC with modified tau.
    Do365(Do365Thresholds),
}

/// The standards wellclear knows. Adding one is a variant here, its name,
/// event and volume below; every result per standard ([`PerStandard`]) gets
/// its slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Standard {
    /// Near mid-air collision.
    Nmac,
    /// ASTM F3442 sUAS well clear.
    AstmF3442,
    /// DO-365 DWC Phase I.
    Do365,
}

impl Named for Standard {
    const KIND: &'static str = "standard";
    /// In report order, smallest volume first.
    const ALL: &'static [Self] = &[Self::Nmac, Self::AstmF3442, Self::Do365];

    /// Command-line, file and report name: `nmac`, `astm-f3442`, `do365`.
    fn name(self) -> &'static str {
        match self {
            Self::Nmac => "nmac",
            Self::AstmF3442 => "astm-f3442",
            Self::Do365 => "do365",
        }
    }

    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(Standard);

impl Standard {
    /// The standard's volume.
    #[inline(always)]
    pub fn volume(self) -> Volume {
        match self {
            Self::Nmac => Volume::Cylinder(Cylinder::NMAC),
            Self::AstmF3442 => Volume::Cylinder(Cylinder::ASTM_F3442),
            Self::Do365 => Volume::Do365(Do365Thresholds::PHASE_1),
        }
    }

    /// The event of entering the volume, as reports print it.
    pub fn event(self) -> &'static str {
        match self {
            Self::Nmac => "NMAC",
            Self::AstmF3442 => "LoWC ASTM F3442",
            Self::Do365 => "LoWC DO-365",
        }
    }

    /// A standard whose volume contains this one's (NMAC lies inside the
    /// F3442 cylinder): a monitor that tests the outer volume first need
    /// only test this one while the outer one is violated.
    #[inline(always)]
    pub fn inside(self) -> Option<Standard> {
        match self {
            Self::Nmac => Some(Self::AstmF3442),
            Self::AstmF3442 | Self::Do365 => None,
        }
    }
}

/// One `T` per [`Standard`], e.g. whether a run violated each volume.
pub type PerStandard<T> = EnumMap<Standard, T, { <Standard as Named>::ALL.len() }>;

/// A closed time interval `[time_in_s, time_out_s]`, s from now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConflictInterval {
    /// First time of violation, s.
    pub time_in_s: f64,
    /// Last time of violation, s.
    pub time_out_s: f64,
}

/// Whether the volume is violated now.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::volume::{test_violation, RelativeState, Standard};
/// let r = RelativeState { position_ned_m: Vector3::new(100.0, 0.0, 20.0), velocity_ned_mps: Vector3::zeros() };
/// assert!(test_violation(&Standard::Nmac.volume(), &r));
/// let r = RelativeState { position_ned_m: Vector3::new(160.0, 0.0, 20.0), ..r };
/// assert!(!test_violation(&Standard::Nmac.volume(), &r));
/// assert!(test_violation(&Standard::AstmF3442.volume(), &r));
/// ```
#[inline]
pub fn test_violation(volume: &Volume, state: &RelativeState) -> bool {
    match volume {
        Volume::Cylinder(c) => {
            let s = state.horizontal_position_m();
            s.norm_squared() < c.radius_m * c.radius_m
                && state.position_ned_m.z.abs() < c.half_height_m
        }
        Volume::Do365(t) => do365_horizontal_now(t, state) && do365_vertical_now(t, state),
    }
}

/// DO-365 horizontal test: `‖s‖ ≤ DTHR`, or `d_cpa ≤ DTHR` and
/// `0 ≤ τ_mod ≤ TTHR` (τ_mod defined only when `s·v < 0`).
#[inline]
fn do365_horizontal_now(t: &Do365Thresholds, state: &RelativeState) -> bool {
    let s = state.horizontal_position_m();
    let v = state.horizontal_velocity_mps();
    let d2 = t.dthr_m * t.dthr_m;
    let s2 = s.norm_squared();
    if s2 <= d2 {
        return true;
    }
    let sv = s.dot(&v);
    if !(sv < 0.0) {
        return false;
    }
    let v2 = v.norm_squared();
    // Converging, so the horizontal CPA is ahead: t = −s·v/‖v‖² > 0 and
    // d_cpa² = ‖s‖² − (s·v)²/‖v‖². Outside the circle τ_mod > 0; both tests
    // are multiplied out (v2 > 0, s·v < 0) to spare the divisions of this
    // per-step check: d_cpa ≤ DTHR ⇔ ‖s‖²‖v‖² − (s·v)² ≤ DTHR²‖v‖², and
    // τ_mod ≤ TTHR ⇔ DTHR² − ‖s‖² ≥ TTHR (s·v).
    s2 * v2 - sv * sv <= d2 * v2 && d2 - s2 >= t.tthr_s * sv
}

/// DO-365 vertical test: `|s_z| ≤ ZTHR`, or `s_z·v_z < 0` and
/// `|s_z| ≤ ZTHR + |v_z|·TCOA`.
#[inline]
fn do365_vertical_now(t: &Do365Thresholds, state: &RelativeState) -> bool {
    let sz = state.position_ned_m.z;
    let vz = state.velocity_ned_mps.z;
    sz.abs() <= t.zthr_m || (sz * vz < 0.0 && sz.abs() <= t.zthr_m + vz.abs() * t.tcoa_s)
}

/// A time interval on the real line (possibly unbounded), or empty.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    const ALL: Span = Span {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    fn intersect(self, other: Span) -> Option<Span> {
        let lo = self.lo.max(other.lo);
        let hi = self.hi.min(other.hi);
        (lo <= hi).then_some(Span { lo, hi })
    }
}

/// `{t : a t² + b t + c ≤ 0}` for `a ≥ 0`, as one interval (it is convex).
fn quadratic_sublevel(a: f64, b: f64, c: f64) -> Option<Span> {
    if a == 0.0 {
        if b == 0.0 {
            return (c <= 0.0).then_some(Span::ALL);
        }
        let root = -c / b;
        return Some(if b > 0.0 {
            Span {
                lo: f64::NEG_INFINITY,
                hi: root,
            }
        } else {
            Span {
                lo: root,
                hi: f64::INFINITY,
            }
        });
    }
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return None;
    }
    // Numerically stable roots.
    let q = -0.5 * (b + b.signum() * discriminant.sqrt());
    let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    Some(Span {
        lo: r1.min(r2),
        hi: r1.max(r2),
    })
}

/// `{t : ‖s + v t‖² ≤ r²}` in the horizontal plane.
fn inside_circle(s: &Vector2<f64>, v: &Vector2<f64>, radius: f64) -> Option<Span> {
    quadratic_sublevel(
        v.norm_squared(),
        2.0 * s.dot(v),
        s.norm_squared() - radius * radius,
    )
}

/// `{t : |s_z + v_z t| ≤ h}`.
fn inside_slab(sz: f64, vz: f64, h: f64) -> Option<Span> {
    if vz == 0.0 {
        return (sz.abs() <= h).then_some(Span::ALL);
    }
    let a = (-h - sz) / vz;
    let b = (h - sz) / vz;
    Some(Span {
        lo: a.min(b),
        hi: a.max(b),
    })
}

/// DO-365 horizontal violation set along the straight line: empty when the
/// horizontal miss distance exceeds DTHR; otherwise from the earlier of the
/// entry into the DTHR circle and the entry into `τ_mod ≤ TTHR` (the roots of
/// `‖s(t)‖² + TTHR s(t)·v − DTHR² = 0`) to the exit from the circle.
fn do365_horizontal_span(t: &Do365Thresholds, s: &Vector2<f64>, v: &Vector2<f64>) -> Option<Span> {
    let circle = inside_circle(s, v, t.dthr_m)?;
    let v2 = v.norm_squared();
    if v2 == 0.0 {
        return Some(circle);
    }
    let sv = s.dot(v);
    let tau_region = quadratic_sublevel(
        v2,
        2.0 * sv + t.tthr_s * v2,
        s.norm_squared() + t.tthr_s * sv - t.dthr_m * t.dthr_m,
    );
    let lo = tau_region.map_or(circle.lo, |r| r.lo.min(circle.lo));
    Some(Span { lo, hi: circle.hi })
}

/// DO-365 vertical violation set: the ZTHR slab, entered TCOA earlier.
fn do365_vertical_span(t: &Do365Thresholds, sz: f64, vz: f64) -> Option<Span> {
    let slab = inside_slab(sz, vz, t.zthr_m)?;
    Some(Span {
        lo: slab.lo - t.tcoa_s,
        hi: slab.hi,
    })
}

/// The conflict interval over `[0, lookahead_s]` for straight-line projection
/// of `state`: `Ok(None)` when there is no violation in the window.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::volume::{compute_conflict_interval, RelativeState, Standard};
/// // Head-on at 100 m/s closing, 6 km apart, co-altitude: inside the
/// // 609.6 m F3442 cylinder from t = 53.904 s to t = 66.096 s.
/// let r = RelativeState {
///     position_ned_m: Vector3::new(6000.0, 0.0, 0.0),
///     velocity_ned_mps: Vector3::new(-100.0, 0.0, 0.0),
/// };
/// let c = compute_conflict_interval(&Standard::AstmF3442.volume(), &r, 180.0).unwrap().unwrap();
/// assert!((c.time_in_s - 53.904).abs() < 1e-9 && (c.time_out_s - 66.096).abs() < 1e-9);
/// // DO-365 adds the 35 s modified-tau lead: it starts when τ_mod reaches 35 s.
/// let c = compute_conflict_interval(&Standard::Do365.volume(), &r, 180.0).unwrap().unwrap();
/// assert!(c.time_in_s < 53.904 - 20.0);
/// ```
pub fn compute_conflict_interval(
    volume: &Volume,
    state: &RelativeState,
    lookahead_s: f64,
) -> Result<Option<ConflictInterval>, VolumeError> {
    if !state.is_finite() {
        return Err(VolumeError::NonFinite);
    }
    if !(lookahead_s.is_finite() && lookahead_s >= 0.0) {
        return Err(VolumeError::InvalidLookahead(lookahead_s));
    }
    let s = state.horizontal_position_m();
    let v = state.horizontal_velocity_mps();
    let (sz, vz) = (state.position_ned_m.z, state.velocity_ned_mps.z);
    let (horizontal, vertical) = match volume {
        Volume::Cylinder(c) => (
            inside_circle(&s, &v, c.radius_m),
            inside_slab(sz, vz, c.half_height_m),
        ),
        Volume::Do365(t) => (
            do365_horizontal_span(t, &s, &v),
            do365_vertical_span(t, sz, vz),
        ),
    };
    let window = Span {
        lo: 0.0,
        hi: lookahead_s,
    };
    let conflict = horizontal
        .and_then(|h| vertical.and_then(|z| h.intersect(z)))
        .and_then(|c| c.intersect(window));
    Ok(conflict.map(|c| ConflictInterval {
        time_in_s: c.lo,
        time_out_s: c.hi,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn rel(p: [f64; 3], v: [f64; 3]) -> RelativeState {
        RelativeState {
            position_ned_m: Vector3::from(p),
            velocity_ned_mps: Vector3::from(v),
        }
    }

    const NMAC: Volume = Volume::Cylinder(Cylinder::NMAC);
    const F3442: Volume = Volume::Cylinder(Cylinder::ASTM_F3442);
    const DO365: Volume = Volume::Do365(Do365Thresholds::PHASE_1);

    #[test]
    fn standards_have_one_name_each_and_nest_as_declared() {
        crate::named::tests::check_names::<Standard>();
        assert_eq!("astm-f3442".parse(), Ok(Standard::AstmF3442));
        assert_eq!(Standard::Do365.to_string(), "do365");
        // `inside`: every point of the inner volume is in the outer one.
        for standard in Standard::ALL {
            let Some(outer) = standard.inside() else {
                continue;
            };
            for i in 0..=40 {
                for j in 0..=40 {
                    let r = rel([f64::from(i) * 20.0, 0.0, f64::from(j) * 5.0], [0.0; 3]);
                    if test_violation(&standard.volume(), &r) {
                        assert!(test_violation(&outer.volume(), &r), "{standard} {r:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn thresholds_in_si() {
        assert_relative_eq!(Cylinder::NMAC.radius_m, 152.4);
        assert_relative_eq!(Cylinder::NMAC.half_height_m, 30.48);
        assert_relative_eq!(Cylinder::ASTM_F3442.radius_m, 609.6);
        assert_relative_eq!(Cylinder::ASTM_F3442.half_height_m, 76.2);
        assert_relative_eq!(Do365Thresholds::PHASE_1.dthr_m, 1219.2);
        assert_relative_eq!(Do365Thresholds::PHASE_1.zthr_m, 137.16);
    }

    #[test]
    fn hand_worked_instantaneous_cases() {
        // NMAC: 100 m and 20 m apart.
        assert!(test_violation(&NMAC, &rel([60.0, 80.0, 20.0], [0.0; 3])));
        // Vertically clear of NMAC, horizontally not.
        assert!(!test_violation(&NMAC, &rel([60.0, 80.0, -31.0], [0.0; 3])));
        // F3442: 600 m horizontal, 70 m vertical: inside; 610 m: outside.
        assert!(test_violation(&F3442, &rel([600.0, 0.0, 70.0], [0.0; 3])));
        assert!(!test_violation(&F3442, &rel([610.0, 0.0, 70.0], [0.0; 3])));
        // DO-365: 2000 m away, closing at 50 m/s on a 500 m miss:
        // ‖s‖² = 4e6, s·v = −2000·50 = −1e5, τ_mod = (1219.2² − 4e6)/(−1e5) = 25.14 s ≤ 35.
        let r = rel([2000.0, 500.0, 100.0], [-50.0, 0.0, 0.0]);
        let tau = (1219.2f64.powi(2) - (2000.0f64.powi(2) + 500.0f64.powi(2))) / (-1e5);
        assert!(tau > 0.0 && tau < 35.0);
        assert!(test_violation(&DO365, &r));
        // The same with a 1300 m miss: d_cpa > DTHR.
        assert!(!test_violation(
            &DO365,
            &rel([2000.0, 1300.0, 100.0], [-50.0, 0.0, 0.0])
        ));
        // Diverging at the same range: τ_mod undefined.
        assert!(!test_violation(
            &DO365,
            &rel([2000.0, 500.0, 100.0], [50.0, 0.0, 0.0])
        ));
        // Vertically 140 m apart: above ZTHR = 137.16 m.
        assert!(!test_violation(&DO365, &rel([100.0, 0.0, 140.0], [0.0; 3])));
        // TCOA > 0 extends the vertical test for converging altitudes.
        let t = Do365Thresholds {
            tcoa_s: 10.0,
            ..Do365Thresholds::PHASE_1
        };
        assert!(test_violation(
            &Volume::Do365(t),
            &rel([100.0, 0.0, 140.0], [0.0, 0.0, -1.0])
        ));
        assert!(!test_violation(
            &Volume::Do365(t),
            &rel([100.0, 0.0, 140.0], [0.0, 0.0, 1.0])
        ));
    }

    #[test]
    fn hand_worked_intervals() {
        // Crossing at 90°, 100 m/s, 1 km away, 50 m miss, 10 m below.
        let r = rel([1000.0, 50.0, 10.0], [-100.0, 0.0, 0.0]);
        let c = compute_conflict_interval(&NMAC, &r, 180.0)
            .unwrap()
            .unwrap();
        let half = (152.4f64.powi(2) - 50.0f64.powi(2)).sqrt() / 100.0;
        assert_relative_eq!(c.time_in_s, 10.0 - half, epsilon = 1e-12);
        assert_relative_eq!(c.time_out_s, 10.0 + half, epsilon = 1e-12);
        // The lookahead cuts it.
        let c = compute_conflict_interval(&NMAC, &r, 9.5).unwrap().unwrap();
        assert_relative_eq!(c.time_out_s, 9.5);
        assert_eq!(compute_conflict_interval(&NMAC, &r, 5.0).unwrap(), None);
        // Already in conflict: starts at 0.
        let c = compute_conflict_interval(&F3442, &rel([100.0, 0.0, 0.0], [-1.0, 0.0, 0.0]), 180.0)
            .unwrap()
            .unwrap();
        assert_eq!(c.time_in_s, 0.0);
        // Vertical crossing limits a horizontal conflict.
        let r = rel([0.0, 0.0, 100.0], [0.0, 0.0, -10.0]);
        let c = compute_conflict_interval(&NMAC, &r, 180.0)
            .unwrap()
            .unwrap();
        assert_relative_eq!(c.time_in_s, (100.0 - 30.48) / 10.0, epsilon = 1e-12);
        assert_relative_eq!(c.time_out_s, (100.0 + 30.48) / 10.0, epsilon = 1e-12);
    }

    #[test]
    fn do365_interval_starts_at_tau_mod_35() {
        let r = rel([6000.0, 0.0, 0.0], [-100.0, 0.0, 0.0]);
        let c = compute_conflict_interval(&DO365, &r, 180.0)
            .unwrap()
            .unwrap();
        // At entry, τ_mod = 35 s: (D² − x²)/(−100 x) = 35 with x = 6000 − 100 t.
        let x = 6000.0 - 100.0 * c.time_in_s;
        assert_relative_eq!(
            (1219.2f64.powi(2) - x * x) / (-100.0 * x),
            35.0,
            max_relative = 1e-9
        );
        assert_relative_eq!(
            c.time_out_s,
            (6000.0 + 1219.2) / 100.0,
            max_relative = 1e-12
        );
    }

    #[test]
    fn boundary_cases() {
        // Parallel flight, no relative motion, inside: the whole window.
        let r = rel([100.0, 50.0, 0.0], [0.0; 3]);
        for v in [NMAC, F3442, DO365] {
            let c = compute_conflict_interval(&v, &r, 180.0).unwrap().unwrap();
            assert_eq!((c.time_in_s, c.time_out_s), (0.0, 180.0));
        }
        // Parallel flight outside: never.
        let r = rel([2000.0, 0.0, 0.0], [0.0; 3]);
        for v in [NMAC, F3442, DO365] {
            assert_eq!(compute_conflict_interval(&v, &r, 180.0).unwrap(), None);
            assert!(!test_violation(&v, &r));
        }
        // Touching the NMAC circle tangentially (miss = radius): a single instant.
        let r = rel([1000.0, 152.4, 0.0], [-100.0, 0.0, 0.0]);
        let c = compute_conflict_interval(&NMAC, &r, 180.0)
            .unwrap()
            .unwrap();
        assert_relative_eq!(c.time_in_s, 10.0, epsilon = 1e-6);
        assert_relative_eq!(c.time_out_s, 10.0, epsilon = 1e-6);
        // On the boundary now: the strict cylinder test says clear.
        assert!(!test_violation(&NMAC, &rel([152.4, 0.0, 0.0], [0.0; 3])));
        // Errors.
        assert_eq!(
            compute_conflict_interval(&NMAC, &rel([f64::NAN, 0.0, 0.0], [0.0; 3]), 1.0),
            Err(VolumeError::NonFinite)
        );
        assert_eq!(
            compute_conflict_interval(&NMAC, &rel([0.0; 3], [0.0; 3]), -1.0),
            Err(VolumeError::InvalidLookahead(-1.0))
        );
    }

    fn state() -> impl Strategy<Value = RelativeState> {
        (
            prop::array::uniform3(-5e3f64..5e3),
            prop::array::uniform3(-200f64..200.0),
        )
            .prop_map(|(p, v)| rel(p, v))
    }

    fn swapped(r: &RelativeState) -> RelativeState {
        RelativeState {
            position_ned_m: -r.position_ned_m,
            velocity_ned_mps: -r.velocity_ned_mps,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        #[test]
        fn swapping_ownship_and_intruder_changes_nothing(r in state()) {
            for v in [NMAC, F3442, DO365] {
                prop_assert_eq!(test_violation(&v, &r), test_violation(&v, &swapped(&r)));
                prop_assert_eq!(
                    compute_conflict_interval(&v, &r, 180.0).unwrap(),
                    compute_conflict_interval(&v, &swapped(&r), 180.0).unwrap()
                );
            }
        }

        #[test]
        fn common_translation_changes_nothing(
            own in prop::array::uniform3(-5e3f64..5e3),
            int in prop::array::uniform3(-5e3f64..5e3),
            v_own in prop::array::uniform3(-100f64..100.0),
            v_int in prop::array::uniform3(-100f64..100.0),
            shift in prop::array::uniform3(-1e4f64..1e4),
        ) {
            let [own, int, v_own, v_int, shift] = [own, int, v_own, v_int, shift].map(Vector3::from);
            let a = RelativeState::between(&own, &v_own, &int, &v_int);
            let b = RelativeState::between(&(own + shift), &v_own, &(int + shift), &v_int);
            for v in [NMAC, F3442, DO365] {
                let ia = compute_conflict_interval(&v, &a, 180.0).unwrap();
                let ib = compute_conflict_interval(&v, &b, 180.0).unwrap();
                match (ia, ib) {
                    (Some(x), Some(y)) => {
                        prop_assert!((x.time_in_s - y.time_in_s).abs() < 1e-6);
                        prop_assert!((x.time_out_s - y.time_out_s).abs() < 1e-6);
                    }
                    (None, None) => {}
                    // Translation perturbs p by rounding; only a grazing
                    // geometry may flip.
                    (Some(x), None) | (None, Some(x)) => prop_assert!(x.time_out_s - x.time_in_s < 1e-3),
                }
            }
        }

        #[test]
        fn interval_agrees_with_sampled_instantaneous_tests(r in state()) {
            for v in [NMAC, F3442, DO365] {
                let interval = compute_conflict_interval(&v, &r, 180.0).unwrap();
                for k in 0..=360 {
                    let t = f64::from(k) * 0.5;
                    let now = test_violation(&v, &r.projected(t));
                    let inside = interval.is_some_and(|c| c.time_in_s <= t && t <= c.time_out_s);
                    if now != inside {
                        // Only within rounding of an interval end.
                        let c = interval.unwrap_or(ConflictInterval { time_in_s: t, time_out_s: t });
                        let near_edge = (t - c.time_in_s).abs() < 1e-6 || (t - c.time_out_s).abs() < 1e-6;
                        prop_assert!(near_edge, "{v:?} {r:?} t={t} now={now} interval={interval:?}");
                    }
                }
            }
        }
    }
}
