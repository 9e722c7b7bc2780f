//! The estimator: nearly-constant-velocity prediction, linear and extended
//! Kalman updates in Joseph form, and out-of-sequence updates by
//! retrodiction.
//!
//! State `x = [n, e, d, vn, ve, vd]` (NED, m and m/s), covariance `P`.
//!
//! **Model.** Per axis, white acceleration of power spectral density `q`
//! (m²/s³): `F(dt) = [[1, dt], [0, 1]]`, `Q(dt) = q [[dt³/3, dt²/2],
//! [dt²/2, dt]]` (Bar-Shalom, Li & Kirubarajan, *Estimation with
//! Applications to Tracking and Navigation*, §6.2.2).
//!
//! **Out-of-sequence measurements.** A measurement stamped `Δ > 0` before
//! the state is used on the current state through the retrodicted model:
//! the state at the measurement time is `x_r = F(−Δ) x` with covariance
//! `P_r = F(−Δ) P F(−Δ)ᵀ + Q(Δ)` (the added `Q` is conservative), and the
//! cross-covariance of `x` and `x_r` is taken as `P F(−Δ)ᵀ`, neglecting
//! the process-noise cross term (Bar-Shalom's one-step "B1"-style
//! approximation). The gain `K = P F(−Δ)ᵀ Hᵀ S⁻¹` with `S = H P_r Hᵀ + R`
//! is then exactly that of an ordinary update of the *current* state with
//! the effective model `H' = H F(−Δ)` and noise `R' = R + H Q(Δ) Hᵀ`, so
//! both kinds of update share one Joseph-form code path and the update of
//! an in-sequence measurement is the case `Δ = 0`.
//!
//! Every result is checked: all finite and `P` positive definite (its
//! Cholesky factorisation succeeds), otherwise the update is refused and
//! the caller keeps the previous estimate.
//!
//! While a track's axes are uncorrelated (started from positions, updated
//! with positions), its prediction, position updates and checks run axis
//! by axis (the crate-private module `tracker::decoupled`), with the same
//! results.

use nalgebra::{Matrix6, Point3, SMatrix, SVector, Vector3, Vector6};

use super::consider::{self, RangeScaleBias};
use super::decoupled;
use crate::measurement::{Angles, Measurement, MeasurementValue, Range, azimuth_elevation};

/// Floor of a position or range variance, m² ((1 mm)²): a σ of zero
/// would make the innovation covariance singular.
pub const POSITION_VARIANCE_FLOOR_M2: f64 = 1e-6;
/// Floor of a velocity variance, m²/s² ((1 mm/s)²).
pub const VELOCITY_VARIANCE_FLOOR_M2PS2: f64 = 1e-6;
/// Floor of an angle variance, rad² ((1 µrad)²).
pub const ANGLE_VARIANCE_FLOOR_RAD2: f64 = 1e-12;
/// Below this range the angles of a target are meaningless, m.
pub const MIN_RANGE_M: f64 = 1.0;
/// Smallest cosine of the predicted elevation of an angles update: within
/// ~0.06° of the zenith or nadir the azimuth and its Jacobian blow up.
pub const MIN_COS_ELEVATION: f64 = 1e-3;

/// The NCV transition `F(dt)` (valid for negative `dt`: retrodiction).
pub fn transition(dt_s: f64) -> Matrix6<f64> {
    let mut f = Matrix6::identity();
    for i in 0..3 {
        f[(i, i + 3)] = dt_s;
    }
    f
}

/// The process noise `Q(|dt|)` of white acceleration with spectral
/// density `psd_m2ps3` per axis. Backwards in time it is also added (with
/// `|dt|`), which keeps a retrodicted covariance conservative.
pub fn process_noise(dt_s: f64, psd_m2ps3: f64) -> Matrix6<f64> {
    let [position, cross, velocity] = process_noise_entries(dt_s, psd_m2ps3);
    let mut q = Matrix6::zeros();
    for i in 0..3 {
        q[(i, i)] = position;
        q[(i, i + 3)] = cross;
        q[(i + 3, i)] = cross;
        q[(i + 3, i + 3)] = velocity;
    }
    q
}

/// The three distinct entries of [`process_noise`] per axis: position
/// variance, position-velocity covariance, velocity variance.
pub(crate) fn process_noise_entries(dt_s: f64, psd_m2ps3: f64) -> [f64; 3] {
    let dt = dt_s.abs();
    [
        psd_m2ps3 * dt * dt * dt / 3.0,
        psd_m2ps3 * dt * dt / 2.0,
        psd_m2ps3 * dt,
    ]
}

/// `F(dt) x`: the position advanced by `dt` × the velocity.
#[inline]
pub(crate) fn predict_state(state: &Vector6<f64>, dt_s: f64) -> Vector6<f64> {
    let mut x = *state;
    for i in 0..3 {
        x[i] += dt_s * state[i + 3];
    }
    x
}

/// `(F x, F P Fᵀ + Q(|dt|))`, symmetrised. Computed by blocks (`F` is
/// identity plus `dt` in the upper right), which costs 72 multiply-adds
/// instead of 432 for the two dense products.
#[inline]
pub fn predict(
    state: &Vector6<f64>,
    covariance: &Matrix6<f64>,
    dt_s: f64,
    psd_m2ps3: f64,
) -> (Vector6<f64>, Matrix6<f64>) {
    let x = predict_state(state, dt_s);
    // F P: add dt × the velocity row to each position row.
    let mut fp = *covariance;
    for i in 0..3 {
        for j in 0..6 {
            fp[(i, j)] += dt_s * covariance[(i + 3, j)];
        }
    }
    // (F P) Fᵀ: add dt × the velocity column to each position column.
    let mut p = fp;
    for j in 0..3 {
        for i in 0..6 {
            p[(i, j)] += dt_s * fp[(i, j + 3)];
        }
    }
    // + Q(|dt|), its twelve non-zero entries only.
    let [position, cross, velocity] = process_noise_entries(dt_s, psd_m2ps3);
    for i in 0..3 {
        p[(i, i)] += position;
        p[(i, i + 3)] += cross;
        p[(i + 3, i)] += cross;
        p[(i + 3, i + 3)] += velocity;
    }
    (x, symmetrise(&p))
}

/// `(A + Aᵀ) / 2`: exactly symmetric (floating-point addition commutes).
pub fn symmetrise<const D: usize>(matrix: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    (matrix + matrix.transpose()) * 0.5
}

/// The smallest pivot [`is_positive_definite`] accepts, relative to its
/// diagonal entry: a matrix closer to singular than that (a correlation
/// within ~1e-10 of ±1) is at the mercy of rounding, and two
/// factorisations of it can disagree on its definiteness.
pub const PIVOT_MARGIN: f64 = 1e-10;

/// Whether every entry is finite and the matrix is positive definite with
/// a margin, as its lower triangle says (the triangle a Cholesky
/// factorisation reads): every pivot of its `L D Lᵀ` factorisation exceeds
/// [`PIVOT_MARGIN`] times its diagonal entry. The pivots are the squares
/// of the Cholesky diagonal, so an accepted matrix has a Cholesky factor
/// (`matrix.cholesky().is_some()`), found here without square roots or a
/// kept factor, which matters because every prediction and update is
/// checked.
///
/// ```
/// use nalgebra::Matrix6;
/// use wellclear_sense::tracker::filter::is_positive_definite;
/// let mut p = Matrix6::identity() * 4.0;
/// p[(1, 0)] = 3.9; // |ρ| < 1: still positive definite
/// p[(0, 1)] = 3.9;
/// assert!(is_positive_definite(&p));
/// p[(1, 0)] = 4.1; // |ρ| > 1
/// assert!(!is_positive_definite(&p));
/// ```
pub fn is_positive_definite(matrix: &Matrix6<f64>) -> bool {
    // A sum of finite numbers times zero is zero; any NaN or infinity
    // (or an overflowing sum, refused too) makes it NaN. Four partial
    // sums, not one chain of 36 dependent additions.
    let mut sums = [0.0f64; 4];
    for chunk in matrix.as_slice().chunks_exact(4) {
        for (sum, v) in sums.iter_mut().zip(chunk) {
            *sum += v;
        }
    }
    if (sums[0] + sums[1] + sums[2] + sums[3]) * 0.0 != 0.0 {
        return false;
    }
    // L (unit diagonal not stored) and D, filled column by column; each
    // column is its own instance so that every loop has a constant trip
    // count, which the compiler unrolls into straight-line code.
    let mut l = [[0.0f64; 6]; 6];
    let mut d = [0.0f64; 6];
    ldl_column::<0>(matrix, &mut l, &mut d)
        && ldl_column::<1>(matrix, &mut l, &mut d)
        && ldl_column::<2>(matrix, &mut l, &mut d)
        && ldl_column::<3>(matrix, &mut l, &mut d)
        && ldl_column::<4>(matrix, &mut l, &mut d)
        && ldl_column::<5>(matrix, &mut l, &mut d)
}

/// Column `J` of the `L D Lᵀ` factorisation of [`is_positive_definite`]:
/// its pivot `D[J]` and `L[i][J]` below it, from the columns before.
/// `false` if the pivot is not above the margin (or not a number).
#[inline(always)]
fn ldl_column<const J: usize>(
    matrix: &Matrix6<f64>,
    l: &mut [[f64; 6]; 6],
    d: &mut [f64; 6],
) -> bool {
    // w[k] = L[J][k] D[k].
    let mut w = [0.0f64; 6];
    let diagonal = matrix[(J, J)];
    let mut pivot = diagonal;
    for k in 0..J {
        w[k] = l[J][k] * d[k];
        pivot -= w[k] * l[J][k];
    }
    // `!(…)` also refuses a NaN.
    if !(pivot > PIVOT_MARGIN * diagonal && pivot > 0.0) {
        return false;
    }
    d[J] = pivot;
    // One division, then products: divisions are slow and serial.
    let inverse = 1.0 / pivot;
    for i in J + 1..6 {
        let mut v = matrix[(i, J)];
        for k in 0..J {
            v -= l[i][k] * w[k];
        }
        l[i][J] = v * inverse;
    }
    true
}

/// `covariance` if it is positive definite, else with its diagonal
/// inflated by a relative jitter (1e-12, then 1e-9, then 1e-6, plus the
/// variance floors) until it is: a prediction of a positive definite
/// matrix is positive definite in exact arithmetic, but with a velocity
/// variance much larger than the position variance (say 10⁹ m/s against
/// 1 mm) rounding can make `F P Fᵀ` singular. Inflating is conservative.
/// `None` if no jitter helps (non-finite entries).
pub fn regularised(covariance: Matrix6<f64>) -> Option<Matrix6<f64>> {
    let mut covariance = covariance;
    regularise(&mut covariance).then_some(covariance)
}

/// [`regularised`] in place: `false`, leaving `covariance` unchanged, where
/// it returns `None` (no copy of the matrix on the common path).
pub fn regularise(covariance: &mut Matrix6<f64>) -> bool {
    if is_positive_definite(covariance) {
        return true;
    }
    for relative in [1e-12, 1e-9, 1e-6] {
        let mut inflated = *covariance;
        for i in 0..6 {
            let floor = if i < 3 {
                POSITION_VARIANCE_FLOOR_M2
            } else {
                VELOCITY_VARIANCE_FLOOR_M2PS2
            };
            inflated[(i, i)] += relative * covariance[(i, i)].abs() + floor;
        }
        if is_positive_definite(&inflated) {
            *covariance = inflated;
            return true;
        }
    }
    false
}

/// An angle wrapped to (−π, π].
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let wrapped = angle_rad.rem_euclid(tau);
    if wrapped > std::f64::consts::PI {
        wrapped - tau
    } else {
        wrapped
    }
}

/// A measurement linearised about a state: innovation `z − h(x)`, Jacobian
/// `H` and noise covariance `R`, of dimension `D`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Linear<const D: usize> {
    pub(super) innovation: SVector<f64, D>,
    pub(super) h: SMatrix<f64, D, 6>,
    pub(super) r: SMatrix<f64, D, D>,
    /// `H`'s velocity columns are zero (a position, angles or range
    /// measured at the state's time): the update reads only the position
    /// rows of `P`, which halves its products.
    pub(super) position_only: bool,
}

/// A linearised measurement of any of the dimensions sensors produce:
/// 2 (bearing only), 3 (position; angles and range) or 6 (position and
/// velocity).
#[derive(Clone, Copy, Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "a temporary of one update, on the stack: boxing would allocate per update"
)]
pub(crate) enum Model {
    Two(Linear<2>),
    Three(Linear<3>),
    Six(Linear<6>),
}

/// The result of a Kalman update.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Updated {
    pub state: Vector6<f64>,
    pub covariance: Matrix6<f64>,
}

impl<const D: usize> Linear<D> {
    /// The model seen from a state `Δ` later (see the module's
    /// documentation): `H' = H F(−Δ)`, `R' = R + H Q(Δ) Hᵀ`.
    fn retrodicted(&self, back: &Matrix6<f64>, noise: &Matrix6<f64>) -> Self {
        let r = self.r + self.h * noise * self.h.transpose();
        Self {
            innovation: self.innovation,
            h: self.h * back,
            r: symmetrise(&r),
            position_only: false,
        }
    }

    /// Squared Mahalanobis distance `νᵀ S⁻¹ ν` of the innovation.
    fn distance_squared(&self, covariance: &Matrix6<f64>) -> Option<f64> {
        let s = if self.position_only {
            self.innovation_covariance_of_position(covariance)
        } else {
            symmetrise(&(self.h * covariance * self.h.transpose() + self.r))
        };
        let cholesky = s.cholesky()?;
        let whitened = cholesky.l().solve_lower_triangular(&self.innovation)?;
        let d2 = whitened.norm_squared();
        d2.is_finite().then_some(d2)
    }

    /// `S = H_p P_pp H_pᵀ + R`, symmetrised, when `H = [H_p 0]`.
    fn innovation_covariance_of_position(&self, covariance: &Matrix6<f64>) -> SMatrix<f64, D, D> {
        let h_position = self.h.fixed_columns::<3>(0);
        let hp = h_position * covariance.fixed_view::<3, 3>(0, 0);
        symmetrise(&(hp * h_position.transpose() + self.r))
    }

    /// Applies [`Self::update`] to `state` and `covariance` in place;
    /// `false`, leaving them unchanged, where it returns `None`.
    fn update_in_place(&self, state: &mut Vector6<f64>, covariance: &mut Matrix6<f64>) -> bool {
        if self.position_only {
            return self.update_of_position_in_place::<false>(state, covariance);
        }
        match self.update(state, covariance) {
            Some(updated) => {
                *state = updated.state;
                *covariance = updated.covariance;
                true
            }
            None => false,
        }
    }

    /// The Joseph-form update `P' = (I − KH) P (I − KH)ᵀ + K R Kᵀ`, or
    /// `None` if `S` or `P'` is not positive definite or anything is not
    /// finite.
    pub(super) fn update(
        &self,
        state: &Vector6<f64>,
        covariance: &Matrix6<f64>,
    ) -> Option<Updated> {
        if self.position_only {
            return self.update_of_position(state, covariance);
        }
        self.update_general_and(state, covariance, None)
    }

    /// [`Self::update`] by the general products, and, when it succeeds,
    /// also `v ← v − K y` for `also = Some((v, y))`, as
    /// [`Self::update_of_position_in_place_and`].
    pub(super) fn update_general_and(
        &self,
        state: &Vector6<f64>,
        covariance: &Matrix6<f64>,
        also: Option<(&mut Vector6<f64>, SVector<f64, D>)>,
    ) -> Option<Updated> {
        let hp = self.h * covariance;
        let s = symmetrise(&(hp * self.h.transpose() + self.r));
        let cholesky = s.cholesky()?;
        // Kᵀ = S⁻¹ H P (P and S symmetric).
        let gain_t = cholesky.solve(&hp);
        let gain = gain_t.transpose();
        let x = state + gain * self.innovation;
        // Joseph form without 6×6×6 products: with A = (I − KH) P,
        // A (I − KH)ᵀ + K R Kᵀ = A + (K R − A Hᵀ) Kᵀ (half the work).
        let a = covariance - gain * hp;
        let p = symmetrise(&(a + (gain * self.r - a * self.h.transpose()) * gain_t));
        if !(x.iter().all(|v| v.is_finite()) && is_positive_definite(&p)) {
            return None;
        }
        if let Some((v, y)) = also {
            // K y = (H P)ᵀ S⁻¹ y.
            *v -= hp.transpose() * cholesky.solve(&y);
        }
        Some(Updated {
            state: x,
            covariance: p,
        })
    }

    /// [`Self::update`] when `H = [H_p 0]`: the same Joseph form with the
    /// products by `H` reduced to its position block (`H P` reads the
    /// position rows of `P`, `A Hᵀ` the position columns of `A`), written
    /// over plain arrays with constant bounds: the compiler unrolls every
    /// loop, which makes this update about twice as fast as the same
    /// products through nalgebra's generic ones.
    fn update_of_position(
        &self,
        state: &Vector6<f64>,
        covariance: &Matrix6<f64>,
    ) -> Option<Updated> {
        let mut updated = Updated {
            state: *state,
            covariance: *covariance,
        };
        self.update_of_position_in_place::<false>(&mut updated.state, &mut updated.covariance)
            .then_some(updated)
    }

    /// [`Self::update_of_position`] in place: `false`, leaving `state` and
    /// `covariance` unchanged, where it returns `None` (no 300-byte result
    /// to copy back). `IDENTITY` says that `H_p` is the identity and `R`
    /// diagonal (a measured position): the products by `H` and by the
    /// zeros of `R` are left out, which changes no bit of the result (each
    /// multiplies by one or adds a zero).
    fn update_of_position_in_place<const IDENTITY: bool>(
        &self,
        state: &mut Vector6<f64>,
        covariance: &mut Matrix6<f64>,
    ) -> bool {
        self.update_of_position_in_place_and::<IDENTITY>(state, covariance, None)
    }

    /// [`Self::update_of_position_in_place`], and, when it succeeds, also
    /// `v ← v − K y` for `also = Some((v, y))`: the gain applied to another
    /// vector (the range bias's cross-covariance, `tracker::consider`).
    #[allow(
        clippy::needless_range_loop,
        reason = "index loops over the matrices read like the formulas"
    )]
    #[inline(always)]
    pub(super) fn update_of_position_in_place_and<const IDENTITY: bool>(
        &self,
        state: &mut Vector6<f64>,
        covariance: &mut Matrix6<f64>,
        also: Option<(&mut Vector6<f64>, SVector<f64, D>)>,
    ) -> bool {
        debug_assert!(self.position_only);
        debug_assert!(
            !IDENTITY
                || (0..D).all(|r| (0..D).all(|c| {
                    let one = if r == c { 1.0 } else { 0.0 };
                    self.h[(r, c)] == one && (r == c || self.r[(r, c)] == 0.0)
                }))
        );
        let p = &*covariance;
        let (hp, s) = self.projected_covariance::<IDENTITY>(p);
        // Kᵀ = S⁻¹ H P, then K (6 × D).
        let Some(gain_t) = solve_spd(&symmetrise(&s), &hp) else {
            return false;
        };
        let mut gain = [[0.0f64; D]; 6];
        for (i, row) in gain.iter_mut().enumerate() {
            for (r, entry) in row.iter_mut().enumerate() {
                *entry = gain_t[r][i];
            }
        }
        let mut x = *state;
        for (i, row) in gain.iter().enumerate() {
            for r in 0..D {
                x[i] += row[r] * self.innovation[r];
            }
        }
        let updated = self.joseph_covariance::<IDENTITY>(p, &hp, &gain, &gain_t);
        if !(x.iter().all(|v| v.is_finite()) && is_positive_definite(&updated)) {
            return false;
        }
        if let Some((v, y)) = also {
            for (i, row) in gain.iter().enumerate() {
                for r in 0..D {
                    v[i] -= row[r] * y[r];
                }
            }
        }
        *state = x;
        *covariance = updated;
        true
    }

    /// `H P` (D × 6) and the innovation's covariance `S = (H P) Hᵀ + R`
    /// (not yet symmetrised) of [`Self::update_of_position_in_place_and`].
    #[allow(
        clippy::needless_range_loop,
        reason = "index loops over the matrices read like the formulas"
    )]
    #[inline(always)]
    fn projected_covariance<const IDENTITY: bool>(
        &self,
        p: &Matrix6<f64>,
    ) -> ([[f64; 6]; D], SMatrix<f64, D, D>) {
        let h = &self.h;
        // H P (D × 6).
        let mut hp = [[0.0f64; 6]; D];
        for (r, row) in hp.iter_mut().enumerate() {
            for (c, entry) in row.iter_mut().enumerate() {
                *entry = if IDENTITY {
                    p[(r, c)]
                } else {
                    h[(r, 0)] * p[(0, c)] + h[(r, 1)] * p[(1, c)] + h[(r, 2)] * p[(2, c)]
                };
            }
        }
        // S = (H P) Hᵀ + R, symmetrised.
        let mut s = SMatrix::<f64, D, D>::zeros();
        for r in 0..D {
            for c in 0..D {
                s[(r, c)] = if IDENTITY {
                    if r == c {
                        hp[r][c] + self.r[(r, c)]
                    } else {
                        hp[r][c]
                    }
                } else {
                    hp[r][0] * h[(c, 0)]
                        + hp[r][1] * h[(c, 1)]
                        + hp[r][2] * h[(c, 2)]
                        + self.r[(r, c)]
                };
            }
        }
        (hp, s)
    }

    /// The Joseph form `P' = (I − K H) P (I − K H)ᵀ + K R Kᵀ`, symmetrised,
    /// of [`Self::update_of_position_in_place_and`], from `H P` and the
    /// gain `K` (and its transpose).
    #[allow(
        clippy::needless_range_loop,
        reason = "index loops over the matrices read like the formulas"
    )]
    #[inline(always)]
    fn joseph_covariance<const IDENTITY: bool>(
        &self,
        p: &Matrix6<f64>,
        hp: &[[f64; 6]; D],
        gain: &[[f64; D]; 6],
        gain_t: &[[f64; 6]; D],
    ) -> Matrix6<f64> {
        let h = &self.h;
        // A = P − K H P; M = K R − A Hᵀ; P' = A + M Kᵀ (see `update`).
        // Every loop over `j` runs along rows in memory (SIMD), each entry
        // summing its terms in the order of `r` as the formulas do.
        let mut a = [[0.0f64; 6]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, entry) in row.iter_mut().enumerate() {
                *entry = p[(i, j)];
            }
            for r in 0..D {
                for j in 0..6 {
                    row[j] -= gain[i][r] * hp[r][j];
                }
            }
        }
        let mut m = [[0.0f64; D]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            for (r, entry) in row.iter_mut().enumerate() {
                *entry = if IDENTITY {
                    -a[i][r] + gain[i][r] * self.r[(r, r)]
                } else {
                    let mut v = -(a[i][0] * h[(r, 0)] + a[i][1] * h[(r, 1)] + a[i][2] * h[(r, 2)]);
                    for q in 0..D {
                        v += gain[i][q] * self.r[(q, r)];
                    }
                    v
                };
            }
        }
        let mut joseph = a;
        for (i, row) in joseph.iter_mut().enumerate() {
            for r in 0..D {
                for j in 0..6 {
                    row[j] += m[i][r] * gain_t[r][j];
                }
            }
        }
        // Symmetrised as `symmetrise` does, straight into the result.
        let mut updated = Matrix6::zeros();
        for i in 0..6 {
            for j in 0..6 {
                updated[(i, j)] = (joseph[i][j] + joseph[j][i]) * 0.5;
            }
        }
        updated
    }
}

/// `S⁻¹ B` for a symmetric positive definite `S` (D × D) and the rows of
/// `B` (D × 6), by an unrolled Cholesky factorisation; `None` if `S` is not
/// positive definite or not finite.
#[allow(
    clippy::needless_range_loop,
    reason = "index loops over the matrices read like the formulas"
)]
fn solve_spd<const D: usize>(s: &SMatrix<f64, D, D>, b: &[[f64; 6]; D]) -> Option<[[f64; 6]; D]> {
    // S = L Lᵀ, the diagonal of L kept as its inverse.
    let mut l = [[0.0f64; D]; D];
    let mut inverse_diagonal = [0.0f64; D];
    for j in 0..D {
        let mut diagonal = s[(j, j)];
        for k in 0..j {
            diagonal -= l[j][k] * l[j][k];
        }
        if !(diagonal > 0.0 && diagonal.is_finite()) {
            return None;
        }
        // Divisions are slow and serial: one per row, then products.
        let inverse = 1.0 / diagonal.sqrt();
        inverse_diagonal[j] = inverse;
        for i in j + 1..D {
            let mut v = s[(i, j)];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v * inverse;
        }
    }
    // L Y = B, then Lᵀ X = Y, column by column of B.
    let mut x = *b;
    for c in 0..6 {
        for i in 0..D {
            let mut v = x[i][c];
            for k in 0..i {
                v -= l[i][k] * x[k][c];
            }
            x[i][c] = v * inverse_diagonal[i];
        }
        for i in (0..D).rev() {
            let mut v = x[i][c];
            for k in i + 1..D {
                v -= l[k][i] * x[k][c];
            }
            x[i][c] = v * inverse_diagonal[i];
        }
    }
    Some(x)
}

impl Model {
    /// The dimension of the measurement.
    pub fn dimension(&self) -> usize {
        match self {
            Self::Two(_) => 2,
            Self::Three(_) => 3,
            Self::Six(_) => 6,
        }
    }

    /// See [`Linear::distance_squared`].
    pub fn distance_squared(&self, covariance: &Matrix6<f64>) -> Option<f64> {
        match self {
            Self::Two(l) => l.distance_squared(covariance),
            Self::Three(l) => l.distance_squared(covariance),
            Self::Six(l) => l.distance_squared(covariance),
        }
    }

    /// See [`Linear::update`].
    pub fn update(&self, state: &Vector6<f64>, covariance: &Matrix6<f64>) -> Option<Updated> {
        match self {
            Self::Two(l) => l.update(state, covariance),
            Self::Three(l) => l.update(state, covariance),
            Self::Six(l) => l.update(state, covariance),
        }
    }

    fn retrodicted(&self, back: &Matrix6<f64>, noise: &Matrix6<f64>) -> Self {
        match self {
            Self::Two(l) => Self::Two(l.retrodicted(back, noise)),
            Self::Three(l) => Self::Three(l.retrodicted(back, noise)),
            Self::Six(l) => Self::Six(l.retrodicted(back, noise)),
        }
    }
}

/// The model of `measurement` for a state at `state_time_s`, which must not
/// be earlier than the measurement (the caller predicts first). `None`
/// when the geometry is degenerate (angles of a target at the sensor or
/// straight above or below it) or the numbers are not finite.
pub(crate) fn effective_model(
    state: &Vector6<f64>,
    state_time_s: f64,
    measurement: &Measurement,
    psd_m2ps3: f64,
) -> Option<Model> {
    let lag_s = state_time_s - measurement.time_s;
    if !(lag_s.is_finite() && lag_s >= 0.0) {
        return None;
    }
    if lag_s == 0.0 {
        return linearise(&measurement.value, state);
    }
    let back = transition(-lag_s);
    let retrodicted = back * state;
    let model = linearise(&measurement.value, &retrodicted)?;
    Some(model.retrodicted(&back, &process_noise(lag_s, psd_m2ps3)))
}

/// A variance from a σ, floored.
fn variance(sigma: f64, floor: f64) -> f64 {
    (sigma * sigma).max(floor)
}

/// Linearises a measurement about `state`.
fn linearise(value: &MeasurementValue, state: &Vector6<f64>) -> Option<Model> {
    let position = state.fixed_rows::<3>(0).into_owned();
    match value {
        MeasurementValue::Position {
            position_ned_m,
            sigma_m,
        } => Some(Model::Three(position_model(
            position_ned_m,
            sigma_m,
            &position,
        ))),
        MeasurementValue::PositionVelocity {
            position_ned_m,
            position_sigma_m,
            velocity_ned_mps,
            velocity_sigma_mps,
            ..
        } => {
            let z = Vector6::new(
                position_ned_m.x,
                position_ned_m.y,
                position_ned_m.z,
                velocity_ned_mps.x,
                velocity_ned_mps.y,
                velocity_ned_mps.z,
            );
            let mut r = Vector6::zeros();
            for i in 0..3 {
                r[i] = variance(position_sigma_m[i], POSITION_VARIANCE_FLOOR_M2);
                r[i + 3] = variance(velocity_sigma_mps[i], VELOCITY_VARIANCE_FLOOR_M2PS2);
            }
            Some(Model::Six(Linear {
                innovation: z - state,
                h: Matrix6::identity(),
                r: Matrix6::from_diagonal(&r),
                position_only: false,
            }))
        }
        MeasurementValue::Angles(angles) => {
            let geometry = AnglesGeometry::try_new(angles, &position)?;
            Some(match &angles.range {
                None => Model::Two(geometry.bearing_model()),
                Some(range) => Model::Three(geometry.bearing_range_model(range)),
            })
        }
    }
}

/// Updates `state` and `covariance` in place with a measurement of the
/// position alone (a position, or angles with or without range) made at
/// the state's own time: the tracker's common case, done without the
/// [`Model`] enum (whose 600-byte moves cost as much as the arithmetic).
/// `None` for a degenerate geometry or a measurement with a velocity
/// (unchanged); `Some(false)` when the update is refused numerically
/// (unchanged); `Some(true)` when applied.
pub(crate) fn update_position_only(
    value: &MeasurementValue,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
) -> Option<bool> {
    let position = state.fixed_rows::<3>(0).into_owned();
    match value {
        MeasurementValue::Position {
            position_ned_m,
            sigma_m,
        } => Some(if decoupled::is_decoupled(covariance) {
            decoupled::update_position(&position_ned_m.coords, sigma_m, state, covariance)
        } else {
            // `H_p = I`, `R` diagonal.
            position_model(position_ned_m, sigma_m, &position)
                .update_of_position_in_place::<true>(state, covariance)
        }),
        MeasurementValue::Angles(angles) => {
            let geometry = AnglesGeometry::try_new(angles, &position)?;
            Some(match &angles.range {
                None => geometry.bearing_model().update_in_place(state, covariance),
                Some(range) => geometry
                    .bearing_range_model(range)
                    .update_in_place(state, covariance),
            })
        }
        MeasurementValue::PositionVelocity { .. } => None,
    }
}

/// [`update_position_only`] for a track that considers a range bias
/// ([`RangeScaleBias`]): an angles measurement made at the state's own
/// time, its range carrying the bias if `scaled` (∂z/∂b the predicted
/// range). `None` for another kind of measurement or a degenerate geometry
/// (unchanged); `Some(false)` when refused numerically; `Some(true)` when
/// applied. Without the [`Model`] enum, as [`update_position_only`].
pub(crate) fn update_angles_considering(
    value: &MeasurementValue,
    scaled: bool,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
    bias: &mut RangeScaleBias,
) -> Option<bool> {
    let MeasurementValue::Angles(angles) = value else {
        return None;
    };
    let position = state.fixed_rows::<3>(0).into_owned();
    let geometry = AnglesGeometry::try_new(angles, &position)?;
    Some(match &angles.range {
        None => consider::update_of(&geometry.bearing_model(), 0.0, state, covariance, bias),
        Some(range) => {
            let range_scale_m = if scaled { geometry.range_m } else { 0.0 };
            let model = geometry.bearing_range_model(range);
            consider::update_of(&model, range_scale_m, state, covariance, bias)
        }
    })
}

/// [`distance_squared_position_only`] for a track that considers a range
/// bias, as [`update_angles_considering`]: `None` for another kind of
/// measurement, a degenerate geometry or a failure.
pub(crate) fn distance_squared_angles_considering(
    value: &MeasurementValue,
    scaled: bool,
    state: &Vector6<f64>,
    covariance: &Matrix6<f64>,
    bias: &RangeScaleBias,
) -> Option<(f64, usize)> {
    let MeasurementValue::Angles(angles) = value else {
        return None;
    };
    let position = state.fixed_rows::<3>(0).into_owned();
    let geometry = AnglesGeometry::try_new(angles, &position)?;
    match &angles.range {
        None => Some((
            consider::distance_squared_of(&geometry.bearing_model(), 0.0, covariance, bias)?,
            2,
        )),
        Some(range) => {
            let range_scale_m = if scaled { geometry.range_m } else { 0.0 };
            let model = geometry.bearing_range_model(range);
            Some((
                consider::distance_squared_of(&model, range_scale_m, covariance, bias)?,
                3,
            ))
        }
    }
}

/// The general (6 × 6) update of a measured position, in place, as
/// [`update_position_only`] would apply it to a coupled covariance: for
/// the tests of [`decoupled`].
#[cfg(test)]
pub(crate) fn update_position_in_general(
    position_ned_m: &Point3<f64>,
    sigma_m: &Vector3<f64>,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
) -> bool {
    let position = state.fixed_rows::<3>(0).into_owned();
    position_model(position_ned_m, sigma_m, &position)
        .update_of_position_in_place::<true>(state, covariance)
}

/// The squared Mahalanobis distance and dimension of a measurement of the
/// position alone made at the state's own time, like
/// [`update_position_only`] without the [`Model`] enum. `None` for a
/// degenerate geometry, a measurement with a velocity, or a failure.
pub(crate) fn distance_squared_position_only(
    value: &MeasurementValue,
    state: &Vector6<f64>,
    covariance: &Matrix6<f64>,
) -> Option<(f64, usize)> {
    let position = state.fixed_rows::<3>(0).into_owned();
    match value {
        MeasurementValue::Position {
            position_ned_m,
            sigma_m,
        } => Some((
            position_model(position_ned_m, sigma_m, &position).distance_squared(covariance)?,
            3,
        )),
        MeasurementValue::Angles(angles) => {
            let geometry = AnglesGeometry::try_new(angles, &position)?;
            match &angles.range {
                None => Some((geometry.bearing_model().distance_squared(covariance)?, 2)),
                Some(range) => Some((
                    geometry
                        .bearing_range_model(range)
                        .distance_squared(covariance)?,
                    3,
                )),
            }
        }
        MeasurementValue::PositionVelocity { .. } => None,
    }
}

/// The model of a measured position about the predicted `position`.
fn position_model(
    position_ned_m: &Point3<f64>,
    sigma_m: &Vector3<f64>,
    position: &Vector3<f64>,
) -> Linear<3> {
    let mut h = SMatrix::<f64, 3, 6>::zeros();
    h.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
    let r = SMatrix::<f64, 3, 3>::from_diagonal(
        &sigma_m.map(|s| variance(s, POSITION_VARIANCE_FLOOR_M2)),
    );
    Linear {
        innovation: position_ned_m.coords - position,
        h,
        r,
        position_only: true,
    }
}

/// The EKF linearisation of azimuth, elevation and optional range of
/// `p − own_position` about a predicted position `p`.
struct AnglesGeometry {
    /// `p − own_position`, m.
    relative: Vector3<f64>,
    range_m: f64,
    /// ∂az/∂p and ∂el/∂p.
    d_azimuth: [f64; 3],
    d_elevation: [f64; 3],
    /// Measured minus predicted azimuth (wrapped) and elevation, rad.
    innovation_angles: [f64; 2],
    angle_variance_rad2: f64,
}

impl AnglesGeometry {
    /// `None` when the target is at the sensor or within
    /// [`MIN_COS_ELEVATION`] of straight above or below it.
    fn try_new(angles: &Angles, position: &Vector3<f64>) -> Option<Self> {
        let relative = position - angles.own_position_ned_m.coords;
        let range_m = relative.norm();
        let horizontal_m = relative.x.hypot(relative.y);
        if !(range_m.is_finite()
            && range_m >= MIN_RANGE_M
            && horizontal_m >= MIN_COS_ELEVATION * range_m)
        {
            return None;
        }
        let (azimuth, elevation) = azimuth_elevation(&relative);
        let (n, e, d) = (relative.x, relative.y, relative.z);
        let (h2, r2) = (horizontal_m * horizontal_m, range_m * range_m);
        // el = atan2(−d, ρ), ρ = √(n² + e²).
        Some(Self {
            relative,
            range_m,
            d_azimuth: [-e / h2, n / h2, 0.0],
            d_elevation: [
                d * n / (r2 * horizontal_m),
                d * e / (r2 * horizontal_m),
                -horizontal_m / r2,
            ],
            innovation_angles: [
                wrap_angle_rad(angles.azimuth_rad - azimuth),
                angles.elevation_rad - elevation,
            ],
            angle_variance_rad2: variance(angles.sigma_rad, ANGLE_VARIANCE_FLOOR_RAD2),
        })
    }

    /// Azimuth and elevation.
    fn bearing_model(&self) -> Linear<2> {
        let mut h = SMatrix::<f64, 2, 6>::zeros();
        for j in 0..3 {
            h[(0, j)] = self.d_azimuth[j];
            h[(1, j)] = self.d_elevation[j];
        }
        Linear {
            innovation: SVector::<f64, 2>::from(self.innovation_angles),
            h,
            r: SMatrix::<f64, 2, 2>::from_diagonal_element(self.angle_variance_rad2),
            position_only: true,
        }
    }

    /// Azimuth, elevation and range.
    fn bearing_range_model(&self, range: &Range) -> Linear<3> {
        let mut h = SMatrix::<f64, 3, 6>::zeros();
        for j in 0..3 {
            h[(0, j)] = self.d_azimuth[j];
            h[(1, j)] = self.d_elevation[j];
            h[(2, j)] = self.relative[j] / self.range_m;
        }
        let r = SMatrix::<f64, 3, 3>::from_diagonal(&Vector3::new(
            self.angle_variance_rad2,
            self.angle_variance_rad2,
            variance(range.sigma_m, POSITION_VARIANCE_FLOOR_M2),
        ));
        Linear {
            innovation: Vector3::new(
                self.innovation_angles[0],
                self.innovation_angles[1],
                range.range_m - self.range_m,
            ),
            h,
            r,
            position_only: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::{Range, line_of_sight};
    use approx::assert_relative_eq;
    use nalgebra::Point3;

    fn position_measurement(time_s: f64, z: [f64; 3], sigma_m: f64) -> Measurement {
        Measurement {
            time_s,
            sensor: 0,
            value: MeasurementValue::Position {
                position_ned_m: Point3::from(z),
                sigma_m: Vector3::repeat(sigma_m),
            },
            truth_index: None,
        }
    }

    fn spd_covariance() -> Matrix6<f64> {
        let a = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        a * a.transpose() + Matrix6::identity() * 3.0
    }

    #[test]
    fn block_prediction_matches_dense_products() {
        let p = spd_covariance();
        let x = Vector6::new(1.0, 2.0, 3.0, 4.0, -5.0, 6.0);
        for dt in [0.0, 0.1, -0.7, 3.0] {
            let (x1, p1) = predict(&x, &p, dt, 2.5);
            let f = transition(dt);
            assert_relative_eq!(x1, f * x, epsilon = 1e-12);
            assert_relative_eq!(
                p1,
                f * p * f.transpose() + process_noise(dt, 2.5),
                epsilon = 1e-9
            );
        }
        // Q of one axis: q [[dt³/3, dt²/2], [dt²/2, dt]].
        let q = process_noise(-2.0, 3.0);
        assert_relative_eq!(q[(1, 1)], 8.0);
        assert_relative_eq!(q[(1, 4)], 6.0);
        assert_relative_eq!(q[(4, 4)], 6.0);
        assert_eq!(q[(0, 4)], 0.0);
    }

    #[test]
    fn joseph_update_of_a_scalar_case() {
        // P_pp = 100, R = 25 per axis: the posterior variance is 20 and the
        // estimate moves 4/5 of the way to the measurement.
        let p = Matrix6::from_diagonal(&Vector6::new(100.0, 100.0, 100.0, 1.0, 1.0, 1.0));
        let m = position_measurement(0.0, [10.0, 0.0, -5.0], 5.0);
        let model = effective_model(&Vector6::zeros(), 0.0, &m, 1.0).unwrap();
        assert_eq!(model.dimension(), 3);
        assert_relative_eq!(model.distance_squared(&p).unwrap(), 125.0 / 125.0);
        let updated = model.update(&Vector6::zeros(), &p).unwrap();
        assert_relative_eq!(updated.state[0], 8.0, epsilon = 1e-12);
        assert_relative_eq!(updated.state[2], -4.0, epsilon = 1e-12);
        assert_relative_eq!(updated.covariance[(0, 0)], 20.0, epsilon = 1e-12);
        assert_relative_eq!(updated.covariance[(3, 3)], 1.0, epsilon = 1e-12);
        assert!(is_positive_definite(&updated.covariance));
    }

    #[test]
    fn zero_sigma_is_floored() {
        let p = Matrix6::identity() * 1e-9;
        let m = position_measurement(0.0, [1.0, 2.0, 3.0], 0.0);
        let model = effective_model(&Vector6::zeros(), 0.0, &m, 1.0).unwrap();
        let updated = model.update(&Vector6::zeros(), &p).unwrap();
        assert!(updated.state.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn out_of_sequence_with_no_lag_is_the_ordinary_update() {
        let p = spd_covariance();
        let x = Vector6::new(5.0, 1.0, -2.0, 3.0, 0.0, 1.0);
        let m = position_measurement(2.0, [6.0, 0.0, -1.0], 2.0);
        let now = effective_model(&x, 2.0, &m, 1.0)
            .unwrap()
            .update(&x, &p)
            .unwrap();
        let late = effective_model(&x, 2.0 + 1e-9, &m, 1.0)
            .unwrap()
            .update(&x, &p)
            .unwrap();
        assert_relative_eq!(now.state, late.state, epsilon = 1e-6);
        assert_relative_eq!(now.covariance, late.covariance, epsilon = 1e-6);
    }

    /// With process noise the retrodiction is approximate: close to the
    /// in-order result (update at the measurement's time, then predict)
    /// and not more confident than it.
    #[test]
    fn retrodiction_is_close_to_the_in_order_update() {
        let p0 = spd_covariance() * 10.0;
        let x0 = Vector6::new(0.0, 0.0, 0.0, 10.0, -3.0, 1.0);
        let m = position_measurement(0.0, [1.0, -1.0, 0.5], 3.0);
        let q = 1.0;
        let at_0 = effective_model(&x0, 0.0, &m, q)
            .unwrap()
            .update(&x0, &p0)
            .unwrap();
        let (x_in_order, p_in_order) = predict(&at_0.state, &at_0.covariance, 0.5, q);
        let (x1, p1) = predict(&x0, &p0, 0.5, q);
        let late = effective_model(&x1, 0.5, &m, q)
            .unwrap()
            .update(&x1, &p1)
            .unwrap();
        let sigma = p_in_order.diagonal().map(f64::sqrt);
        for i in 0..6 {
            assert!(
                (late.state[i] - x_in_order[i]).abs() < 0.1 * sigma[i],
                "{i}: {late:?}"
            );
        }
        assert!(late.covariance.trace() >= p_in_order.trace() * (1.0 - 1e-9));
        assert!(late.covariance.trace() < p_in_order.trace() * 1.1);
        assert!(is_positive_definite(&late.covariance));
    }

    #[test]
    fn ill_conditioned_predictions_are_regularised() {
        // Position σ 1 mm, velocity σ 10⁹ m/s: F P Fᵀ rounds to singular.
        let p = Matrix6::from_diagonal(&Vector6::new(1e-6, 1e-6, 1e-6, 1e18, 1e18, 1e18));
        let (_, predicted) = predict(&Vector6::zeros(), &p, 0.75, 0.0);
        let fixed = regularised(predicted).unwrap();
        assert!(is_positive_definite(&fixed));
        assert!(fixed[(0, 0)] >= predicted[(0, 0)]);
        assert!(regularised(Matrix6::from_element(f64::NAN)).is_none());
        assert_eq!(regularised(p), Some(p));
    }

    /// The out-of-sequence update equals the exact fusion when there is no
    /// process noise: with `q = 0` retrodiction is exact.
    #[test]
    fn retrodiction_is_exact_without_process_noise() {
        let p0 = spd_covariance();
        let x0 = Vector6::new(0.0, 0.0, 0.0, 10.0, -3.0, 1.0);
        let m = position_measurement(0.0, [1.0, -1.0, 0.5], 3.0);
        // Exact: update at t = 0, then predict to t = 1.5.
        let at_0 = effective_model(&x0, 0.0, &m, 0.0)
            .unwrap()
            .update(&x0, &p0)
            .unwrap();
        let (x_exact, p_exact) = predict(&at_0.state, &at_0.covariance, 1.5, 0.0);
        // Out of sequence: predict first, then update with the old measurement.
        let (x1, p1) = predict(&x0, &p0, 1.5, 0.0);
        let late = effective_model(&x1, 1.5, &m, 0.0)
            .unwrap()
            .update(&x1, &p1)
            .unwrap();
        assert_relative_eq!(late.state, x_exact, epsilon = 1e-9);
        assert_relative_eq!(late.covariance, p_exact, epsilon = 1e-9);
    }

    /// The position-only products give the dense update and distance, for
    /// every model whose Jacobian has zero velocity columns.
    #[test]
    fn position_only_update_matches_the_dense_one() {
        fn check<const D: usize>(model: &Linear<D>, x: &Vector6<f64>, p: &Matrix6<f64>) {
            assert!(model.position_only);
            assert!(model.h.fixed_columns::<3>(3).iter().all(|v| *v == 0.0));
            let dense = Linear {
                position_only: false,
                ..*model
            };
            let (fast, slow) = (model.update(x, p).unwrap(), dense.update(x, p).unwrap());
            assert_relative_eq!(fast.state, slow.state, epsilon = 1e-9, max_relative = 1e-12);
            assert_relative_eq!(
                fast.covariance,
                slow.covariance,
                epsilon = 1e-9,
                max_relative = 1e-12
            );
            assert_relative_eq!(
                model.distance_squared(p).unwrap(),
                dense.distance_squared(p).unwrap(),
                max_relative = 1e-12
            );
        }
        let p = spd_covariance() * 40.0;
        let x = Vector6::new(900.0, -400.0, -250.0, -30.0, 5.0, 1.0);
        let position = position_measurement(0.0, [905.0, -398.0, -251.0], 5.0);
        let Some(Model::Three(model)) = linearise(&position.value, &x) else {
            panic!("expected a 3-D model");
        };
        check(&model, &x, &p);
        for range in [None, Some(Range::unbiased(1000.0, 30.0))] {
            let value = MeasurementValue::Angles(Angles {
                own_position_ned_m: Point3::new(0.0, 0.0, -300.0),
                azimuth_rad: -0.41,
                elevation_rad: 0.06,
                sigma_rad: 0.5e-3,
                range,
            });
            match linearise(&value, &x) {
                Some(Model::Two(model)) => check(&model, &x, &p),
                Some(Model::Three(model)) => check(&model, &x, &p),
                other => panic!("unexpected model {other:?}"),
            }
        }
    }

    #[test]
    fn the_pivot_test_agrees_with_cholesky() {
        let base = spd_covariance();
        let mut seen = [false; 2];
        for k in 0..200u32 {
            // A family crossing the boundary of positive definiteness.
            let shift = f64::from(k) * 0.05 - 5.0;
            let mut m = base;
            m[(2, 4)] += shift * 3.0;
            m[(4, 2)] += shift * 3.0;
            m[(5, 5)] += shift;
            let definite = is_positive_definite(&m);
            assert_eq!(definite, m.cholesky().is_some(), "shift {shift}");
            seen[usize::from(definite)] = true;
        }
        assert_eq!(seen, [true, true], "the family crosses the boundary");
        let mut nan = base;
        nan[(5, 0)] = f64::NAN;
        assert!(!is_positive_definite(&nan));
        assert!(!is_positive_definite(&(base * f64::MAX)));
    }

    #[test]
    fn angle_jacobian_matches_finite_differences() {
        let own = Point3::new(10.0, -20.0, -300.0);
        let state = Vector6::new(1500.0, 800.0, -700.0, 0.0, 0.0, 0.0);
        let angles = Angles {
            own_position_ned_m: own,
            azimuth_rad: 0.0,
            elevation_rad: 0.0,
            sigma_rad: 1e-3,
            range: Some(Range::unbiased(0.0, 5.0)),
        };
        let value = MeasurementValue::Angles(angles);
        let Some(Model::Three(base)) = linearise(&value, &state) else {
            panic!("expected a 3-D model");
        };
        for j in 0..3 {
            let step = 1e-3;
            let mut moved = state;
            moved[j] += step;
            let Some(Model::Three(other)) = linearise(&value, &moved) else {
                panic!("expected a 3-D model");
            };
            // The innovation is z − h(x): its change is −H Δx.
            for i in 0..3 {
                let numeric = -(other.innovation[i] - base.innovation[i]) / step;
                assert_relative_eq!(numeric, base.h[(i, j)], epsilon = 1e-7, max_relative = 1e-4);
            }
        }
        // The measured angles of the true line of sight give a zero innovation.
        let relative = state.fixed_rows::<3>(0) - own.coords;
        let (az, el) = azimuth_elevation(&relative);
        let u = line_of_sight(az, el);
        assert_relative_eq!(u * relative.norm(), relative, epsilon = 1e-9);
    }

    #[test]
    fn degenerate_angles_are_refused() {
        let angles = |own: Point3<f64>| {
            MeasurementValue::Angles(Angles {
                own_position_ned_m: own,
                azimuth_rad: 0.0,
                elevation_rad: 0.0,
                sigma_rad: 1e-3,
                range: None,
            })
        };
        let state = Vector6::new(0.0, 0.0, -1000.0, 0.0, 0.0, 0.0);
        // At the sensor, and straight overhead.
        assert!(linearise(&angles(Point3::new(0.0, 0.0, -1000.2)), &state).is_none());
        assert!(linearise(&angles(Point3::origin()), &state).is_none());
        assert!(linearise(&angles(Point3::new(100.0, 0.0, 0.0)), &state).is_some());
    }

    #[test]
    fn angles_wrap_to_the_half_open_interval() {
        let pi = std::f64::consts::PI;
        assert_relative_eq!(wrap_angle_rad(pi), pi);
        assert_relative_eq!(wrap_angle_rad(-pi), pi);
        assert_relative_eq!(wrap_angle_rad(3.0 * pi / 2.0), -pi / 2.0, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle_rad(-0.1), -0.1, epsilon = 1e-15);
        // Across the ±π seam the innovation is small, not ~2π.
        let own = Point3::origin();
        let state = Vector6::new(-1000.0, -1.0, 0.0, 0.0, 0.0, 0.0);
        let value = MeasurementValue::Angles(Angles {
            own_position_ned_m: own,
            azimuth_rad: pi - 0.001,
            elevation_rad: 0.0,
            sigma_rad: 1e-3,
            range: None,
        });
        let Some(Model::Two(model)) = linearise(&value, &state) else {
            panic!("expected a 2-D model");
        };
        assert!(model.innovation[0].abs() < 0.01);
    }
}
