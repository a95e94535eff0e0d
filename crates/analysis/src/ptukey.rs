//! The studentized range distribution: P(Q < q) for `cc` means and `df`
//! degrees of freedom, by the algorithm of Copenhaver & Holland (1988) as
//! R's `ptukey` implements it (Gauss-Legendre quadrature of the range of
//! normals, integrated over the chi distribution of the standard error), and
//! its quantile by bracketing and bisection.

// The quadrature constants are kept to the digits they are published with.
#![allow(clippy::excessive_precision)]

use statrs::distribution::{ContinuousCDF, Normal};
use statrs::function::gamma::ln_gamma;

fn pnorm(x: f64) -> f64 {
    Normal::new(0.0, 1.0).expect("standard normal").cdf(x)
}

// Half of the 12-point Gauss-Legendre rule (nodes, weights).
const XLEG: [f64; 6] = [
    0.981_560_634_246_719_250_690_549_090_149,
    0.904_117_256_370_474_856_678_465_866_119,
    0.769_902_674_194_304_687_036_893_833_213,
    0.587_317_954_286_617_447_296_702_418_941,
    0.367_831_498_998_180_193_752_691_536_644,
    0.125_233_408_511_468_915_472_441_369_464,
];
const ALEG: [f64; 6] = [
    0.047_175_336_386_511_827_194_615_961_485,
    0.106_939_325_995_318_430_960_254_718_194,
    0.160_078_328_543_346_226_334_652_529_543,
    0.203_167_426_723_065_921_749_064_455_810,
    0.233_492_536_538_354_808_760_849_898_925,
    0.249_147_045_813_402_785_000_562_436_043,
];
// Half of the 16-point Gauss-Legendre rule.
const XLEGQ: [f64; 8] = [
    0.989_400_934_991_649_932_596_154_173_450,
    0.944_575_023_073_232_576_077_988_415_535,
    0.865_631_202_387_831_743_880_467_897_712,
    0.755_404_408_355_003_033_895_101_194_847,
    0.617_876_244_402_643_748_446_671_764_049,
    0.458_016_777_657_227_386_342_419_442_984,
    0.281_603_550_779_258_913_230_460_501_460,
    0.095_012_509_837_637_440_185_319_335_425,
];
const ALEGQ: [f64; 8] = [
    0.027_152_459_411_754_094_851_780_572_456,
    0.062_253_523_938_647_892_862_843_836_994,
    0.095_158_511_682_492_784_809_925_107_602,
    0.124_628_971_255_533_872_052_476_282_192,
    0.149_595_988_816_576_732_081_501_730_547,
    0.169_156_519_395_002_538_189_312_079_030,
    0.182_603_415_044_923_588_866_763_667_969,
    0.189_450_610_455_068_496_285_396_723_208,
];

/// P(range of `cc` standard normals < w), raised to the `rr`-th power (`rr` ranges).
pub fn wprob(w: f64, rr: f64, cc: f64) -> f64 {
    const C1: f64 = -30.0;
    const C3: f64 = 60.0;
    const BB: f64 = 8.0;
    const WLAR: f64 = 3.0;
    let qsqz = w * 0.5;
    if qsqz >= BB {
        return 1.0;
    }
    // P(-w/2 < Z < w/2)^cc
    let mut pr_w = 2.0 * pnorm(qsqz) - 1.0;
    pr_w = if pr_w >= 1.0 { 1.0 } else { pr_w.powf(cc) };
    let wincr = if w > WLAR { 2 } else { 3 };
    let mut blb = qsqz;
    let binc = (BB - qsqz) / wincr as f64;
    let mut bub = blb + binc;
    let mut einsum = 0.0;
    let cc1 = cc - 1.0;
    for _ in 0..wincr {
        let mut elsum = 0.0;
        let a = 0.5 * (bub + blb);
        let b = 0.5 * (bub - blb);
        for jj in 1..=12usize {
            let (j, xx) = if jj > 6 { (12 - jj, XLEG[12 - jj]) } else { (jj - 1, -XLEG[jj - 1]) };
            let ac = a + b * xx;
            let qexpo = ac * ac;
            if qexpo > C3 {
                break;
            }
            let pplus = 2.0 * pnorm(ac);
            let pminus = 2.0 * pnorm(ac - w);
            let mut rinsum = pplus * 0.5 - pminus * 0.5;
            if rinsum >= (C1 / cc1).exp() {
                rinsum = ALEG[j] * (-(0.5 * qexpo)).exp() * rinsum.powf(cc1);
                elsum += rinsum;
            }
        }
        elsum *= (2.0 * b) * cc / (2.0 * std::f64::consts::PI).sqrt();
        einsum += elsum;
        blb = bub;
        bub += binc;
    }
    pr_w += einsum;
    if pr_w <= (C1 / rr).exp() {
        return 0.0;
    }
    pr_w = pr_w.powf(rr);
    pr_w.min(1.0)
}

/// P(Q < q) for the studentized range of `cc` means with `df` error degrees
/// of freedom (one range). `df = f64::INFINITY` gives the range of normals.
pub fn ptukey(q: f64, cc: f64, df: f64) -> f64 {
    ptukey_ranges(q, 1.0, cc, df)
}

/// [`ptukey`] for `rr` independent ranges (R's `nranges`).
pub fn ptukey_ranges(q: f64, rr: f64, cc: f64, df: f64) -> f64 {
    const EPS1: f64 = -30.0;
    const EPS2: f64 = 1.0e-14;
    const DHAF: f64 = 100.0;
    const DQUAR: f64 = 800.0;
    const DEIGH: f64 = 5000.0;
    const DLARG: f64 = 25000.0;
    if q.is_nan() || cc.is_nan() || df.is_nan() {
        return f64::NAN;
    }
    if q <= 0.0 {
        return 0.0;
    }
    if df < 2.0 || rr < 1.0 || cc < 2.0 {
        return f64::NAN;
    }
    if !q.is_finite() {
        return 1.0;
    }
    if df > DLARG {
        return wprob(q, rr, cc);
    }
    let f2 = df * 0.5;
    let mut f2lf = f2 * df.ln() - df * std::f64::consts::LN_2 - ln_gamma(f2);
    let f21 = f2 - 1.0;
    let ff4 = df * 0.25;
    let ulen: f64 = if df <= DHAF {
        1.0
    } else if df <= DQUAR {
        0.5
    } else if df <= DEIGH {
        0.25
    } else {
        0.125
    };
    f2lf += ulen.ln();
    let mut ans = 0.0;
    for i in 1..=50 {
        let mut otsum = 0.0;
        let twa1 = (2 * i - 1) as f64 * ulen;
        for jj in 1..=16usize {
            let (j, t1) = if jj > 8 {
                let j = jj - 8 - 1;
                (j, f2lf + f21 * (twa1 + XLEGQ[j] * ulen).ln() - (XLEGQ[j] * ulen + twa1) * ff4)
            } else {
                let j = jj - 1;
                (j, f2lf + f21 * (twa1 - XLEGQ[j] * ulen).ln() + (XLEGQ[j] * ulen - twa1) * ff4)
            };
            if t1 >= EPS1 {
                let qsqz = if jj > 8 {
                    q * ((XLEGQ[j] * ulen + twa1) * 0.5).sqrt()
                } else {
                    q * ((-(XLEGQ[j] * ulen) + twa1) * 0.5).sqrt()
                };
                let wprb = wprob(qsqz, rr, cc);
                otsum += wprb * ALEGQ[j] * t1.exp();
            }
        }
        if i as f64 * ulen >= 1.0 && otsum <= EPS2 {
            break;
        }
        ans += otsum;
    }
    ans.min(1.0)
}

/// The `p`-quantile of the studentized range (R's `qtukey`), by bisection to 1e-12.
pub fn qtukey(p: f64, cc: f64, df: f64) -> f64 {
    if !(0.0..1.0).contains(&p) || p == 0.0 {
        return if p == 0.0 { 0.0 } else { f64::NAN };
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while ptukey(hi, cc, df) < p {
        hi *= 2.0;
        if hi > 1e6 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ptukey(mid, cc, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}
