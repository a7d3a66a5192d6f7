//! The statistics of the study's analyses.
//!
//! Distributions come from `statrs`; the tests it lacks are written here: the exact sign
//! test, the paired permutation test, Pearson's χ² test of homogeneity on an r×2 table, and
//! the one-sample Kolmogorov–Smirnov test with the exact distribution of its statistic
//! (Marsaglia, Tsang and Wang, 2003). Each is checked in the tests against SciPy.

use preyswarm_world::rng::{Stream, stream};
use rand::RngExt;
use statrs::distribution::{Binomial, ChiSquared, ContinuousCDF, DiscreteCDF};

/// Mean of the values (NaN for none).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Mean, sample standard deviation and a 95 % confidence interval of the mean (Student's
/// t with n − 1 degrees of freedom) of `x`; `None` without values. With one value the sd
/// is 0 and the interval is that value alone's: unbounded, reported as NaN.
pub fn mean_ci95(x: &[f64]) -> Option<(f64, f64, f64, f64)> {
    use statrs::distribution::StudentsT;
    if x.is_empty() {
        return None;
    }
    let (m, s) = (mean(x), sd(x));
    if x.len() < 2 {
        return Some((m, s, f64::NAN, f64::NAN));
    }
    let t = StudentsT::new(0.0, 1.0, (x.len() - 1) as f64).expect("df ≥ 1").inverse_cdf(0.975);
    let half = t * s / (x.len() as f64).sqrt();
    Some((m, s, m - half, m + half))
}

/// Sample standard deviation (n − 1 in the denominator; 0 for fewer than two values).
pub fn sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// The exact one-sided sign test that the first of each pair tends to be larger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignTest {
    /// Pairs where the first is larger.
    pub positive: u32,
    /// Pairs where the second is larger.
    pub negative: u32,
    /// Pairs that tie (left out, as usual).
    pub ties: u32,
    /// P(X ≥ positive) for X ~ Binomial(positive + negative, 1/2); 1 with no untied pair.
    pub p: f64,
}

/// The sign test on paired differences (first minus second).
pub fn sign_test(diffs: &[f64]) -> SignTest {
    let positive = diffs.iter().filter(|&&d| d > 0.0).count() as u32;
    let negative = diffs.iter().filter(|&&d| d < 0.0).count() as u32;
    let ties = diffs.len() as u32 - positive - negative;
    let n = positive + negative;
    let p = if n == 0 || positive == 0 {
        1.0
    } else {
        let b = Binomial::new(0.5, n as u64).expect("valid binomial");
        // P(X ≥ k) = 1 − P(X ≤ k − 1), computed as the survival function to keep precision.
        b.sf(positive as u64 - 1)
    };
    SignTest { positive, negative, ties, p }
}

/// A paired permutation test on the mean difference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PermutationTest {
    /// The observed mean difference.
    pub mean_diff: f64,
    /// P(mean ≥ observed) under random signs: the first larger.
    pub p_greater: f64,
    /// P(|mean| ≥ |observed|).
    pub p_two_sided: f64,
    /// Whether every sign assignment was enumerated (else a seeded Monte Carlo).
    pub exact: bool,
    /// Sign assignments counted.
    pub resamples: u64,
}

/// The index of the permutation test's stream among the analyses' ([`Stream::Statistics`]).
const PERMUTATION: u64 = 1;

/// The paired permutation test of differences (first minus second): exact enumeration of
/// all 2ⁿ sign flips for up to `exact_up_to` pairs, otherwise `resamples` random flips
/// drawn from `seed` (the observed assignment included, as SciPy does).
pub fn paired_permutation(diffs: &[f64], exact_up_to: usize, resamples: u64, seed: u64) -> PermutationTest {
    let n = diffs.len();
    let obs: f64 = diffs.iter().sum();
    // Sums are compared with a tolerance, so that equal sums in another order count.
    let tol = 1e-9 * diffs.iter().map(|d| d.abs()).sum::<f64>().max(1.0);
    let (mut ge, mut abs_ge, total, exact);
    if n <= exact_up_to {
        exact = true;
        total = 1u64 << n;
        ge = 0u64;
        abs_ge = 0u64;
        for mask in 0..total {
            let s: f64 = diffs.iter().enumerate().map(|(i, &d)| if mask >> i & 1 == 1 { -d } else { d }).sum();
            ge += (s >= obs - tol) as u64;
            abs_ge += (s.abs() >= obs.abs() - tol) as u64;
        }
    } else {
        exact = false;
        let mut rng = stream(seed, Stream::Statistics, PERMUTATION);
        ge = 1;
        abs_ge = 1;
        for _ in 0..resamples {
            let s: f64 = diffs.iter().map(|&d| if rng.random_bool(0.5) { -d } else { d }).sum();
            ge += (s >= obs - tol) as u64;
            abs_ge += (s.abs() >= obs.abs() - tol) as u64;
        }
        total = resamples + 1;
    }
    PermutationTest {
        mean_diff: if n == 0 { 0.0 } else { obs / n as f64 },
        p_greater: ge as f64 / total as f64,
        p_two_sided: abs_ge as f64 / total as f64,
        exact,
        resamples: total,
    }
}

/// The index of the bootstrap's stream among the analyses' ([`Stream::Statistics`]); each
/// bootstrap of a report adds its own `index` to it.
const BOOTSTRAP: u64 = 1 << 8;
/// The index of the division test's permutations among the analyses' streams.
const DIVISION: u64 = 2;

/// Wilson's score interval at 95 % for a proportion of `k` successes in `n` trials
/// (`None` without trials). Unlike the normal approximation it stays in [0, 1] and keeps
/// its coverage near 0 and 1.
pub fn wilson95(k: u64, n: u64) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// A percentile bootstrap 95 % interval of a statistic of `n` units (pairs, colonies):
/// `resamples` draws of `n` units with replacement from `seed` (its stream `index`), the
/// statistic of each (`None`, as for a resample without data, is left out), and the 2.5 %
/// and 97.5 % quantiles of those. `None` when no resample has a value.
pub fn bootstrap95(
    n: usize,
    resamples: u32,
    seed: u64,
    index: u64,
    mut statistic: impl FnMut(&[usize]) -> Option<f64>,
) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let mut rng = stream(seed, Stream::Statistics, BOOTSTRAP + index);
    let mut draw = vec![0usize; n];
    let mut values = Vec::with_capacity(resamples as usize);
    for _ in 0..resamples {
        for d in draw.iter_mut() {
            *d = rng.random_range(0..n);
        }
        if let Some(v) = statistic(&draw).filter(|v| v.is_finite()) {
            values.push(v);
        }
    }
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some((quantile(&values, 0.025), quantile(&values, 0.975)))
}

/// The test of division within colonies: do the robots of one colony end further apart
/// from one another than their own records elsewhere would make them?
///
/// Robots differ (some retrieve better, so end as foragers more often), and a colony is a
/// set of distinct robots: both spread a colony's values without any division of labour.
/// So the null deals each robot's values among its own runs, keeping who is in which
/// colony: it keeps each robot's own distribution and breaks only the link between
/// teammates' fates. A division (one robot's foraging going with another's loafing) makes
/// teammates' values negatively correlated, and W larger than under that null.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivisionTest {
    /// Colonies with at least two robots, the ones compared.
    pub colonies: usize,
    /// W, the mean over colonies of the sample variance of their robots' values.
    pub within: f64,
    /// `E₀[W]`, W's expectation under the null: for each colony, the mean of its robots'
    /// own variances plus the spread of their own means, averaged over colonies.
    pub expected: f64,
    /// The effect ρ = 1 − W / `E₀[W]`, the correlation between teammates' values beyond
    /// what each robot brings: below 0 the colonies divide, 0 is no relation, above 0 whole
    /// colonies end alike.
    pub rho: f64,
    /// Percentile bootstrap 95 % interval of ρ over colonies.
    pub ci: Option<(f64, f64)>,
    /// One-sided p-value: the share of deals under the null (the observed one included)
    /// whose W is at least the observed.
    pub p: f64,
    /// Deals counted, the observed one included.
    pub permutations: u64,
}

/// One colony's robots: (robot identity, value).
pub type Colony = Vec<(usize, f64)>;

/// Mean over `colonies` of their sample variances.
fn within_variance<'a>(colonies: impl IntoIterator<Item = &'a Colony>) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for c in colonies {
        let m = c.iter().map(|x| x.1).sum::<f64>() / c.len() as f64;
        sum += c.iter().map(|x| (x.1 - m).powi(2)).sum::<f64>() / (c.len() - 1) as f64;
        n += 1;
    }
    sum / n as f64
}

/// `E₀[W]` of `colonies` (see [`DivisionTest::expected`]), each robot's mean and variance
/// (over its runs, n in the denominator) taken from `colonies` themselves.
fn expected_within(colonies: &[&Colony], robots: usize) -> f64 {
    let mut n = vec![0.0f64; robots];
    let (mut s1, mut s2) = (vec![0.0f64; robots], vec![0.0f64; robots]);
    for c in colonies {
        for &(r, v) in c.iter() {
            n[r] += 1.0;
            s1[r] += v;
            s2[r] += v * v;
        }
    }
    let mean = |r: usize| s1[r] / n[r];
    let var = |r: usize| (s2[r] / n[r] - mean(r).powi(2)).max(0.0);
    let mut sum = 0.0;
    for c in colonies {
        let k = c.len() as f64;
        let m = c.iter().map(|x| mean(x.0)).sum::<f64>() / k;
        let own = c.iter().map(|x| var(x.0)).sum::<f64>() / k;
        let between = c.iter().map(|x| (mean(x.0) - m).powi(2)).sum::<f64>() / (k - 1.0);
        sum += own + between;
    }
    sum / colonies.len() as f64
}

/// The [`DivisionTest`] of `colonies` (robot identities below `robots`; colonies of fewer
/// than two robots are left out): `permutations` deals under the null and `resamples`
/// bootstrap draws, from `seed`. `None` with fewer than two colonies, or when the null
/// leaves nothing to deal (no robot whose values differ between its runs).
pub fn division_test(
    colonies: &[Colony],
    robots: usize,
    permutations: u64,
    resamples: u32,
    seed: u64,
) -> Option<DivisionTest> {
    let kept: Vec<&Colony> = colonies.iter().filter(|c| c.len() >= 2).collect();
    if kept.len() < 2 || kept.iter().flat_map(|c| c.iter()).any(|x| x.0 >= robots) {
        return None;
    }
    let within = within_variance(kept.iter().copied());
    let expected = expected_within(&kept, robots);
    // Nothing to deal when every robot ended alike in all its runs: every deal is the
    // observed one.
    let mut first: Vec<Option<f64>> = vec![None; robots];
    let fixed = kept.iter().flat_map(|c| c.iter()).all(|&(r, v)| *first[r].get_or_insert(v) == v);
    if fixed || expected.is_nan() || expected <= 0.0 {
        return None;
    }
    // Each robot's values, and where each of its places is.
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); robots];
    for c in &kept {
        for &(r, v) in c.iter() {
            values[r].push(v);
        }
    }
    let mut dealt: Vec<Colony> = kept.iter().map(|c| (*c).clone()).collect();
    let tol = 1e-12 * expected;
    let mut rng = stream(seed, Stream::Statistics, DIVISION);
    let mut at_least = 1u64;
    let mut next = vec![0usize; robots];
    for _ in 0..permutations {
        for v in values.iter_mut() {
            for i in (1..v.len()).rev() {
                let j = rng.random_range(0..=i);
                v.swap(i, j);
            }
        }
        next.iter_mut().for_each(|n| *n = 0);
        for c in dealt.iter_mut() {
            for x in c.iter_mut() {
                x.1 = values[x.0][next[x.0]];
                next[x.0] += 1;
            }
        }
        at_least += (within_variance(&dealt) >= within - tol) as u64;
    }
    let ci = bootstrap95(kept.len(), resamples, seed, DIVISION, |draw| {
        let picked: Vec<&Colony> = draw.iter().map(|&i| kept[i]).collect();
        let e = expected_within(&picked, robots);
        (e > 0.0).then(|| 1.0 - within_variance(picked.iter().copied()) / e)
    });
    Some(DivisionTest {
        colonies: kept.len(),
        within,
        expected,
        rho: 1.0 - within / expected,
        ci,
        p: at_least as f64 / (permutations + 1) as f64,
        permutations: permutations + 1,
    })
}

/// Pearson's χ² test of homogeneity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChiSquare {
    /// The statistic.
    pub statistic: f64,
    /// Degrees of freedom.
    pub df: u32,
    /// P(χ²(df) ≥ statistic); 1 when there is nothing to compare.
    pub p: f64,
}

/// χ² test that the two column proportions are the same in every row of an r×2 table
/// (no continuity correction). Rows with no observations are left out.
pub fn chi_square_homogeneity(table: &[[u64; 2]]) -> ChiSquare {
    let rows: Vec<[u64; 2]> = table.iter().copied().filter(|r| r[0] + r[1] > 0).collect();
    let cols = [rows.iter().map(|r| r[0]).sum::<u64>(), rows.iter().map(|r| r[1]).sum::<u64>()];
    let total = (cols[0] + cols[1]) as f64;
    if rows.len() < 2 || cols[0] == 0 || cols[1] == 0 {
        return ChiSquare { statistic: 0.0, df: rows.len().saturating_sub(1) as u32, p: 1.0 };
    }
    let mut stat = 0.0;
    for r in &rows {
        let rt = (r[0] + r[1]) as f64;
        for c in 0..2 {
            let e = rt * cols[c] as f64 / total;
            stat += (r[c] as f64 - e).powi(2) / e;
        }
    }
    let df = (rows.len() - 1) as u32;
    let p = ChiSquared::new(df as f64).expect("df ≥ 1").sf(stat);
    ChiSquare { statistic: stat, df, p }
}

/// The one-sample Kolmogorov–Smirnov test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KsTest {
    /// D = sup |F_n − F|, evaluated at the sample points as SciPy does.
    pub statistic: f64,
    /// Two-sided p-value from the exact distribution of D for this n.
    pub p: f64,
}

/// The KS test of a sample against the distribution function `cdf`.
pub fn ks_one_sample(sample: &[f64], cdf: impl Fn(f64) -> f64) -> KsTest {
    let mut x = sample.to_vec();
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n == 0 {
        return KsTest { statistic: 0.0, p: 1.0 };
    }
    let mut d: f64 = 0.0;
    for (i, &v) in x.iter().enumerate() {
        let f = cdf(v);
        d = d.max((i + 1) as f64 / n as f64 - f).max(f - i as f64 / n as f64);
    }
    KsTest { statistic: d, p: (1.0 - kolmogorov_cdf(n, d)).clamp(0.0, 1.0) }
}

/// P(D_n < d), the exact distribution of the two-sided KS statistic for a sample of n
/// (Marsaglia, Tsang & Wang, *Evaluating Kolmogorov's distribution*, J. Stat. Softw. 2003).
pub fn kolmogorov_cdf(n: usize, d: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    if d >= 1.0 {
        return 1.0;
    }
    let nd = n as f64 * d;
    let k = nd.floor() as usize + 1;
    let m = 2 * k - 1;
    let h = k as f64 - nd;
    let mut hm = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            hm[i * m + j] = if i + 1 >= j { 1.0 } else { 0.0 };
        }
    }
    for i in 0..m {
        hm[i * m] -= h.powi(i as i32 + 1);
        hm[(m - 1) * m + i] -= h.powi((m - i) as i32);
    }
    if 2.0 * h - 1.0 > 0.0 {
        hm[(m - 1) * m] += (2.0 * h - 1.0).powi(m as i32);
    }
    for i in 0..m {
        for j in 0..m {
            if i + 1 > j {
                for g in 1..=(i + 1 - j) {
                    hm[i * m + j] /= g as f64;
                }
            }
        }
    }
    let (q, mut e) = matrix_power(&hm, m, n);
    let mut s = q[(k - 1) * m + k - 1];
    for i in 1..=n {
        s = s * i as f64 / n as f64;
        if s < 1e-140 {
            s *= 1e140;
            e -= 140;
        }
    }
    s * 10f64.powi(e)
}

fn matrix_mul(a: &[f64], b: &[f64], m: usize) -> Vec<f64> {
    let mut c = vec![0.0; m * m];
    for i in 0..m {
        for k in 0..m {
            let aik = a[i * m + k];
            if aik != 0.0 {
                for j in 0..m {
                    c[i * m + j] += aik * b[k * m + j];
                }
            }
        }
    }
    c
}

/// A^n with a decimal exponent kept apart to avoid overflow: returns (V, e), A^n = V·10^e.
fn matrix_power(a: &[f64], m: usize, n: usize) -> (Vec<f64>, i32) {
    if n == 1 {
        return (a.to_vec(), 0);
    }
    let (half, e) = matrix_power(a, m, n / 2);
    let mut v = matrix_mul(&half, &half, m);
    let mut e = 2 * e;
    if n % 2 == 1 {
        v = matrix_mul(a, &v, m);
    }
    if v[(m / 2) * m + m / 2] > 1e140 {
        for x in v.iter_mut() {
            *x *= 1e-140;
        }
        e += 140;
    }
    (v, e)
}

/// The geometric distribution on whole seconds 1, 2, … with success probability `p` per
/// second (mean 1/p): P(T ≤ t) = 1 − (1 − p)^⌊t⌋, statrs's, read at any time t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometric {
    /// Success probability per second.
    pub p: f64,
    dist: statrs::distribution::Geometric,
}

impl Geometric {
    /// The geometric distribution with the given mean (at least 1).
    pub fn with_mean(mean: f64) -> Geometric {
        let p = 1.0 / mean.max(1.0);
        Geometric { p, dist: statrs::distribution::Geometric::new(p).expect("0 < p ≤ 1") }
    }
    /// P(T ≤ t).
    pub fn cdf(&self, t: f64) -> f64 {
        if t < 1.0 { 0.0 } else { self.dist.cdf(t.floor() as u64) }
    }
    /// The median: the smallest whole k with P(T ≤ k) ≥ 1/2.
    pub fn median(&self) -> f64 {
        if self.p >= 1.0 {
            return 1.0;
        }
        let mut k = ((0.5f64).ln() / (1.0 - self.p).ln()).ceil().max(1.0);
        // Guard the boundary against rounding in the logarithms.
        while k > 1.0 && self.cdf(k - 1.0) >= 0.5 {
            k -= 1.0;
        }
        while self.cdf(k) < 0.5 {
            k += 1.0;
        }
        k
    }
}

/// The `q`-quantile of sorted values, interpolating linearly between order statistics (as
/// numpy's and R's default, type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    //! Reference values from SciPy 1.17.1 (Python 3.11), computed with the calls shown.
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn wilson_interval_matches_scipy() {
        // scipy.stats.binomtest(k, n).proportion_ci(method='wilson')
        for (k, n, lo, hi) in [
            (5, 10, 0.236593090512564, 0.7634069094874361),
            (0, 20, 0.0, 0.16112515805281935),
            (780, 1000, 0.7532805086371257, 0.8045765066109634),
            (3, 3, 0.4385029682449546, 1.0),
            (17, 60, 0.18506828428432712, 0.40767285164391187),
        ] {
            let (a, b) = wilson95(k, n).unwrap();
            assert!(close(a, lo, 1e-9) || (lo == 0.0 && a.abs() < 1e-15), "{k}/{n}: {a} vs {lo}");
            assert!(close(b, hi, 1e-9), "{k}/{n}: {b} vs {hi}");
        }
        assert_eq!(wilson95(0, 0), None);
    }

    #[test]
    fn the_bootstrap_interval_brackets_the_mean_and_narrows_with_more_units() {
        let x: Vec<f64> = (0..400).map(|i| ((i * 37) % 100) as f64).collect();
        let mean_of = |d: &[usize]| Some(d.iter().map(|&i| x[i]).sum::<f64>() / d.len() as f64);
        let (lo, hi) = bootstrap95(x.len(), 2000, 1, 0, mean_of).unwrap();
        let m = mean(&x);
        // The normal interval: mean ± 1.96 sd / √n.
        let half = 1.96 * sd(&x) / (x.len() as f64).sqrt();
        assert!(lo < m && m < hi, "{lo} {m} {hi}");
        assert!(((hi - lo) / (2.0 * half) - 1.0).abs() < 0.1, "{lo} {hi} against ±{half}");
        let small = bootstrap95(40, 2000, 1, 0, |d| Some(d.iter().map(|&i| x[i]).sum::<f64>() / d.len() as f64));
        let (a, b) = small.unwrap();
        assert!(b - a > 2.0 * (hi - lo), "ten times fewer units, a wider interval");
        assert_eq!(bootstrap95(x.len(), 2000, 1, 0, mean_of), Some((lo, hi)), "seeded");
        assert_ne!(bootstrap95(x.len(), 2000, 2, 0, mean_of), Some((lo, hi)), "another seed, another draw");
    }

    /// Colonies of 4 drawn from a pool of 6, with each robot's value from `value(colony,
    /// robot, its place among the colony's members, rng)`.
    fn colonies(
        n: usize,
        seed: u64,
        mut value: impl FnMut(usize, usize, usize, &mut preyswarm_world::rng::StreamRng) -> f64,
    ) -> Vec<Colony> {
        let mut rng = stream(seed, Stream::Statistics, 7);
        (0..n)
            .map(|i| {
                let mut pool: Vec<usize> = (0..6).collect();
                for k in 0..4 {
                    let j = rng.random_range(k..6);
                    pool.swap(k, j);
                }
                let mut places: Vec<usize> = (0..4).collect();
                for k in (1..4).rev() {
                    let j = rng.random_range(0..=k);
                    places.swap(k, j);
                }
                (0..4).map(|k| (pool[k], value(i, pool[k], places[k], &mut rng))).collect()
            })
            .collect()
    }

    #[test]
    fn the_division_test_finds_divided_colonies_and_not_robots_that_differ() {
        // In every colony two robots forage and two loaf, whoever they are: divided.
        let divided = colonies(300, 1, |_, _, place, _| if place < 2 { 0.05 } else { 0.0015 });
        let d = division_test(&divided, 6, 999, 500, 1).unwrap();
        assert!(d.rho < -0.3 && d.p < 0.01 && d.ci.unwrap().1 < -0.2, "{d:?}");
        // Robots 0 and 1 are the better ones: they forage 80 % of their runs, the others
        // 10 %, each run on its own. Teams of distinct robots spread the colonies' values,
        // but teammates' fates are unrelated: no division.
        let able = colonies(
            2000,
            2,
            |_, r, _, rng| if rng.random_bool(if r < 2 { 0.8 } else { 0.1 }) { 0.05 } else { 0.0015 },
        );
        let a = division_test(&able, 6, 999, 500, 1).unwrap();
        let (lo, hi) = a.ci.unwrap();
        assert!(lo < 0.0 && 0.0 < hi && a.rho.abs() < 0.04 && a.p > 0.01, "{a:?}");
        // Pooling the robots instead (the plain variance of all values as W's
        // expectation) would have called that a division.
        let all: Vec<f64> = able.iter().flatten().map(|x| x.1).collect();
        assert!(a.within / sd(&all).powi(2) > 1.03, "the confound this test removes");
        // Whole colonies end alike: teammates correlated, no division.
        let alike =
            colonies(300, 3, |i, _, _, rng| if i % 2 == 0 { 0.05 } else { 0.0015 + rng.random::<f64>() * 1e-4 });
        let s = division_test(&alike, 6, 999, 500, 1).unwrap();
        assert!(s.rho > 0.5 && s.p > 0.99 && s.ci.unwrap().0 > 0.3, "{s:?}");
        assert_eq!(
            division_test(&[vec![(0, 1.0), (1, 1.0)], vec![(0, 1.0), (1, 1.0)]], 2, 99, 10, 1),
            None,
            "nothing to deal"
        );
        assert_eq!(division_test(&[vec![(0, 1.0), (1, 2.0)], vec![(2, 3.0)]], 3, 99, 10, 1), None, "one colony");
    }

    #[test]
    fn the_expected_within_variance_is_the_mean_of_deals_and_the_p_value_their_exact_share() {
        // Three colonies; robot 0 in all three, robot 1 in two, robots 2 and 3 once.
        let c: Vec<Colony> =
            vec![vec![(0, 0.0), (1, 5.0)], vec![(0, 4.0), (1, 1.0), (2, 2.0)], vec![(0, 3.0), (3, 2.5)]];
        // Every deal: robot 0's three values in 3! orders, robot 1's two in 2.
        let (v0, v1) = ([0.0, 4.0, 3.0], [5.0, 1.0]);
        let obs = within_variance(&c);
        let (mut sum, mut ge, mut n) = (0.0, 0u64, 0u64);
        for p in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            for q in [[0, 1], [1, 0]] {
                let d: Vec<Colony> = vec![
                    vec![(0, v0[p[0]]), (1, v1[q[0]])],
                    vec![(0, v0[p[1]]), (1, v1[q[1]]), (2, 2.0)],
                    vec![(0, v0[p[2]]), (3, 2.5)],
                ];
                let w = within_variance(&d);
                sum += w;
                ge += (w >= obs - 1e-12) as u64;
                n += 1;
            }
        }
        let t = division_test(&c, 4, 100_000, 10, 5).unwrap();
        assert!(close(t.expected, sum / n as f64, 1e-12), "{} against the deals' mean {}", t.expected, sum / n as f64);
        assert!(
            (t.p - ge as f64 / n as f64).abs() < 0.005,
            "Monte Carlo {} against exact {}",
            t.p,
            ge as f64 / n as f64
        );
    }

    #[test]
    fn mean_and_sd() {
        let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&x), 5.0);
        // numpy.std(x, ddof=1) = 2.138089935299395
        assert!(close(sd(&x), 2.138089935299395, 1e-14));
        assert_eq!(sd(&[1.0]), 0.0);
    }

    #[test]
    fn sign_test_matches_scipy_binomtest() {
        // scipy.stats.binomtest(8, 10, 0.5, alternative='greater').pvalue = 0.0546875
        let d = [1.0, 2.0, -1.0, 3.0, 0.5, 1.0, -2.0, 4.0, 1.0, 1.0, 0.0];
        let t = sign_test(&d);
        assert_eq!((t.positive, t.negative, t.ties), (8, 2, 1));
        assert!(close(t.p, 0.0546875, 1e-12));
        // binomtest(10, 10, ...) = 0.0009765625; binomtest(3, 7, ...) = 0.7734375
        assert!(close(sign_test(&[1.0; 10]).p, 0.0009765625, 1e-12));
        assert!(close(sign_test(&[1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0]).p, 0.7734375, 1e-12));
        assert_eq!(sign_test(&[0.0, 0.0]).p, 1.0);
    }

    #[test]
    fn paired_permutation_matches_scipy_exact_enumeration() {
        // base = [12, 9, 15, 11, 14, 10, 13, 12, 16, 11], control = [10, 9, 12, 13, 11, 10, 12, 9, 14, 10];
        // scipy.stats.permutation_test((base - control,), np.mean, permutation_type='samples',
        //   alternative='greater' | 'two-sided', n_resamples=np.inf): 0.02734375 and 0.0546875.
        let base = [12.0, 9.0, 15.0, 11.0, 14.0, 10.0, 13.0, 12.0, 16.0, 11.0];
        let control = [10.0, 9.0, 12.0, 13.0, 11.0, 10.0, 12.0, 9.0, 14.0, 10.0];
        let d: Vec<f64> = base.iter().zip(&control).map(|(a, b)| a - b).collect();
        let t = paired_permutation(&d, 20, 0, 1);
        assert!(t.exact && t.resamples == 1024);
        assert!(close(t.p_greater, 0.02734375, 1e-12), "{}", t.p_greater);
        assert!(close(t.p_two_sided, 0.0546875, 1e-12), "{}", t.p_two_sided);
        assert!(close(t.mean_diff, 1.3, 1e-12));
        // The seeded Monte Carlo version agrees within its error (sd ≈ 0.0016 at 10⁴).
        let mc = paired_permutation(&d, 5, 10_000, 7);
        assert!(!mc.exact && (mc.p_greater - 0.02734375).abs() < 0.01);
        assert_eq!(mc, paired_permutation(&d, 5, 10_000, 7));
    }

    #[test]
    fn chi_square_matches_scipy_chi2_contingency() {
        // scipy.stats.chi2_contingency([[7,3],[2,8],[5,5],[4,6],[6,4],[1,9]], correction=False):
        // statistic 11.040000000000001, dof 5, p 0.050592643919797974
        let t = chi_square_homogeneity(&[[7, 3], [2, 8], [5, 5], [4, 6], [6, 4], [1, 9]]);
        assert!(close(t.statistic, 11.04, 1e-12));
        assert_eq!(t.df, 5);
        assert!(close(t.p, 0.050592643919797974, 1e-9), "{}", t.p);
        // A robot that never ran is left out rather than dividing by zero.
        let u = chi_square_homogeneity(&[[7, 3], [0, 0], [2, 8], [5, 5], [4, 6], [6, 4], [1, 9]]);
        assert_eq!(u, t);
    }

    #[test]
    fn kolmogorov_distribution_matches_scipy_kstwo() {
        // scipy.stats.kstwo.sf(0.2, 15) = 0.5220497790075043; sf(0.1, 40) = 0.7818109707182903;
        // sf(0.05, 100) = 0.9532159710635725
        assert!(close(1.0 - kolmogorov_cdf(15, 0.2), 0.5220497790075043, 1e-10));
        assert!(close(1.0 - kolmogorov_cdf(40, 0.1), 0.7818109707182903, 1e-10));
        assert!(close(1.0 - kolmogorov_cdf(100, 0.05), 0.9532159710635725, 1e-9));
    }

    #[test]
    fn ks_against_a_geometric_matches_scipy_kstest() {
        // x = the 15 times below; p = 1/mean(x) = 0.004710463509609346;
        // scipy.stats.kstest(x, lambda v: scipy.stats.geom.cdf(np.floor(v), p), method='exact'):
        // statistic 0.09820886865766942, pvalue 0.9956207151890208; geom.median(p) = 147.0
        let x = [35.2, 410.7, 120.0, 88.4, 260.1, 15.9, 530.3, 199.9, 75.5, 301.2, 44.4, 150.0, 620.8, 98.7, 233.3];
        let g = Geometric::with_mean(mean(&x));
        assert!(close(g.p, 0.004710463509609346, 1e-12));
        let t = ks_one_sample(&x, |v| g.cdf(v));
        assert!(close(t.statistic, 0.09820886865766942, 1e-10), "{}", t.statistic);
        assert!(close(t.p, 0.9956207151890208, 1e-9), "{}", t.p);
        assert_eq!(g.median(), 147.0);
    }
}
