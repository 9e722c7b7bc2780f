//! A range bias considered, not estimated: the consider covariance of a
//! track whose ranges share one relative error.
//!
//! A camera's size-based range is `r̂ = r (1 + b) + w`: the per-frame error
//! `w` is new in every frame, but `b`, the camera's wrong guess of the
//! target's wingspan, is the same in every frame of that target
//! ([`crate::Range`]). A Kalman filter told that the whole error is white
//! averages `b` away as if it were noise, and after a few seconds at 15 Hz
//! claims a range (and a closing speed) far better than any number of
//! biased ranges can give: its covariance is overconfident, its NEES far
//! outside the χ² band (the test `a_range_bias_taken_as_noise_fails_the_nees_check`).
//!
//! Estimating `b` as a seventh state does not help: bearings and ranges
//! that share one scale cannot tell `b` from the range it multiplies
//! unless the ownship manoeuvres. So `b` is *considered* (consider
//! covariance analysis, as orbit determination treats its unestimated
//! parameters): the filter runs on the per-frame noise alone, and the track keeps the
//! variance `σ_b²` (fixed) and the cross-covariance `c = E[e b]` of its
//! error `e = x − x̂` with `b`, so that its covariance is that of the whole
//! error, `P = P_w + c cᵀ / σ_b²` (`P_w`: the error the noise leaves, `c /
//! σ_b²` the error per unit of bias). With the innovation `ν = z − h(x̂) =
//! H e + h_b b + v` (`h_b` = ∂z/∂b: the predicted range for the range row
//! of a biased range, 0 for every other row and measurement):
//!
//! - the gain is the filter's on the noise alone: `K = P_w Hᵀ (H P_w Hᵀ +
//!   R)⁻¹`, `x ← x + K ν`, `P_w` by the Joseph form;
//! - the error per unit of bias moves as the estimate does: `c ← (I − K H)
//!   c − σ_b² K h_b`; predicted, `c ← F(dt) c` (`b` is constant);
//! - the gate's innovation covariance is the whole one, `S = H P Hᵀ + H c
//!   h_bᵀ + h_b cᵀ Hᵀ + σ_b² h_b h_bᵀ + R`.
//!
//! `P` (the track's covariance) stays the covariance of the whole error,
//! the bias's share included, so every reader of it (gates, the planner's
//! uncertainty modes, the σ written out) needs nothing else. Measurements
//! without a bias update `c` too (`h_b = 0`).
//!
//! **Why not the Schmidt gain** `(P Hᵀ + c h_bᵀ) S⁻¹`, optimal for the
//! linear model: with it the filter's own covariance carries the bias's
//! share, hundreds of metres along the line of sight, and a Cartesian EKF
//! with so long an ellipse tilts against the line of sight as the target
//! moves across it: the next bearing then "observes" the range, lateral
//! corrections of metres drag the range by hundreds, and the track ends
//! overconfident again (NEES about 10 instead of 6 in the test
//! `camera_with_a_range_bias_is_consistent`, which passes with the gain
//! above). The noise-only gain keeps the ellipse the filter works with as
//! short as without a bias.

use nalgebra::{Matrix6, SMatrix, SVector, Vector6};

use super::filter::{Linear, Model, is_positive_definite, symmetrise};

/// The bias of one sensor's ranges of a track's target, considered by the
/// track (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeScaleBias {
    /// The sensor whose ranges carry it.
    pub sensor: usize,
    /// Its variance `σ_b²` (dimensionless, fixed).
    pub variance: f64,
    /// `E[(x − x̂) b]`, the cross-covariance of the track's error (truth
    /// minus estimate) with it: position rows in m, velocity rows in m/s.
    pub cross_covariance: Vector6<f64>,
}

impl RangeScaleBias {
    /// A bias of `variance` on the ranges of `sensor`, uncorrelated with
    /// the track so far (met at a track's first biased range from that
    /// sensor after its start).
    pub fn new(sensor: usize, variance: f64) -> Self {
        Self {
            sensor,
            variance,
            cross_covariance: Vector6::zeros(),
        }
    }

    /// Predicted over `dt_s` with the track: `c ← F(dt) c`.
    ///
    /// ```
    /// use nalgebra::Vector6;
    /// use wellclear_sense::tracker::RangeScaleBias;
    /// let mut bias = RangeScaleBias::new(0, 0.04);
    /// bias.cross_covariance = Vector6::new(40.0, 0.0, 0.0, -2.0, 0.0, 0.0);
    /// bias.predict(5.0);
    /// assert_eq!(bias.cross_covariance, Vector6::new(30.0, 0.0, 0.0, -2.0, 0.0, 0.0));
    /// ```
    pub fn predict(&mut self, dt_s: f64) {
        let c = &mut self.cross_covariance;
        for i in 0..3 {
            c[i] += dt_s * c[i + 3];
        }
    }
}

/// `∂z/∂b` of a model: `range_scale_m` in the range row of a three-row
/// angles-and-range model, zero elsewhere (the caller passes 0 for a
/// measurement without a range of the bias's sensor).
fn bias_column<const D: usize>(range_scale_m: f64) -> SVector<f64, D> {
    let mut h_b = SVector::<f64, D>::zeros();
    if D == 3 {
        h_b[2] = range_scale_m;
    }
    h_b
}

/// The whole innovation covariance `S` of the module docs.
fn innovation_covariance<const D: usize>(
    model: &Linear<D>,
    range_scale_m: f64,
    covariance: &Matrix6<f64>,
    bias: &RangeScaleBias,
) -> SMatrix<f64, D, D> {
    let h_b = bias_column::<D>(range_scale_m);
    // With `H = [H_p 0]` on the position block alone.
    let (hc, hph) = if model.position_only {
        let h_p = model.h.fixed_columns::<3>(0);
        (
            h_p * bias.cross_covariance.fixed_rows::<3>(0),
            h_p * covariance.fixed_view::<3, 3>(0, 0) * h_p.transpose(),
        )
    } else {
        (
            model.h * bias.cross_covariance,
            model.h * covariance * model.h.transpose(),
        )
    };
    let s = hph
        + hc * h_b.transpose()
        + h_b * hc.transpose()
        + h_b * h_b.transpose() * bias.variance
        + model.r;
    symmetrise(&s)
}

/// [`distance_squared`] of one linearised model.
pub(super) fn distance_squared_of<const D: usize>(
    model: &Linear<D>,
    range_scale_m: f64,
    covariance: &Matrix6<f64>,
    bias: &RangeScaleBias,
) -> Option<f64> {
    let cholesky = innovation_covariance(model, range_scale_m, covariance, bias).cholesky()?;
    let whitened = cholesky.l().solve_lower_triangular(&model.innovation)?;
    let d2 = whitened.norm_squared();
    d2.is_finite().then_some(d2)
}

/// [`update`] of one linearised model.
pub(super) fn update_of<const D: usize>(
    model: &Linear<D>,
    range_scale_m: f64,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
    bias: &mut RangeScaleBias,
) -> bool {
    if !(bias.variance > 0.0) {
        return false;
    }
    let h_b = bias_column::<D>(range_scale_m);
    let c = bias.cross_covariance;
    // The error the noise leaves, the bias's share `c cᵀ / σ_b²` set apart
    // (exactly symmetric: `P` is, and `cᵢ cⱼ = cⱼ cᵢ` in floating point).
    let mut noise = *covariance - c * c.transpose() / bias.variance;
    // `c ← c − K (H c + σ_b² h_b)`, with the filter's own update of `x`
    // and `P_w` (the unrolled one for `H = [H_p 0]`).
    let y = if model.position_only {
        model.h.fixed_columns::<3>(0) * c.fixed_rows::<3>(0) + h_b * bias.variance
    } else {
        model.h * c + h_b * bias.variance
    };
    let mut x = *state;
    let mut cross = c;
    let applied = if model.position_only {
        model.update_of_position_in_place_and::<false>(&mut x, &mut noise, Some((&mut cross, y)))
    } else {
        match model.update_general_and(&x, &noise, Some((&mut cross, y))) {
            Some(updated) => {
                (x, noise) = (updated.state, updated.covariance);
                true
            }
            None => false,
        }
    };
    if !applied {
        return false;
    }
    // Positive definite with `P_w` in exact arithmetic (a positive
    // semi-definite term added), not always in rounding: checked. Exactly
    // symmetric, as `P_w` above.
    let p = noise + cross * cross.transpose() / bias.variance;
    if !(cross.iter().all(|v| v.is_finite()) && is_positive_definite(&p)) {
        return false;
    }
    *state = x;
    *covariance = p;
    bias.cross_covariance = cross;
    true
}

/// The squared Mahalanobis distance of `model`'s innovation under the
/// bias (`range_scale_m` = ∂z/∂b of its range row, see the module docs).
pub(crate) fn distance_squared(
    model: &Model,
    range_scale_m: f64,
    covariance: &Matrix6<f64>,
    bias: &RangeScaleBias,
) -> Option<f64> {
    match model {
        Model::Two(l) => distance_squared_of(l, 0.0, covariance, bias),
        Model::Three(l) => distance_squared_of(l, range_scale_m, covariance, bias),
        Model::Six(l) => distance_squared_of(l, 0.0, covariance, bias),
    }
}

/// The update of the module docs, in place; `false`, leaving everything
/// unchanged, when `S`, the new `P_w` or the new `P` is not positive
/// definite, a number is not finite, or the bias has no variance.
pub(crate) fn update(
    model: &Model,
    range_scale_m: f64,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
    bias: &mut RangeScaleBias,
) -> bool {
    match model {
        Model::Two(l) => update_of(l, 0.0, state, covariance, bias),
        Model::Three(l) => update_of(l, range_scale_m, state, covariance, bias),
        Model::Six(l) => update_of(l, 0.0, state, covariance, bias),
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;
    use nalgebra::{Point3, SMatrix, Vector3};

    use super::*;
    use crate::measurement::{Angles, Measurement, MeasurementValue, Range};
    use crate::tracker::filter::effective_model;

    fn covariance() -> Matrix6<f64> {
        let a = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        a * a.transpose() * 30.0 + Matrix6::from_diagonal(&Vector6::repeat(50.0))
    }

    fn state() -> Vector6<f64> {
        Vector6::new(1500.0, 300.0, -320.0, -60.0, 4.0, 1.0)
    }

    fn camera(range: Option<Range>) -> Measurement {
        let own = Point3::new(0.0, 0.0, -300.0);
        let relative = Vector3::new(1480.0, 310.0, -25.0);
        let (azimuth_rad, elevation_rad) = crate::measurement::azimuth_elevation(&relative);
        Measurement {
            time_s: 0.0,
            sensor: 0,
            value: MeasurementValue::Angles(Angles {
                own_position_ned_m: own,
                azimuth_rad,
                elevation_rad,
                sigma_rad: 5e-4,
                range,
            }),
            truth_index: None,
        }
    }

    fn model_of(m: &Measurement) -> Model {
        effective_model(&state(), 0.0, m, 1.0).unwrap()
    }

    /// The augmented state `[x, b]` updated by the Joseph form with the
    /// noise-only gain and a zero `b` row of the gain: what the update
    /// stands for (the Joseph form gives the error covariance of any gain).
    fn augmented_update(
        m: &Measurement,
        range_scale_m: f64,
        bias: &RangeScaleBias,
    ) -> (Vector6<f64>, Matrix6<f64>, Vector6<f64>) {
        let Model::Three(l) = model_of(m) else {
            panic!("not an angles-and-range model");
        };
        let mut p7 = SMatrix::<f64, 7, 7>::zeros();
        p7.fixed_view_mut::<6, 6>(0, 0).copy_from(&covariance());
        p7.fixed_view_mut::<6, 1>(0, 6)
            .copy_from(&bias.cross_covariance);
        p7.fixed_view_mut::<1, 6>(6, 0)
            .copy_from(&bias.cross_covariance.transpose());
        p7[(6, 6)] = bias.variance;
        let mut h7 = SMatrix::<f64, 3, 7>::zeros();
        h7.fixed_view_mut::<3, 6>(0, 0).copy_from(&l.h);
        h7[(2, 6)] = range_scale_m;
        let noise = covariance()
            - bias.cross_covariance * bias.cross_covariance.transpose() / bias.variance;
        let gain =
            noise * l.h.transpose() * (l.h * noise * l.h.transpose() + l.r).try_inverse().unwrap();
        let mut k7 = SMatrix::<f64, 7, 3>::zeros();
        k7.fixed_view_mut::<6, 3>(0, 0).copy_from(&gain);
        let a7 = SMatrix::<f64, 7, 7>::identity() - k7 * h7;
        let p_new = a7 * p7 * a7.transpose() + k7 * l.r * k7.transpose();
        let x = state() + k7.fixed_view::<6, 3>(0, 0) * l.innovation;
        (
            x,
            p_new.fixed_view::<6, 6>(0, 0).into_owned(),
            p_new.fixed_view::<6, 1>(0, 6).into_owned(),
        )
    }

    #[test]
    fn update_is_the_augmented_joseph_update() {
        let range = Range {
            range_m: 1540.0,
            sigma_m: 40.0,
            scale_sigma: 0.2,
        };
        let m = camera(Some(range));
        let mut bias = RangeScaleBias::new(0, 0.04);
        bias.cross_covariance = Vector6::new(1.0, 0.3, -0.1, -0.05, 0.01, 0.0);
        let expected = augmented_update(&m, range.range_m, &bias);
        let (mut x, mut p) = (state(), covariance());
        assert!(update(
            &model_of(&m),
            range.range_m,
            &mut x,
            &mut p,
            &mut bias
        ));
        assert_relative_eq!(x, expected.0, max_relative = 1e-9);
        assert_relative_eq!(p, expected.1, max_relative = 1e-8, epsilon = 1e-9);
        assert_relative_eq!(
            bias.cross_covariance,
            expected.2,
            max_relative = 1e-8,
            epsilon = 1e-9
        );
    }

    #[test]
    fn without_bias_terms_it_is_the_ordinary_update() {
        for m in [
            camera(None),
            camera(Some(Range::unbiased(1540.0, 40.0))),
            Measurement {
                value: MeasurementValue::Position {
                    position_ned_m: Point3::new(1490.0, 305.0, -318.0),
                    sigma_m: Vector3::repeat(5.0),
                },
                ..camera(None)
            },
            Measurement {
                value: MeasurementValue::PositionVelocity {
                    position_ned_m: Point3::new(1490.0, 305.0, -318.0),
                    position_sigma_m: Vector3::repeat(10.0),
                    velocity_ned_mps: Vector3::new(-58.0, 3.0, 0.0),
                    velocity_sigma_mps: Vector3::repeat(1.0),
                    icao: None,
                },
                ..camera(None)
            },
        ] {
            let model = model_of(&m);
            let expected = model.update(&state(), &covariance()).unwrap();
            let (mut x, mut p) = (state(), covariance());
            let mut bias = RangeScaleBias::new(0, 0.04);
            assert!(update(&model, 0.0, &mut x, &mut p, &mut bias));
            assert_relative_eq!(x, expected.state, max_relative = 1e-9);
            assert_relative_eq!(p, expected.covariance, max_relative = 1e-8, epsilon = 1e-9);
            assert_eq!(bias.cross_covariance, Vector6::zeros());
            let d2 = distance_squared(&model, 0.0, &covariance(), &bias).unwrap();
            assert_relative_eq!(
                d2,
                model.distance_squared(&covariance()).unwrap(),
                max_relative = 1e-9
            );
        }
    }

    /// Fused again and again, biased ranges bring the range's variance to
    /// the bias's share, `(σ_b r)²`, never below.
    #[test]
    fn the_bias_bounds_what_repeated_ranges_give() {
        let r = 1540.0;
        let range = Range {
            range_m: r,
            sigma_m: 40.0,
            scale_sigma: 0.2,
        };
        let m = camera(Some(range));
        let u = Vector3::new(1480.0, 310.0, -25.0).normalize();
        // On the measured line of sight, the range known to ±1 km: the
        // ranges make it, up to the bias's share.
        let mut p = Matrix6::from_diagonal(&Vector6::new(1e6, 1e6, 1e6, 1e4, 1e4, 1e4));
        let mut x = state();
        x.fixed_rows_mut::<3>(0)
            .copy_from(&(Vector3::new(0.0, 0.0, -300.0) + u * r));
        let mut bias = RangeScaleBias::new(0, 0.04);
        for _ in 0..200 {
            let model = effective_model(&x, 0.0, &m, 1.0).unwrap();
            assert!(update(&model, r, &mut x, &mut p, &mut bias));
        }
        let along = (u.transpose() * p.fixed_view::<3, 3>(0, 0) * u)[(0, 0)];
        let expected = (0.2 * r).powi(2);
        assert!(along > 0.95 * expected, "σ along {}", along.sqrt());
        assert!(along < 1.05 * expected, "σ along {}", along.sqrt());
    }
}
