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

use nalgebra::{Matrix6, SMatrix, SVector, Vector3, Vector6};

use crate::measurement::{Angles, Measurement, MeasurementValue, azimuth_elevation};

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
    let dt = dt_s.abs();
    let position = psd_m2ps3 * dt * dt * dt / 3.0;
    let cross = psd_m2ps3 * dt * dt / 2.0;
    let velocity = psd_m2ps3 * dt;
    let mut q = Matrix6::zeros();
    for i in 0..3 {
        q[(i, i)] = position;
        q[(i, i + 3)] = cross;
        q[(i + 3, i)] = cross;
        q[(i + 3, i + 3)] = velocity;
    }
    q
}

/// `(F x, F P Fᵀ + Q(|dt|))`, symmetrised. Computed by blocks (`F` is
/// identity plus `dt` in the upper right), which costs 72 multiply-adds
/// instead of 432 for the two dense products.
pub fn predict(
    state: &Vector6<f64>,
    covariance: &Matrix6<f64>,
    dt_s: f64,
    psd_m2ps3: f64,
) -> (Vector6<f64>, Matrix6<f64>) {
    let mut x = *state;
    for i in 0..3 {
        x[i] += dt_s * state[i + 3];
    }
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
    p += process_noise(dt_s, psd_m2ps3);
    (x, symmetrise(&p))
}

/// `(A + Aᵀ) / 2`: exactly symmetric (floating-point addition commutes).
pub fn symmetrise<const D: usize>(matrix: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    (matrix + matrix.transpose()) * 0.5
}

/// Whether every entry is finite and the matrix is symmetric positive
/// definite (its Cholesky factorisation succeeds).
pub fn is_positive_definite(matrix: &Matrix6<f64>) -> bool {
    matrix.iter().all(|v| v.is_finite()) && matrix.cholesky().is_some()
}

/// `covariance` if it is positive definite, else with its diagonal
/// inflated by a relative jitter (1e-12, then 1e-9, then 1e-6, plus the
/// variance floors) until it is: a prediction of a positive definite
/// matrix is positive definite in exact arithmetic, but with a velocity
/// variance much larger than the position variance (say 10⁹ m/s against
/// 1 mm) rounding can make `F P Fᵀ` singular. Inflating is conservative.
/// `None` if no jitter helps (non-finite entries).
pub fn regularised(covariance: Matrix6<f64>) -> Option<Matrix6<f64>> {
    if is_positive_definite(&covariance) {
        return Some(covariance);
    }
    for relative in [1e-12, 1e-9, 1e-6] {
        let mut inflated = covariance;
        for i in 0..6 {
            let floor = if i < 3 {
                POSITION_VARIANCE_FLOOR_M2
            } else {
                VELOCITY_VARIANCE_FLOOR_M2PS2
            };
            inflated[(i, i)] += relative * covariance[(i, i)].abs() + floor;
        }
        if is_positive_definite(&inflated) {
            return Some(inflated);
        }
    }
    None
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
    innovation: SVector<f64, D>,
    h: SMatrix<f64, D, 6>,
    r: SMatrix<f64, D, D>,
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
        }
    }

    /// Squared Mahalanobis distance `νᵀ S⁻¹ ν` of the innovation.
    fn distance_squared(&self, covariance: &Matrix6<f64>) -> Option<f64> {
        let s = symmetrise(&(self.h * covariance * self.h.transpose() + self.r));
        let cholesky = s.cholesky()?;
        let whitened = cholesky.l().solve_lower_triangular(&self.innovation)?;
        let d2 = whitened.norm_squared();
        d2.is_finite().then_some(d2)
    }

    /// The Joseph-form update `P' = (I − KH) P (I − KH)ᵀ + K R Kᵀ`, or
    /// `None` if `S` or `P'` is not positive definite or anything is not
    /// finite.
    fn update(&self, state: &Vector6<f64>, covariance: &Matrix6<f64>) -> Option<Updated> {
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
        (x.iter().all(|v| v.is_finite()) && is_positive_definite(&p)).then_some(Updated {
            state: x,
            covariance: p,
        })
    }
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
        } => {
            let mut h = SMatrix::<f64, 3, 6>::zeros();
            h.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
            let r = SMatrix::<f64, 3, 3>::from_diagonal(
                &sigma_m.map(|s| variance(s, POSITION_VARIANCE_FLOOR_M2)),
            );
            Some(Model::Three(Linear {
                innovation: position_ned_m.coords - position,
                h,
                r,
            }))
        }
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
            }))
        }
        MeasurementValue::Angles(angles) => linearise_angles(angles, &position),
    }
}

/// The EKF model of azimuth, elevation and optional range of
/// `p − own_position`.
fn linearise_angles(angles: &Angles, position: &Vector3<f64>) -> Option<Model> {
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
    // ∂az/∂p and ∂el/∂p (el = atan2(−d, ρ), ρ = √(n² + e²)).
    let d_azimuth = [-e / h2, n / h2, 0.0];
    let d_elevation = [
        d * n / (r2 * horizontal_m),
        d * e / (r2 * horizontal_m),
        -horizontal_m / r2,
    ];
    let angle_variance = variance(angles.sigma_rad, ANGLE_VARIANCE_FLOOR_RAD2);
    let innovation_angles = [
        wrap_angle_rad(angles.azimuth_rad - azimuth),
        angles.elevation_rad - elevation,
    ];
    match angles.range {
        None => {
            let mut h = SMatrix::<f64, 2, 6>::zeros();
            for j in 0..3 {
                h[(0, j)] = d_azimuth[j];
                h[(1, j)] = d_elevation[j];
            }
            Some(Model::Two(Linear {
                innovation: SVector::<f64, 2>::from(innovation_angles),
                h,
                r: SMatrix::<f64, 2, 2>::from_diagonal_element(angle_variance),
            }))
        }
        Some(range) => {
            let mut h = SMatrix::<f64, 3, 6>::zeros();
            for j in 0..3 {
                h[(0, j)] = d_azimuth[j];
                h[(1, j)] = d_elevation[j];
                h[(2, j)] = relative[j] / range_m;
            }
            let r = SMatrix::<f64, 3, 3>::from_diagonal(&Vector3::new(
                angle_variance,
                angle_variance,
                variance(range.sigma_m, POSITION_VARIANCE_FLOOR_M2),
            ));
            Some(Model::Three(Linear {
                innovation: Vector3::new(
                    innovation_angles[0],
                    innovation_angles[1],
                    range.range_m - range_m,
                ),
                h,
                r,
            }))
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

    #[test]
    fn angle_jacobian_matches_finite_differences() {
        let own = Point3::new(10.0, -20.0, -300.0);
        let state = Vector6::new(1500.0, 800.0, -700.0, 0.0, 0.0, 0.0);
        let angles = Angles {
            own_position_ned_m: own,
            azimuth_rad: 0.0,
            elevation_rad: 0.0,
            sigma_rad: 1e-3,
            range: Some(Range {
                range_m: 0.0,
                sigma_m: 5.0,
            }),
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
