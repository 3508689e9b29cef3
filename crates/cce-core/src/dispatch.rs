//! Run-time choice of an AVX2 build for the few loops where it pays.
//!
//! [`dispatched!`](crate::dispatched) defines a function compiled twice on x86-64: as
//! is, and with AVX2 enabled, the AVX2 build chosen at run time when the CPU has it.
//! Wider vectors change no result: Rust never fuses a multiply and an add on its own
//! (FMA stays disabled), and +, -, *, / and sqrt are correctly rounded at any width,
//! so both builds give the same bits. The whole crate could be built for AVX2 instead,
//! but a binary built that way dies on an older CPU; this keeps one portable binary.

/// Defines `fn name(args) -> ret { body }` compiled as is and for AVX2 on x86-64, the
/// AVX2 build called when the CPU has it (see the [module](crate::dispatch) doc). The
/// arguments are plain identifiers with types; the function may not be generic.
#[macro_export]
macro_rules! dispatched {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    generic($($arg),*)
                }
                if std::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            generic($($arg),*)
        }
    };
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The loop shape of the CMA kernels: a division, products and sums per entry
    /// (inlined, so that the AVX2 build below compiles it for AVX2).
    #[inline(always)]
    fn portable(out: &mut [f64], x: &[f64], m: &[f64], sigma: f64, w: f64) {
        for ((o, x), m) in out.iter_mut().zip(x).zip(m) {
            let y = (x - m) / sigma;
            *o += w * y * y + (w * (x - m)) / sigma;
        }
    }

    crate::dispatched! {
        fn dispatched_copy(out: &mut [f64], x: &[f64], m: &[f64], sigma: f64, w: f64) {
            portable(out, x, m, sigma, w)
        }
    }

    /// Both builds give the same bits, here on inputs spread over 600 binary orders of
    /// magnitude, subnormals and signed zeros included. On a CPU without AVX2 both
    /// calls run the portable build and the test holds trivially.
    #[test]
    fn the_avx2_build_gives_the_same_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut draw = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| {
                    let e = rng.random_range(-300..300);
                    let s = if rng.random::<bool>() { 1.0 } else { -1.0 };
                    s * rng.random::<f64>() * 2f64.powi(e)
                })
                .collect()
        };
        let n = 4099;
        let (mut x, m, start) = (draw(n), draw(n), draw(n));
        x[0] = 5e-324;
        x[1] = -0.0;
        for (sigma, w) in [(0.3, 0.7), (1e-300, 1e-10), (7.5e3, 2.0)] {
            let (mut a, mut b) = (start.clone(), start.clone());
            portable(&mut a, &x, &m, sigma, w);
            dispatched_copy(&mut b, &x, &m, sigma, w);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "sigma {sigma}, w {w}");
        }
    }
}
