//! Block-tridiagonal solver with 2x2 blocks (twisted block Thomas algorithm), O(N).
//!
//! The Jacobian of each step's implicit system couples a node only to its two neighbours
//! (NOTES Sec. 4), so an exact Newton step costs O(N).  No pivoting: the mass term
//! `eta_1/dt^2 I` makes the matrix block diagonally dominant for tension states at moderate
//! Courant numbers, and the matrix is block SPD for pure tension at any Courant number (the
//! pressure term only adds a small antisymmetric part).  A singular pivot block is reported.
//!
//! The elimination reads the matrix through [`BlockRows`], one block row at a time (stored
//! blocks: [`Blocks`]).
//!
//! The factorisation ([`Factorization::factor`]) and the substitutions
//! ([`Factorization::solve`]) are separate: one factorisation serves any number of
//! right-hand sides, and the kernel benchmark times the two apart.

use std::ops::{Add, Div, Mul, Sub};

use nalgebra::Matrix2;

use crate::model::V2;

/// A 2x2 block, row-major `[a00, a01, a10, a11]` (plain numbers: the elimination packs two
/// rows' blocks side by side, one per vector lane).
pub type Block = [f64; 4];

/// Row-major block of a nalgebra matrix.
#[inline(always)]
pub fn block(m: &Matrix2<f64>) -> Block {
    [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]
}

/// A block-tridiagonal matrix, one block row at a time: row `u` is
/// `lower(u) x_{u-1} + diag(u) x_u + upper(u) x_{u+1}` (`lower(0)` and `upper(len-1)` are
/// never asked for).
pub trait BlockRows {
    /// Number of block rows.
    fn len(&self) -> usize;
    /// Whether there are no rows.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Diagonal block of row `u`.
    fn diag(&self, u: usize) -> Block;
    /// Block coupling row `u` to row `u - 1`.
    fn lower(&self, u: usize) -> Block;
    /// Block coupling row `u` to row `u + 1`.
    fn upper(&self, u: usize) -> Block;
}

/// Stored blocks: `diag[i]`, `lower[i]` (row i to i-1, `lower[0]` unused), `upper[i]` (row i
/// to i+1, last unused).
#[derive(Debug, Clone, Copy)]
pub struct Blocks<'a> {
    /// Diagonal blocks.
    pub diag: &'a [Matrix2<f64>],
    /// Sub-diagonal blocks.
    pub lower: &'a [Matrix2<f64>],
    /// Super-diagonal blocks.
    pub upper: &'a [Matrix2<f64>],
}

impl BlockRows for Blocks<'_> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.diag.len()
    }
    #[inline(always)]
    fn diag(&self, u: usize) -> Block {
        block(&self.diag[u])
    }
    #[inline(always)]
    fn lower(&self, u: usize) -> Block {
        block(&self.lower[u])
    }
    #[inline(always)]
    fn upper(&self, u: usize) -> Block {
        block(&self.upper[u])
    }
}

/// The twisted factorisation of one block-tridiagonal matrix, and its workspace: no
/// allocation per factorisation once the size is reached.
///
/// With the pivots `P_i` of the top part (`i < k`, eliminated downwards) and of the bottom
/// part (`i > k`, eliminated upwards, the mirror image), row `i` stores `P_i^{-1}` and the
/// back-substitution coupling `G_i = P_i^{-1} U_i` (top; `P_i^{-1} L_i` at the bottom), so
/// that the back substitution is `x_i = z_i - G_i x_{i+1}`: one product and one
/// subtraction on its chain.  The forward elimination reads the off-diagonal blocks of the
/// matrix itself.
#[derive(Debug, Default, Clone)]
pub struct Factorization {
    g: Vec<Block>,
    inv: Vec<Block>,
    /// The forward couplings of [`Self::solve`], made by its first call after a factorisation.
    fwd: Vec<Block>,
    fwd_ready: bool,
    /// Order of the factorised matrix (0 before the first factorisation).
    n: usize,
}

/// Error of the block elimination: pivot block `row` is singular (or not finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularPivot {
    /// Row (0-based, in the unknowns' numbering) whose pivot block could not be inverted.
    pub row: usize,
}

/// What the elimination works on: one `f64` (a single chain) or two side by side (the top
/// and bottom chains in the two lanes of one vector register; every operation is the same
/// correctly rounded IEEE operation in either form, so the results are identical).
trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> {
    fn splat(x: f64) -> Self;
    /// Whether every lane is finite and non-zero (an invertible pivot's `1/det`).
    fn all_invertible(self) -> bool;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn all_invertible(self) -> bool {
        self.is_finite() && self != 0.0
    }
}

/// Two lanes: the top chain in lane 0, the bottom chain in lane 1.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(16))]
struct F2([f64; 2]);

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F2 {
            type Output = F2;
            #[inline(always)]
            fn $f(self, o: F2) -> F2 {
                F2([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Lane for F2 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F2([x, x])
    }
    #[inline(always)]
    fn all_invertible(self) -> bool {
        self.0[0].all_invertible() && self.0[1].all_invertible()
    }
}

type M<L> = [L; 4];
type V<L> = [L; 2];

#[inline(always)]
fn mm<L: Lane>(a: &M<L>, b: &M<L>) -> M<L> {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

#[inline(always)]
fn mv<L: Lane>(a: &M<L>, x: &V<L>) -> V<L> {
    [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]]
}

#[inline(always)]
fn scale<L: Lane>(a: &M<L>, s: L) -> M<L> {
    [a[0] * s, a[1] * s, a[2] * s, a[3] * s]
}

/// `a - b s`.
#[inline(always)]
fn sub_scaled<L: Lane>(a: &M<L>, b: &M<L>, s: L) -> M<L> {
    [a[0] - b[0] * s, a[1] - b[1] * s, a[2] - b[2] * s, a[3] - b[3] * s]
}

#[inline(always)]
fn vsub<L: Lane>(a: &V<L>, b: &V<L>) -> V<L> {
    [a[0] - b[0], a[1] - b[1]]
}

/// Adjugate of a 2x2 block: `inv(m) = adj(m) / det(m)`.
#[inline(always)]
fn adj<L: Lane>(m: &M<L>) -> M<L> {
    let z = L::splat(0.0);
    [m[3], z - m[1], z - m[2], m[0]]
}

/// `1/det(m)`: one division; the same formula for a block and its mirror image (so the
/// mirror symmetry stays exact).
#[inline(always)]
fn inv_det<L: Lane>(m: &M<L>) -> L {
    L::splat(1.0) / (m[0] * m[3] - m[1] * m[2])
}

/// Two blocks side by side, one per lane.
#[inline(always)]
fn pair(a: Block, b: Block) -> M<F2> {
    [F2([a[0], b[0]]), F2([a[1], b[1]]), F2([a[2], b[2]]), F2([a[3], b[3]])]
}

#[inline(always)]
fn pair_v(a: V2, b: V2) -> V<F2> {
    [F2([a.x, b.x]), F2([a.y, b.y])]
}

#[inline(always)]
fn lane_m(m: &M<F2>, l: usize) -> Block {
    [m[0].0[l], m[1].0[l], m[2].0[l], m[3].0[l]]
}

#[inline(always)]
fn lane_v(v: &V<F2>, l: usize) -> V2 {
    V2::new(v[0].0[l], v[1].0[l])
}

/// One chain's state after a row: its pivot `p` with `r = 1/det p`, the coupling `cb` of
/// that row to the next one down the chain, and the solved eliminated right-hand side
/// `z = P^{-1} y`.
#[derive(Clone, Copy)]
struct Chain<L> {
    p: M<L>,
    r: L,
    cb: M<L>,
    z: V<L>,
}

/// What one elimination row leaves: the previous row's back-substitution coupling
/// `G = P^{-1} cb`, this row's inverse pivot and its `z`.
struct RowOut<L> {
    g_prev: M<L>,
    inv: M<L>,
}

/// The first row of a chain.
#[inline(always)]
fn first_row<L: Lane>(d: M<L>, cb: M<L>, b: V<L>) -> (Chain<L>, M<L>) {
    let r = inv_det(&d);
    let inv = scale(&adj(&d), r);
    (Chain { p: d, r, cb, z: mv(&inv, &b) }, inv)
}

/// One elimination row from the previous row's state: `c` couples this row to the
/// previous one, `cb` this row to the next.  The products `H = adj(P) cb_prev` and
/// `X = c H` do not wait on the division, so only `1/det`, one scaling and one
/// subtraction sit on the chain from pivot to pivot:
/// `P_i = D_i - X r_prev`, `G_prev = H r_prev`, `y = b - c z_prev`, `z = P_i^{-1} y`.
#[inline(always)]
fn next_row<L: Lane>(s: &mut Chain<L>, d: M<L>, c: M<L>, cb: M<L>, b: V<L>) -> RowOut<L> {
    let h = mm(&adj(&s.p), &s.cb);
    let x = mm(&c, &h);
    let g_prev = scale(&h, s.r);
    let p = sub_scaled(&d, &x, s.r);
    let y = vsub(&b, &mv(&c, &s.z));
    let r = inv_det(&p);
    let inv = scale(&adj(&p), r);
    *s = Chain { p, r, cb, z: mv(&inv, &y) };
    RowOut { g_prev, inv }
}

/// The rows' blocks for the top (lane 0: row `i`) and the bottom (lane 1: row `j`) chain: the
/// diagonal, the coupling to the previous row of the chain, and to the next one.
#[inline(always)]
fn paired_rows<R: BlockRows>(rows: &R, i: usize, j: usize) -> (M<F2>, M<F2>, M<F2>) {
    (pair(rows.diag(i), rows.diag(j)), pair(rows.lower(i), rows.upper(j)), pair(rows.upper(i), rows.lower(j)))
}

impl Factorization {
    /// Factorises the block-tridiagonal matrix with diagonal blocks `diag[i]`, sub-diagonal
    /// blocks `lower[i]` (coupling row i to i-1, `lower[0]` unused) and super-diagonal
    /// blocks `upper[i]` (row i to i+1, last unused).
    pub fn factor(
        &mut self,
        diag: &[Matrix2<f64>],
        lower: &[Matrix2<f64>],
        upper: &[Matrix2<f64>],
    ) -> Result<(), SingularPivot> {
        self.eliminate::<false, _>(&Self::blocks(diag, lower, upper), &mut [])
    }

    fn blocks<'a>(
        diag: &'a [Matrix2<f64>],
        lower: &'a [Matrix2<f64>],
        upper: &'a [Matrix2<f64>],
    ) -> Blocks<'a> {
        let n = diag.len();
        assert!(lower.len() == n && upper.len() == n, "block arrays of different lengths");
        Blocks { diag, lower, upper }
    }

    /// Factorises as [`Self::factor`] and solves `A x = rhs` in place: the forward
    /// elimination of `rhs` rides along the factorisation (its short dependency chain hides
    /// under the pivots' longer one), then one back substitution.
    pub fn factor_solve(
        &mut self,
        diag: &[Matrix2<f64>],
        lower: &[Matrix2<f64>],
        upper: &[Matrix2<f64>],
        rhs: &mut [V2],
    ) -> Result<(), SingularPivot> {
        assert_eq!(rhs.len(), diag.len(), "right-hand side of the wrong size for this matrix");
        self.eliminate::<true, _>(&Self::blocks(diag, lower, upper), rhs)?;
        self.back_substitute(rhs);
        Ok(())
    }

    /// Twisted factorisation: eliminate from the top and from the bottom towards the middle
    /// row `k = n/2`.  Same cost as the one-sided Thomas algorithm, and mirror-exact: when
    /// the matrix is the image of itself under the reflection row `i <-> n-1-i` conjugated
    /// by `diag(-1, 1)` (the mirror-symmetric pressure impact), both halves perform the same
    /// floating-point operations up to exact sign flips, so solutions of mirror-symmetric
    /// systems are mirror-symmetric bit for bit.  A one-sided sweep breaks the symmetry at
    /// round-off level, which the compressive instability then amplifies.
    ///
    /// Each row waits on the previous row's pivot: the two chains run side by side in the
    /// two lanes of one vector register (same operations, so the mirror exactness holds),
    /// which halves the instructions; an even order leaves the top one row more, done
    /// alone.  With `RHS`, the forward elimination of `rhs` rides along and leaves `z_i` in
    /// `rhs[i]` (the twist row solved).
    fn eliminate<const RHS: bool, R: BlockRows>(
        &mut self,
        rows: &R,
        rhs: &mut [V2],
    ) -> Result<(), SingularPivot> {
        let n = rows.len();
        assert!(!RHS || rhs.len() == n, "right-hand side of the wrong size for this matrix");
        self.n = 0;
        self.fwd_ready = false;
        self.g.resize(n, [0.0; 4]);
        self.inv.resize(n, [0.0; 4]);
        if n == 0 {
            return Ok(());
        }
        let k = n / 2;
        let nb = n - 1 - k; // rows in the bottom part (nb == k or k - 1)
        let b_at = |rhs: &[V2], i: usize| if RHS { rhs[i] } else { V2::zeros() };
        let bad = |row| Err(SingularPivot { row });
        // The paired chains: top rows 0..nb, bottom rows n-1 down to n-nb.
        let mut top: Option<Chain<f64>> = None;
        let mut bot: Option<Chain<f64>> = None;
        if nb > 0 {
            let d = pair(rows.diag(0), rows.diag(n - 1));
            let cb = pair(rows.upper(0), rows.lower(n - 1));
            let (mut s, inv) = first_row(d, cb, pair_v(b_at(rhs, 0), b_at(rhs, n - 1)));
            if !s.r.all_invertible() {
                return bad(if s.r.0[0].all_invertible() { n - 1 } else { 0 });
            }
            self.inv[0] = lane_m(&inv, 0);
            self.inv[n - 1] = lane_m(&inv, 1);
            if RHS {
                rhs[0] = lane_v(&s.z, 0);
                rhs[n - 1] = lane_v(&s.z, 1);
            }
            for i in 1..nb {
                let j = n - 1 - i;
                let (d, c, cb) = paired_rows(rows, i, j);
                let out = next_row(&mut s, d, c, cb, pair_v(b_at(rhs, i), b_at(rhs, j)));
                if !s.r.all_invertible() {
                    return bad(if s.r.0[0].all_invertible() { j } else { i });
                }
                self.g[i - 1] = lane_m(&out.g_prev, 0);
                self.g[j + 1] = lane_m(&out.g_prev, 1);
                self.inv[i] = lane_m(&out.inv, 0);
                self.inv[j] = lane_m(&out.inv, 1);
                if RHS {
                    rhs[i] = lane_v(&s.z, 0);
                    rhs[j] = lane_v(&s.z, 1);
                }
            }
            let lane = |l: usize| Chain {
                p: lane_m(&s.p, l),
                r: s.r.0[l],
                cb: lane_m(&s.cb, l),
                z: [s.z[0].0[l], s.z[1].0[l]],
            };
            top = Some(lane(0));
            bot = Some(lane(1));
        }
        // The top's extra row when n is even (row k-1 = nb), alone.
        if k > nb {
            let i = nb;
            let (d, c, cb) = (rows.diag(i), if i > 0 { rows.lower(i) } else { [0.0; 4] }, rows.upper(i));
            let b = b_at(rhs, i);
            let s = match &mut top {
                None => first_row(d, cb, [b.x, b.y]).0,
                Some(s) => {
                    let out = next_row(s, d, c, cb, [b.x, b.y]);
                    self.g[i - 1] = out.g_prev;
                    *s
                }
            };
            if !s.r.all_invertible() {
                return bad(i);
            }
            self.inv[i] = scale(&adj(&s.p), s.r);
            if RHS {
                rhs[i] = V2::new(s.z[0], s.z[1]);
            }
            top = Some(s);
        }
        // The twist row takes both sides.
        let mut piv = rows.diag(k);
        let mut y = b_at(rhs, k);
        if let Some(s) = top {
            let c = rows.lower(k);
            let h = mm(&adj(&s.p), &s.cb);
            self.g[k - 1] = scale(&h, s.r);
            piv = sub_scaled(&piv, &mm(&c, &h), s.r);
            let cz = mv(&c, &s.z);
            y -= V2::new(cz[0], cz[1]);
        }
        if let Some(s) = bot {
            let c = rows.upper(k);
            let h = mm(&adj(&s.p), &s.cb);
            self.g[k + 1] = scale(&h, s.r);
            piv = sub_scaled(&piv, &mm(&c, &h), s.r);
            let cz = mv(&c, &s.z);
            y -= V2::new(cz[0], cz[1]);
        }
        let r = inv_det(&piv);
        if !r.all_invertible() {
            return bad(k);
        }
        self.inv[k] = scale(&adj(&piv), r);
        if RHS {
            let x = mv(&self.inv[k], &[y.x, y.y]);
            rhs[k] = V2::new(x[0], x[1]);
        }
        self.n = n;
        Ok(())
    }

    /// Solves `A x = rhs` in place (`rhs` becomes `x`) with the last factorisation of `A`,
    /// whose off-diagonal blocks are passed again.  `rhs` must have one entry per block row.
    ///
    /// The first solve after a factorisation stores each row's forward coupling
    /// `M_i = P_i^{-1} L_i` (top; `P_j^{-1} U_j` at the bottom), so that the forward sweep is
    /// `z_i = P_i^{-1} b_i - M_i z_{i-1}`: the product with `P_i^{-1}` is off the sweep's
    /// dependency chain, which keeps one product and one subtraction per row; the two
    /// chains run side by side in the two lanes (mirror-exact as the factorisation).  A
    /// lagged Newton iteration re-solves with one factorisation over many steps, so this is
    /// its cost per iteration.  Equal to [`Self::factor_solve`]'s solution up to rounding
    /// (the products are grouped differently).
    // Rows of three parallel arrays (the couplings, the inverse pivots, the matrix).
    #[allow(clippy::needless_range_loop)]
    pub fn solve(&mut self, lower: &[Matrix2<f64>], upper: &[Matrix2<f64>], rhs: &mut [V2]) {
        let n = self.n;
        assert_eq!(rhs.len(), n, "right-hand side of the wrong size for this factorisation");
        assert!(lower.len() == n && upper.len() == n, "block arrays of different lengths");
        if n == 0 {
            return;
        }
        let k = n / 2;
        let nb = n - 1 - k;
        if !self.fwd_ready {
            self.fwd.resize(n, [0.0; 4]);
            for i in 1..k {
                self.fwd[i] = mm(&self.inv[i], &block(&lower[i]));
            }
            for j in k + 1..n - 1 {
                self.fwd[j] = mm(&self.inv[j], &block(&upper[j]));
            }
            self.fwd_ready = true;
        }
        // Forward, paired: top rows 0..nb in lane 0, bottom rows n-1 down to n-nb in lane 1.
        let mut z = pair_v(V2::zeros(), V2::zeros());
        for t in 0..nb {
            let (i, j) = (t, n - 1 - t);
            let y = mv(&pair(self.inv[i], self.inv[j]), &pair_v(rhs[i], rhs[j]));
            z = if t == 0 { y } else { vsub(&y, &mv(&pair(self.fwd[i], self.fwd[j]), &z)) };
            rhs[i] = lane_v(&z, 0);
            rhs[j] = lane_v(&z, 1);
        }
        if k > nb {
            // The top's extra row (row nb), alone.
            let i = nb;
            let y = mv(&self.inv[i], &[rhs[i].x, rhs[i].y]);
            let zi = if i == 0 {
                y
            } else {
                let prev = rhs[i - 1];
                let mz = mv(&self.fwd[i], &[prev.x, prev.y]);
                [y[0] - mz[0], y[1] - mz[1]]
            };
            rhs[i] = V2::new(zi[0], zi[1]);
        }
        let mut y = rhs[k];
        if k > 0 {
            let c = mv(&block(&lower[k]), &[rhs[k - 1].x, rhs[k - 1].y]);
            y -= V2::new(c[0], c[1]);
        }
        if k + 1 < n {
            let c = mv(&block(&upper[k]), &[rhs[k + 1].x, rhs[k + 1].y]);
            y -= V2::new(c[0], c[1]);
        }
        let x = mv(&self.inv[k], &[y.x, y.y]);
        rhs[k] = V2::new(x[0], x[1]);
        self.back_substitute(rhs);
    }

    /// Substitute outwards from the twist row: `x_i = z_i - G_i x_{i+1}` up, the mirror
    /// image down, the two chains in the two lanes.
    fn back_substitute(&self, rhs: &mut [V2]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let k = n / 2;
        let nb = n - 1 - k;
        let mut x = pair_v(rhs[k], rhs[k]);
        for t in 0..nb {
            let (i, j) = (k - 1 - t, k + 1 + t);
            let z = pair_v(rhs[i], rhs[j]);
            x = vsub(&z, &mv(&pair(self.g[i], self.g[j]), &x));
            rhs[i] = lane_v(&x, 0);
            rhs[j] = lane_v(&x, 1);
        }
        if k > nb {
            // The top's extra row (row 0 of an even order).
            let i = k - 1 - nb;
            let up = lane_v(&x, 0);
            let gx = mv(&self.g[i], &[up.x, up.y]);
            rhs[i] -= V2::new(gx[0], gx[1]);
        }
    }
}

/// Factorises and solves `A x = rhs` in place (`rhs` becomes `x`); see
/// [`Factorization::factor`] for the block layout.
pub fn solve_in_place(
    diag: &[Matrix2<f64>],
    lower: &[Matrix2<f64>],
    upper: &[Matrix2<f64>],
    rhs: &mut [V2],
    ws: &mut Factorization,
) -> Result<(), SingularPivot> {
    ws.factor_solve(diag, lower, upper, rhs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A small deterministic generator so the test needs no extra crate.
    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn block_thomas_matches_a_dense_lu_solve() {
        let mut s = 7u64;
        // Odd and even orders: the paired chains, the top's extra row, a lone twist row.
        for n in [1usize, 2, 3, 4, 10, 57, 499, 500] {
            let mut r = || lcg(&mut s);
            let mk = |r: &mut dyn FnMut() -> f64| Matrix2::new(r(), r(), r(), r());
            let mut diag = Vec::new();
            let mut lower = Vec::new();
            let mut upper = Vec::new();
            let mut b = Vec::new();
            for _ in 0..n {
                // Diagonally dominant like the mass-dominated Jacobian.
                diag.push(mk(&mut r) + Matrix2::identity() * 4.0);
                lower.push(mk(&mut r));
                upper.push(mk(&mut r));
                b.push(V2::new(r(), r()));
            }
            let mut dense = DMatrix::<f64>::zeros(2 * n, 2 * n);
            for i in 0..n {
                dense.view_mut((2 * i, 2 * i), (2, 2)).copy_from(&diag[i]);
                if i > 0 {
                    dense.view_mut((2 * i, 2 * i - 2), (2, 2)).copy_from(&lower[i]);
                }
                if i + 1 < n {
                    dense.view_mut((2 * i, 2 * i + 2), (2, 2)).copy_from(&upper[i]);
                }
            }
            let rhs = nalgebra::DVector::from_iterator(2 * n, b.iter().flat_map(|v| [v.x, v.y]));
            let x_dense = dense.lu().solve(&rhs).unwrap();
            let mut x = b.clone();
            solve_in_place(&diag, &lower, &upper, &mut x, &mut Factorization::default()).unwrap();
            // The separate factorisation and substitution (twice: the second re-uses the
            // forward couplings the first stored), against the same dense solution.
            let mut f = Factorization::default();
            f.factor(&diag, &lower, &upper).unwrap();
            let mut x2 = b.clone();
            f.solve(&lower, &upper, &mut x2);
            let mut x3 = b.clone();
            f.solve(&lower, &upper, &mut x3);
            assert_eq!(x2, x3, "n={n}: a re-solve");
            // Factorised again with another matrix of the same order: the re-solve must use
            // the new matrix's couplings, not the stored ones of the old.
            let diag2: Vec<_> = diag.iter().map(|d| d * 1.5).collect();
            f.factor(&diag2, &lower, &upper).unwrap();
            let mut x4 = b.clone();
            f.solve(&lower, &upper, &mut x4);
            let mut x5 = b.clone();
            solve_in_place(&diag2, &lower, &upper, &mut x5, &mut Factorization::default()).unwrap();
            for i in 0..n {
                assert!((x4[i] - x5[i]).amax() < 1e-13, "n={n} i={i}: a re-solve after a new factorisation");
            }
            for i in 0..n {
                // Well-conditioned (dominance 4 vs off-diagonal sums below 2): agreement to a
                // few ulps times n.
                for y in [x[i], x2[i]] {
                    assert!((y.x - x_dense[2 * i]).abs() < 1e-12, "n={n} i={i}");
                    assert!((y.y - x_dense[2 * i + 1]).abs() < 1e-12, "n={n} i={i}");
                }
            }
        }
    }

    #[test]
    fn a_singular_pivot_is_reported_with_its_row() {
        let z = Matrix2::zeros();
        let diag = vec![Matrix2::identity(), z];
        let mut b = vec![V2::new(1.0, 1.0), V2::new(1.0, 1.0)];
        let err = solve_in_place(&diag, &[z, z], &[z, z], &mut b, &mut Default::default());
        assert_eq!(err, Err(SingularPivot { row: 1 }));
        let diag = vec![Matrix2::identity(), Matrix2::identity(), z, Matrix2::identity()];
        let mut b = vec![V2::new(1.0, 1.0); 4];
        let err = solve_in_place(&diag, &[z; 4], &[z; 4], &mut b, &mut Default::default());
        assert_eq!(err, Err(SingularPivot { row: 2 }));
    }

    #[test]
    fn twisted_solve_of_a_mirror_symmetric_system_is_mirror_symmetric_bit_for_bit() {
        // Build a random system and its exact mirror image: row i <-> n-1-i, conjugated by
        // P = diag(-1, 1); L and U swap roles.
        let p = Matrix2::new(-1.0, 0.0, 0.0, 1.0);
        let mut s = 3u64;
        for n in [5usize, 9, 31] {
            let mut r = || lcg(&mut s);
            let mut diag = vec![Matrix2::zeros(); n];
            let mut lower = vec![Matrix2::zeros(); n];
            let mut upper = vec![Matrix2::zeros(); n];
            let mut b = vec![V2::zeros(); n];
            for i in 0..n / 2 {
                let j = n - 1 - i;
                diag[i] = Matrix2::new(r(), r(), r(), r()) + Matrix2::identity() * 4.0;
                diag[j] = p * diag[i] * p;
                lower[i] = Matrix2::new(r(), r(), r(), r());
                upper[i] = Matrix2::new(r(), r(), r(), r());
                upper[j] = p * lower[i] * p;
                lower[j] = p * upper[i] * p;
                b[i] = V2::new(r(), r());
                b[j] = p * b[i];
            }
            let c = n / 2;
            let d = r();
            diag[c] = Matrix2::new(4.0 + d, 0.0, 0.0, 4.0 + r());
            lower[c] = Matrix2::new(r(), r(), r(), r());
            upper[c] = p * lower[c] * p;
            b[c] = V2::new(0.0, r());
            let mut f = Factorization::default();
            let mut b2 = b.clone();
            solve_in_place(&diag, &lower, &upper, &mut b, &mut f).unwrap();
            // The re-solve with the stored factorisation is mirror-exact too.
            f.solve(&lower, &upper, &mut b2);
            for x in [&b, &b2] {
                for i in 0..n {
                    let m = p * x[n - 1 - i];
                    assert_eq!((x[i].x, x[i].y), (m.x + 0.0, m.y), "n={n} i={i}");
                }
            }
        }
    }
}
