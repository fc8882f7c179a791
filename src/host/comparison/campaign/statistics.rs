//! The statistics of a campaign: order statistics of a metric's distribution and the paired
//! comparison of two allocators on the same draws (Wilcoxon's signed-rank test).
//!
//! **Quantiles** are the linear interpolation of the order statistics (Hyndman and Fan's
//! type 7, the default of R and NumPy): `q(p) = x_(⌊h⌋) + (h − ⌊h⌋)(x_(⌊h⌋+1) − x_(⌊h⌋))`,
//! `h = (n − 1) p` on the sorted sample (0-based).
//!
//! **Signed-rank test.** For paired differences `d_i = a_i − b_i`, the differences that are
//! zero (`|d_i| ≤ 1e-12 · max(|a_i|, |b_i|, 1)`: two allocators that return the same thrusts
//! up to rounding) are dropped (Wilcoxon's convention); the others are ranked by `|d_i|`
//! (ties share the mean rank) and `W⁺ = Σ_{d_i > 0} rank_i`. Under the null hypothesis (the
//! differences are symmetric about zero), with `n` non-zero differences:
//! exactly, when `n ≤ 30` and no ranks tie, from the distribution of the subset sums of
//! `{1, …, n}`; otherwise by the normal approximation with the tie-corrected variance
//! `σ² = n(n+1)(2n+1)/24 − Σ_t (t³ − t)/48` and a continuity correction of ½. The p-value is
//! two-sided.

/// Median, 95th percentile, worst (largest) and mean of a sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// The largest value (every campaign metric is smaller-is-better).
    pub worst: f64,
    /// The mean.
    pub mean: f64,
}

/// The type-7 quantile `p ∈ [0, 1]` of an ascending `sorted` sample (NaN when empty).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// The [`Summary`] of a sample (its order does not matter; NaN entries are ignored).
pub fn summarise(values: &[f64]) -> Summary {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    v.sort_by(f64::total_cmp);
    Summary {
        median: quantile(&v, 0.5),
        p95: quantile(&v, 0.95),
        worst: v.last().copied().unwrap_or(f64::NAN),
        mean: if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        },
    }
}

/// The complementary error function, `erfc(x) = 2/√π ∫_x^∞ e^{−t²} dt`, by the Chebyshev
/// fit of Numerical Recipes (`erfcc`, fractional error below 1.2e-7 everywhere).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// The outcome of a signed-rank test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedRank {
    /// Non-zero differences.
    pub n: usize,
    /// `W⁺`, the rank sum of the positive differences.
    pub w_plus: f64,
    /// Two-sided p-value (1 when `n = 0`).
    pub p_value: f64,
    /// Whether it is exact (else the normal approximation).
    pub exact: bool,
}

/// Wilcoxon's signed-rank test of the pairs `(a_i, b_i)` (see the module docs).
pub fn signed_rank(pairs: &[(f64, f64)]) -> SignedRank {
    let mut d: Vec<f64> = pairs
        .iter()
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| {
            let scale = a.abs().max(b.abs()).max(1.0);
            let diff = a - b;
            if diff.abs() <= 1e-12 * scale {
                0.0
            } else {
                diff
            }
        })
        .filter(|x| *x != 0.0)
        .collect();
    let n = d.len();
    if n == 0 {
        return SignedRank {
            n,
            w_plus: 0.0,
            p_value: 1.0,
            exact: true,
        };
    }
    d.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
    let mut ranks = vec![0.0; n];
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && d[j + 1].abs() == d[i].abs() {
            j += 1;
        }
        let mean_rank = (i + j) as f64 / 2.0 + 1.0;
        for r in ranks.iter_mut().take(j + 1).skip(i) {
            *r = mean_rank;
        }
        let t = (j - i + 1) as f64;
        tie_term += t * t * t - t;
        i = j + 1;
    }
    let w_plus: f64 = d
        .iter()
        .zip(&ranks)
        .filter(|(x, _)| **x > 0.0)
        .map(|(_, r)| r)
        .sum();
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    if n <= 30 && tie_term == 0.0 {
        // Counts of subsets of {1..n} by their sum.
        let total = n * (n + 1) / 2;
        let mut counts = vec![0f64; total + 1];
        counts[0] = 1.0;
        for k in 1..=n {
            for s in (k..=total).rev() {
                counts[s] += counts[s - k];
            }
        }
        let all = 2f64.powi(n as i32);
        let w = w_plus.round() as usize;
        let (lo, hi) = (w.min(total - w), w.max(total - w));
        let tail: f64 = counts[..=lo].iter().sum::<f64>() + counts[hi..].iter().sum::<f64>();
        let p = if lo == hi { 1.0 } else { (tail / all).min(1.0) };
        return SignedRank {
            n,
            w_plus,
            p_value: p,
            exact: true,
        };
    }
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term / 48.0;
    let dev = (w_plus - mean).abs() - 0.5;
    let z = dev.max(0.0) / var.sqrt();
    SignedRank {
        n,
        w_plus,
        p_value: erfc(z / core::f64::consts::SQRT_2).min(1.0),
        exact: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_the_order_statistics_as_numpy_does() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        // numpy.percentile([1,2,3,4,10], 95) = 8.8
        assert!((quantile(&v, 0.95) - 8.8).abs() < 1e-12);
        let s = summarise(&[10.0, 1.0, 4.0, 3.0, 2.0, f64::NAN]);
        assert_eq!((s.median, s.worst, s.mean), (3.0, 10.0, 4.0));
        assert!(summarise(&[]).median.is_nan());
    }

    #[test]
    fn erfc_matches_tabulated_values() {
        // erfc(0) = 1, erfc(1) = 0.157299207, erfc(2) = 0.004677735, erfc(-1) = 1.842700793.
        for (x, want) in [
            (0.0, 1.0),
            (1.0, 0.157_299_207),
            (2.0, 0.004_677_735),
            (-1.0, 1.842_700_793),
        ] {
            assert!(
                ((erfc(x) - want) / want).abs() < 2e-7,
                "erfc({x}) = {}",
                erfc(x)
            );
        }
    }

    #[test]
    fn the_exact_signed_rank_test_matches_hand_counts() {
        // Five positive differences: W⁺ = 15, the most extreme of 2⁵ = 32 outcomes, two-sided
        // p = 2/32.
        let all_up: Vec<(f64, f64)> = (1..=5).map(|k| (k as f64, 0.0)).collect();
        let r = signed_rank(&all_up);
        assert_eq!((r.n, r.w_plus, r.exact), (5, 15.0, true));
        assert!((r.p_value - 2.0 / 32.0).abs() < 1e-15);
        // d = (1, −2, 3): W⁺ = 4 of at most 6. Subset sums of {1, 2, 3}: 0 1 2 3 3 4 5 6;
        // as or more extreme (≤ 2 or ≥ 4): six of eight, p = 0.75.
        let r = signed_rank(&[(1.0, 0.0), (0.0, 2.0), (3.0, 0.0)]);
        assert_eq!(r.w_plus, 4.0);
        assert!((r.p_value - 0.75).abs() < 1e-15, "{}", r.p_value);
        // Equal pairs carry no information.
        let r = signed_rank(&[(1.0, 1.0), (2.0, 2.0 + 1e-15)]);
        assert_eq!((r.n, r.p_value), (0, 1.0));
    }

    #[test]
    fn the_normal_approximation_agrees_with_the_exact_test_near_n_30() {
        let pairs: Vec<(f64, f64)> = (1..=30)
            .map(|k| {
                let d = k as f64 * if k % 5 == 0 { -1.0 } else { 1.0 };
                (d, 0.0)
            })
            .collect();
        let exact = signed_rank(&pairs);
        let mut tied = pairs.clone();
        tied.push((0.5, 0.0));
        tied.push((-0.5, 0.0));
        let approx = signed_rank(&tied);
        assert!(exact.exact && !approx.exact);
        assert!(
            exact.p_value > 0.0 && exact.p_value < 0.05,
            "{}",
            exact.p_value
        );
        assert!(
            (approx.p_value - exact.p_value).abs() < 0.01,
            "{} vs {}",
            approx.p_value,
            exact.p_value
        );
    }
}
