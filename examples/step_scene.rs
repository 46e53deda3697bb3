//! Embedding the solver in another program: read a scene (a file or a built-in name), build
//! its problem, step it and print what a caller would look at, with only the `cablesim-core`
//! and `cablesim-scenes` crates (no Rerun, MCAP, Parquet or plotting in the build).
//!
//! ```sh
//! cargo run --release -p cablesim-scenes --example step_scene -- pressure-impact 2000
//! cargo run --release -p cablesim-scenes --example step_scene -- examples/scenes/whip.toml
//! ```

use std::path::Path;
use std::process::ExitCode;

use cablesim_scenes::prelude::*;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "pressure-impact".to_string());
    let scene = if Path::new(&which).exists() {
        load::read(Path::new(&which), &[])?
    } else {
        Scene::builtin(&which)?
    };
    let steps = match args.next() {
        Some(s) => s.parse::<u64>().map_err(|e| format!("steps {s:?}: {e}"))?,
        None => scene.numerics.steps,
    }
    .min(scene.numerics.steps);

    // The scene's validation and construction: only the physics it uses is built.
    let scenario = build(&scene)?;
    let mut stepper = Stepper::new(scenario.problem, scene.numerics.inner, scene.outputs.loops)?;
    let e0 = stepper.initial_energy().total;
    println!(
        "{}: {} cells, dt = {:e}, {} of {} steps",
        scene.name,
        stepper.cells(),
        stepper.dt(),
        steps,
        scene.numerics.steps
    );
    println!(
        "{:>8} {:>10} {:>9} {:>9} {:>10} {:>6} {:>5}",
        "step", "t", "lam min", "lam max", "E_T", "inner", "loops"
    );
    let every = (steps / 10).max(1);
    for _ in 0..steps {
        let s = stepper.step()?;
        if s.step % every == 0 || s.step == steps {
            println!(
                "{:>8} {:>10.5} {:>9.4} {:>9.4} {:>10.5} {:>6} {:>5}",
                s.step, s.time, s.lambda_min, s.lambda_max, s.energy.total, s.inner_iterations, s.loops
            );
        }
    }
    let e = stepper.energy();
    println!(
        "E_T(0) = {e0:.6}, E_T = {:.6}, dissipated {:.6}, pressure work {:.6}, budget error {:.3e}",
        e.total, e.dissipated, e.pressure_work, e.budget_error
    );
    Ok(())
}
