//! Quantiles of the χ² distribution, for association gates and for the
//! consistency tests of the filter.
//!
//! Two degrees of freedom have the closed form `−2 ln(1 − p)`. Any other
//! number is solved for by bisection on the regularized lower incomplete
//! gamma function `P(k/2, x/2)` (series below `a + 1`, Lentz continued
//! fraction above, log-gamma from a Lanczos approximation): the result is
//! accurate to about 1e-10 relative, far better than the Wilson–Hilferty
//! approximation, which is 1.8 % high for χ²₃(0.999). Gates are computed
//! once per tracker, so the few microseconds of the bisection do not matter.

/// Relative tolerance of the series and continued fraction.
const EPSILON: f64 = 1e-15;
/// Smallest magnitude the continued fraction divides by (Lentz's method).
const TINY: f64 = 1e-300;
/// Iteration cap of the series and continued fraction; with `a ≤ 10⁴`
/// both converge in well under this.
const MAX_TERMS: usize = 100_000;

/// The `probability` quantile of χ² with `dof` degrees of freedom: the `x`
/// with `P(χ²_dof ≤ x) = probability`.
///
/// Returns 0 for `probability ≤ 0` or `dof = 0`, `+∞` for
/// `probability ≥ 1`, and NaN for a NaN probability.
///
/// ```
/// use wellclear_sense::tracker::chi2::chi2_quantile;
/// // The 99.9 % gate of a 3-D position measurement.
/// assert!((chi2_quantile(0.999, 3) - 16.266).abs() < 1e-3);
/// // Two degrees of freedom: −2 ln(1 − p) exactly.
/// assert!((chi2_quantile(0.99, 2) - 9.2103).abs() < 1e-4);
/// ```
pub fn chi2_quantile(probability: f64, dof: u32) -> f64 {
    if probability.is_nan() {
        return f64::NAN;
    }
    if probability <= 0.0 || dof == 0 {
        return 0.0;
    }
    if probability >= 1.0 {
        return f64::INFINITY;
    }
    if dof == 2 {
        return -2.0 * (-probability).ln_1p();
    }
    let k = f64::from(dof);
    let cdf = |x: f64| regularized_lower_gamma(0.5 * k, 0.5 * x);
    // Bracket: the mean plus ten standard deviations, doubled until above.
    let (mut low, mut high) = (0.0, k + 10.0 * (2.0 * k).sqrt() + 10.0);
    for _ in 0..64 {
        if cdf(high) >= probability {
            break;
        }
        low = high;
        high *= 2.0;
    }
    for _ in 0..200 {
        let middle = 0.5 * (low + high);
        if cdf(middle) < probability {
            low = middle;
        } else {
            high = middle;
        }
        if high - low <= 1e-13 * high {
            break;
        }
    }
    0.5 * (low + high)
}

/// The cumulative distribution of χ² with `dof` degrees of freedom at `x`.
pub fn chi2_cdf(x: f64, dof: u32) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 || dof == 0 {
        return if dof == 0 && x >= 0.0 { 1.0 } else { 0.0 };
    }
    regularized_lower_gamma(0.5 * f64::from(dof), 0.5 * x)
}

/// `ln Γ(a)` for `a > 0` (Lanczos, g = 7, nine terms: ~1e-15 relative).
fn ln_gamma(a: f64) -> f64 {
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        // Reflection: Γ(a) Γ(1 − a) = π / sin(πa).
        let pi = std::f64::consts::PI;
        return (pi / (pi * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let x = a - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (i, c) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// `P(a, x) = γ(a, x) / Γ(a)` for `a > 0`, `x ≥ 0`.
fn regularized_lower_gamma(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefactor = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        // Series: e^{-x} x^a / Γ(a) Σ x^n / (a (a+1) … (a+n)).
        let (mut term, mut sum, mut denominator) = (1.0 / a, 1.0 / a, a);
        for _ in 0..MAX_TERMS {
            denominator += 1.0;
            term *= x / denominator;
            sum += term;
            if term.abs() < sum.abs() * EPSILON {
                break;
            }
        }
        (sum * log_prefactor.exp()).clamp(0.0, 1.0)
    } else {
        // Continued fraction of Q(a, x) (modified Lentz).
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..MAX_TERMS {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < EPSILON {
                break;
            }
        }
        (1.0 - log_prefactor.exp() * h).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: R's `qchisq` (and the usual printed tables).
    #[test]
    fn quantiles_match_reference_values() {
        let cases: [(f64, u32, f64); 11] = [
            (0.95, 1, 3.841_458_820_694_124),
            (0.999, 1, 10.827_566_170_662_733),
            (0.99, 2, 9.210_340_371_976_182),
            (0.999, 2, 13.815_510_557_964_274),
            (0.95, 3, 7.814_727_903_251_178),
            (0.999, 3, 16.266_236_196_238_13),
            (0.99, 4, 13.276_704_135_987_622),
            (0.999, 6, 22.457_744_484_825_323),
            (0.5, 10, 9.341_817_765_591_966),
            (0.025, 100, 74.221_927_474_637_5),
            (0.975, 100, 129.561_197_185_836_6),
        ];
        for (p, k, expected) in cases {
            let got = chi2_quantile(p, k);
            assert!(
                ((got - expected) / expected).abs() < 1e-9,
                "chi2({k}) quantile {p}: {got} instead of {expected}"
            );
            assert!((chi2_cdf(got, k) - p).abs() < 1e-10);
        }
    }

    /// At many degrees of freedom Wilson–Hilferty is accurate to ~1e-4.
    #[test]
    fn large_dof_agrees_with_wilson_hilferty() {
        for (p, z) in [
            (0.025, -1.959_963_984_540_054),
            (0.975, 1.959_963_984_540_054),
        ] {
            for k in [300u32, 600, 1200] {
                let kf = f64::from(k);
                let c = 2.0 / (9.0 * kf);
                let wilson_hilferty = kf * (1.0 - c + z * c.sqrt()).powi(3);
                let got = chi2_quantile(p, k);
                assert!(
                    ((got - wilson_hilferty) / got).abs() < 2e-4,
                    "{k} {p}: {got} vs {wilson_hilferty}"
                );
            }
        }
    }

    #[test]
    fn edge_cases() {
        assert_eq!(chi2_quantile(0.0, 3), 0.0);
        assert_eq!(chi2_quantile(-1.0, 3), 0.0);
        assert_eq!(chi2_quantile(0.5, 0), 0.0);
        assert_eq!(chi2_quantile(1.0, 3), f64::INFINITY);
        assert!(chi2_quantile(f64::NAN, 3).is_nan());
        // Extreme tails stay finite and ordered.
        let tail = chi2_quantile(1.0 - 1e-12, 6);
        assert!(tail.is_finite() && tail > chi2_quantile(0.999, 6));
        assert!(chi2_quantile(1e-12, 6) > 0.0);
    }

    #[test]
    fn log_gamma_of_integers_and_halves() {
        // Γ(5) = 24, Γ(1/2) = √π, Γ(0.1) ≈ 9.513507698668732.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(0.1) - 9.513_507_698_668_732f64.ln()).abs() < 1e-12);
    }
}
