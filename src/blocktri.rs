//! Block-tridiagonal solver with 2x2 blocks (twisted block Thomas algorithm), O(N).
//!
//! The Jacobian of each step's implicit system couples a node only to its two neighbours
//! (NOTES Sec. 4), so an exact Newton step costs O(N).  No pivoting: the mass term
//! `eta_1/dt^2 I` makes the matrix block diagonally dominant for tension states at moderate
//! Courant numbers, and the matrix is block SPD for pure tension at any Courant number (the
//! pressure term only adds a small antisymmetric part).  A singular pivot block is reported.

use nalgebra::Matrix2;

use crate::model::V2;

/// Reusable workspace for [`solve_in_place`]: no allocation per solve.
#[derive(Debug, Default, Clone)]
pub struct BlockTriWorkspace {
    inv_pivot: Vec<Matrix2<f64>>,
}

/// Error of the block elimination: pivot block `row` is singular (or not finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularPivot {
    /// Row (0-based, in the unknowns' numbering) whose pivot block could not be inverted.
    pub row: usize,
}

/// Solves `A x = rhs` in place (`rhs` becomes `x`) for the block-tridiagonal `A` with
/// diagonal blocks `diag[i]`, sub-diagonal blocks `lower[i]` (coupling row i to i-1,
/// `lower[0]` unused) and super-diagonal blocks `upper[i]` (row i to i+1, last unused).
///
/// Twisted factorisation: eliminate from the top and from the bottom towards the middle
/// row `k = n/2`, solve there, substitute outwards.  Same cost as the one-sided Thomas
/// algorithm, and mirror-exact: when `A` and `rhs` are the images of themselves under the
/// reflection row `i <-> n-1-i` conjugated by `diag(-1, 1)` (the mirror-symmetric pressure
/// impact), both halves perform the same floating-point operations up to exact sign flips,
/// so the solution is mirror-symmetric bit for bit.  A one-sided sweep breaks the symmetry
/// at round-off level, which the compressive instability then amplifies.
pub fn solve_in_place(
    diag: &[Matrix2<f64>],
    lower: &[Matrix2<f64>],
    upper: &[Matrix2<f64>],
    rhs: &mut [V2],
    ws: &mut BlockTriWorkspace,
) -> Result<(), SingularPivot> {
    let n = diag.len();
    debug_assert!(lower.len() == n && upper.len() == n && rhs.len() == n);
    ws.inv_pivot.resize(n, Matrix2::zeros());
    if n == 0 {
        return Ok(());
    }
    // Explicit 2x2 inverse: the same formula for a block and its mirror image (so the
    // mirror symmetry stays exact), one division, and a single finiteness test that also
    // catches a zero determinant.
    let invert = |m: Matrix2<f64>, row: usize| -> Result<Matrix2<f64>, SingularPivot> {
        let (a, b, c, d) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let r = 1.0 / (a * d - b * c);
        if r.is_finite() && r != 0.0 {
            Ok(Matrix2::new(d * r, -b * r, -c * r, a * r))
        } else {
            Err(SingularPivot { row })
        }
    };
    let k = n / 2;
    // Top part, rows 0..k: P_i = D_i - L_i P_{i-1}^{-1} U_{i-1},  y_i = b_i - L_i P_{i-1}^{-1} y_{i-1};
    // bottom part, rows n-1 down to k+1, its mirror image.  The two elimination chains are
    // independent: interleaving them lets the processor overlap their latencies (each row
    // waits on the previous row's inverse), and each chain still performs exactly the same
    // operations as alone, so the mirror exactness holds.
    let top = |i: usize, rhs: &mut [V2], inv: &mut [Matrix2<f64>]| -> Result<(), SingularPivot> {
        let mut piv = diag[i];
        if i > 0 {
            let m = lower[i] * inv[i - 1];
            piv -= m * upper[i - 1];
            let prev = rhs[i - 1];
            rhs[i] -= m * prev;
        }
        inv[i] = invert(piv, i)?;
        Ok(())
    };
    let bottom = |i: usize, rhs: &mut [V2], inv: &mut [Matrix2<f64>]| -> Result<(), SingularPivot> {
        let mut piv = diag[i];
        if i + 1 < n {
            let m = upper[i] * inv[i + 1];
            piv -= m * lower[i + 1];
            let next = rhs[i + 1];
            rhs[i] -= m * next;
        }
        inv[i] = invert(piv, i)?;
        Ok(())
    };
    let nb = n - 1 - k; // rows in the bottom part
    for j in 0..k.max(nb) {
        if j < k {
            top(j, rhs, &mut ws.inv_pivot)?;
        }
        if j < nb {
            bottom(n - 1 - j, rhs, &mut ws.inv_pivot)?;
        }
    }
    // The twist row takes both sides.
    let mut piv = diag[k];
    let mut y = rhs[k];
    if k > 0 {
        let m = lower[k] * ws.inv_pivot[k - 1];
        piv -= m * upper[k - 1];
        y -= m * rhs[k - 1];
    }
    if k + 1 < n {
        let m = upper[k] * ws.inv_pivot[k + 1];
        piv -= m * lower[k + 1];
        y -= m * rhs[k + 1];
    }
    ws.inv_pivot[k] = invert(piv, k)?;
    rhs[k] = ws.inv_pivot[k] * y;
    // Substitute outwards, up with U and down with L, interleaved likewise.
    for j in 1..=k.max(nb) {
        if j <= k {
            let i = k - j;
            let next = rhs[i + 1];
            rhs[i] = ws.inv_pivot[i] * (rhs[i] - upper[i] * next);
        }
        if j <= nb {
            let i = k + j;
            let prev = rhs[i - 1];
            rhs[i] = ws.inv_pivot[i] * (rhs[i] - lower[i] * prev);
        }
    }
    Ok(())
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
            solve_in_place(&diag, &lower, &upper, &mut x, &mut BlockTriWorkspace::default()).unwrap();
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
