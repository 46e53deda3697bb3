//! Ensemble statistics of one quantity at one point: the sample mean, the sample standard
//! deviation (divisor n - 1) and a percentile bootstrap confidence interval for the mean.
//!
//! Bootstrap: [`BOOTSTRAP_RESAMPLES`] = 2000 resamples with replacement of the n values,
//! drawn by SplitMix64 seeded with [`BOOTSTRAP_SEED`] afresh for every quantity (so a
//! quantity's interval does not depend on which others are computed); the interval is the
//! 2.5 % and 97.5 % quantiles of the resampled means ([`LEVEL`] = 0.95), each the linear
//! interpolation between order statistics (NumPy's default, "type 7").  Missing values
//! (a window a run never reached, `lam_pre` without loops) are left out: n counts the rest.

use serde::{Deserialize, Serialize};

use crate::study::plan::SplitMix64;

/// Resamples of the bootstrap.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
/// Seed of the bootstrap's generator.
pub const BOOTSTRAP_SEED: u64 = 0x5EED_2026;
/// Confidence level of the interval.
pub const LEVEL: f64 = 0.95;

/// The statistics of a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Values used.
    pub n: usize,
    /// Mean (absent for n = 0).
    pub mean: Option<f64>,
    /// Sample standard deviation (absent for n < 2).
    pub std: Option<f64>,
    /// Lower end of the bootstrap interval of the mean.
    pub ci_low: Option<f64>,
    /// Upper end.
    pub ci_high: Option<f64>,
}

/// The quantile `q` of sorted values (linear interpolation, type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The statistics of the finite values of `values`.
pub fn stats(values: &[Option<f64>]) -> Stats {
    let x: Vec<f64> = values.iter().flatten().copied().filter(|v| v.is_finite()).collect();
    let n = x.len();
    if n == 0 {
        return Stats { n, mean: None, std: None, ci_low: None, ci_high: None };
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let std = (n > 1).then(|| (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
    let mut rng = SplitMix64(BOOTSTRAP_SEED);
    let mut means: Vec<f64> =
        (0..BOOTSTRAP_RESAMPLES).map(|_| (0..n).map(|_| x[rng.below(n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let a = 0.5 * (1.0 - LEVEL);
    Stats {
        n,
        mean: Some(mean),
        std,
        ci_low: Some(quantile(&means, a)),
        ci_high: Some(quantile(&means, 1.0 - a)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_deviation_of_a_known_sample_and_an_interval_around_its_mean() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sample std sqrt(32/7).
        let s = stats(&[2., 4., 4., 4., 5., 5., 7., 9.].map(Some));
        assert_eq!(s.n, 8);
        assert_eq!(s.mean, Some(5.0));
        assert!((s.std.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        let (lo, hi) = (s.ci_low.unwrap(), s.ci_high.unwrap());
        assert!(lo < 5.0 && 5.0 < hi, "[{lo}, {hi}]");
        // The bootstrap's standard error is the plug-in one, sqrt(32/8) / sqrt(8) = 0.707: a
        // 95 % interval of about +-1.96 x 0.707 = +-1.39; 20 % slack for the resampling noise
        // of 2000 resamples and the discreteness of 8 values.
        let half = 0.5 * (hi - lo);
        assert!((half - 1.96 * 0.707).abs() < 0.2 * 1.96 * 0.707, "half width {half}");
    }

    #[test]
    fn missing_values_are_left_out_and_a_single_value_has_no_spread() {
        let s = stats(&[None, Some(3.0), Some(f64::NAN)]);
        assert_eq!((s.n, s.mean, s.std, s.ci_low, s.ci_high), (1, Some(3.0), None, Some(3.0), Some(3.0)));
        assert_eq!(stats(&[None]).mean, None);
    }

    #[test]
    fn type_7_quantiles() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert!((quantile(&v, 0.25) - 1.75).abs() < 1e-15);
    }
}
