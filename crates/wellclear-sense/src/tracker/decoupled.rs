//! The filter of [`super::filter`] axis by axis, for a covariance whose
//! axes are uncorrelated.
//!
//! A track started from a position (or a position and a velocity) has no
//! covariance between its north, east and down axes, and the NCV
//! prediction and an update with a measured position (`H = [I 0]`, `R`
//! diagonal) keep it so: every cross-axis entry stays exactly zero until an
//! angles measurement couples the axes. The 6 × 6 state is then three
//! independent 2 × 2 filters (position, velocity per axis), and the
//! general routines spend most of their work multiplying and adding those
//! zeros.
//!
//! These routines perform, per axis, **the same floating-point operations
//! in the same order** as the general ones restricted to the non-zero
//! entries: a term of the general sums that is a product by an exact zero
//! adds zero, which changes no bit, so the results are identical (a
//! property test compares them bit for bit). They are a shortcut, not a
//! second filter: anything but the common case (a coupled covariance, a
//! prediction that needs regularising, a refused update) goes to the
//! general routine.

use nalgebra::{Matrix6, Vector3, Vector6};

use super::filter::{
    PIVOT_MARGIN, POSITION_VARIANCE_FLOOR_M2, predict_state, process_noise_entries,
};

/// Whether every entry of `covariance` between two different axes (north,
/// east, down; position or velocity) is zero.
pub(crate) fn is_decoupled(covariance: &Matrix6<f64>) -> bool {
    let mut nonzero = false;
    for j in 0..6 {
        for i in 0..6 {
            // `|` rather than `||`: no branch per entry.
            nonzero |= i % 3 != j % 3 && covariance[(i, j)] != 0.0;
        }
    }
    !nonzero
}

/// The 2 × 2 block of axis `a`: `[position-position, position-velocity
/// (upper), velocity-position (lower), velocity-velocity]`.
fn block(covariance: &Matrix6<f64>, a: usize) -> [f64; 4] {
    [
        covariance[(a, a)],
        covariance[(a, a + 3)],
        covariance[(a + 3, a)],
        covariance[(a + 3, a + 3)],
    ]
}

/// `covariance` with the three blocks `blocks` and zeros elsewhere.
fn from_blocks(blocks: &[[f64; 4]; 3]) -> Matrix6<f64> {
    let mut covariance = Matrix6::zeros();
    for (a, b) in blocks.iter().enumerate() {
        covariance[(a, a)] = b[0];
        covariance[(a, a + 3)] = b[1];
        covariance[(a + 3, a)] = b[2];
        covariance[(a + 3, a + 3)] = b[3];
    }
    covariance
}

/// [`super::filter::predict`] of a decoupled covariance: the same result.
pub(crate) fn predict(
    state: &Vector6<f64>,
    covariance: &Matrix6<f64>,
    dt_s: f64,
    psd_m2ps3: f64,
) -> (Vector6<f64>, Matrix6<f64>) {
    let x = predict_state(state, dt_s);
    let [position, cross, velocity] = process_noise_entries(dt_s, psd_m2ps3);
    let mut blocks = [[0.0; 4]; 3];
    for (a, predicted) in blocks.iter_mut().enumerate() {
        let [pp, pv, vp, vv] = block(covariance, a);
        // F P (position row += dt × velocity row), then (F P) Fᵀ
        // (position column += dt × velocity column), then + Q.
        let (fp_pp, fp_pv) = (pp + dt_s * vp, pv + dt_s * vv);
        let p_pp = fp_pp + dt_s * fp_pv + position;
        let p_pv = fp_pv + cross;
        let p_vp = vp + dt_s * vv + cross;
        let p_vv = vv + velocity;
        // Symmetrised as `symmetrise` does.
        let off = (p_pv + p_vp) * 0.5;
        *predicted = [(p_pp + p_pp) * 0.5, off, off, (p_vv + p_vv) * 0.5];
    }
    (x, from_blocks(&blocks))
}

/// [`super::filter::is_positive_definite`] of a decoupled covariance: the
/// same answer (the pivots of the 6 × 6 `L D Lᵀ` are those of the three
/// 2 × 2 blocks).
pub(crate) fn is_positive_definite(covariance: &Matrix6<f64>) -> bool {
    // The general test first refuses a matrix whose entries do not sum to
    // a finite number; below this bound no sum of 36 entries overflows,
    // so that test passes, and beyond it (or for a NaN) the general test
    // decides.
    const LARGEST_ENTRY: f64 = 1e300;
    let mut bounded = true;
    for a in 0..3 {
        for v in block(covariance, a) {
            bounded &= v.abs() < LARGEST_ENTRY; // false for a NaN
        }
    }
    if !bounded {
        return super::filter::is_positive_definite(covariance);
    }
    let mut definite = true;
    for a in 0..3 {
        let [pp, _, vp, vv] = block(covariance, a);
        // Mirrors `ldl_column` for columns `a` and `a + 3`.
        let pivot = pp;
        definite &= pivot > PIVOT_MARGIN * pp && pivot > 0.0;
        let l = vp * (1.0 / pivot);
        let pivot = vv - l * pivot * l;
        definite &= pivot > PIVOT_MARGIN * vv && pivot > 0.0;
    }
    definite
}

/// [`super::filter::update_position_only`] of a measured position with a
/// decoupled covariance, in place: the same result, `false` (unchanged)
/// where the general update refuses.
pub(crate) fn update_position(
    measured_ned_m: &Vector3<f64>,
    sigma_m: &Vector3<f64>,
    state: &mut Vector6<f64>,
    covariance: &mut Matrix6<f64>,
) -> bool {
    let mut x = *state;
    let mut blocks = [[0.0; 4]; 3];
    for (a, updated) in blocks.iter_mut().enumerate() {
        let [pp, pv, vp, vv] = block(covariance, a);
        let r = (sigma_m[a] * sigma_m[a]).max(POSITION_VARIANCE_FLOOR_M2);
        let innovation = measured_ned_m[a] - state[a];
        // S = P_pp + R, symmetrised; its Cholesky factor; Kᵀ = S⁻¹ (H P)
        // by the forward and back substitutions.
        let s = pp + r;
        let s = (s + s) * 0.5;
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        let inverse = 1.0 / s.sqrt();
        let (kp, kv) = (pp * inverse * inverse, pv * inverse * inverse);
        x[a] += kp * innovation;
        x[a + 3] += kv * innovation;
        // A = P − K H P; M = K R − A Hᵀ; P' = A + M Kᵀ, symmetrised.
        let (a_pp, a_pv) = (pp - kp * pp, pv - kp * pv);
        let (a_vp, a_vv) = (vp - kv * pp, vv - kv * pv);
        let (m_p, m_v) = (-a_pp + kp * r, -a_vp + kv * r);
        let (j_pp, j_pv) = (a_pp + m_p * kp, a_pv + m_p * kv);
        let (j_vp, j_vv) = (a_vp + m_v * kp, a_vv + m_v * kv);
        let off = (j_pv + j_vp) * 0.5;
        *updated = [(j_pp + j_pp) * 0.5, off, off, (j_vv + j_vv) * 0.5];
    }
    let updated = from_blocks(&blocks);
    if !(x.iter().all(|v| v.is_finite()) && is_positive_definite(&updated)) {
        return false;
    }
    *state = x;
    *covariance = updated;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::filter;
    use nalgebra::Point3;
    use proptest::prelude::*;

    /// A decoupled covariance: per axis, variances `10^position_exp` and
    /// `10^velocity_exp`, correlation `rho` (beyond ±1: indefinite).
    fn decoupled_covariance(axes: &[(f64, f64, f64); 3]) -> Matrix6<f64> {
        let mut blocks = [[0.0; 4]; 3];
        for (b, &(position_exp, velocity_exp, rho)) in blocks.iter_mut().zip(axes) {
            let (pp, vv) = (10f64.powf(position_exp), 10f64.powf(velocity_exp));
            let pv = rho * (pp * vv).sqrt();
            *b = [pp, pv, pv, vv];
        }
        from_blocks(&blocks)
    }

    fn bits(m: &Matrix6<f64>) -> Vec<u64> {
        m.iter().map(|v| v.to_bits()).collect()
    }

    fn state_bits(x: &Vector6<f64>) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    fn axis() -> impl Strategy<Value = (f64, f64, f64)> {
        (-6.0f64..9.0, -6.0f64..9.0, -0.999_999f64..0.999_999)
    }

    #[test]
    fn decoupling_is_detected() {
        let mut p = decoupled_covariance(&[(1.0, 2.0, 0.5), (1.0, 2.0, -0.5), (0.0, 1.0, 0.9)]);
        assert!(is_decoupled(&p));
        p[(1, 3)] = 1e-300; // east position with north velocity
        p[(3, 1)] = 1e-300;
        assert!(!is_decoupled(&p));
    }

    #[test]
    fn non_finite_and_huge_entries_are_decided_as_in_general() {
        let base = decoupled_covariance(&[(1.0, 2.0, 0.5); 3]);
        for value in [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e307, f64::MAX] {
            for index in [(0, 0), (3, 0), (5, 5)] {
                let mut p = base;
                p[index] = value;
                p[(index.1, index.0)] = value;
                assert_eq!(
                    is_positive_definite(&p),
                    filter::is_positive_definite(&p),
                    "{value} at {index:?}"
                );
            }
        }
        // Finite entries whose sum overflows: refused by both.
        let huge = decoupled_covariance(&[(307.5, 307.5, 0.0); 3]);
        assert!(!filter::is_positive_definite(&huge));
        assert!(!is_positive_definite(&huge));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// The prediction is the general one, bit for bit, and stays
        /// decoupled.
        #[test]
        fn prediction_is_the_general_one(
            axes in [axis(), axis(), axis()],
            state in proptest::array::uniform6(-1e4f64..1e4),
            dt_s in 1e-4f64..30.0,
            psd in 0.0f64..100.0,
        ) {
            let p = decoupled_covariance(&axes);
            let x = Vector6::from(state);
            let (fast_x, fast_p) = predict(&x, &p, dt_s, psd);
            let (x_general, p_general) = filter::predict(&x, &p, dt_s, psd);
            prop_assert_eq!(state_bits(&fast_x), state_bits(&x_general));
            prop_assert_eq!(bits(&fast_p), bits(&p_general));
            prop_assert!(is_decoupled(&fast_p));
        }

        /// The positive-definiteness test gives the general answer, on
        /// both sides of the boundary.
        #[test]
        fn definiteness_is_the_general_one(
            axes in [axis(), axis(), axis()],
            stretch in prop_oneof![Just(1.0), 0.999f64..1.001, 1.0f64..3.0],
            which in 0usize..3,
        ) {
            let mut axes = axes;
            axes[which].2 *= stretch; // |ρ| ≥ 1 makes it indefinite
            let p = decoupled_covariance(&axes);
            prop_assert_eq!(is_positive_definite(&p), filter::is_positive_definite(&p));
        }

        /// The update with a measured position is the general one, bit for
        /// bit (state, covariance, and whether it is refused).
        #[test]
        fn position_update_is_the_general_one(
            axes in [axis(), axis(), axis()],
            state in proptest::array::uniform6(-1e4f64..1e4),
            offset in proptest::array::uniform3(-1e3f64..1e3),
            sigma in proptest::array::uniform3(prop_oneof![Just(0.0), 1e-4f64..1e3]),
        ) {
            let p = decoupled_covariance(&axes);
            let x = Vector6::from(state);
            let measured = Point3::new(
                state[0] + offset[0],
                state[1] + offset[1],
                state[2] + offset[2],
            );
            let sigma = Vector3::from(sigma);
            let (mut fast_x, mut fast_p) = (x, p);
            let (mut general_x, mut general_p) = (x, p);
            let fast = update_position(&measured.coords, &sigma, &mut fast_x, &mut fast_p);
            let general =
                filter::update_position_in_general(&measured, &sigma, &mut general_x, &mut general_p);
            prop_assert_eq!(fast, general);
            prop_assert_eq!(state_bits(&fast_x), state_bits(&general_x));
            prop_assert_eq!(bits(&fast_p), bits(&general_p));
            prop_assert!(is_decoupled(&fast_p));
        }
    }
}
