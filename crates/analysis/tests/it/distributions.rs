//! Distribution functions: studentized range against closed forms and
//! published tables; F, chi-square and normal against published values.

use analysis::ptukey::{ptukey, qtukey};
use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, Normal, StudentsT};

use crate::close;

#[test]
fn two_means_studentized_range_is_a_t_distribution() {
    // Q for two means is |X1 - X2| / s = sqrt(2) |T|.
    for df in [2.0, 3.0, 5.0, 10.0, 27.0, 100.0, 1000.0, 5000.0] {
        let t = StudentsT::new(0.0, 1.0, df).unwrap();
        // The algorithm (like R's ptukey, which it follows) integrates the
        // chi density with 16-point Gauss-Legendre on unit intervals; at
        // df = 2 that density does not vanish at 0 and the error grows to
        // about 1e-4. From df = 3 on it is below 1e-8.
        let tol = if df < 3.0 { 2e-4 } else { 1e-8 };
        for q in [0.1, 0.5, 1.0, 2.0, 2.8, 3.5, 5.0, 8.0] {
            close(ptukey(q, 2.0, df), 2.0 * t.cdf(q / 2f64.sqrt()) - 1.0, tol);
        }
    }
    // Infinite df: the range of two normals.
    let n = Normal::new(0.0, 1.0).unwrap();
    for q in [0.3, 1.0, 2.77, 4.0] {
        close(ptukey(q, 2.0, f64::INFINITY.min(1e9)), 2.0 * n.cdf(q / 2f64.sqrt()) - 1.0, 1e-9);
    }
}

#[test]
fn studentized_range_quantiles_match_published_tables() {
    // Upper 5% and 1% points of the studentized range (e.g. Harter 1960; the
    // tables in Montgomery's "Design and Analysis of Experiments").
    let table = [
        (0.95, 3.0, 10.0, 3.877),
        (0.95, 3.0, 20.0, 3.578),
        (0.95, 4.0, 30.0, 3.845),
        (0.95, 5.0, 10.0, 4.654),
        (0.95, 10.0, 60.0, 4.646),
        (0.99, 3.0, 10.0, 5.270),
        (0.99, 5.0, 20.0, 5.294),
    ];
    for (p, k, df, q) in table {
        close(qtukey(p, k, df), q, 1.5e-3);
        close(ptukey(q, k, df), p, 3e-4);
    }
    // R: qtukey(0.95, 3, 27) = 3.506426
    close(qtukey(0.95, 3.0, 27.0), 3.506426, 2e-6);
}

#[test]
fn studentized_range_edge_cases() {
    assert_eq!(ptukey(0.0, 3.0, 10.0), 0.0);
    assert_eq!(ptukey(-1.0, 3.0, 10.0), 0.0);
    assert_eq!(ptukey(f64::INFINITY, 3.0, 10.0), 1.0);
    assert!(ptukey(1.0, 1.0, 10.0).is_nan());
    assert!(ptukey(1.0, 3.0, 1.0).is_nan());
    // Monotone in q.
    let mut last = 0.0;
    for i in 1..100 {
        let p = ptukey(i as f64 * 0.1, 4.0, 15.0);
        assert!(p >= last);
        last = p;
    }
    close(last, 1.0, 1e-4);
}

#[test]
fn f_chi_square_and_normal_published_values() {
    close(FisherSnedecor::new(2.0, 27.0).unwrap().sf(4.846088), 0.01591, 1e-5);
    close(ChiSquared::new(1.0).unwrap().inverse_cdf(0.95), 3.841459, 1e-6);
    close(Normal::new(0.0, 1.0).unwrap().inverse_cdf(0.975), 1.959964, 1e-6);
}
