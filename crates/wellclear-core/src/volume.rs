//! Standard well-clear volumes and near mid-air collisions, as instantaneous
//! tests on a relative state and as conflict intervals over a lookahead for
//! straight-line (constant-velocity) projection.
//!
//! - **NMAC**: horizontal distance ≤ 500 ft (152.4 m) and vertical distance
//!   ≤ 100 ft (30.48 m).
//! - **ASTM F3442** sUAS well clear: a cylinder, horizontal ≤ 2000 ft
//!   (609.6 m) and vertical ≤ 250 ft (76.2 m).
//! - **DO-365 DWC**, Phase I, no sensor-uncertainty mitigation:
//!   DTHR = 4000 ft (1219.2 m), ZTHR = 450 ft (137.16 m), TTHR = 35 s,
//!   TCOA = 0. Horizontally violated when `‖s‖ ≤ DTHR`, or when
//!   `d_cpa ≤ DTHR` and `0 ≤ τ_mod ≤ TTHR` with the modified tau
//!   `τ_mod = (DTHR² − ‖s‖²) / (s·v)` of converging `s·v < 0`; vertically
//!   when `|s_z| ≤ ZTHR`, or when converging with the time to co-altitude
//!   `−s_z / v_z ≤ TCOA`.
//!
//! `s`, `v` are the horizontal (north, east) relative position and velocity
//! of the intruder with respect to the ownship (intruder − ownship for both,
//! the crate's convention); `s_z`, `v_z` the vertical ones.
//!
//! **Boundaries**, as in NASA's DAIDALUS: every volume is closed (`≤` on
//! every threshold), and a conflict is a stretch of time of positive length
//! in it: the interval is reported only when its entry time is strictly
//! before its exit time, so a grazing touch (a tangent pass, a state on the
//! boundary moving out) is no conflict. The instantaneous test follows the
//! same rule (DAIDALUS's violation is its conflict over `[0, 0]`): a state
//! is in violation when it is in the closed volume and not leaving it at
//! once, so [`test_violation`] is true exactly when the conflict interval
//! starts now. A static intruder exactly 609.6 m away violates F3442; one
//! 609.6 m away and moving out, or passing tangentially, does not.
//!
//! Conflict intervals are computed in closed form from quadratics: each
//! volume's horizontal and vertical violation sets along a straight line are
//! single closed intervals, and the conflict is their intersection with
//! `[0, lookahead]`.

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
    /// The relative state is so large that its squares overflow (components
    /// beyond about 1e76 m or m/s); callers bound their inputs far below
    /// this (scenarios and the probe: ±1e7 m, ±1e4 m/s).
    #[error("relative state too large: its squares overflow")]
    OutOfRange,
    /// The lookahead must be finite and > 0 (a conflict has a positive
    /// length).
    #[error("lookahead {0} s must be finite and > 0")]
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

/// A cylinder: violated when the horizontal distance is at most `radius_m`
/// and the vertical distance at most `half_height_m` (closed; see the
/// module docs for the boundary).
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

/// The default member of [`Cylinder::containing_ellipsoid_semi_axes_m`]
/// that protecting a standard's volume takes: `u = 1/2`, `a = r√2`,
/// `c = h√2`.
pub const DEFAULT_PROTECT_HORIZONTAL_SHARE: f64 = 0.5;

impl Cylinder {
    /// Semi-axes `[a, a, c]` of an ellipsoid of revolution that contains the
    /// cylinder, touching its rim: the family `r²/a² + h²/c² = 1`, one
    /// member for each `horizontal_share` `u = r²/a²` in (0, 1):
    /// `a = r/√u`, `c = h/√(1 − u)`. `u = 1/2` (`a = r√2`, `c = h√2`) has
    /// the least vertical cross-section, `u = 2/3` (`a = r√(3/2)`, `c = h√3`)
    /// the least volume. `None` for a share outside (0, 1).
    ///
    /// ```
    /// use wellclear_core::volume::Cylinder;
    /// let c = Cylinder::ASTM_F3442.containing_ellipsoid_semi_axes_m(0.5).unwrap();
    /// assert!((c.x - 862.1).abs() < 0.05 && (c.z - 107.76).abs() < 0.01);
    /// assert!(Cylinder::NMAC.containing_ellipsoid_semi_axes_m(1.0).is_none());
    /// ```
    pub fn containing_ellipsoid_semi_axes_m(&self, horizontal_share: f64) -> Option<Vector3<f64>> {
        (horizontal_share > 0.0 && horizontal_share < 1.0).then(|| {
            let a = self.radius_m / horizontal_share.sqrt();
            let c = self.half_height_m / (1.0 - horizontal_share).sqrt();
            Vector3::new(a, a, c)
        })
    }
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

    /// The standard's cylinder: its own for NMAC and ASTM F3442, DTHR and
    /// ZTHR for DO-365 (whose modified-tau extension no fixed volume holds).
    pub fn cylinder(self) -> Cylinder {
        match self.volume() {
            Volume::Cylinder(cylinder) => cylinder,
            Volume::Do365(t) => Cylinder {
                radius_m: t.dthr_m,
                half_height_m: t.zthr_m,
            },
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

/// A closed time interval `[time_in_s, time_out_s]`, s from now, with
/// `time_in_s < time_out_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConflictInterval {
    /// First time of violation, s.
    pub time_in_s: f64,
    /// Last time of violation, s.
    pub time_out_s: f64,
}

/// Whether the volume is violated now: the state is in the closed volume and
/// not leaving it at once (on a boundary it must be moving inwards or
/// staying), which is exactly when [`compute_conflict_interval`] starts at
/// 0. Cheap enough for a per-step monitor: outside the volume it costs what a
/// plain membership test costs.
///
/// ```
/// use nalgebra::Vector3;
/// use wellclear_core::volume::{test_violation, RelativeState, Standard};
/// let r = RelativeState { position_ned_m: Vector3::new(100.0, 0.0, 20.0), velocity_ned_mps: Vector3::zeros() };
/// assert!(test_violation(&Standard::Nmac.volume(), &r));
/// let r = RelativeState { position_ned_m: Vector3::new(160.0, 0.0, 20.0), ..r };
/// assert!(!test_violation(&Standard::Nmac.volume(), &r));
/// assert!(test_violation(&Standard::AstmF3442.volume(), &r));
/// // Exactly 609.6 m away: violated while static, not while moving out.
/// let r = RelativeState { position_ned_m: Vector3::new(609.6, 0.0, 0.0), ..r };
/// assert!(test_violation(&Standard::AstmF3442.volume(), &r));
/// let r = RelativeState { velocity_ned_mps: Vector3::new(1.0, 0.0, 0.0), ..r };
/// assert!(!test_violation(&Standard::AstmF3442.volume(), &r));
/// ```
// Always inlined: the monitor calls it once per standard and step with a
// constant volume, and inlined it compiles to that volume's constants;
// out of line (as LTO chose with `#[inline]`) the Monte Carlo ran 9 %
// more instructions.
#[inline(always)]
pub fn test_violation(volume: &Volume, state: &RelativeState) -> bool {
    match volume {
        Volume::Cylinder(c) => {
            let s2 = state.horizontal_position_m().norm_squared();
            let r2 = c.radius_m * c.radius_m;
            let sz = state.position_ned_m.z;
            // Outside first: the common case of the per-step monitor.
            if !(s2 <= r2 && sz.abs() <= c.half_height_m) {
                return false;
            }
            !leaves_circle(s2, r2, state)
                && !leaves_slab(sz, state.velocity_ned_mps.z, c.half_height_m)
        }
        Volume::Do365(t) => do365_horizontal_now(t, state) && do365_vertical_now(t, state),
    }
}

/// On the circle `‖s‖² = r²` and not moving inwards (tangent or outwards):
/// the straight line leaves the closed disc at once.
#[inline]
fn leaves_circle(s2: f64, r2: f64, state: &RelativeState) -> bool {
    let v = state.horizontal_velocity_mps();
    s2 == r2 && state.horizontal_position_m().dot(&v) >= 0.0 && v.norm_squared() != 0.0
}

/// On a face `|s_z| = h` of the slab and moving away from it.
#[inline]
fn leaves_slab(sz: f64, vz: f64, h: f64) -> bool {
    sz.abs() == h && sz * vz > 0.0
}

/// `‖s‖² + TTHR s·v − DTHR²`: ≤ 0 exactly when `τ_mod ≤ TTHR`, for a
/// state converging (`s·v < 0`) from outside the DTHR circle. One
/// expression for the instantaneous test and the interval, so that they
/// agree to the last bit.
#[inline]
fn tau_mod_excess(t: &Do365Thresholds, s2: f64, sv: f64, d2: f64) -> f64 {
    s2 + t.tthr_s * sv - d2
}

/// DO-365 horizontal test: `‖s‖ ≤ DTHR` and not leaving the circle, or
/// `d_cpa ≤ DTHR` and `0 ≤ τ_mod ≤ TTHR` (τ_mod defined only when
/// `s·v < 0`).
#[inline]
fn do365_horizontal_now(t: &Do365Thresholds, state: &RelativeState) -> bool {
    let s = state.horizontal_position_m();
    let d2 = t.dthr_m * t.dthr_m;
    let s2 = s.norm_squared();
    if s2 <= d2 {
        return !leaves_circle(s2, d2, state);
    }
    let v = state.horizontal_velocity_mps();
    let sv = s.dot(&v);
    if !(sv < 0.0) {
        return false;
    }
    // Converging from outside the circle, so τ_mod > 0 and the horizontal
    // CPA is ahead. Both tests are multiplied out (‖v‖² > 0, s·v < 0) to
    // spare the divisions of this per-step check, with the interval's own
    // expressions: d_cpa ≤ DTHR ⇔ `circle_discriminant` ≥ 0, and
    // τ_mod ≤ TTHR ⇔ `tau_mod_excess` ≤ 0. A point of this set never is its
    // exit (that is the circle's), so no leaving test is needed.
    tau_mod_excess(t, s2, sv, d2) <= 0.0
        && circle_discriminant(&s, &v, t.dthr_m, v.norm_squared(), sv, s2 - d2) >= 0.0
}

/// DO-365 vertical test: `|s_z| ≤ ZTHR`, or converging (`s_z·v_z ≤ 0`)
/// with the time to co-altitude `−s_z/v_z ≤ TCOA` (multiplied out:
/// `|s_z| ≤ |v_z| TCOA`); and not leaving the ZTHR slab.
#[inline]
fn do365_vertical_now(t: &Do365Thresholds, state: &RelativeState) -> bool {
    let sz = state.position_ned_m.z;
    let vz = state.velocity_ned_mps.z;
    let inside = sz.abs() <= t.zthr_m || (sz * vz <= 0.0 && sz.abs() <= vz.abs() * t.tcoa_s);
    inside && !leaves_slab(sz, vz, t.zthr_m)
}

/// A closed time interval on the real line (possibly unbounded).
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

/// The roots `lo ≤ hi` of `a t² + 2 b t + c` (`a > 0`) from its reduced
/// discriminant `delta = b² − a c ≥ 0`, in the cancellation-free form
/// `q = −(b + sign(b) √delta)`, roots `q/a` and `c/q`: a root is exactly 0
/// when `c` is, so a state on a boundary is exactly on the interval's end.
fn roots(a: f64, b: f64, c: f64, delta: f64) -> Span {
    let q = if b < 0.0 {
        delta.sqrt() - b
    } else {
        -b - delta.sqrt()
    };
    if q == 0.0 {
        // b = 0 and delta = 0: the double root 0.
        return Span { lo: 0.0, hi: 0.0 };
    }
    let (r1, r2) = (q / a, c / q);
    Span {
        lo: r1.min(r2),
        hi: r1.max(r2),
    }
}

/// Reduced discriminant of `‖s + v t‖² − r² = a t² + 2 (s·v) t + c`
/// (`a = ‖v‖²`, `c = ‖s‖² − r²`): `(s·v)² − a c`, by Lagrange's identity
/// also `a (r² − d_cpa²) = r² a − (s × v)²`, ≥ 0 exactly when the line meets
/// the closed disc (`d_cpa ≤ r`).
///
/// Inside or on the circle (`c ≤ 0`) the first form adds two non-negative
/// terms: it stays ≥ 0, and is exact on the circle. Outside, the second
/// spares the cancellation of `(s·v)²` against `‖s‖²‖v‖²` far away, and a
/// value within its rounding error (a few ulps of its terms) is a tangent,
/// exactly 0: a pass whose miss distance equals the threshold as typed in
/// decimal (`152.4` m abeam at 100 m/s) is tangent, not a conflict of a few
/// nanoseconds or a miss by rounding. That decides the miss distance to
/// about `10⁻¹⁵ ‖s‖`, 10⁻¹¹ m at 10 km.
#[inline]
fn circle_discriminant(s: &Vector2<f64>, v: &Vector2<f64>, r: f64, a: f64, sv: f64, c: f64) -> f64 {
    if c <= 0.0 {
        return sv * sv - a * c;
    }
    let r2a = r * r * a;
    let (sv_x, sv_y) = (s.x * v.y, s.y * v.x);
    let cross = sv_x - sv_y;
    let delta = r2a - cross * cross;
    let rounding = 8.0 * f64::EPSILON * (r2a + cross.abs() * (sv_x.abs() + sv_y.abs()));
    if delta.abs() <= rounding { 0.0 } else { delta }
}

/// `{t : ‖s + v t‖ ≤ r}` in the horizontal plane.
fn inside_circle(s: &Vector2<f64>, v: &Vector2<f64>, radius: f64) -> Option<Span> {
    let a = v.norm_squared();
    let c = s.norm_squared() - radius * radius;
    if a == 0.0 {
        return (c <= 0.0).then_some(Span::ALL);
    }
    let sv = s.dot(v);
    let delta = circle_discriminant(s, v, radius, a, sv, c);
    (delta >= 0.0).then(|| roots(a, sv, c, delta))
}

/// `{t : |s_z + v_z t| ≤ exit_h}`, entered early at the height
/// `entry_h ≥ exit_h` (DO-365's TCOA; a cylinder enters where it exits).
fn inside_slab(sz: f64, vz: f64, entry_h: f64, exit_h: f64) -> Option<Span> {
    if vz == 0.0 {
        return (sz.abs() <= exit_h).then_some(Span::ALL);
    }
    // Moving up (v_z > 0) the slab is entered at −entry_h and left at
    // +exit_h; moving down the other way round.
    let (entry, exit) = if vz > 0.0 {
        (-entry_h - sz, exit_h - sz)
    } else {
        (entry_h - sz, -exit_h - sz)
    };
    let (lo, hi) = (entry / vz, exit / vz);
    (lo <= hi).then_some(Span { lo, hi })
}

/// DO-365 horizontal violation set along the straight line: empty when the
/// horizontal miss distance exceeds DTHR; otherwise from the entry into
/// `τ_mod ≤ TTHR` (the first root of `‖s(t)‖² + TTHR s(t)·v − DTHR² = 0`,
/// never after the entry into the DTHR circle) to the exit from the circle.
fn do365_horizontal_span(t: &Do365Thresholds, s: &Vector2<f64>, v: &Vector2<f64>) -> Option<Span> {
    let a = v.norm_squared();
    let d2 = t.dthr_m * t.dthr_m;
    let s2 = s.norm_squared();
    let c = s2 - d2;
    if a == 0.0 {
        return (c <= 0.0).then_some(Span::ALL);
    }
    let sv = s.dot(v);
    let delta = circle_discriminant(s, v, t.dthr_m, a, sv, c);
    if delta < 0.0 {
        return None;
    }
    let circle = roots(a, sv, c, delta);
    // ‖s(t)‖² + TTHR s(t)·v − DTHR² = a t² + 2 (s·v + TTHR a/2) t + c_τ,
    // whose reduced discriminant is delta + (TTHR a/2)².
    let half_lead = 0.5 * t.tthr_s * a;
    let tau = roots(
        a,
        sv + half_lead,
        tau_mod_excess(t, s2, sv, d2),
        delta + half_lead * half_lead,
    );
    Some(Span {
        lo: tau.lo.min(circle.lo),
        hi: circle.hi,
    })
}

/// The conflict interval over `[0, lookahead_s]` for straight-line projection
/// of `state`: `Ok(None)` when there is no violation of positive length in
/// the window (a grazing touch is none). The interval starts at 0 exactly
/// when [`test_violation`] holds now.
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
/// // A pass exactly 609.6 m abeam (speed a power of two, so the tangent is
/// // exact) only touches the cylinder: no conflict.
/// let r = RelativeState {
///     position_ned_m: Vector3::new(6000.0, 609.6, 0.0),
///     velocity_ned_mps: Vector3::new(-128.0, 0.0, 0.0),
/// };
/// assert_eq!(compute_conflict_interval(&Standard::AstmF3442.volume(), &r, 180.0), Ok(None));
/// ```
pub fn compute_conflict_interval(
    volume: &Volume,
    state: &RelativeState,
    lookahead_s: f64,
) -> Result<Option<ConflictInterval>, VolumeError> {
    if !state.is_finite() {
        return Err(VolumeError::NonFinite);
    }
    if !(lookahead_s.is_finite() && lookahead_s > 0.0) {
        return Err(VolumeError::InvalidLookahead(lookahead_s));
    }
    // Every intermediate is at most a product of two squared magnitudes.
    let scale = state.position_ned_m.norm_squared() + state.velocity_ned_mps.norm_squared();
    if !(scale * scale).is_finite() {
        return Err(VolumeError::OutOfRange);
    }
    let s = state.horizontal_position_m();
    let v = state.horizontal_velocity_mps();
    let (sz, vz) = (state.position_ned_m.z, state.velocity_ned_mps.z);
    let (horizontal, vertical) = match volume {
        Volume::Cylinder(c) => (
            inside_circle(&s, &v, c.radius_m),
            inside_slab(sz, vz, c.half_height_m, c.half_height_m),
        ),
        Volume::Do365(t) => (
            do365_horizontal_span(t, &s, &v),
            inside_slab(sz, vz, t.zthr_m.max(vz.abs() * t.tcoa_s), t.zthr_m),
        ),
    };
    let window = Span {
        lo: 0.0,
        hi: lookahead_s,
    };
    let conflict = horizontal
        .and_then(|h| vertical.and_then(|z| h.intersect(z)))
        .and_then(|c| c.intersect(window))
        .filter(|c| c.lo < c.hi);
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
        // TCOA > 0 extends the vertical test to converging altitudes whose
        // time to co-altitude is at most TCOA (DAIDALUS's WCV_TCOA): 140 m
        // closing at 20 m/s is 7 s away, at 10 m/s 14 s (ZTHR + 10 s of
        // closure would wrongly accept that: 237 m).
        let t = Volume::Do365(Do365Thresholds {
            tcoa_s: 10.0,
            ..Do365Thresholds::PHASE_1
        });
        assert!(test_violation(
            &t,
            &rel([100.0, 0.0, 140.0], [0.0, 0.0, -20.0])
        ));
        assert!(!test_violation(
            &t,
            &rel([100.0, 0.0, 140.0], [0.0, 0.0, -10.0])
        ));
        assert!(!test_violation(
            &t,
            &rel([100.0, 0.0, 140.0], [0.0, 0.0, 20.0])
        ));
        // Already within TCOA of co-altitude: the interval starts now, and
        // ends when the 137.16 m slab is left on the other side.
        let c = compute_conflict_interval(&t, &rel([100.0, 0.0, 140.0], [0.0, 0.0, -20.0]), 180.0)
            .unwrap()
            .unwrap();
        assert_eq!(c.time_in_s, 0.0);
        assert_relative_eq!(c.time_out_s, (140.0 + 137.16) / 20.0, epsilon = 1e-12);
        // 400 m away it starts when 10 s from co-altitude: at 200 m.
        let c = compute_conflict_interval(&t, &rel([100.0, 0.0, 400.0], [0.0, 0.0, -20.0]), 180.0)
            .unwrap()
            .unwrap();
        assert_relative_eq!(c.time_in_s, (400.0 - 200.0) / 20.0, epsilon = 1e-12);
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

    /// The three standards with their horizontal radius and half-height, m.
    const STANDARDS: [(Volume, f64, f64); 3] = [
        (NMAC, 152.4, 30.48),
        (F3442, 609.6, 76.2),
        (DO365, 1219.2, 137.16),
    ];

    fn interval(v: &Volume, r: &RelativeState) -> Option<(f64, f64)> {
        compute_conflict_interval(v, r, 180.0)
            .unwrap()
            .map(|c| (c.time_in_s, c.time_out_s))
    }

    #[test]
    fn no_relative_motion() {
        // Inside: the whole window.
        let r = rel([100.0, 50.0, 0.0], [0.0; 3]);
        for v in [NMAC, F3442, DO365] {
            assert_eq!(interval(&v, &r), Some((0.0, 180.0)));
        }
        // Outside: never.
        let r = rel([2000.0, 0.0, 0.0], [0.0; 3]);
        for v in [NMAC, F3442, DO365] {
            assert_eq!(interval(&v, &r), None);
            assert!(!test_violation(&v, &r));
        }
    }

    #[test]
    fn exactly_on_each_threshold_now() {
        for (v, radius, half_height) in STANDARDS {
            // Static on the circle, on a face of the slab, on both: violated,
            // for the whole window (the F3442 case of the issue: 609.6 m).
            for p in [
                [radius, 0.0, 0.0],
                [0.0, -radius, 0.0],
                [0.0, 0.0, half_height],
                [0.0, 0.0, -half_height],
                [radius, 0.0, half_height],
            ] {
                let r = rel(p, [0.0; 3]);
                assert!(test_violation(&v, &r), "{v:?} {p:?}");
                assert_eq!(interval(&v, &r), Some((0.0, 180.0)), "{v:?} {p:?}");
            }
            // One ulp outside, static: clear.
            let r = rel([radius.next_up(), 0.0, 0.0], [0.0; 3]);
            assert!(!test_violation(&v, &r));
            assert_eq!(interval(&v, &r), None);
            let r = rel([0.0, 0.0, half_height.next_up()], [0.0; 3]);
            assert!(!test_violation(&v, &r));
            assert_eq!(interval(&v, &r), None);
            // On the circle moving in: violated, and the conflict starts now
            // and lasts until the far side (2r at 4 m/s, or the window).
            let r = rel([radius, 0.0, 0.0], [-4.0, 0.0, 0.0]);
            assert!(test_violation(&v, &r));
            assert_eq!(interval(&v, &r), Some((0.0, (radius / 2.0).min(180.0))));
            // Moving out, or along the tangent: touched only.
            for velocity in [[4.0, 0.0, 0.0], [0.0, 128.0, 0.0], [0.0, -0.5, 0.0]] {
                let r = rel([radius, 0.0, 0.0], velocity);
                assert!(!test_violation(&v, &r), "{v:?} {velocity:?}");
                assert_eq!(interval(&v, &r), None, "{v:?} {velocity:?}");
            }
            // On a face of the slab (NED: +h is below): moving in is
            // violated until the other face; moving away is not.
            let r = rel([0.0, 0.0, half_height], [0.0, 0.0, -1.0]);
            assert!(test_violation(&v, &r));
            assert_eq!(
                interval(&v, &r),
                Some((0.0, (2.0 * half_height).min(180.0)))
            );
            let r = rel([0.0, 0.0, half_height], [0.0, 0.0, 1.0]);
            assert!(!test_violation(&v, &r));
            assert_eq!(interval(&v, &r), None);
            // Leaving the circle while entering the slab: the two sets meet
            // at t = 0 only.
            let r = rel([radius, 0.0, half_height], [4.0, 0.0, -1.0]);
            assert!(!test_violation(&v, &r));
            assert_eq!(interval(&v, &r), None);
        }
    }

    #[test]
    fn tangential_passes() {
        // A speed that is a power of two keeps the tangent exact: the
        // discriminant is exactly 0. CPA at 6000/128 = 46.875 s.
        for (v, radius, half_height) in [STANDARDS[0], STANDARDS[1]] {
            for miss in [radius, -radius] {
                let r = rel([6000.0, miss, 0.0], [-128.0, 0.0, 0.0]);
                assert_eq!(interval(&v, &r), None, "{v:?} {miss}");
                assert!(!test_violation(&v, &r.projected(46.875)));
            }
            // At 100 m/s rounding puts the discriminant a few ulps off 0:
            // still a tangent (the radii are the doubles of 152.4 and
            // 609.6 as typed).
            let r = rel([6000.0, radius, 0.0], [-100.0, 0.0, 0.0]);
            assert_eq!(interval(&v, &r), None, "{v:?}");
            // A micrometre inside: a (short) conflict around CPA.
            let r = rel([6000.0, radius - 1e-6, 0.0], [-128.0, 0.0, 0.0]);
            let (t_in, t_out) = interval(&v, &r).unwrap();
            assert!(t_in < 46.875 && 46.875 < t_out && t_out - t_in < 1e-3);
            // Level with a face of the slab, a head-on pass is inside it.
            let r = rel([6000.0, 0.0, half_height], [-128.0, 0.0, 0.0]);
            let (t_in, t_out) = interval(&v, &r).unwrap();
            assert_relative_eq!(t_in, (6000.0 - radius) / 128.0, epsilon = 1e-12);
            assert_relative_eq!(t_out, (6000.0 + radius) / 128.0, epsilon = 1e-12);
        }
        // DO-365: a miss of exactly DTHR has d_cpa ≤ DTHR, so the modified
        // tau makes it a conflict from 35 s before CPA up to CPA, where the
        // horizontal test stops (τ_mod is undefined once diverging).
        let r = rel([6000.0, 1219.2, 0.0], [-128.0, 0.0, 0.0]);
        let (t_in, t_out) = interval(&DO365, &r).unwrap();
        assert_relative_eq!(t_in, 46.875 - 35.0, epsilon = 1e-9);
        assert_relative_eq!(t_out, 46.875, epsilon = 1e-9);
        assert!(test_violation(&DO365, &r.projected(20.0)));
        assert!(!test_violation(&DO365, &r.projected(46.875)));
        // The same at 100 m/s and at an angle, decimal inputs: rounding
        // puts the discriminant a few ulps either side of 0, still tangent.
        for (p, vel) in [
            ([6000.0, 1219.2], [-100.0, 0.0]),
            (
                [3000.0, 3000.0 + 1219.2 * std::f64::consts::SQRT_2],
                [-70.0, -70.0],
            ),
        ] {
            let r = rel([p[0], p[1], 0.0], [vel[0], vel[1], 0.0]);
            let (t_in, t_out) = interval(&DO365, &r).unwrap();
            assert_relative_eq!(t_out - t_in, 35.0, epsilon = 1e-6);
        }
        // A micrometre wider: d_cpa > DTHR, never.
        let r = rel([6000.0, 1219.2 + 1e-6, 0.0], [-128.0, 0.0, 0.0]);
        assert_eq!(interval(&DO365, &r), None);
        assert!(!test_violation(&DO365, &r.projected(20.0)));
    }

    #[test]
    fn do365_tau_mod_exactly_tthr() {
        // Head-on at 16 m/s from this range, ‖s‖² + 35 s·v − DTHR² is
        // exactly 0: τ_mod = 35 s to the last bit (searched for offline).
        let x = 1530.9391032340463;
        assert_eq!((1219.2 * 1219.2 - x * x) / (-16.0 * x), 35.0);
        let r = rel([x, 0.0, 0.0], [-16.0, 0.0, 0.0]);
        assert!(test_violation(&DO365, &r));
        let (t_in, t_out) = interval(&DO365, &r).unwrap();
        assert_eq!(t_in, 0.0);
        assert_relative_eq!(t_out, (x + 1219.2) / 16.0, epsilon = 1e-9);
        // A millimetre further: τ_mod > 35 s, not yet; it is reached about
        // 1 mm / 16 m/s later.
        let r = rel([x + 1e-3, 0.0, 0.0], [-16.0, 0.0, 0.0]);
        assert!(!test_violation(&DO365, &r));
        let (t_in, _) = interval(&DO365, &r).unwrap();
        assert_relative_eq!(t_in, 1e-3 / 16.0, max_relative = 1e-3);
    }

    #[test]
    fn invalid_queries() {
        assert_eq!(
            compute_conflict_interval(&NMAC, &rel([f64::NAN, 0.0, 0.0], [0.0; 3]), 1.0),
            Err(VolumeError::NonFinite)
        );
        for lookahead in [-1.0, 0.0, f64::INFINITY] {
            assert!(matches!(
                compute_conflict_interval(&NMAC, &rel([0.0; 3], [0.0; 3]), lookahead),
                Err(VolumeError::InvalidLookahead(_))
            ));
        }
        // Squares that overflow once gave a false conflict over the whole
        // window; now an error (and the probe bounds its inputs far below).
        for r in [
            rel([1e200, 0.0, 0.0], [-64.0, 0.0, 0.0]),
            rel([1000.0, 0.0, 0.0], [-1e160, 0.0, 0.0]),
        ] {
            assert_eq!(
                compute_conflict_interval(&F3442, &r, 180.0),
                Err(VolumeError::OutOfRange)
            );
            assert!(!test_violation(&F3442, &r));
        }
    }

    fn state() -> impl Strategy<Value = RelativeState> {
        (
            prop::array::uniform3(-5e3f64..5e3),
            prop::array::uniform3(-200f64..200.0),
        )
            .prop_map(|(p, v)| rel(p, v))
    }

    /// A velocity component that is often exactly 0, ±0 or small.
    fn boundary_component() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            (-3i32..=3).prop_map(f64::from),
            -200f64..200.0,
        ]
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
        fn instantaneous_test_is_the_interval_starting_now(r in state()) {
            for v in [NMAC, F3442, DO365] {
                let starts_now = compute_conflict_interval(&v, &r, 180.0)
                    .unwrap()
                    .is_some_and(|c| c.time_in_s == 0.0);
                prop_assert_eq!(test_violation(&v, &r), starts_now, "{:?} {:?}", v, r);
            }
        }

        #[test]
        fn on_a_boundary_too(
            standard in 0usize..3,
            on_circle in any::<bool>(),
            sign in prop_oneof![Just(1.0), Just(-1.0)],
            axis in any::<bool>(),
            other in prop_oneof![Just(0.0), -3e3f64..3e3],
            velocity in prop::array::uniform3(boundary_component()),
        ) {
            let (v, radius, half_height) = STANDARDS[standard];
            let p = if on_circle {
                let h = if axis { [sign * radius, 0.0] } else { [0.0, sign * radius] };
                [h[0], h[1], other.clamp(-half_height, half_height)]
            } else {
                [other, other * 0.5, sign * half_height]
            };
            let r = rel(p, velocity);
            let starts_now = compute_conflict_interval(&v, &r, 180.0)
                .unwrap()
                .is_some_and(|c| c.time_in_s == 0.0);
            prop_assert_eq!(test_violation(&v, &r), starts_now, "{:?} {:?}", v, r);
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
