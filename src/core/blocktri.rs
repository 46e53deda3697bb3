//! Block-tridiagonal solver with 2x2 blocks (twisted block Thomas algorithm), O(N).
//!
//! The Jacobian of each step's implicit system couples a node only to its two neighbours
//! (NOTES Sec. 4), so an exact Newton step costs O(N).  No pivoting: the mass term
//! `eta_1/dt^2 I` makes the matrix block diagonally dominant for tension states at moderate
//! Courant numbers, and the matrix is block SPD for pure tension at any Courant number (the
//! pressure term only adds a small antisymmetric part).  A singular pivot block is reported.
//!
//! The factorisation ([`Factorization::factor`]) and the substitutions
//! ([`Factorization::solve`]) are separate: one factorisation serves any number of
//! right-hand sides, and the kernel benchmark times the two apart.

use nalgebra::Matrix2;

use crate::core::model::V2;

/// The twisted factorisation of one block-tridiagonal matrix, and its workspace: no
/// allocation per factorisation once the size is reached.
///
/// Row `i` of the top part (`i < k`) stores the multiplier `M_i = L_i P_{i-1}^{-1}` and the
/// inverse pivot `P_i^{-1}`; the bottom part (`i > k`) stores the mirror image
/// `U_i P_{i+1}^{-1}`; the twist row `k` takes a multiplier from each side.  The back
/// substitution reads the off-diagonal blocks of the matrix itself.
#[derive(Debug, Default, Clone)]
pub struct Factorization {
    mult: Vec<Matrix2<f64>>,
    inv: Vec<Matrix2<f64>>,
    /// The twist row's multiplier from the bottom side (`mult[k]` holds the top one).
    twist_mult_bottom: Matrix2<f64>,
    /// Order of the factorised matrix (0 before the first factorisation).
    n: usize,
}

/// Error of the block elimination: pivot block `row` is singular (or not finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularPivot {
    /// Row (0-based, in the unknowns' numbering) whose pivot block could not be inverted.
    pub row: usize,
}

/// Adjugate of a 2x2 block: `inv(m) = adj(m) / det(m)`.
#[inline(always)]
fn adj(m: &Matrix2<f64>) -> Matrix2<f64> {
    Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)])
}

/// `1/det(m)`, or the singular row.  One division, and a single finiteness test that also
/// catches a zero determinant.  The same formula for a block and its mirror image (so the
/// mirror symmetry stays exact).
#[inline(always)]
fn inv_det(m: &Matrix2<f64>, row: usize) -> Result<f64, SingularPivot> {
    let r = 1.0 / (m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]);
    if r.is_finite() && r != 0.0 {
        Ok(r)
    } else {
        Err(SingularPivot { row })
    }
}

impl Factorization {
    /// Factorises the block-tridiagonal matrix with diagonal blocks `diag[i]`, sub-diagonal
    /// blocks `lower[i]` (coupling row i to i-1, `lower[0]` unused) and super-diagonal
    /// blocks `upper[i]` (row i to i+1, last unused).
    ///
    /// Twisted factorisation: eliminate from the top and from the bottom towards the middle
    /// row `k = n/2`.  Same cost as the one-sided Thomas algorithm, and mirror-exact: when
    /// the matrix is the image of itself under the reflection row `i <-> n-1-i` conjugated
    /// by `diag(-1, 1)` (the mirror-symmetric pressure impact), both halves perform the same
    /// floating-point operations up to exact sign flips, so solutions of mirror-symmetric
    /// systems are mirror-symmetric bit for bit.  A one-sided sweep breaks the symmetry at
    /// round-off level, which the compressive instability then amplifies.
    ///
    /// Each row waits on the previous row's pivot.  The pivot recursion is written
    /// `P_i = D_i - (L_i adj(P_{i-1}) U_{i-1}) / det(P_{i-1})` so that the products run in
    /// parallel with the determinant and its division, and only the division and one fused
    /// update remain on the critical path; the two elimination chains are interleaved so the
    /// processor overlaps their latencies.
    pub fn factor(
        &mut self,
        diag: &[Matrix2<f64>],
        lower: &[Matrix2<f64>],
        upper: &[Matrix2<f64>],
    ) -> Result<(), SingularPivot> {
        self.eliminate::<false>(diag, lower, upper, &mut [])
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
        self.eliminate::<true>(diag, lower, upper, rhs)?;
        self.back_substitute(lower, upper, rhs);
        Ok(())
    }

    /// The twisted elimination, with the forward elimination of `rhs` when `RHS`; leaves
    /// `rhs[k]` solved.
    ///
    /// Written with iterators over pre-split slices (top rows forward, bottom rows backward)
    /// so the loop carries no bounds checks, and the previous row's pivot and eliminated
    /// right-hand side stay in registers.
    fn eliminate<const RHS: bool>(
        &mut self,
        diag: &[Matrix2<f64>],
        lower: &[Matrix2<f64>],
        upper: &[Matrix2<f64>],
        rhs: &mut [V2],
    ) -> Result<(), SingularPivot> {
        let n = diag.len();
        assert!(lower.len() == n && upper.len() == n, "block arrays of different lengths");
        assert!(!RHS || rhs.len() == n, "right-hand side of the wrong size for this matrix");
        self.n = 0;
        self.mult.resize(n, Matrix2::zeros());
        self.inv.resize(n, Matrix2::zeros());
        if n == 0 {
            return Ok(());
        }
        let k = n / 2;
        let nb = n - 1 - k; // rows in the bottom part
                            // Rows 0..k on top, k the twist, k+1..n at the bottom.
        let (mult_top, mult_rest) = self.mult.split_at_mut(k);
        let (inv_top, inv_rest) = self.inv.split_at_mut(k);
        let (mult_twist, mult_bot) = mult_rest.split_at_mut(1);
        let (inv_twist, inv_bot) = inv_rest.split_at_mut(1);
        let (rhs_top, rhs_rest) = if RHS { rhs.split_at_mut(k) } else { (&mut [][..], &mut [][..]) };
        let (rhs_twist, rhs_bot) = if RHS { rhs_rest.split_at_mut(1) } else { (&mut [][..], &mut [][..]) };
        // Per side: the previous row's pivot, its 1/det, and its eliminated right-hand side.
        let mut top = (diag[0], 0.0, V2::zeros());
        let mut bot = (diag[n - 1], 0.0, V2::zeros());
        if k > 0 {
            top.1 = inv_det(&top.0, 0)?;
            inv_top[0] = adj(&top.0) * top.1;
            if RHS {
                top.2 = rhs_top[0];
            }
        }
        if nb > 0 {
            bot.1 = inv_det(&bot.0, n - 1)?;
            inv_bot[nb - 1] = adj(&bot.0) * bot.1;
            if RHS {
                bot.2 = rhs_bot[nb - 1];
            }
        }
        // Rows after each side's first, up to the twist (empty ranges for n <= 3).
        let top_rows = k.min(1)..k;
        let bot_rows = (k + 1).min(n - 1)..n - 1;
        let mut t_it = top_rows
            .clone()
            .zip(diag[top_rows.clone()].iter().zip(lower[top_rows.clone()].iter()))
            .zip(upper[..top_rows.len()].iter())
            .zip(mult_top[top_rows.clone()].iter_mut().zip(inv_top[top_rows.clone()].iter_mut()));
        let mut b_it = bot_rows
            .clone()
            .rev()
            .zip(diag[bot_rows.clone()].iter().rev().zip(upper[bot_rows.clone()].iter().rev()))
            .zip(lower[bot_rows.start + 1..].iter().rev())
            .zip(mult_bot[..bot_rows.len()].iter_mut().rev().zip(inv_bot[..bot_rows.len()].iter_mut().rev()));
        let mut t_rhs = rhs_top.iter_mut().skip(1);
        let mut b_rhs = rhs_bot.iter_mut().rev().skip(1);
        loop {
            let t = t_it.next();
            let b = b_it.next();
            if t.is_none() && b.is_none() {
                break;
            }
            if let Some((((i, (d, c)), c_back), (m, inv))) = t {
                row::<RHS>(&mut top, d, c, c_back, m, inv, t_rhs.next(), i)?;
            }
            if let Some((((i, (d, c)), c_back), (m, inv))) = b {
                row::<RHS>(&mut bot, d, c, c_back, m, inv, b_rhs.next(), i)?;
            }
        }
        // The twist row takes both sides.
        let mut piv = diag[k];
        let mut y = if RHS { rhs_twist[0] } else { V2::zeros() };
        if k > 0 {
            let x = lower[k] * adj(&top.0);
            let m = x * top.1;
            mult_twist[0] = m;
            piv -= (x * upper[k - 1]) * top.1;
            y -= m * top.2;
        }
        if k + 1 < n {
            let x = upper[k] * adj(&bot.0);
            let m = x * bot.1;
            self.twist_mult_bottom = m;
            piv -= (x * lower[k + 1]) * bot.1;
            y -= m * bot.2;
        }
        let r = inv_det(&piv, k)?;
        inv_twist[0] = adj(&piv) * r;
        if RHS {
            rhs_twist[0] = inv_twist[0] * y;
        }
        self.n = n;
        Ok(())
    }

    /// `x_k` from the eliminated right-hand side.
    fn solve_twist_row(&self, rhs: &mut [V2]) {
        let (n, k) = (self.n, self.n / 2);
        let mut y = rhs[k];
        if k > 0 {
            y -= self.mult[k] * rhs[k - 1];
        }
        if k + 1 < n {
            y -= self.twist_mult_bottom * rhs[k + 1];
        }
        rhs[k] = self.inv[k] * y;
    }

    /// Solves `A x = rhs` in place (`rhs` becomes `x`) with the last factorisation of `A`,
    /// whose off-diagonal blocks are passed again.  `rhs` must have one entry per block row.
    pub fn solve(&self, lower: &[Matrix2<f64>], upper: &[Matrix2<f64>], rhs: &mut [V2]) {
        let n = self.n;
        assert_eq!(rhs.len(), n, "right-hand side of the wrong size for this factorisation");
        if n == 0 {
            return;
        }
        let k = n / 2;
        let nb = n - 1 - k;
        // Forward: y_i = b_i - M_i y_{i-1} from the top, the mirror image from the bottom
        // (the same operations as in the fused elimination).
        for j in 1..k.max(nb) {
            if j < k {
                let prev = rhs[j - 1];
                rhs[j] -= self.mult[j] * prev;
            }
            if j < nb {
                let i = n - 1 - j;
                let next = rhs[i + 1];
                rhs[i] -= self.mult[i] * next;
            }
        }
        self.solve_twist_row(rhs);
        self.back_substitute(lower, upper, rhs);
    }

    /// Substitute outwards from the twist row: `x_i = P_i^{-1} (y_i - U_i x_{i+1})` up, the
    /// mirror image down (iterators over pre-split slices, the neighbour in a register).
    fn back_substitute(&self, lower: &[Matrix2<f64>], upper: &[Matrix2<f64>], rhs: &mut [V2]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let k = n / 2;
        let (top, rest) = rhs.split_at_mut(k);
        let (twist, bot) = rest.split_at_mut(1);
        let (mut up, mut down) = (twist[0], twist[0]);
        let mut t_it = top.iter_mut().rev().zip(self.inv[..k].iter().rev().zip(upper[..k].iter().rev()));
        let mut b_it = bot.iter_mut().zip(self.inv[k + 1..n].iter().zip(lower[k + 1..n].iter()));
        loop {
            let t = t_it.next();
            let b = b_it.next();
            if t.is_none() && b.is_none() {
                break;
            }
            if let Some((x, (inv, u))) = t {
                *x = inv * (*x - u * up);
                up = *x;
            }
            if let Some((x, (inv, l))) = b {
                *x = inv * (*x - l * down);
                down = *x;
            }
        }
    }
}

/// One elimination row: from the previous pivot `p` (with `r = 1/det p`) and its eliminated
/// right-hand side `y` in `state`, through the coupling blocks `c` (this row to the previous
/// one) and `c_back` (the previous row to this one).  The products `c adj(p)` and
/// `c adj(p) c_back` do not wait on the division, so only `1/det`, one scaling and one
/// subtraction sit on the chain from pivot to pivot.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row<const RHS: bool>(
    state: &mut (Matrix2<f64>, f64, V2),
    d: &Matrix2<f64>,
    c: &Matrix2<f64>,
    c_back: &Matrix2<f64>,
    mult: &mut Matrix2<f64>,
    inv: &mut Matrix2<f64>,
    b: Option<&mut V2>,
    index: usize,
) -> Result<(), SingularPivot> {
    let (p, r, y) = *state;
    let x = c * adj(&p);
    let m = x * r;
    *mult = m;
    let piv = d - (x * c_back) * r;
    let r_new = inv_det(&piv, index)?;
    *inv = adj(&piv) * r_new;
    let mut y_new = V2::zeros();
    if RHS {
        if let Some(b) = b {
            *b -= m * y;
            y_new = *b;
        }
    }
    *state = (piv, r_new, y_new);
    Ok(())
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
        for n in [1usize, 2, 3, 10, 57] {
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
            // The separate factorisation and substitution perform the same operations as
            // the fused elimination: bit-for-bit the same solution.
            let mut f = Factorization::default();
            f.factor(&diag, &lower, &upper).unwrap();
            let mut x2 = b.clone();
            f.solve(&lower, &upper, &mut x2);
            assert_eq!(x, x2, "n={n}");
            for i in 0..n {
                // Well-conditioned (dominance 4 vs off-diagonal sums below 2): agreement to a
                // few ulps times n.
                assert!((x[i].x - x_dense[2 * i]).abs() < 1e-12, "n={n} i={i}");
                assert!((x[i].y - x_dense[2 * i + 1]).abs() < 1e-12, "n={n} i={i}");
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
            solve_in_place(&diag, &lower, &upper, &mut b, &mut Default::default()).unwrap();
            for i in 0..n {
                let m = p * b[n - 1 - i];
                assert_eq!((b[i].x, b[i].y), (m.x + 0.0, m.y), "n={n} i={i}");
            }
        }
    }
}
