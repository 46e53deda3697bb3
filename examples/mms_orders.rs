//! Prints the observed orders of the scheme on the manufactured solution, for both laws and
//! both inner solvers: time refinement at a fine fixed grid, space refinement at a small dt.
//!
//! `cargo run --release -p cablesim-scenes --example mms_orders`

use cablesim_core::inner::rk::JAMESON_RK4;
use cablesim_core::inner::{InnerOptions, InnerSolver, PseudoStep};
use cablesim_core::model::Law;
use cablesim_core::stepper::Stepper;
use cablesim_scenes::mms::{self, Manufactured};
use cablesim_scenes::Reference;

fn error(m: Manufactured, inner: InnerOptions, cells: usize, dt: f64, t_end: f64) -> (f64, f64) {
    let steps = (t_end / dt).round() as u64;
    let sc = mms::scenario(m, cells, dt, steps);
    let mut s = Stepper::new(sc.problem, inner, false).expect("the manufactured problem is valid");
    let t0 = std::time::Instant::now();
    for _ in 0..steps {
        if let Err(e) = s.step() {
            eprintln!("{e}");
            return (f64::NAN, 0.0);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let t = s.time();
    let e = s
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| (p - m.position(i as f64 / cells as f64, t)).amax())
        .fold(0.0, f64::max);
    (e, wall)
}

fn main() {
    let newton = InnerOptions { solver: InnerSolver::NEWTON, tol: 1e-14, max_iter: 50 };
    let rk = InnerOptions {
        solver: InnerSolver::Rk4 { alpha: JAMESON_RK4, dt_star: PseudoStep::Auto },
        tol: 1e-14,
        max_iter: 2000,
    };
    for law in [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }] {
        let m = Manufactured::new(law, 1e-2, 0.5);
        for (name, inner) in [("newton", newton), ("rk4", rk)] {
            println!("\n{} / {name}: time refinement, 2000 cells, t = 0.5", law.name());
            println!("{:>10} {:>13} {:>7} {:>9}", "dt", "max error", "order", "wall s");
            let mut prev: Option<f64> = None;
            for k in [40.0, 80.0, 160.0, 320.0] {
                let (e, w) = error(m, inner, 2000, 1.0 / k, 0.5);
                let o = prev.map(|p| format!("{:.3}", (p / e).log2())).unwrap_or_default();
                println!("{:>10.3e} {e:>13.5e} {o:>7} {w:>9.3}", 1.0 / k);
                prev = Some(e);
            }
        }
        println!("\n{} / newton: space refinement, dt = 1e-3, t = 0.5", law.name());
        println!("{:>10} {:>13} {:>7}", "cells", "max error", "order");
        let mut prev: Option<f64> = None;
        for n in [20usize, 40, 80, 160, 320] {
            let (e, _) = error(m, newton, n, 1e-3, 0.5);
            let o = prev.map(|p| format!("{:.3}", (p / e).log2())).unwrap_or_default();
            println!("{n:>10} {e:>13.5e} {o:>7}");
            prev = Some(e);
        }
    }
}
