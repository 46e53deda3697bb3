//! What a scene produces to run: the [`Scenario`], its optional [`Reference`] solution, and
//! the error norms against a reference (one definition each, used by the runner's error
//! series, `validate`, `bench`, the tests and the examples).

use std::any::Any;
use std::sync::Arc;

use cablesim_core::model::V2;
use cablesim_core::stepper::Problem;

/// A solution to compare against (exact or manufactured).
pub trait Reference: Send + Sync + Any {
    /// Position of material point `s` at time `t`.
    fn position(&self, s: f64, t: f64) -> V2;
    /// Short description for logs and summaries.
    fn describe(&self) -> String;
    /// A label for viewers.
    fn describe_short(&self) -> String {
        "reference".to_string()
    }
    /// The concrete solution, for the figures only one kind of reference has (the transverse
    /// impact's stretch, angle and kink errors).
    fn as_any(&self) -> &dyn Any;
}

/// A ready-to-run scene.
#[derive(Clone)]
pub struct Scenario {
    /// The discrete problem.
    pub problem: Problem,
    /// Steps to take.
    pub steps: u64,
    /// Reference solution, where the scene has one.
    pub reference: Option<Arc<dyn Reference>>,
    /// How the static start was reached, for a scene with `[initial.equilibrium]`.
    pub equilibrium: Option<cablesim_core::equilibrium::Equilibrium>,
}

/// Material coordinate of node `i` of `n` cells.
#[inline]
fn node_s(i: usize, n: usize) -> f64 {
    i as f64 / n as f64
}

/// L1 profile error `int |r - r_ref| dS` of the nodes `p` (node i at S = i/N) at time `t`,
/// by the trapezoid rule.
pub fn l1_error(reference: &dyn Reference, p: &[V2], t: f64) -> f64 {
    let n = p.len() - 1;
    let mut l1 = 0.0;
    for (i, q) in p.iter().enumerate() {
        let w = if i == 0 || i == n { 0.5 } else { 1.0 };
        l1 += w * (q - reference.position(node_s(i, n), t)).norm();
    }
    l1 / n as f64
}

/// Max-norm position error `max_i max(|x_i - x_ref|, |y_i - y_ref|)` at time `t`.
pub fn max_error(reference: &dyn Reference, p: &[V2], t: f64) -> f64 {
    let n = p.len() - 1;
    p.iter().enumerate().map(|(i, q)| (q - reference.position(node_s(i, n), t)).amax()).fold(0.0, f64::max)
}

/// A straight, unstretched cable from (0,0) to (1,0) at rest.
pub fn straight_at_rest(cells: usize) -> Vec<V2> {
    (0..=cells).map(|i| V2::new(i as f64 / cells as f64, 0.0)).collect()
}

/// A straight, unstretched cable from (-1/2, 0) to (1/2, 0) at rest, written so that node
/// `N - i` is the exact floating-point mirror `x -> -x` of node `i`.
pub fn straight_at_rest_centred(cells: usize) -> Vec<V2> {
    let half = cells as f64 / 2.0;
    (0..=cells).map(|i| V2::new((i as f64 - half) / cells as f64, 0.0)).collect()
}
