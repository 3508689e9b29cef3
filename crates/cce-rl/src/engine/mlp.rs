//! The MLP of one policy, packed once per call in f32 for a forward pass that is
//! vectorised over hidden units (not over trajectories).
//!
//! A hidden layer of width n is padded to whole tiles of 32 units (4 vectors of 8).
//! Its weights are stored transposed per tile: for tile k and input i, the 32 weights
//! W[32 k .. 32 k + 32][i] are contiguous (`[V8; 4]`), so one input's column is 4
//! aligned loads and feeds 4 FMAs per trajectory. Two trajectories run per pass
//! ([`tile`] with B = 2: 8 accumulators, 4 weight vectors and 2 broadcasts in 16 ymm
//! registers), so each loaded weight vector feeds 2 FMAs. The padded units have zero
//! weights and biases, hence are exactly tanh(0) = 0, and the next layer's weights for
//! them are zero too.
//!
//! The output layer (2 units) is a dot product per unit over the padded input vectors,
//! two trajectories at a time, the four sums reduced together in a fixed order
//! ([`Arith::reduce4`]). Every trajectory's arithmetic is the same whatever it is
//! paired with, so results do not depend on M, on the chunking or on the thread count.

use super::approx::Arith;

/// Eight f32 lanes, 32-byte aligned (one ymm register).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(super) struct V8(pub(super) [f32; 8]);

const ZERO: V8 = V8([0.0; 8]);

/// Output units per tile (4 vectors).
const TILE: usize = 32;

/// A hidden layer: `tiles` tiles of 32 units over `n_in` inputs.
#[derive(Default)]
struct Hidden {
    n_in: usize,
    /// [tile][input] -> 32 weights.
    w: Vec<[V8; 4]>,
    /// [tile] -> 32 biases.
    b: Vec<[V8; 4]>,
}

/// The packed network. [`Net::pack`] refills it for the next policy without allocating,
/// once it has seen the shape; [`Net::size_buffers`] sizes the activation buffers.
#[derive(Default)]
pub(super) struct Net {
    hidden: Vec<Hidden>,
    /// Output rows, each padded to the input stride (in V8s), zero beyond n_in.
    out_w: Vec<V8>,
    out_b: Vec<f32>,
    /// Stride (in V8s) of each activation vector: the input (obs), then each hidden layer.
    strides: Vec<usize>,
    /// theta in f32 (the packing's source).
    theta: Vec<f32>,
}

impl Net {
    /// Pack theta (flat layout of [`crate::policy`], converted to f32 with clamping)
    /// for `sizes` = [n_0, hidden.., n_out].
    pub(super) fn pack(&mut self, sizes: &[usize], theta: &[f64]) {
        let n_layers = sizes.len() - 1;
        assert_eq!(sizes[n_layers], 2, "the nav policy has two outputs");
        // First the whole of theta to f32 in one pass (it vectorises), then the
        // transposes below are plain f32 moves.
        self.theta.clear();
        self.theta.extend(theta.iter().map(|&t| t.clamp(-f32::MAX as f64, f32::MAX as f64) as f32));
        let theta = &self.theta[..];
        self.strides.clear();
        self.strides.push(sizes[0].div_ceil(8));
        self.hidden.resize_with(n_layers - 1, Hidden::default);
        let mut offset = 0;
        for (k, pair) in sizes.windows(2).enumerate() {
            let (n_in, n_out) = (pair[0], pair[1]);
            let w = &theta[offset..offset + n_in * n_out];
            let b = &theta[offset + n_in * n_out..offset + n_in * n_out + n_out];
            offset += n_in * n_out + n_out;
            if k + 1 < n_layers {
                let tiles = n_out.div_ceil(TILE);
                let layer = &mut self.hidden[k];
                layer.n_in = n_in;
                layer.w.resize(tiles * n_in, [ZERO; 4]);
                layer.b.resize(tiles, [ZERO; 4]);
                // Tile t, input i holds W[32 t + r][i] for r < 32 (zero beyond n_out), so
                // every packed f32 is written. Row by row: W's rows are read in order.
                for (t, tile) in layer.w.chunks_exact_mut(n_in).enumerate() {
                    for r in 0..TILE {
                        let o = t * TILE + r;
                        let (v, l) = (r / 8, r % 8);
                        match w.get(o * n_in..(o + 1) * n_in) {
                            Some(row) => {
                                for (column, &x) in tile.iter_mut().zip(row) {
                                    column[v].0[l] = x;
                                }
                            }
                            None => tile.iter_mut().for_each(|column| column[v].0[l] = 0.0),
                        }
                    }
                }
                for (o, cell) in flat_tiles(&mut layer.b).iter_mut().enumerate() {
                    *cell = b.get(o).copied().unwrap_or(0.0);
                }
                self.strides.push(tiles * 4);
            } else {
                let stride = self.strides[k];
                self.out_w.resize(n_out * stride, ZERO);
                for (row, weights) in self.out_w.chunks_exact_mut(stride).zip(w.chunks_exact(n_in)) {
                    let row = flat_mut(row);
                    row[..n_in].copy_from_slice(weights);
                    row[n_in..].fill(0.0);
                }
                self.out_b.clear();
                self.out_b.extend_from_slice(b);
            }
        }
    }

    /// Size `bufs` (one activation buffer per layer) for `lanes` trajectories.
    pub(super) fn size_buffers(&self, lanes: usize, bufs: &mut Vec<Vec<V8>>) {
        bufs.resize_with(self.strides.len(), Vec::new);
        // The forward pass writes every entry it reads, so a buffer of the right size
        // needs no clearing.
        for (buf, &stride) in bufs.iter_mut().zip(&self.strides) {
            if buf.len() != stride * lanes {
                refill(buf, ZERO, stride * lanes);
            }
        }
    }

    /// Stride (in V8s) of the input vectors in the first activation buffer.
    pub(super) fn input_stride(&self) -> usize {
        self.strides[0]
    }

    /// Forward pass of trajectories from..to whose inputs are in `bufs[0]`; the output
    /// layer's pre-activations go to `out[o][t]`.
    #[inline(always)]
    pub(super) fn forward<A: Arith, const L: usize>(
        &self,
        bufs: &mut [Vec<V8>],
        from: usize,
        to: usize,
        out: &mut [[f32; L]],
    ) {
        self.hidden_layers::<A>(bufs, from, to);
        self.output_layer::<A, L>(bufs, from, to, out);
    }

    /// The hidden layers, tanh included: `bufs[k + 1]` from `bufs[k]`.
    #[inline(always)]
    fn hidden_layers<A: Arith>(&self, bufs: &mut [Vec<V8>], from: usize, to: usize) {
        for (k, layer) in self.hidden.iter().enumerate() {
            let (before, after) = bufs.split_at_mut(k + 1);
            let (input, output) = (&before[k][..], &mut after[0][..]);
            let (si, so) = (self.strides[k], self.strides[k + 1]);
            let tiles = so / 4;
            let mut t = from;
            while t + 2 <= to {
                let x = [flat(&input[t * si..(t + 1) * si]), flat(&input[(t + 1) * si..(t + 2) * si])];
                for tile_k in 0..tiles {
                    let w = &layer.w[tile_k * layer.n_in..(tile_k + 1) * layer.n_in];
                    let acc = tile::<A, 2>(w, &layer.b[tile_k], x);
                    for (b, acc) in acc.iter().enumerate() {
                        let dst = &mut output[(t + b) * so + 4 * tile_k..(t + b) * so + 4 * tile_k + 4];
                        dst.copy_from_slice(acc);
                    }
                }
                t += 2;
            }
            if t < to {
                let x = [flat(&input[t * si..(t + 1) * si])];
                for tile_k in 0..tiles {
                    let w = &layer.w[tile_k * layer.n_in..(tile_k + 1) * layer.n_in];
                    let acc = tile::<A, 1>(w, &layer.b[tile_k], x);
                    let dst = &mut output[t * so + 4 * tile_k..t * so + 4 * tile_k + 4];
                    dst.copy_from_slice(&acc[0]);
                }
            }
            // tanh in a pass of its own over the pre-activation vectors: fused into the
            // tile loop it needs more than 16 registers and spills.
            A::tanh_vectors(flat8(&mut output[from * so..to * so]));
        }
    }

    /// The output layer's pre-activations `out[o][t]` from the last hidden layer.
    #[inline(always)]
    fn output_layer<A: Arith, const L: usize>(
        &self,
        bufs: &[Vec<V8>],
        from: usize,
        to: usize,
        out: &mut [[f32; L]],
    ) {
        let last = &bufs[self.hidden.len()];
        let s = self.strides[self.hidden.len()];
        let (row0, row1) = self.out_w.split_at(s);
        let mut t = from;
        while t < to {
            // Two trajectories (the second a repeat of the first at an odd end).
            let t1 = (t + 1).min(to - 1);
            let (h0, h1) = (&last[t * s..(t + 1) * s], &last[t1 * s..(t1 + 1) * s]);
            let mut acc = [[0.0f32; 8]; 4];
            for (((r0, r1), x0), x1) in row0.iter().zip(row1).zip(h0).zip(h1) {
                // Lane loops index several arrays at once (the engine's style).
                #[allow(clippy::needless_range_loop)]
                for l in 0..8 {
                    acc[0][l] = A::fmadd(r0.0[l], x0.0[l], acc[0][l]);
                    acc[1][l] = A::fmadd(r1.0[l], x0.0[l], acc[1][l]);
                    acc[2][l] = A::fmadd(r0.0[l], x1.0[l], acc[2][l]);
                    acc[3][l] = A::fmadd(r1.0[l], x1.0[l], acc[3][l]);
                }
            }
            let sums = A::reduce4(&acc);
            out[0][t] = self.out_b[0] + sums[0];
            out[1][t] = self.out_b[1] + sums[1];
            out[0][t1] = self.out_b[0] + sums[2];
            out[1][t1] = self.out_b[1] + sums[3];
            t += 2;
        }
    }
}

/// `v` = `len` copies of `value`, reusing its allocation.
fn refill<T: Copy>(v: &mut Vec<T>, value: T, len: usize) {
    v.clear();
    v.resize(len, value);
}

/// The f32 view of a slice of tiles.
fn flat_tiles(v: &mut [[V8; 4]]) -> &mut [f32] {
    // SAFETY: [V8; 4] is 32 contiguous f32s (V8 is repr(C) around [f32; 8], size 32).
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<f32>(), v.len() * TILE) }
}

/// The mutable f32 view of a slice of V8.
fn flat_mut(v: &mut [V8]) -> &mut [f32] {
    // SAFETY: V8 is repr(C) around [f32; 8] (size 32, no padding).
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<f32>(), v.len() * 8) }
}

/// The f32 view of a slice of V8.
#[inline(always)]
fn flat(v: &[V8]) -> &[f32] {
    // SAFETY: V8 is repr(C) around [f32; 8] (size 32, no padding), so a slice of n V8s
    // is 8 n contiguous, initialised f32s with the same lifetime.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len() * 8) }
}

/// The lane arrays of a slice of V8.
#[inline(always)]
fn flat8(v: &mut [V8]) -> &mut [[f32; 8]] {
    // SAFETY: V8 is repr(C) around [f32; 8], so the two have the same layout.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<[f32; 8]>(), v.len()) }
}

/// acc[b] = bias + sum_i w[i] x[b][i] for B trajectories at once (32 units each).
///
/// For two trajectories, the loop over the inputs is written out for the widths of the
/// paper's net (the nav observation's 4, the hidden layers' 30): 3% faster on the whole
/// rollout, most likely the loop's exit branch, mispredicted once per call. Any other
/// width, and the single trajectory at an odd end (unrolled too, it came out slower from
/// code layout alone), run the same arithmetic in a loop.
#[inline(always)]
fn tile<A: Arith, const B: usize>(w: &[[V8; 4]], bias: &[V8; 4], x: [&[f32]; B]) -> [[V8; 4]; B] {
    if B == 2 {
        if let Ok(w) = <&[[V8; 4]; 30]>::try_from(w) {
            return tile_unrolled::<A, B, 30>(w, bias, x);
        }
        if let Ok(w) = <&[[V8; 4]; 4]>::try_from(w) {
            return tile_unrolled::<A, B, 4>(w, bias, x);
        }
    }
    tile_looped::<A, B>(w, bias, x)
}

/// [`tile`] as a loop over the inputs.
#[inline(always)]
fn tile_looped<A: Arith, const B: usize>(w: &[[V8; 4]], bias: &[V8; 4], x: [&[f32]; B]) -> [[V8; 4]; B] {
    let n_in = w.len();
    let x: [&[f32]; B] = std::array::from_fn(|b| &x[b][..n_in]);
    let mut acc = [*bias; B];
    for (i, wi) in w.iter().enumerate() {
        for b in 0..B {
            let xb = x[b][i];
            for v in 0..4 {
                for l in 0..8 {
                    acc[b][v].0[l] = A::fmadd(wi[v].0[l], xb, acc[b][v].0[l]);
                }
            }
        }
    }
    acc
}

/// [`tile`] for N inputs (N <= 32), the loop written out (the same operations in the
/// same order as [`tile_looped`]).
#[inline(always)]
fn tile_unrolled<A: Arith, const B: usize, const N: usize>(
    w: &[[V8; 4]; N],
    bias: &[V8; 4],
    x: [&[f32]; B],
) -> [[V8; 4]; B] {
    const { assert!(N <= 32) };
    let x: [&[f32; N]; B] =
        std::array::from_fn(|b| x[b][..N].try_into().expect("an input per weight column"));
    let mut acc = [*bias; B];
    macro_rules! inputs {
        ($($i:literal)*) => {$(
            if $i < N {
                let wi = &w[$i];
                for b in 0..B {
                    let xb = x[b][$i];
                    for v in 0..4 {
                        for l in 0..8 {
                            acc[b][v].0[l] = A::fmadd(wi[v].0[l], xb, acc[b][v].0[l]);
                        }
                    }
                }
            }
        )*};
    }
    inputs!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31);
    acc
}

#[cfg(test)]
mod tests {
    use super::super::backends::{Fused, Plain};
    use super::*;
    use cce_core::rng::{stream, Purpose};
    use rand_distr::{Distribution, Uniform};

    /// n inputs' weight columns, a bias and two input vectors, uniform in [-1, 1).
    fn case(n: usize, seed: u64) -> (Vec<[V8; 4]>, [V8; 4], [Vec<f32>; 2]) {
        let mut rng = stream(seed, Purpose::User, 0, 0);
        let uniform = Uniform::new(-1.0f32, 1.0).expect("a valid range");
        let mut v8 = || V8(std::array::from_fn(|_| uniform.sample(&mut rng)));
        let w: Vec<[V8; 4]> = (0..n).map(|_| std::array::from_fn(|_| v8())).collect();
        let bias = std::array::from_fn(|_| v8());
        let x = [(); 2].map(|_| (0..n).map(|_| uniform.sample(&mut rng)).collect());
        (w, bias, x)
    }

    /// Every packed weight and bias is theta's entry for it (the flat layout: per layer
    /// W row-major [out][in], then b), and every padded cell is 0; theta = 1, 2, 3, ..
    /// so that each entry is distinct and exact in f32.
    #[test]
    fn packing_puts_each_weight_where_the_layout_says() {
        let sizes = [4usize, 40, 33, 2];
        let count: usize = sizes.windows(2).map(|p| p[0] * p[1] + p[1]).sum();
        let theta: Vec<f64> = (1..=count).map(|k| k as f64).collect();
        let mut net = Net::default();
        // Twice, the second time over the first packing's buffers (as between policies).
        for shift in [1000.0, 0.0] {
            let shifted: Vec<f64> = theta.iter().map(|t| t + shift).collect();
            net.pack(&sizes, &shifted);
        }
        let mut offset = 0;
        for (k, pair) in sizes.windows(2).enumerate() {
            let (n_in, n_out) = (pair[0], pair[1]);
            let w = |o: usize, i: usize| theta[offset + o * n_in + i] as f32;
            let b = |o: usize| theta[offset + n_in * n_out + o] as f32;
            if k + 1 < sizes.len() - 1 {
                let layer = &net.hidden[k];
                let tiles = n_out.div_ceil(TILE);
                assert_eq!(
                    (layer.w.len(), layer.b.len(), net.strides[k + 1]),
                    (tiles * n_in, tiles, tiles * 4)
                );
                for t in 0..tiles {
                    for r in 0..TILE {
                        let o = t * TILE + r;
                        for i in 0..n_in {
                            let cell = layer.w[t * n_in + i][r / 8].0[r % 8];
                            assert_eq!(
                                cell,
                                if o < n_out { w(o, i) } else { 0.0 },
                                "layer {k}, unit {o}, input {i}"
                            );
                        }
                        assert_eq!(layer.b[t][r / 8].0[r % 8], if o < n_out { b(o) } else { 0.0 });
                    }
                }
            } else {
                let stride = net.strides[k];
                for o in 0..n_out {
                    for i in 0..stride * 8 {
                        let cell = net.out_w[o * stride + i / 8].0[i % 8];
                        assert_eq!(cell, if i < n_in { w(o, i) } else { 0.0 }, "output {o}, input {i}");
                    }
                }
                assert_eq!(net.out_b, [b(0), b(1)]);
            }
            offset += n_in * n_out + n_out;
        }
        assert_eq!(offset, count);
    }

    #[test]
    fn the_unrolled_tiles_equal_the_loop_bit_for_bit() {
        fn check<A: Arith, const N: usize>(seed: u64) {
            let (w, bias, x) = case(N, seed);
            let x = [&x[0][..], &x[1][..]];
            let looped = tile_looped::<A, 2>(&w, &bias, x);
            let columns: &[[V8; 4]; N] = w[..].try_into().unwrap();
            assert_eq!(tile_unrolled::<A, 2, N>(columns, &bias, x), looped);
            assert_eq!(tile::<A, 2>(&w, &bias, x), looped);
            // The loop itself against a plain sum in the same order.
            for (b, xb) in x.iter().enumerate() {
                for r in 0..TILE {
                    let mut sum = bias[r / 8].0[r % 8];
                    for (i, column) in w.iter().enumerate() {
                        sum = A::fmadd(column[r / 8].0[r % 8], xb[i], sum);
                    }
                    assert_eq!(looped[b][r / 8].0[r % 8].to_bits(), sum.to_bits());
                }
            }
        }
        for seed in 1..4 {
            check::<Plain, 4>(seed);
            check::<Plain, 30>(seed);
            check::<Fused, 4>(seed);
            check::<Fused, 30>(seed);
        }
    }
}
