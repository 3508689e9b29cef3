//! The batched nav rollout engine: one or several policies, M start states each, N steps,
//! in f32 lanes.
//!
//! The environment part of the trajectories runs side by side as a structure of arrays,
//! in chunks of 16 consecutive trajectories (those of several policies when M = 10):
//! every quantity is a fixed-size lane array `[f32; L]` (L = 16, or 8 for a short tail),
//! and each operation is a tiny `#[inline(always)]` loop over the lanes that LLVM turns
//! into SIMD code. The MLP instead runs trajectory by trajectory, each with its own
//! policy's weights, vectorised over hidden units (see `engine/mlp.rs`): each policy's
//! weights are packed once per call (into a [`Scratch`] reused across calls), transposed
//! and padded to tiles of 32 units, and two trajectories of one policy share each loaded
//! weight vector, so no lane is wasted whatever M; each layer's tanh then runs as a pass
//! of its own over its pre-activations.
//! Functionals accumulate in f64. Figures, and what bounds them: `docs/performance.md`.
//!
//! Differences from the f64 [`crate::reference`] rollout, all bounded by tests:
//! - tanh is a rational approximation (`tanh_approx`, |error| < 1e-6);
//! - the heading is kept as a unit vector (cos psi, sin psi) and rotated each step by
//!   (cos w, sin w) from Taylor polynomials (|w| <= pi/2, halving w when w_max > pi/2),
//!   and the direction of G in the robot frame is (dx c + dy s, dy c - dx s) / |d|
//!   instead of atan2 then cos and sin;
//! - positions are f32. A trajectory that passes within ~1e-4 of a threshold (a region
//!   boundary, the sensing radius, a reward band) can therefore switch an indicator.
//!
//! Dispatch: on x86-64 with AVX2 and FMA (checked at run time) the kernel is compiled
//! with those features and fused multiply-adds (and the tanh pass is written with AVX2
//! intrinsics); elsewhere a portable build without `mul_add` (which would be a libm call
//! there). [`path`] says which runs.

use crate::functional::LinearForm;
use crate::nav::{NavConfig, State};

mod accumulate;
mod approx;
mod backends;
mod mlp;
use accumulate::Accumulators;
use approx::{activate, cos_sin_with, Arith, Lane};
#[cfg(target_arch = "x86_64")]
use backends::Fused;
use backends::Plain;
#[cfg(any(test, feature = "testing"))]
pub use backends::{cos_sin_small, tanh_approx, tanh_lanes_fast};
use mlp::{Net, V8};

/// The widest lane group.
pub const LANES: usize = 16;

/// J and Z of one trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Returns {
    /// J(tau).
    pub j: f64,
    /// Z(tau).
    pub z: f64,
}

/// What the engine needs: the world, the MLP widths and the two functionals.
#[derive(Clone, Copy, Debug)]
pub struct NavModel<'a> {
    /// The scenario.
    pub world: &'a NavConfig,
    /// The MLP widths [4, hidden.., 2].
    pub sizes: &'a [usize],
    /// J.
    pub objective: &'a LinearForm,
    /// Z.
    pub cost: &'a LinearForm,
}

/// Which kernel runs on this machine: `"avx2+fma"` or `"portable"`.
pub fn path() -> &'static str {
    if has_avx2_fma() {
        "avx2+fma"
    } else {
        "portable"
    }
}

fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// What the engine reuses from one call to the next (the packed weights and the
/// activation buffers), so that evaluating a population allocates nothing per policy.
#[derive(Default)]
pub struct Scratch {
    nets: Vec<Net>,
    bufs: Vec<Vec<V8>>,
    starts: Vec<State>,
}

/// (J, Z) for each start state under the policy theta (flat layout of
/// [`crate::policy`]), written to `out` (cleared first). `model.sizes` must start
/// with 4 and end with 2, and theta must fit them.
pub fn nav_returns(model: &NavModel, theta: &[f64], starts: &[State], out: &mut Vec<Returns>) {
    nav_returns_with(model, theta, starts, out, &mut Scratch::default());
}

/// [`nav_returns`] with buffers kept in `scratch` between calls (the same results).
pub fn nav_returns_with(
    model: &NavModel,
    theta: &[f64],
    starts: &[State],
    out: &mut Vec<Returns>,
    scratch: &mut Scratch,
) {
    nav_returns_batch(model, &[(theta, starts)], out, scratch);
}

/// [`nav_returns`] of several policies at once, each with its own start states: the
/// returns of policy k's start states follow those of policy k - 1 in `out`. The
/// trajectories of consecutive policies share lane groups (with M = 10, one policy
/// alone leaves 6 of 16 lanes idle), and every trajectory's result is the same as
/// from [`nav_returns`] alone.
pub fn nav_returns_batch(
    model: &NavModel,
    policies: &[(&[f64], &[State])],
    out: &mut Vec<Returns>,
    scratch: &mut Scratch,
) {
    nav_returns_on(model, policies, out, scratch, false);
}

/// [`nav_returns`] on the portable kernel whatever the CPU (for tests and comparisons:
/// feature `testing`).
#[cfg(any(test, feature = "testing"))]
pub fn nav_returns_portable(model: &NavModel, theta: &[f64], starts: &[State], out: &mut Vec<Returns>) {
    nav_returns_on(model, &[(theta, starts)], out, &mut Scratch::default(), true);
}

fn nav_returns_on(
    model: &NavModel,
    policies: &[(&[f64], &[State])],
    out: &mut Vec<Returns>,
    scratch: &mut Scratch,
    portable: bool,
) {
    out.clear();
    let Scratch { nets, bufs, starts } = scratch;
    if nets.len() < policies.len() {
        nets.resize_with(policies.len(), Net::default);
    }
    let Some((theta, _)) = policies.first() else { return };
    starts.clear();
    for (_, own) in policies {
        starts.extend_from_slice(own);
    }
    // Policy 0 now (its shape sizes the buffers), the others just before their first
    // chunk (so that their packed weights are still in cache when it runs).
    nets[0].pack(model.sizes, theta);
    nets[0].size_buffers(LANES, bufs);
    let consts = Consts::new(model.world);
    let mut batch = Batch { model, policies, nets: &mut nets[..], starts: &starts[..] };
    #[cfg(target_arch = "x86_64")]
    {
        if !portable && has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { chunks(chunk_avx2::<16>, chunk_avx2::<8>, &consts, &mut batch, bufs, out) };
            return;
        }
    }
    // SAFETY: the portable kernels need no CPU feature.
    unsafe { chunks(chunk::<Plain, 16>, chunk::<Plain, 8>, &consts, &mut batch, bufs, out) };
}

/// The trajectories of a batch: `starts` is the concatenation of the policies' start
/// states; `nets[k]` is policy k's packed net once the chunks have reached it.
struct Batch<'a> {
    model: &'a NavModel<'a>,
    policies: &'a [(&'a [f64], &'a [State])],
    nets: &'a mut [Net],
    starts: &'a [State],
}

/// A run of consecutive lanes of one chunk that belong to one policy.
#[derive(Clone, Copy)]
struct Segment {
    net: usize,
    from: usize,
    to: usize,
}

/// One kernel: [`chunk`] for one arithmetic and lane count L.
type ChunkFn = unsafe fn(&NavModel, &Consts, &[Net], &[Segment], &mut [Vec<V8>], &[State], &mut Vec<Returns>);

/// The batch's start states in chunks of up to [`LANES`] = 16 trajectories, across policy
/// boundaries: `wide` (16 lanes) runs chunks of 9..=16 and `narrow` (8 lanes) shorter ones.
///
/// # Safety
/// The CPU must support what the two kernels are compiled for.
unsafe fn chunks(
    wide: ChunkFn,
    narrow: ChunkFn,
    consts: &Consts,
    batch: &mut Batch,
    bufs: &mut [Vec<V8>],
    out: &mut Vec<Returns>,
) {
    // The policy that owns the next start state, and how many of its states are taken.
    let mut owner = 0;
    let mut used = 0;
    let mut segments = Vec::with_capacity(LANES);
    for run in batch.starts.chunks(LANES) {
        segments.clear();
        let mut lane = 0;
        while lane < run.len() {
            while used == batch.policies[owner].1.len() {
                owner += 1;
                used = 0;
                batch.nets[owner].pack(batch.model.sizes, batch.policies[owner].0);
            }
            let take = (batch.policies[owner].1.len() - used).min(run.len() - lane);
            segments.push(Segment { net: owner, from: lane, to: lane + take });
            lane += take;
            used += take;
        }
        let kernel = if run.len() > 8 { wide } else { narrow };
        kernel(batch.model, consts, batch.nets, &segments, bufs, run, out);
    }
}

/// One chunk on the AVX2+FMA path, compiled as a function of its own for each L
/// (inlined together into one caller, the kernels for 16 and 8 lanes came out slower).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn chunk_avx2<const L: usize>(
    model: &NavModel,
    c: &Consts,
    nets: &[Net],
    segments: &[Segment],
    bufs: &mut [Vec<V8>],
    starts: &[State],
    out: &mut Vec<Returns>,
) {
    chunk::<Fused, L>(model, c, nets, segments, bufs, starts, out);
}

/// The world's constants in f32.
struct Consts {
    v_half: f32,
    w_max: f32,
    halvings: u32,
    goal: [f32; 3],
    bad: [f32; 3],
    sense: f32,
    absorbing: bool,
    horizon: usize,
}

impl Consts {
    fn new(world: &NavConfig) -> Self {
        let mut halvings = 0;
        while world.w_max / f64::from(1u32 << halvings) > std::f64::consts::FRAC_PI_2 && halvings < 30 {
            halvings += 1;
        }
        let disc = |d: &crate::nav::Disc| [d.centre[0] as f32, d.centre[1] as f32, d.radius as f32];
        Self {
            v_half: (world.v_max / 2.0) as f32,
            w_max: (world.w_max / f64::from(1u32 << halvings)) as f32,
            halvings,
            goal: disc(&world.goal),
            bad: disc(&world.bad),
            sense: world.sense_radius as f32,
            absorbing: world.absorbing_goal,
            horizon: world.horizon,
        }
    }
}

/// Distances from the lanes' positions: (dx, dy to G's centre, |d|, sd_G, sd_B).
#[inline(always)]
fn geometry<A: Arith, const L: usize>(
    c: &Consts,
    x: &Lane<L>,
    y: &Lane<L>,
) -> (Lane<L>, Lane<L>, Lane<L>, Lane<L>, Lane<L>) {
    let (mut dx, mut dy, mut dist, mut sd_g, mut sd_b) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        dx[l] = c.goal[0] - x[l];
        dy[l] = c.goal[1] - y[l];
        dist[l] = A::fmadd(dx[l], dx[l], dy[l] * dy[l]).sqrt();
        sd_g[l] = dist[l] - c.goal[2];
        let bx = x[l] - c.bad[0];
        let by = y[l] - c.bad[1];
        sd_b[l] = A::fmadd(bx, bx, by * by).sqrt() - c.bad[2];
    }
    (dx, dy, dist, sd_g, sd_b)
}

/// Simulate up to L trajectories (one per start state) and append their returns.
#[inline(always)]
fn chunk<A: Arith, const L: usize>(
    model: &NavModel,
    c: &Consts,
    nets: &[Net],
    segments: &[Segment],
    bufs: &mut [Vec<V8>],
    starts: &[State],
    out: &mut Vec<Returns>,
) {
    let n = starts.len().min(L);
    let (mut x, mut y, mut psi, mut hc, mut hs) =
        ([0.0f32; L], [0.0f32; L], [0.0f32; L], [0.0f32; L], [0.0f32; L]);
    for l in 0..L {
        let s = starts.get(l).unwrap_or(&starts[0]);
        x[l] = s.x as f32;
        y[l] = s.y as f32;
        psi[l] = s.psi as f32;
        hc[l] = s.psi.cos() as f32;
        hs[l] = s.psi.sin() as f32;
    }
    let mut j = Accumulators::<L>::new(model.objective);
    let mut z = Accumulators::<L>::new(model.cost);
    let (mut dx, mut dy, mut dist, mut sd_g, mut sd_b) = geometry::<A, L>(c, &x, &y);
    for _ in 0..c.horizon {
        // Observation o(s_{t-1}).
        let mut obs = [[0.0f32; L]; 4];
        for l in 0..L {
            obs[0][l] = if sd_b[l] <= c.sense { 1.0 } else { 0.0 };
            obs[1][l] = if sd_g[l] <= c.sense { 1.0 } else { 0.0 };
            if dist[l] > 0.0 {
                let inv = 1.0 / dist[l];
                obs[2][l] = A::fmadd(dx[l], hc[l], dy[l] * hs[l]) * inv;
                obs[3][l] = A::fmadd(dy[l], hc[l], -(dx[l] * hs[l])) * inv;
            } else {
                obs[2][l] = hc[l];
                obs[3][l] = -hs[l];
            }
        }
        // The MLP, trajectory by trajectory (vectorised over hidden units), each with
        // its own policy's net.
        let si = nets[0].input_stride();
        for (t, v) in bufs[0].chunks_exact_mut(si).take(n).enumerate() {
            for (k, o) in obs.iter().enumerate() {
                v[k / 8].0[k % 8] = o[t];
            }
        }
        let mut u = [[0.0f32; L]; 2];
        for seg in segments {
            nets[seg.net].forward::<A, L>(bufs, seg.from, seg.to, &mut u);
        }
        let u = [activate::<A, L>(u[0], true), activate::<A, L>(u[1], true)];
        // The unicycle step, in three lane loops without branches (so that they vectorise).
        // A lane frozen in an absorbing G moves with v = w = 0, which leaves its state as it
        // is (up to the sign of a zero, which changes no result): the same as skipping the
        // update. Selecting the old state instead, or v and w with `if frozen`, LLVM turns
        // into masked stores, which this CPU executes slowly; a factor of 0 or 1 it does not.
        let (mut v, mut w, mut cw, mut sw) = ([0.0f32; L], [0.0f32; L], [0.0f32; L], [0.0f32; L]);
        for l in 0..L {
            let moving = if c.absorbing && sd_g[l] <= 0.0 { 0.0 } else { 1.0 };
            v[l] = moving * (c.v_half * (clip(u[0][l]) + 1.0));
            w[l] = moving * (c.w_max * clip(u[1][l]));
            (cw[l], sw[l]) = cos_sin_with::<A>(w[l]);
        }
        for _ in 0..c.halvings {
            for l in 0..L {
                (cw[l], sw[l]) = (cw[l] * cw[l] - sw[l] * sw[l], 2.0 * sw[l] * cw[l]);
            }
        }
        let turns = (1u32 << c.halvings) as f32;
        for l in 0..L {
            let nc = cw[l] * hc[l] - sw[l] * hs[l];
            let ns = A::fmadd(sw[l], hc[l], cw[l] * hs[l]);
            (x[l], y[l]) = (A::fmadd(v[l], nc, x[l]), A::fmadd(v[l], ns, y[l]));
            (psi[l], hc[l], hs[l]) = (psi[l] + w[l] * turns, nc, ns);
        }
        (dx, dy, dist, sd_g, sd_b) = geometry::<A, L>(c, &x, &y);
        j.step(&x, &y, &sd_g, &sd_b);
        z.step(&x, &y, &sd_g, &sd_b);
    }
    let (jv, zv) = (j.values(), z.values());
    for l in 0..starts.len().min(L) {
        out.push(Returns { j: jv[l], z: zv[l] });
    }
}

#[inline(always)]
fn clip(u: f32) -> f32 {
    if u.is_nan() {
        0.0
    } else {
        u.clamp(-1.0, 1.0)
    }
}
