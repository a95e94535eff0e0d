//! Descriptive statistics, one-way ANOVA with generalized eta squared,
//! Tukey-Kramer comparisons, and Poisson regression by IRLS with Wald and
//! profile-likelihood intervals.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, Normal};

use crate::ptukey::{ptukey, qtukey};

/// Mean and sample standard deviation (n - 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Mean.
    pub mean: f64,
    /// Standard deviation with n - 1 (NaN for n < 2).
    pub sd: f64,
    /// Number of values.
    pub n: usize,
}

/// Summary of `xs`.
pub fn summary(xs: &[f64]) -> Summary {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
    Summary { mean, sd: if n > 1 { (ss / (n - 1) as f64).sqrt() } else { f64::NAN }, n }
}

/// One Tukey-Kramer comparison.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pair {
    /// Mean of the later level minus the earlier.
    pub diff: f64,
    /// Lower end of the 95% family-wise interval.
    pub lwr: f64,
    /// Upper end.
    pub upr: f64,
    /// Studentized range statistic.
    pub q: f64,
    /// Adjusted p-value.
    pub p_adj: f64,
}

/// A one-way between-subjects ANOVA.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Anova {
    /// F statistic.
    #[serde(rename = "F")]
    pub f: f64,
    /// Numerator degrees of freedom (groups - 1).
    pub df1: f64,
    /// Denominator degrees of freedom (N - groups).
    pub df2: f64,
    /// Mean squared error.
    #[serde(rename = "MSE")]
    pub mse: f64,
    /// p-value.
    pub p: f64,
    /// Generalized eta squared (SS_effect / (SS_effect + SS_error) in this design).
    pub ges: f64,
    /// Sum of squares between groups.
    pub ss_between: f64,
    /// Sum of squares within groups.
    pub ss_within: f64,
    /// Tukey-Kramer comparisons `"B-A"` (later level minus earlier), in level order.
    pub tukey: Vec<(String, Pair)>,
}

/// Why a test cannot be computed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StatsError {
    /// Fewer than two groups with data.
    #[error("needs at least two conditions with data, found {0}")]
    TooFewGroups(usize),
    /// No residual degrees of freedom.
    #[error("needs more observations than conditions")]
    NoResidualDf,
    /// A group without observations.
    #[error("condition `{0}` has no observations")]
    EmptyGroup(String),
}

/// One-way ANOVA and Tukey-Kramer over `groups` (name, values) in level order.
pub fn anova(groups: &[(String, Vec<f64>)]) -> Result<Anova, StatsError> {
    if let Some((name, _)) = groups.iter().find(|g| g.1.is_empty()) {
        return Err(StatsError::EmptyGroup(name.clone()));
    }
    let k = groups.len();
    if k < 2 {
        return Err(StatsError::TooFewGroups(k));
    }
    let n: usize = groups.iter().map(|g| g.1.len()).sum();
    if n <= k {
        return Err(StatsError::NoResidualDf);
    }
    let grand = groups.iter().flat_map(|g| g.1.iter()).sum::<f64>() / n as f64;
    let means: Vec<f64> = groups.iter().map(|g| g.1.iter().sum::<f64>() / g.1.len() as f64).collect();
    let ss_between: f64 = groups.iter().zip(&means).map(|(g, m)| g.1.len() as f64 * (m - grand).powi(2)).sum();
    let ss_within: f64 = groups.iter().zip(&means).map(|(g, m)| g.1.iter().map(|x| (x - m).powi(2)).sum::<f64>()).sum();
    let (df1, df2) = ((k - 1) as f64, (n - k) as f64);
    let mse = ss_within / df2;
    let f = (ss_between / df1) / mse;
    let p = if f.is_finite() { FisherSnedecor::new(df1, df2).expect("valid df").sf(f) } else { 0.0 };
    let qcrit = qtukey(0.95, k as f64, df2);
    let mut tukey = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            let diff = means[j] - means[i];
            let se = (mse / 2.0 * (1.0 / groups[i].1.len() as f64 + 1.0 / groups[j].1.len() as f64)).sqrt();
            let q = diff.abs() / se;
            let p_adj = 1.0 - ptukey(q, k as f64, df2);
            tukey.push((
                format!("{}-{}", groups[j].0, groups[i].0),
                Pair { diff, lwr: diff - qcrit * se, upr: diff + qcrit * se, q, p_adj: p_adj.max(0.0) },
            ));
        }
    }
    Ok(Anova { f, df1, df2, mse, p, ges: ss_between / (ss_between + ss_within), ss_between, ss_within, tukey })
}

/// A fitted Poisson regression (log link).
#[derive(Clone, Debug, PartialEq)]
pub struct Poisson {
    /// Coefficients.
    pub beta: Vec<f64>,
    /// Standard errors.
    pub se: Vec<f64>,
    /// Residual deviance.
    pub deviance: f64,
    /// Null deviance (intercept only).
    pub null_deviance: f64,
    /// IRLS iterations.
    pub iterations: u32,
}

fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        let (top, rest) = a.split_at_mut(c + 1);
        let pivot_row = &top[c];
        for (r, row) in rest.iter_mut().enumerate() {
            let f = row[c] / pivot_row[c];
            for (x, p) in row[c..].iter_mut().zip(&pivot_row[c..]) {
                *x -= f * p;
            }
            b[c + 1 + r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c][k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    Some(x)
}

fn deviance(y: &[f64], mu: &[f64]) -> f64 {
    2.0 * y.iter().zip(mu).map(|(&y, &m)| if y > 0.0 { y * (y / m).ln() - (y - m) } else { m }).sum::<f64>()
}

/// IRLS for `y ~ Poisson(exp(X beta + offset))`; `None` if the fit diverges.
/// A converged fit: coefficients, Fisher information, deviance, iterations.
type Fit = (Vec<f64>, Vec<Vec<f64>>, f64, u32);

fn irls(x: &[Vec<f64>], y: &[f64], offset: &[f64]) -> Option<Fit> {
    let p = x.first().map_or(0, Vec::len);
    let n = y.len();
    let mut mu: Vec<f64> = y.iter().map(|&v| v + 0.1).collect();
    let mut eta: Vec<f64> = mu.iter().map(|m| m.ln()).collect();
    let mut dev_old = f64::INFINITY;
    let mut beta = vec![0.0; p];
    for it in 1..=100 {
        let mut xtwx = vec![vec![0.0; p]; p];
        let mut xtwz = vec![0.0; p];
        for i in 0..n {
            let z = eta[i] - offset[i] + (y[i] - mu[i]) / mu[i];
            let w = mu[i];
            for a in 0..p {
                xtwz[a] += x[i][a] * w * z;
                for b in 0..p {
                    xtwx[a][b] += x[i][a] * w * x[i][b];
                }
            }
        }
        beta = if p == 0 { Vec::new() } else { solve(xtwx.clone(), xtwz)? };
        for i in 0..n {
            eta[i] = offset[i] + (0..p).map(|a| x[i][a] * beta[a]).sum::<f64>();
            mu[i] = eta[i].exp();
        }
        let dev = deviance(y, &mu);
        if !dev.is_finite() {
            return None;
        }
        if (dev - dev_old).abs() / (dev.abs() + 0.1) < 1e-12 {
            // Final weights for the covariance.
            let mut info = vec![vec![0.0; p]; p];
            for i in 0..n {
                for a in 0..p {
                    for b in 0..p {
                        info[a][b] += x[i][a] * mu[i] * x[i][b];
                    }
                }
            }
            return Some((beta, info, dev, it));
        }
        dev_old = dev;
    }
    let _ = beta;
    None
}

fn invert(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let p = a.len();
    let mut cols = Vec::with_capacity(p);
    for j in 0..p {
        let e: Vec<f64> = (0..p).map(|i| f64::from(i == j)).collect();
        cols.push(solve(a.to_vec(), e)?);
    }
    Some((0..p).map(|i| (0..p).map(|j| cols[j][i]).collect()).collect())
}

/// Why a Poisson fit failed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FitError {
    /// IRLS did not converge (e.g. a level with only zero counts).
    #[error("the Poisson fit does not converge (a condition with only zero counts has an infinite coefficient)")]
    NoConvergence,
}

/// Fit a Poisson regression with design matrix `x` (rows) and counts `y`.
pub fn poisson(x: &[Vec<f64>], y: &[f64]) -> Result<Poisson, FitError> {
    let zero = vec![0.0; y.len()];
    let (beta, info, deviance, iterations) = irls(x, y, &zero).ok_or(FitError::NoConvergence)?;
    let cov = invert(&info).ok_or(FitError::NoConvergence)?;
    let se = (0..beta.len()).map(|j| cov[j][j].sqrt()).collect();
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let null_deviance = deviance_of_mean(y, mean);
    Ok(Poisson { beta, se, deviance, null_deviance, iterations })
}

fn deviance_of_mean(y: &[f64], mean: f64) -> f64 {
    deviance(y, &vec![mean; y.len()])
}

/// Wald interval `b -/+ z(1 - alpha/2) se`.
pub fn wald(b: f64, se: f64, level: f64) -> [f64; 2] {
    let z = Normal::new(0.0, 1.0).expect("normal").inverse_cdf(0.5 + level / 2.0);
    [b - z * se, b + z * se]
}

/// Two-sided p-value of a z statistic.
pub fn z_p(z: f64) -> f64 {
    2.0 * Normal::new(0.0, 1.0).expect("normal").sf(z.abs())
}

/// The deviance with coefficient `j` fixed at `b` (the others refitted).
pub fn profile_deviance(x: &[Vec<f64>], y: &[f64], j: usize, b: f64) -> Option<f64> {
    let offset: Vec<f64> = x.iter().map(|r| r[j] * b).collect();
    let reduced: Vec<Vec<f64>> =
        x.iter().map(|r| r.iter().enumerate().filter(|&(k, _)| k != j).map(|(_, &v)| v).collect()).collect();
    irls(&reduced, y, &offset).map(|r| r.2)
}

/// Profile-likelihood interval for coefficient `j`: where the deviance rises
/// by the chi-square(1) quantile at `level` (as R's `confint` for glm).
pub fn profile_ci(x: &[Vec<f64>], y: &[f64], fit: &Poisson, j: usize, level: f64) -> [f64; 2] {
    let cut = ChiSquared::new(1.0).expect("chi2").inverse_cdf(level);
    let b0 = fit.beta[j];
    let se = fit.se[j];
    let rise = |b: f64| profile_deviance(x, y, j, b).map_or(f64::INFINITY, |d| d - fit.deviance - cut);
    let mut out = [f64::NAN; 2];
    for (side, sign) in [(0usize, -1.0), (1, 1.0)] {
        let (mut inner, mut outer) = (b0, b0 + sign * se);
        let mut tries = 0;
        while rise(outer) < 0.0 && tries < 60 {
            inner = outer;
            outer = b0 + sign * se * 2f64.powi(tries + 1);
            tries += 1;
        }
        if rise(outer) < 0.0 {
            out[side] = sign * f64::INFINITY;
            continue;
        }
        for _ in 0..200 {
            let mid = 0.5 * (inner + outer);
            if rise(mid) < 0.0 {
                inner = mid;
            } else {
                outer = mid;
            }
            if (outer - inner).abs() < 1e-12 * (1.0 + b0.abs()) {
                break;
            }
        }
        out[side] = 0.5 * (inner + outer);
    }
    out
}
