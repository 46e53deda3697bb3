//! The implicit system of one step: the residual of Eq. 20 and its exact block-tridiagonal
//! Jacobian, with the working arrays they fill.  Every time scheme writes its step as
//!
//! ```text
//! R(w) = mass w + cin - L(w, kb w + vh) = 0
//! ```
//!
//! for its unknown `w` (W^{n+1} for the paper's scheme, the intermediate configuration for
//! generalized-alpha), with the history terms `cin`, `vh` and the slopes `mass`, `kb` of the
//! scheme; `L` is the spatial operator below, the same for all schemes.
//!
//! Grid: N cells, nodes `i = 0..=N` at `S_i = i dS`.  Cell `j` (nodes j, j+1) carries the
//! stretch `lam_j = |a_j|`, `a_j = (r_{j+1} - r_j)/dS`, and the flux
//! `F_j = (T(lam_j)/lam_j) a_j + mu (v_{j+1} - v_j)/dS`.  Interior node `i` balances
//! `(F_i - F_{i-1})/dS + p_i (-y_S, x_S)_i + s_i` (central `r_S` at the node) against the
//! inertia.  Both ends are prescribed (fixed or moving); the unknowns are the interior nodes.

// Stencil loops index several parallel arrays (positions, fluxes, residuals) at i-1, i, i+1:
// index loops are the clearest form here.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix2;

use crate::model::{CableModel, Law, V2};

/// Per-node load of the current level: pressure on an index range, and body forces.
#[derive(Debug, Clone, Default)]
pub(crate) struct Loads {
    /// Loaded node range (inclusive) and per-node pressure (only that range is read).
    pub(crate) pressure: Option<(usize, usize)>,
    pub(crate) p: Vec<f64>,
    /// Body force per node (manufactured solutions only).
    pub(crate) body: Option<Vec<V2>>,
    /// Uniform body force (gravity).
    pub(crate) gravity: Option<V2>,
    /// The time they were set for.
    pub(crate) time: f64,
}

impl Loads {
    /// Whether any load acts.
    pub(crate) fn any(&self) -> bool {
        self.pressure.is_some() || self.body.is_some() || self.gravity.is_some()
    }
}

/// The residual kernel's constants.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disc {
    pub(crate) n: usize,
    pub(crate) ds: f64,
    pub(crate) inv_ds: f64,
    /// `eta_1 / dt^2`.
    pub(crate) mass: f64,
    /// `BDF3[0] / dt`.
    pub(crate) kb: f64,
    /// `dt^2 / eta_1`: position-equivalent residual scale.
    pub(crate) rho_scale: f64,
    pub(crate) mu: f64,
    pub(crate) law: Law,
    /// First unknown node: 1, or 0 when the end at S = 0 is free.
    pub(crate) lo: usize,
    /// Last unknown node: N - 1, or N when the end at S = 1 is free.
    pub(crate) hi: usize,
}

impl Disc {
    /// Number of unknown nodes (rows of the Newton matrix).
    pub(crate) fn unknowns(&self) -> usize {
        (self.hi + 1).saturating_sub(self.lo)
    }
}

/// Arrays written by a residual evaluation.
#[derive(Debug, Clone, Default)]
pub(crate) struct Eval {
    pub(crate) res: Vec<V2>,
    pub(crate) flux: Vec<V2>,
    pub(crate) lam: Vec<f64>,
    /// `T/lam` per cell (scratch of the evaluation).
    pub(crate) tov: Vec<f64>,
    /// Range of squared wave speeds over the cells, filled on request.
    pub(crate) c2_min: f64,
    pub(crate) c2_max: f64,
}

impl Eval {
    /// Interior node with the largest residual component (the first non-finite one if any):
    /// only failure reports need it, so it is found on demand.
    pub(crate) fn worst_node(&self, lo: usize, hi: usize) -> usize {
        let mut worst = -1.0f64;
        let mut at = lo;
        for i in lo..=hi {
            let r = self.res[i];
            if !(r.x.is_finite() && r.y.is_finite()) {
                return i;
            }
            let m = r.x.abs().max(r.y.abs());
            if m > worst {
                worst = m;
                at = i;
            }
        }
        at
    }
}

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Want {
    /// Flux, stretch and residual.
    Residual,
    /// Also the range of wave speeds (the RK pseudo-step needs it).
    WaveSpeeds,
    /// Flux, stretch and residual rows without their norm (an explicit step's accelerations):
    /// returns 0.
    Forces,
    /// Stretch of every cell and the flux of the two end cells only (the diagnostics of a
    /// new level): no residual, returns 0.
    Stretch,
}

/// Residual of Eq. 20 at the iterate `w` (all N+1 nodes; ends prescribed), returning the
/// position-equivalent max norm over the interior nodes.  The Jacobian is assembled
/// separately ([`assemble_jacobian`]) from the stretches this leaves in `e.lam`, only when a
/// factorisation is due.
pub(crate) fn evaluate(
    d: &Disc,
    w: &[V2],
    cin: &[V2],
    vh: &[V2],
    loads: &Loads,
    e: &mut Eval,
    want: Want,
) -> f64 {
    // One copy of the kernel per law, so the constitutive law is inlined into the loop.
    match d.law {
        Law::Hooke => {
            evaluate_law(d, w, cin, vh, loads, e, want, |l| Law::Hooke.tension_over_stretch_and_slope(l))
        }
        law @ Law::MooneyRivlin { .. } => {
            evaluate_law(d, w, cin, vh, loads, e, want, move |l| law.tension_over_stretch_and_slope(l))
        }
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate_law(
    d: &Disc,
    w: &[V2],
    cin: &[V2],
    vh: &[V2],
    loads: &Loads,
    e: &mut Eval,
    want: Want,
    law: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let n = d.n;
    let speeds = want == Want::WaveSpeeds;
    let (w, flux, lam_out, tov) = (&w[..=n], &mut e.flux[..n], &mut e.lam[..n], &mut e.tov[..n]);
    stretches(d, w, lam_out);
    let vis = d.mu * d.inv_ds;
    let vel = |i: usize| w[i] * d.kb + vh[i];
    if want == Want::Stretch {
        // The budget's boundary power needs the flux of the two end cells only.
        for j in [0, n - 1] {
            let a = (w[j + 1] - w[j]) * d.inv_ds;
            flux[j] = a * law(lam_out[j]).0 + (vel(j + 1) - vel(j)) * vis;
        }
        return 0.0;
    }
    if let Some(range) = tensions(lam_out, tov, speeds, &law) {
        (e.c2_min, e.c2_max) = range;
    }
    let res = &mut e.res[..=n];
    let loaded = loads.any();
    // Flux of each cell and, in the same pass, the residual of the node it closes.  The two
    // loops stay scalar, each node's x and y in one register, by the empty `black_box` in
    // their bodies: without it LLVM vectorises them two nodes per iteration, which costs a
    // transpose of the interleaved x/y pairs in and out (`unpcklpd`/`movhlps`), which is
    // slower (`bench kernels`; `bench/results/`, "scalar residual loops").  The same
    // operations either way: the same numbers.
    let node = |i: usize, f_left: V2, f_right: V2| w[i] * d.mass + cin[i] - (f_right - f_left) * d.inv_ds;
    let mut f_prev = (w[1] - w[0]) * (d.inv_ds * tov[0]);
    if d.mu != 0.0 {
        let mut v_prev = vel(1);
        f_prev += (v_prev - vel(0)) * vis;
        flux[0] = f_prev;
        for j in 1..n {
            let v_next = vel(j + 1);
            let f = (w[j + 1] - w[j]) * (d.inv_ds * tov[j]) + (v_next - v_prev) * vis;
            v_prev = v_next;
            flux[j] = f;
            res[j] = node(j, f_prev, f);
            f_prev = f;
            std::hint::black_box(());
        }
    } else {
        flux[0] = f_prev;
        for j in 1..n {
            let f = (w[j + 1] - w[j]) * (d.inv_ds * tov[j]);
            flux[j] = f;
            res[j] = node(j, f_prev, f);
            f_prev = f;
            std::hint::black_box(());
        }
    }
    if loaded {
        if let Some((p0, p1)) = loads.pressure {
            let h = 0.5 * d.inv_ds;
            for i in p0..=p1 {
                let rs = (w[i + 1] - w[i - 1]) * h;
                res[i] -= V2::new(-rs.y, rs.x) * loads.p[i];
            }
        }
        if let Some(body) = &loads.body {
            for i in 1..n {
                res[i] -= body[i];
            }
        }
        if let Some(g) = loads.gravity {
            for r in &mut res[1..n] {
                *r -= g;
            }
        }
    }
    // max |R_i|_inf over the interior nodes, in a pass of its own: folded into the node loops
    // above it was a serial chain (NaN flag and NaN-aware max per node) that cost the loop
    // a third of its time; here it runs two nodes per iteration in vector registers.
    let (mut worst, mut nan) = if want == Want::Forces { (0.0, false) } else { max_norm(&res[1..n]) };
    // A free end carries half a cell's mass and no tension from outside (the natural
    // boundary condition): (dS/2) r_tt = +-F_end (+ the body force), i.e.
    // R = mass w + cin -+ 2 F / dS - g.
    if d.lo == 0 || d.hi == n {
        for (i, f) in [(0, flux[0] * (2.0 * d.inv_ds)), (n, -flux[n - 1] * (2.0 * d.inv_ds))] {
            if (i == 0 && d.lo == 0) || (i == n && d.hi == n) {
                let mut r = w[i] * d.mass + cin[i] - f;
                if let Some(g) = loads.gravity {
                    r -= g;
                }
                res[i] = r;
                // The free end's row joins the interior nodes' maximum.
                nan |= r.x.is_nan() | r.y.is_nan();
                worst = worst.max(r.x.abs().max(r.y.abs()));
            }
        }
    }
    if nan {
        return f64::NAN;
    }
    worst * d.rho_scale
}

/// `max_i |r_i|_inf` over `res` and whether any component is NaN (the maximum skips NaN).
/// Four lanes (two nodes' x and y) of independent maxima and NaN flags, combined at the end:
/// the same maximum as a left-to-right fold, which is exact whatever the order.
#[inline(always)]
pub(crate) fn max_norm(res: &[V2]) -> (f64, bool) {
    // `a > m` is false for NaN: the plain select is x86's `maxpd`, NaN is flagged apart.
    let sel = |m: f64, a: f64| if a > m { a } else { m };
    let mut acc = [0.0f64; 4];
    let mut bad = [false; 4];
    let pairs = res.chunks_exact(2);
    let rest = pairs.remainder();
    for p in pairs {
        let v = [p[0].x.abs(), p[0].y.abs(), p[1].x.abs(), p[1].y.abs()];
        for k in 0..4 {
            bad[k] |= v[k].is_nan();
            acc[k] = sel(acc[k], v[k]);
        }
    }
    for r in rest {
        bad[0] |= r.x.is_nan() | r.y.is_nan();
        acc[0] = sel(acc[0], r.x.abs());
        acc[1] = sel(acc[1], r.y.abs());
    }
    (sel(sel(acc[0], acc[1]), sel(acc[2], acc[3])), bad.iter().any(|&b| b))
}

/// The stretches of the cells of `w` into `lam`.  Separate passes over the cells (squared
/// stretch, its root; then the law, then the flux) so that the square roots and the divisions
/// of the law run two cells per instruction: these throughput-bound operations are most of
/// an evaluation's cost.
#[inline(always)]
pub(crate) fn stretches(d: &Disc, w: &[V2], lam: &mut [f64]) {
    for j in 0..lam.len() {
        let a = (w[j + 1] - w[j]) * d.inv_ds;
        lam[j] = a.norm_squared();
    }
    for l in lam.iter_mut() {
        *l = l.sqrt();
    }
}

/// `T/lam` of every cell into `tov`; with `speeds` also the range of the squared wave speeds
/// `T/lam` and `T'` over the cells.
#[inline(always)]
pub(crate) fn tensions(
    lam: &[f64],
    tov: &mut [f64],
    speeds: bool,
    law: &impl Fn(f64) -> (f64, f64),
) -> Option<(f64, f64)> {
    for (t, &l) in tov.iter_mut().zip(lam) {
        *t = law(l).0;
    }
    speeds.then(|| {
        let (mut c2_min, mut c2_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for &l in lam {
            let (to, sl) = law(l);
            c2_min = c2_min.min(to).min(sl);
            c2_max = c2_max.max(to).max(sl);
        }
        (c2_min, c2_max)
    })
}

/// Block-tridiagonal Jacobian of the residual on the interior nodes (row u = node u+1) at
/// the iterate `w` whose stretches `lam` the last evaluation left:
/// `D = mass I + (K_{i-1} + K_i)/dS^2`, `L = -K_{i-1}/dS^2 + P_i`, `U = -K_i/dS^2 - P_i`,
/// with the cell stiffness `K_j = dF_j/da_j = (T/lam) I + (T' - T/lam) t t^T + mu kb I`
/// (`t = a_j/lam_j`) and `P_i = p_i/(2 dS) [[0,-1],[1,0]]` from the follower pressure
/// (central r_S).
pub(crate) fn assemble_jacobian(d: &Disc, w: &[V2], lam: &[f64], loads: &Loads, m: &mut JacobianBlocks) {
    match d.law {
        Law::Hooke => assemble_law(d, w, lam, loads, m, |l| Law::Hooke.tension_over_stretch_and_slope(l)),
        law @ Law::MooneyRivlin { .. } => {
            assemble_law(d, w, lam, loads, m, move |l| law.tension_over_stretch_and_slope(l))
        }
    }
}

#[inline(always)]
fn assemble_law(
    d: &Disc,
    w: &[V2],
    lam: &[f64],
    loads: &Loads,
    m: &mut JacobianBlocks,
    law: impl Fn(f64) -> (f64, f64),
) {
    let n = d.n;
    let inv_ds2 = d.inv_ds * d.inv_ds;
    let mu_kb = d.mu * d.kb;
    let cell = |j: usize| {
        let l = lam[j];
        let t = (w[j + 1] - w[j]) * (d.inv_ds / l);
        let (to, sl) = law(l);
        let g = (sl - to) * inv_ds2;
        let diag = (to + mu_kb) * inv_ds2;
        let gx = g * t.x;
        Matrix2::new(diag + gx * t.x, gx * t.y, gx * t.y, diag + g * t.y * t.y)
    };
    let off = d.lo;
    let mut kl = cell(0);
    if d.lo == 0 {
        // The free end's row: d/dw of mass w + cin - 2 F_0 / dS.
        m.diag[0] = Matrix2::identity() * d.mass + kl * 2.0;
        m.upper[0] = -kl * 2.0;
    }
    for i in 1..n {
        let u = i - off;
        let kr = cell(i);
        // Parenthesised so that a node and its mirror image add in the same order.
        m.diag[u] = Matrix2::identity() * d.mass + (kl + kr);
        m.lower[u] = -kl;
        m.upper[u] = -kr;
        kl = kr;
    }
    if d.hi == n {
        // The free end's row: d/dw of mass w + cin + 2 F_{N-1} / dS.
        m.diag[n - off] = Matrix2::identity() * d.mass + kl * 2.0;
        m.lower[n - off] = -kl * 2.0;
    }
    if let Some((p0, p1)) = loads.pressure {
        for i in p0..=p1 {
            let c = loads.p[i] * 0.5 * d.inv_ds;
            let rot = Matrix2::new(0.0, -c, c, 0.0);
            m.upper[i - off] -= rot;
            m.lower[i - off] += rot;
        }
    }
}

/// The blocks of the Newton matrix.
#[derive(Debug, Clone, Default)]
pub(crate) struct JacobianBlocks {
    pub(crate) diag: Vec<Matrix2<f64>>,
    pub(crate) lower: Vec<Matrix2<f64>>,
    pub(crate) upper: Vec<Matrix2<f64>>,
}

/// The implicit system of the step being solved: its constants, history terms, loads, the
/// arrays a residual evaluation fills and the Newton matrix.  One value, so the residual is
/// `sys.residual(w)` wherever it is needed.
#[derive(Debug, Clone)]
pub(crate) struct ImplicitSystem {
    /// Constants of the residual (grid, slopes, law, viscosity).
    pub(crate) disc: Disc,
    /// History term of the inertia per node.
    pub(crate) cin: Vec<V2>,
    /// History term of the velocity per node.
    pub(crate) vh: Vec<V2>,
    /// Loads of the level being solved.
    pub(crate) loads: Loads,
    /// What the last evaluation wrote.
    pub(crate) eval: Eval,
    /// The Newton matrix of the last assembly.
    pub(crate) jac: JacobianBlocks,
}

impl ImplicitSystem {
    /// A system on `disc`'s grid with zero history terms and no loads.
    pub(crate) fn new(disc: Disc, body_force: bool) -> Self {
        let n = disc.n;
        let z = vec![V2::zeros(); n + 1];
        ImplicitSystem {
            disc,
            cin: z.clone(),
            vh: z.clone(),
            loads: Loads {
                pressure: None,
                p: vec![0.0; n + 1],
                body: body_force.then(|| z.clone()),
                gravity: None,
                time: 0.0,
            },
            eval: Eval {
                res: z,
                flux: vec![V2::zeros(); n],
                lam: vec![1.0; n],
                tov: vec![0.0; n],
                ..Default::default()
            },
            // Allocated by the first assembly: an explicit step never assembles.
            jac: JacobianBlocks::default(),
        }
    }

    /// The residual at the iterate `w` (position-equivalent max norm; `want` says what else
    /// to compute).
    #[inline]
    pub(crate) fn residual(&mut self, w: &[V2], want: Want) -> f64 {
        evaluate(&self.disc, w, &self.cin, &self.vh, &self.loads, &mut self.eval, want)
    }

    /// The spatial operator alone at positions `w` with velocities `vel` (mass = kb = 0, the
    /// history term `vh` replaced by `vel`; `cin` must be zero when `want` needs the
    /// residual): the forces of a level, for its diagnostics and its acceleration.
    pub(crate) fn forces(&mut self, w: &[V2], vel: &[V2], want: Want) -> f64 {
        let d0 = Disc { mass: 0.0, kb: 0.0, ..self.disc };
        evaluate(&d0, w, &self.cin, vel, &self.loads, &mut self.eval, want)
    }

    /// The fluxes of the two end cells at positions `w` with velocities `vel`, from the
    /// stretches the last evaluation left (the energy budget's boundary power needs the
    /// flux with the new level's velocities; an explicit step evaluated it with predicted
    /// ones).
    pub(crate) fn end_fluxes(&mut self, w: &[V2], vel: &[V2]) {
        let d = self.disc;
        let n = d.n;
        for j in [0, n - 1] {
            let a = (w[j + 1] - w[j]) * d.inv_ds;
            let to = d.law.tension_over_stretch(self.eval.lam[j]);
            self.eval.flux[j] = a * to + (vel[j + 1] - vel[j]) * (d.mu * d.inv_ds);
        }
    }

    /// The Newton matrix at the iterate `w` of the last evaluation.
    #[inline]
    pub(crate) fn assemble(&mut self, w: &[V2]) {
        let m = self.disc.unknowns();
        if self.jac.diag.len() != m {
            let z = vec![Matrix2::zeros(); m];
            self.jac = JacobianBlocks { diag: z.clone(), lower: z.clone(), upper: z };
        }
        assemble_jacobian(&self.disc, w, &self.eval.lam, &self.loads, &mut self.jac)
    }

    /// Loads acting at level `level` (time `t`): the pressure patch on levels 1..=n of its
    /// duration, the smooth forcing at every level.
    pub(crate) fn set_loads(&mut self, model: &CableModel, level: u64, t: f64) {
        let n = self.disc.n;
        self.loads.time = t;
        self.loads.pressure = None;
        self.loads.gravity = model.gravity;
        if !model.pressure.is_empty() {
            // The union of the acting patches' ranges, cleared, then each patch added (for one
            // patch at full load p = 0 + magnitude, exactly the magnitude).
            let acting = |p: &crate::model::PressurePatch| {
                let f = p.profile.factor(level, t);
                (f != 0.0 && p.magnitude != 0.0)
                    .then(|| p.node_range(n).map(|r| (r, p.magnitude * f)))
                    .flatten()
            };
            let mut union: Option<(usize, usize)> = None;
            for (r, _) in model.pressure.iter().filter_map(acting) {
                union = Some(union.map_or(r, |u| (u.0.min(r.0), u.1.max(r.1))));
            }
            if let Some((a, b)) = union {
                self.loads.p[a..=b].fill(0.0);
                for (((lo, hi), v), patch) in model.pressure.iter().filter_map(|p| acting(p).map(|a| (a, p)))
                {
                    for (i, p) in self.loads.p.iter_mut().enumerate().take(hi + 1).skip(lo) {
                        // A cells patch's weight is 1: exactly the magnitude, as before.
                        *p += v * patch.weight(i, n);
                    }
                }
                self.loads.pressure = Some((a, b));
            }
        }
        if let Some(f) = &model.forcing {
            let ds = self.disc.ds;
            for i in 1..n {
                self.loads.p[i] = f.pressure(i as f64 * ds, t);
            }
            self.loads.pressure = Some((1, n - 1));
            if let Some(body) = &mut self.loads.body {
                for (i, b) in body.iter_mut().enumerate().take(n).skip(1) {
                    *b = f.body_force(i as f64 * ds, t);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The left-to-right fold the vector form replaced: NaN-aware, one node after another.
    fn reference(res: &[V2]) -> (f64, bool) {
        let (mut worst, mut nan) = (0.0f64, false);
        for r in res {
            nan |= r.x.is_nan() | r.y.is_nan();
            worst = worst.max(r.x.abs().max(r.y.abs()));
        }
        (worst, nan)
    }

    #[test]
    fn the_lane_norm_is_the_fold_it_replaced_bit_for_bit() {
        // Odd and even lengths (the remainder node), the maximum in each of the four lanes
        // and in the remainder, infinities (a maximum, not NaN), NaN in each lane.  The max
        // of a set is exact, so equality is to the bit.
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for len in [0usize, 1, 2, 3, 4, 5, 498, 499] {
            let base: Vec<V2> = (0..len).map(|_| V2::new(next(), next())).collect();
            assert_eq!(max_norm(&base), reference(&base), "len {len}");
            for at in 0..len.min(5) {
                for (special, nan) in
                    [(1e300, false), (f64::INFINITY, false), (f64::NEG_INFINITY, false), (f64::NAN, true)]
                {
                    for comp in 0..2 {
                        let mut r = base.clone();
                        let i = len - 1 - at;
                        if comp == 0 {
                            r[i].x = special;
                        } else {
                            r[i].y = special;
                        }
                        let (m, flagged) = max_norm(&r);
                        let (m0, nan0) = reference(&r);
                        assert_eq!(flagged, nan, "len {len}, node {i}, component {comp}");
                        assert_eq!(nan0, nan);
                        assert_eq!(m.to_bits(), m0.to_bits(), "len {len}, node {i}, component {comp}");
                    }
                }
            }
        }
    }
}
