//! The core's one source of randomness: a counter-based generator.
//!
//! A draw is a pure function of `(seed, stream, k)`: there is no state to
//! carry, a run can start anywhere, one stream's draws do not move when
//! another stream is added, and the same key gives the same bits on every
//! target. Every step is integer arithmetic or a plain IEEE operation (no
//! fused multiply-add, the portable `libm` for `ln` and `cos`), so a
//! Cortex-M build and an x86-64 build draw the same numbers.
//!
//! The faults ([`crate::faults`]) and the noise ([`crate::noise`]) take
//! their streams from [`streams`], so no two signals share one.

/// The stream numbers of every random signal of a run. A signal of three
/// axes takes three consecutive numbers from its base.
pub mod streams {
    /// Missed controller periods.
    pub const MISSED: u64 = 1;
    /// Torque delivery jitter.
    pub const JITTER: u64 = 2;
    /// Pose dropouts.
    pub const DROPOUT: u64 = 3;
    /// Position outliers: whether one occurs.
    pub const OUTLIER: u64 = 4;
    /// Position outliers: their direction.
    pub const OUTLIER_DIRECTION: u64 = 5;
    /// The disturbance noise's white input, axes `+0..+3`.
    pub const DISTURBANCE: u64 = 0x100;
    /// The disturbance noise filter's stationary initial state, axes `+0..+3`.
    pub const DISTURBANCE_START: u64 = 0x200;
    /// Measurement noise, axes `+0..+3`: each draw is a pair, one number
    /// for the pose q and one for the body velocity V.
    pub const MEASUREMENT: u64 = 0x300;
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// 64 random bits for `(seed, stream, k)`.
#[inline(always)]
pub fn bits(seed: u64, stream: u64, k: u64) -> u64 {
    mix(seed ^ mix(stream.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ mix(k)))
}

/// A uniform number on `[0, 1)` for `(seed, stream, k)`: the top 53 bits
/// of [`bits`], so every value is a multiple of 2⁻⁵³.
#[inline(always)]
pub fn unit(seed: u64, stream: u64, k: u64) -> f64 {
    (bits(seed, stream, k) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Two independent standard normal numbers for `(seed, stream, k)`, by
/// the Box–Muller transform of the uniforms at counters `2k` and `2k + 1`:
/// `r = sqrt(-2 ln(1 - u1))`, `(r cos(2 pi u2), r sin(2 pi u2))`.
///
/// `1 - u1` lies in `(0, 1]`, so the logarithm is finite and both numbers
/// are at most `sqrt(-2 ln 2⁻⁵³) ≈ 8.57` in magnitude.
#[inline]
pub fn normal_pair(seed: u64, stream: u64, k: u64) -> (f64, f64) {
    let u1 = unit(seed, stream, k.wrapping_mul(2));
    let u2 = unit(seed, stream, k.wrapping_mul(2).wrapping_add(1));
    let radius = libm::sqrt(-2.0 * libm::log(1.0 - u1));
    let (s, c) = libm::sincos(core::f64::consts::TAU * u2);
    (radius * c, radius * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_draws_are_in_range_and_keyed() {
        let n = 100_000;
        let mean = (0..n).map(|k| unit(1, 1, k)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 5e-3, "mean {mean}");
        assert!((0..n).all(|k| (0.0..1.0).contains(&unit(1, 1, k))));
        assert_ne!(unit(1, 1, 5), unit(2, 1, 5));
        assert_ne!(unit(1, 1, 5), unit(1, 2, 5));
    }

    #[test]
    fn normal_draws_have_unit_moments() {
        let n = 200_000u64;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        let mut s12 = 0.0;
        for k in 0..n / 2 {
            let (a, b) = normal_pair(7, streams::DISTURBANCE, k);
            for z in [a, b] {
                s1 += z;
                s2 += z * z;
                s4 += z * z * z * z;
            }
            s12 += a * b;
        }
        let (m1, m2, m4) = (s1 / n as f64, s2 / n as f64, s4 / n as f64);
        // The two halves of a pair are uncorrelated: standard error 1/sqrt(n/2) = 3.2e-3.
        assert!((s12 / (n / 2) as f64).abs() < 1.5e-2, "pair correlation {}", s12 / (n / 2) as f64);
        // Standard errors: 1/sqrt(n) = 2.2e-3 for the mean, sqrt(2/n) = 3.2e-3 for the variance.
        assert!(m1.abs() < 1e-2, "mean {m1}");
        assert!((m2 - 1.0).abs() < 1.5e-2, "variance {m2}");
        assert!((m4 - 3.0).abs() < 0.1, "fourth moment {m4} (3 for a normal)");
    }

    #[test]
    fn the_largest_normal_draw_is_bounded() {
        let worst = libm::sqrt(-2.0 * libm::log(1.0 / (1u64 << 53) as f64));
        assert!((worst - 8.5717).abs() < 1e-3);
        assert!((0..100_000).all(|k| {
            let (a, b) = normal_pair(3, 9, k);
            a.abs() <= worst && b.abs() <= worst
        }));
    }
}
