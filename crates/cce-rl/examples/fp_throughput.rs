//! How many 256-bit floating-point instructions this CPU issues per nanosecond, one core:
//! the figures behind `docs/performance.md` (the MLP's arithmetic limit, and why long
//! dependency chains such as tanh's run below it).
//!
//! `cargo run --release -p cce-rl --example fp_throughput` (x86-64 with AVX2 and FMA).

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::time::Instant;

    /// `k` independent chains, each advanced `n` times by `op`; returns ops per ns.
    macro_rules! throughput {
        ($k:expr, $n:expr, |$a:ident, $b:ident, $c:ident| $op:expr) => {{
            #[target_feature(enable = "avx2,fma")]
            unsafe fn run(n: usize) -> f32 {
                let mut acc = [_mm256_set1_ps(0.5); $k];
                #[allow(unused_variables)]
                let ($b, $c) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
                for _ in 0..n {
                    for x in acc.iter_mut() {
                        let $a = *x;
                        *x = $op;
                    }
                }
                let mut s = [0.0f32; 8];
                _mm256_storeu_ps(
                    s.as_mut_ptr(),
                    acc.iter().fold(_mm256_setzero_ps(), |s, &x| _mm256_add_ps(s, x)),
                );
                s[0]
            }
            let started = Instant::now();
            // SAFETY: `main` checked for AVX2 and FMA.
            let sink = unsafe { run($n) };
            let seconds = started.elapsed().as_secs_f64();
            std::hint::black_box(sink);
            ($k * $n) as f64 / seconds / 1e9
        }};
    }

    /// 12 independent FMA chains, plus per round one division (of the first chain's value,
    /// so not on a chain of its own) summed into an add chain; returns instructions (14 per
    /// round) per ns, to show how much a division holds up the FMAs around it.
    fn fma_with_div(n: usize) -> f64 {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn run(n: usize) -> f32 {
            let mut acc = [_mm256_set1_ps(0.5); 12];
            let mut q = _mm256_set1_ps(0.5);
            let (b, c) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
            for _ in 0..n {
                for x in acc.iter_mut() {
                    *x = _mm256_fmadd_ps(*x, b, c);
                }
                q = _mm256_add_ps(q, _mm256_div_ps(acc[0], b));
            }
            let mut s = [0.0f32; 8];
            let sum = acc.iter().fold(q, |s, &x| _mm256_add_ps(s, x));
            _mm256_storeu_ps(s.as_mut_ptr(), sum);
            s[0]
        }
        let started = Instant::now();
        // SAFETY: `main` checked for AVX2 and FMA.
        let sink = unsafe { run(n) };
        let seconds = started.elapsed().as_secs_f64();
        std::hint::black_box(sink);
        (14 * n) as f64 / seconds / 1e9
    }

    pub fn main() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            println!("this CPU lacks AVX2 or FMA");
            return;
        }
        let n = 10_000_000;
        println!("256-bit instructions per ns, one core (independent chains unless noted):");
        println!("  fma          {:.2}", throughput!(12, n, |a, b, c| _mm256_fmadd_ps(a, b, c)));
        println!("  mul          {:.2}", throughput!(12, n, |a, b, c| _mm256_mul_ps(a, b)));
        println!("  add          {:.2}", throughput!(12, n, |a, b, c| _mm256_add_ps(a, c)));
        println!("  max          {:.2}", throughput!(12, n, |a, b, c| _mm256_max_ps(a, c)));
        println!("  div          {:.2}", throughput!(12, n / 4, |a, b, c| _mm256_div_ps(a, b)));
        let pair = throughput!(6, n, |a, b, c| _mm256_add_ps(_mm256_fmadd_ps(a, b, c), c));
        println!("  fma + add    {:.2} (both counted)", 2.0 * pair);
        println!("  12 fma + div + add {:.2} (all 14 counted)", fma_with_div(n / 2));
        println!(
            "  fma, 1 chain {:.2} (latency bound: ns^-1 / latency)",
            throughput!(1, n, |a, b, c| _mm256_fmadd_ps(a, b, c))
        );
        println!("  add, 1 chain {:.2}", throughput!(1, n, |a, b, c| _mm256_add_ps(a, c)));
        println!(
            "  128-bit fma  {:.2}",
            throughput!(12, n, |a, b, c| _mm256_castps128_ps256(_mm_fmadd_ps(
                _mm256_castps256_ps128(a),
                _mm256_castps256_ps128(b),
                _mm256_castps256_ps128(c)
            )))
        );
    }
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    x86::main();
    #[cfg(not(target_arch = "x86_64"))]
    println!("x86-64 only");
}
