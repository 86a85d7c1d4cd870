//! A vectorisable `tanh` for the hidden layers.
//!
//! `f32::tanh` calls libm once per element and cannot be vectorised; at batch size 1 it would
//! cost more than the matrix products of a decision. This one is `sign(x)·(1 − e)/(1 + e)` with
//! `e = exp(−2|x|)` from a Cody–Waite range reduction and a degree-7 Taylor polynomial, written
//! so the compiler vectorises it. Its absolute error is below 3e-7 over all of `f32` (tested
//! against `f64::tanh`), the same order as the rounding of the products around it.

/// `exp(x)` for `x ≤ 0` (values below −87 flush to 0), relative error below 2e-7.
#[inline(always)]
pub fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split in a high part exact in f32 and a low correction.
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding and removing 1.5·2^23 rounds to the nearest integer (ties to even) in a way
    // that vectorises, unlike `f32::round`.
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let shifted = x * LOG2E + ROUND;
    let n = shifted - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // e^r on |r| ≤ ln2/2, Horner form of Σ r^k / k!, k ≤ 7.
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n by the exponent bits; n ∈ [−126, 0] here. n is read from the low mantissa bits of
    // `shifted` (1.5·2²³ + n) rather than by a float-to-int cast, which would not vectorise.
    let n_int = shifted.to_bits() as i32 - ROUND.to_bits() as i32;
    let scale = f32::from_bits(((n_int + 127) as u32) << 23);
    p * scale
}

/// `tanh(x)`, absolute error < 3e-7.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let e = exp_nonpositive(-2.0 * x.abs());
    let t = (1.0 - e) / (1.0 + e);
    t.copysign(x)
}

/// Applies [`tanh`] in place.
pub fn tanh_in_place(v: &mut [f32]) {
    crate::dispatch!(tanh_loop(v))
}

/// [`tanh`] over a slice, for kernels already inside a [`crate::dispatch!`] call.
#[inline(always)]
pub(crate) fn tanh_loop(v: &mut [f32]) {
    for x in v {
        *x = tanh(*x);
    }
}

/// `out[i] = exp(x[i] − max)` for `max ≥ every x[i]` (a softmax's numerators); returns their sum.
pub fn exp_shifted(x: &[f32], max: f32, out: &mut Vec<f32>) -> f32 {
    out.clear();
    out.resize(x.len(), 0.0);
    crate::dispatch!(exp_shifted_loop(x, max, out));
    out.iter().sum()
}

#[inline(always)]
fn exp_shifted_loop(x: &[f32], max: f32, out: &mut [f32]) {
    for (o, v) in out.iter_mut().zip(x) {
        *o = exp_nonpositive(v - max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_accurate_on_the_negative_axis() {
        let mut worst = 0.0f64;
        let mut x = -90.0f32;
        while x <= 0.0 {
            let want = (x as f64).exp();
            worst = worst.max(((exp_nonpositive(x) as f64 - want) / want.max(1e-30)).abs());
            x += 1.0e-3;
        }
        assert!(worst < 2e-7, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn tanh_is_accurate_everywhere() {
        let mut worst = 0.0f64;
        let mut x = -30.0f32;
        while x <= 30.0 {
            worst = worst.max((tanh(x) as f64 - (x as f64).tanh()).abs());
            x += 1.0e-4;
        }
        for x in [
            0.0f32,
            -0.0,
            1e-30,
            -1e-30,
            1e-8,
            100.0,
            -100.0,
            f32::MAX,
            f32::MIN,
        ] {
            worst = worst.max((tanh(x) as f64 - (x as f64).tanh()).abs());
        }
        assert!(worst < 3e-7, "worst absolute error {worst:e}");
        assert_eq!(tanh(0.0), 0.0);
        assert!(tanh(-0.5) < 0.0 && tanh(0.5) > 0.0);
    }
}
