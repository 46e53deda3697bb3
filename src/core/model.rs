//! The physics: constitutive laws, viscosity, loads and boundary conditions of the
//! nondimensional cable (paper Eqs. 17–18; corrected forms in `shared/paper/NOTES.md`).
//!
//! Units: length L = 1, force EA, time L*sqrt(rho/E); the small-strain longitudinal wave
//! speed is 1 for every law here.  The equation of motion is
//!
//! ```text
//! r_tt = d/dS [ (T(lam)/lam) r_S + mu r_St ] + p(S,t) (-y_S, x_S) + s(S,t),   lam = |r_S|
//! ```
//!
//! where `s` is a body force used only by the manufactured-solution scene.

use nalgebra::Vector2;
use std::sync::Arc;

/// A 2D vector in double precision.
pub type V2 = Vector2<f64>;

/// The Mooney–Rivlin `beta` of the paper's transverse-impact validation (Sec. IV).
pub const PAPER_MOONEY_RIVLIN_BETA: f64 = 0.6;

/// Constitutive law of the string: tension `T(lam)` as a function of the stretch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case")]
pub enum Law {
    /// Hooke's law with compression allowed (paper Eq. 10): `T = lam - 1`.
    Hooke,
    /// Uniaxial incompressible Mooney–Rivlin, `beta = C1/(C1+C2)` in `[0, 1]`, scaled so that
    /// the small-strain wave speed is 1 (NOTES Sec. 2):
    /// `T = (1/3) (beta + (1-beta)/lam) (lam - 1/lam^2)`.
    MooneyRivlin {
        /// `C1 / (C1 + C2)`, in `[0, 1]`.
        beta: f64,
    },
}

impl Law {
    /// Tension `T(lam)`.
    #[inline(always)]
    pub fn tension(&self, lam: f64) -> f64 {
        match *self {
            Law::Hooke => lam - 1.0,
            Law::MooneyRivlin { beta } => {
                let il = 1.0 / lam;
                (beta + (1.0 - beta) * il) * (lam - il * il) / 3.0
            }
        }
    }

    /// `T/lam` and `dT/dlam` together: what the residual and the Jacobian need.
    #[inline(always)]
    pub fn tension_over_stretch_and_slope(&self, lam: f64) -> (f64, f64) {
        match *self {
            Law::Hooke => (1.0 - 1.0 / lam, 1.0),
            Law::MooneyRivlin { beta } => {
                let il = 1.0 / lam;
                let il3 = il * il * il;
                let a = beta + (1.0 - beta) * il;
                let t_over = a * (1.0 - il3) / 3.0;
                let slope = (beta * (1.0 + 2.0 * il3) + 3.0 * (1.0 - beta) * il3 * il) / 3.0;
                (t_over, slope)
            }
        }
    }

    /// `T/lam` alone (the squared transverse wave speed `c_T^2`).
    #[inline(always)]
    pub fn tension_over_stretch(&self, lam: f64) -> f64 {
        self.tension_over_stretch_and_slope(lam).0
    }

    /// Squared longitudinal wave speed `c_L^2 = dT/dlam`.
    #[inline(always)]
    pub fn c_l2(&self, lam: f64) -> f64 {
        self.tension_over_stretch_and_slope(lam).1
    }

    /// Squared transverse wave speed `c_T^2 = T/lam` (negative in compression).
    #[inline(always)]
    pub fn c_t2(&self, lam: f64) -> f64 {
        self.tension_over_stretch(lam)
    }

    /// Strain energy per unit reference length, `w(lam) = integral_1^lam T`, so that
    /// `E_T = integral w(lam) + |r_t|^2/2 dS` (paper Eq. 30 for Hooke).
    #[inline(always)]
    pub fn strain_energy(&self, lam: f64) -> f64 {
        match *self {
            Law::Hooke => 0.5 * (lam - 1.0) * (lam - 1.0),
            Law::MooneyRivlin { beta } => {
                let il = 1.0 / lam;
                (beta * (0.5 * lam * lam + il - 1.5) + (1.0 - beta) * (lam + 0.5 * il * il - 1.5)) / 3.0
            }
        }
    }

    /// Short name used in file names and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Law::Hooke => "hooke",
            Law::MooneyRivlin { .. } => "mooney-rivlin",
        }
    }
}

/// Motion prescribed at one end of the cable.
#[derive(Clone)]
pub enum EndMotion {
    /// Fixed in space at this position.
    Fixed(V2),
    /// Starts at `start` and moves with constant velocity `velocity` for `t > 0`
    /// (at rest for `t <= 0`: the impulsive start of the transverse impact).
    ConstantVelocity {
        /// The position for `t <= 0`.
        start: V2,
        /// The velocity for `t > 0`.
        velocity: V2,
    },
    /// Any smooth prescribed path `t -> r(t)` (used by the manufactured solution).
    Path(Arc<dyn Fn(f64) -> V2 + Send + Sync>),
    /// Free: the end node is an unknown with half a cell's mass and no tension from outside
    /// (the natural boundary condition `T = 0` of the discretisation).
    Free,
}

impl std::fmt::Debug for EndMotion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EndMotion::Fixed(p) => write!(f, "Fixed({}, {})", p.x, p.y),
            EndMotion::ConstantVelocity { start, velocity } => write!(
                f,
                "ConstantVelocity(start=({}, {}), velocity=({}, {}))",
                start.x, start.y, velocity.x, velocity.y
            ),
            EndMotion::Path(_) => write!(f, "Path(<fn>)"),
            EndMotion::Free => write!(f, "Free"),
        }
    }
}

impl EndMotion {
    /// Position of the end at time `t` (NaN for a free end, whose position is an unknown:
    /// the stepper never asks for it).
    #[inline]
    pub fn position(&self, t: f64) -> V2 {
        match self {
            EndMotion::Fixed(p) => *p,
            EndMotion::ConstantVelocity { start, velocity } => {
                if t > 0.0 {
                    start + velocity * t
                } else {
                    *start
                }
            }
            EndMotion::Path(f) => f(t),
            EndMotion::Free => V2::new(f64::NAN, f64::NAN),
        }
    }

    /// Velocity of the end at time `t` (0 for a fixed or free end; a constant-velocity end
    /// is at rest for `t <= 0`; a path by a central difference, step 1e-5 (truncation
    /// ~1e-11 for the smooth paths shipped, rounding ~1e-11)).
    pub fn velocity(&self, t: f64) -> V2 {
        match self {
            EndMotion::Fixed(_) | EndMotion::Free => V2::zeros(),
            EndMotion::ConstantVelocity { velocity, .. } => {
                if t > 0.0 {
                    *velocity
                } else {
                    V2::zeros()
                }
            }
            EndMotion::Path(f) => {
                let h = 1e-5;
                (f(t + h) - f(t - h)) / (2.0 * h)
            }
        }
    }

    /// Whether the end is free.
    pub fn is_free(&self) -> bool {
        matches!(self, EndMotion::Free)
    }

    /// Whether the end ever moves (a fixed end does no work).
    pub fn moves(&self) -> bool {
        !matches!(self, EndMotion::Fixed(_))
    }
}

/// When a load acts: the factor of its magnitude at level `level` (time `t`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum LoadProfile {
    /// On the levels `first ..= last` (paper Eq. 29: "applied for 10 time steps before it is
    /// instantaneously removed" is `first = 1, last = 10`).
    Steps {
        /// First loaded level.
        first: u64,
        /// Last loaded level.
        last: u64,
    },
    /// While `start <= t <= end`.
    Times {
        /// Start time.
        start: f64,
        /// End time.
        end: f64,
    },
    /// From 0 at `start` linearly to 1 at `end`, then 1.
    Ramp {
        /// Start time.
        start: f64,
        /// End time.
        end: f64,
    },
    /// Piecewise-linear in t between the rows (t increasing), 0 outside them.
    Table(Vec<(f64, f64)>),
    /// At every level.
    Always,
}

impl LoadProfile {
    /// The times where the factor jumps or bends (an adaptive run's steps land on them).
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            LoadProfile::Times { start, end } | LoadProfile::Ramp { start, end } => vec![*start, *end],
            LoadProfile::Table(rows) => rows.iter().map(|r| r.0).collect(),
            LoadProfile::Steps { .. } | LoadProfile::Always => Vec::new(),
        }
    }

    /// The factor at level `level`, time `t`.
    pub fn factor(&self, level: u64, t: f64) -> f64 {
        match self {
            LoadProfile::Steps { first, last } => f64::from(u8::from((*first..=*last).contains(&level))),
            LoadProfile::Times { start, end } => f64::from(u8::from(t >= *start && t <= *end)),
            LoadProfile::Ramp { start, end } => {
                if t <= *start {
                    0.0
                } else if t >= *end {
                    1.0
                } else {
                    (t - start) / (end - start)
                }
            }
            LoadProfile::Table(rows) => match rows.iter().position(|r| r.0 > t) {
                None => {
                    if rows.last().is_some_and(|r| r.0 == t) {
                        rows[rows.len() - 1].1
                    } else {
                        0.0
                    }
                }
                Some(0) => 0.0,
                Some(k) => {
                    let (a, b) = (rows[k - 1], rows[k]);
                    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
                }
            },
            LoadProfile::Always => 1.0,
        }
    }
}

/// How wide a pressure patch is.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PatchWidth {
    /// `k` cells: nodes `i` with `|i - center N| <= k` carry the full pressure (paper Eq. 29,
    /// `k = 4`: 9 nodes).  What it loads depends on the grid: the loaded length is
    /// `(2k + 1) dS`.
    Cells(usize),
    /// A half-width `w` in material length: the pressure acts on `[center - w, center + w]`
    /// of S, and node `i` carries it times the fraction of its own length, the dual cell
    /// `[S_i - dS/2, S_i + dS/2]`, that lies inside (1 inside, a fraction at the two edges).
    /// The loaded length is `2w` on every grid whose interior nodes reach the patch: the
    /// same physical load at any N.  `w = (k + 1/2) dS` gives the `Cells(k)` load exactly.
    Length(f64),
}

/// A follower-pressure patch: magnitude `magnitude` on the nodes of its width around
/// `center` (in S), scaled by its profile (paper Eq. 29 is the patch at the middle, 4 cells
/// wide, acting on the first 10 steps).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PressurePatch {
    /// Nondimensional pressure `|p|` (positive pushes along `(-y_S, x_S)`, i.e. +y for a cable
    /// lying along +x).
    pub magnitude: f64,
    /// Centre in S.
    pub center: f64,
    /// Its width.
    pub width: PatchWidth,
    /// When it acts.
    pub profile: LoadProfile,
}

/// Snaps `x` (in cells) to the nearest half cell when it is within round-off of one, so
/// that a material edge meant to fall on a dual-cell boundary (`(k + 1/2) dS`) does so
/// exactly and loads no sliver of the next node.
fn snap_half(x: f64) -> f64 {
    let h = (2.0 * x).round() / 2.0;
    if (x - h).abs() <= 1e-9 * x.abs().max(1.0) {
        h
    } else {
        x
    }
}

impl PressurePatch {
    /// The patch's extent in cells, `[a, b]` on the node index axis: nodes whose dual cells
    /// `[i - 1/2, i + 1/2]` overlap it carry load.
    fn extent(&self, cells: usize) -> (f64, f64) {
        let c = self.center * cells as f64;
        match self.width {
            PatchWidth::Cells(k) => (c - k as f64, c + k as f64),
            PatchWidth::Length(w) => (snap_half(c - w * cells as f64), snap_half(c + w * cells as f64)),
        }
    }

    /// Loaded node range `[first, last]` on a grid of `cells` cells (interior nodes only;
    /// `None` if no interior node is within reach).
    pub fn node_range(&self, cells: usize) -> Option<(usize, usize)> {
        let (a, b) = self.extent(cells);
        // Cells: |i - c N| <= k in floating point, exact for the paper's c = 1/2 (c N and k
        // are integers or halves), so odd N (middle between two nodes) works too.  Length:
        // the nodes whose dual cells overlap [a, b] by more than nothing.
        let (first, last) = match self.width {
            PatchWidth::Cells(_) => (a.ceil(), b.floor()),
            PatchWidth::Length(_) => ((a - 0.5).floor() + 1.0, (b + 0.5).ceil() - 1.0),
        };
        let (first, last) = (first.max(1.0), last.min(cells as f64 - 1.0));
        (first <= last).then_some((first as usize, last as usize))
    }

    /// The fraction of the pressure node `i` carries on a grid of `cells` cells: 1 for a
    /// `Cells` patch, the overlap of its dual cell with the patch for a `Length` one (exactly
    /// 1 for the nodes wholly inside).
    pub fn weight(&self, i: usize, cells: usize) -> f64 {
        match self.width {
            PatchWidth::Cells(_) => 1.0,
            PatchWidth::Length(_) => {
                let (a, b) = self.extent(cells);
                let x = i as f64;
                ((x + 0.5).min(b) - (x - 0.5).max(a)).clamp(0.0, 1.0)
            }
        }
    }
}

/// A smooth distributed load `p(S, t)` and body force `s(S, t)`, evaluated per node; used by
/// the manufactured-solution scene only.
pub trait Forcing: Send + Sync {
    /// Follower pressure `p(S, t)` (multiplies `(-y_S, x_S)`).
    fn pressure(&self, s: f64, t: f64) -> f64;
    /// Body force `s(S, t)` per unit reference length.
    fn body_force(&self, s: f64, t: f64) -> V2;
}

/// The complete physical model of one run.
#[derive(Clone)]
pub struct CableModel {
    /// Constitutive law.
    pub law: Law,
    /// Voigt loss coefficient `mu` (0 disables the viscous term and its cost).
    pub mu: f64,
    /// Follower pressure patches (paper Eq. 29 is one).
    pub pressure: Vec<PressurePatch>,
    /// A uniform body force per unit unstretched length (gravity), if any.
    pub gravity: Option<V2>,
    /// Optional smooth forcing (manufactured solutions).
    pub forcing: Option<Arc<dyn Forcing>>,
    /// Motion of the end at S = 0.
    pub left: EndMotion,
    /// Motion of the end at S = 1.
    pub right: EndMotion,
}

impl std::fmt::Debug for CableModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CableModel")
            .field("law", &self.law)
            .field("mu", &self.mu)
            .field("pressure", &self.pressure)
            .field("gravity", &self.gravity)
            .field("forcing", &self.forcing.as_ref().map(|_| "<fn>"))
            .field("left", &self.left)
            .field("right", &self.right)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of `f` at `x`; step 1e-5 gives a truncation error near 1e-10 for
    /// these smooth functions, well below the 1e-7 relative tolerance used below.
    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-5;
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn strain_energy_derivative_is_tension_and_tension_derivative_is_c_l2() {
        for law in [
            Law::Hooke,
            Law::MooneyRivlin { beta: 0.0 },
            Law::MooneyRivlin { beta: 0.6 },
            Law::MooneyRivlin { beta: 1.0 },
        ] {
            for &lam in &[0.3, 0.7, 1.0, 1.3, 2.1, 3.5] {
                let dw = fd(|l| law.strain_energy(l), lam);
                let dt = fd(|l| law.tension(l), lam);
                assert!((dw - law.tension(lam)).abs() < 1e-7 * (1.0 + dw.abs()), "{law:?} {lam}");
                assert!((dt - law.c_l2(lam)).abs() < 1e-7 * (1.0 + dt.abs()), "{law:?} {lam}");
                let (to, _) = law.tension_over_stretch_and_slope(lam);
                assert!((to * lam - law.tension(lam)).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn every_law_has_unit_small_strain_wave_speed_and_zero_tension_at_rest() {
        for law in [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }, Law::MooneyRivlin { beta: 0.0 }] {
            assert!((law.c_l2(1.0) - 1.0).abs() < 1e-15);
            assert_eq!(law.tension(1.0), 0.0);
            assert_eq!(law.strain_energy(1.0), 0.0);
        }
    }

    #[test]
    fn mooney_rivlin_matches_the_reference_transverse_speed() {
        // NOTES Sec. 3: beta = 0.6, lam1 = 2.148039 gives U = c_T(lam1) = 0.485418.
        let law = Law::MooneyRivlin { beta: 0.6 };
        assert!((law.c_t2(2.148039).sqrt() - 0.485418).abs() < 2e-6);
        assert!((Law::Hooke.c_t2(1.683850).sqrt() - 0.637278).abs() < 2e-6);
    }

    #[test]
    fn pressure_patch_loads_nine_nodes_centred_on_the_middle() {
        let p = PressurePatch {
            magnitude: 3000.0,
            center: 0.5,
            width: PatchWidth::Cells(4),
            profile: LoadProfile::Steps { first: 1, last: 10 },
        };
        assert_eq!(p.node_range(500), Some((246, 254)));
        // Odd N: the middle S = 0.5 lies between nodes 2 and 3 of 5 cells; k = 1 takes 2..3.
        let p1 = PressurePatch { width: PatchWidth::Cells(1), ..p.clone() };
        assert_eq!(p1.node_range(5), Some((2, 3)));
        // Off centre, clipped to the interior nodes.
        let p2 = PressurePatch { center: 0.0, width: PatchWidth::Cells(2), ..p.clone() };
        assert_eq!(p2.node_range(100), Some((1, 2)));
        assert_eq!(p.profile.factor(10, 0.0), 1.0);
        assert_eq!(p.profile.factor(11, 0.0), 0.0);
        assert_eq!(p.profile.factor(0, 0.0), 0.0);
    }

    #[test]
    fn a_patch_in_material_length_loads_the_same_length_on_every_grid() {
        let at = |w: f64| PressurePatch {
            magnitude: 1.0,
            center: 0.5,
            width: PatchWidth::Length(w),
            profile: LoadProfile::Always,
        };
        // The loaded length, sum of weights times dS, is 2w on every grid, whether the edges
        // fall on dual-cell boundaries or not (round-off only: the weights are exact
        // differences of numbers of a few cells).
        for w in [0.008, 0.009, 0.0123] {
            for n in [250usize, 333, 500, 1000, 2000, 4000] {
                let (lo, hi) = at(w).node_range(n).unwrap();
                let len: f64 = (lo..=hi).map(|i| at(w).weight(i, n)).sum::<f64>() / n as f64;
                assert!((len - 2.0 * w).abs() < 1e-12, "w {w}, N {n}: loaded length {len}");
                assert!((lo..=hi).all(|i| at(w).weight(i, n) > 0.0), "w {w}, N {n}: an unloaded end");
            }
        }
        // (k + 1/2) dS is the paper's k-cell patch exactly: the same nodes, every weight 1.
        let paper = PressurePatch { width: PatchWidth::Cells(4), ..at(0.0) };
        assert_eq!(at(0.009).node_range(500), paper.node_range(500));
        assert!((246..=254).all(|i| at(0.009).weight(i, 500) == 1.0));
        // At N = 250 the same material patch covers 4.5 cells: 3 whole nodes, 0.75 of two.
        assert_eq!(at(0.009).node_range(250), Some((123, 127)));
        assert_eq!((at(0.009).weight(123, 250), at(0.009).weight(125, 250)), (0.75, 1.0));
    }

    #[test]
    fn load_profiles_give_their_factors() {
        let ramp = LoadProfile::Ramp { start: 1.0, end: 3.0 };
        assert_eq!((ramp.factor(0, 0.5), ramp.factor(0, 2.0), ramp.factor(0, 9.0)), (0.0, 0.5, 1.0));
        let table = LoadProfile::Table(vec![(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)]);
        assert_eq!((table.factor(0, -1.0), table.factor(0, 0.5), table.factor(0, 2.0)), (0.0, 1.0, 0.0));
        assert_eq!(table.factor(0, 2.5), 0.0);
        let times = LoadProfile::Times { start: 0.1, end: 0.2 };
        assert_eq!((times.factor(0, 0.05), times.factor(0, 0.15)), (0.0, 1.0));
    }
}
