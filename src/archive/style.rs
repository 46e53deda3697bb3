//! What both file outputs show the same way: the stretch colour map, the text of a loop
//! event, and the run properties.

use crate::topics::{key, RERUN_CRATE_VERSION, VERSION};
use cablesim_core::loops::{LoopEvent, LoopEventKind};
use cablesim_run::RunContext;

/// Colour of a cell by stretch: grey at lam = 1, blue in compression (deepest at 0), red in
/// tension (saturating at lam = 3).  Shared by the Rerun and Foxglove views.
pub fn stretch_color(lam: f64) -> [f64; 3] {
    let grey = [0.62, 0.62, 0.62];
    if lam < 1.0 {
        let t = (1.0 - lam).clamp(0.0, 1.0);
        [grey[0] * (1.0 - t) + 0.05 * t, grey[1] * (1.0 - t) + 0.25 * t, grey[2] * (1.0 - t) + 0.95 * t]
    } else {
        let t = (lam.ln() / 3f64.ln()).clamp(0.0, 1.0);
        [grey[0] * (1.0 - t) + 0.9 * t, grey[1] * (1.0 - t) + 0.1 * t, grey[2] * (1.0 - t) + 0.1 * t]
    }
}

/// [`stretch_color`] in 8 bits per channel, what both viewers draw: Rerun's colours are 8-bit,
/// and the Foxglove archive stores these same values (as `c / 255`), so the two views agree
/// exactly and the archive's colours repeat from node to node (neighbouring cells mostly
/// round to the same colour), which its compression removes almost for free.
pub fn stretch_rgb8(lam: f64) -> [u8; 3] {
    stretch_color(lam).map(|c| (c * 255.0) as u8)
}

/// The text of a loop event, as both viewers show it.
pub fn loop_event_text(e: &LoopEvent) -> String {
    let what = match e.kind {
        LoopEventKind::Formed => "formed",
        LoopEventKind::Closed => "closed",
    };
    format!(
        "loop {} {what} at step {} (t = {:.4}): S in [{:.4}, {:.4}], crossing at ({:.4}, {:.4}); {} loop(s) now",
        e.id, e.step, e.time, e.s_start, e.s_end, e.position[0], e.position[1], e.loops_now
    )
}

/// Run properties (Rerun recording properties, MCAP run metadata): the full configuration
/// (as JSON, and as the scene file that reproduces the run) and versions, in the order of
/// [`key::COMMON`].
pub fn run_properties(ctx: &RunContext) -> Vec<(&'static str, String)> {
    vec![
        (key::NAME, ctx.name.to_string()),
        (key::CONFIG, serde_json::to_string(ctx.config).expect("serialisable")),
        (key::VERSION, VERSION.to_string()),
        (key::RERUN_CRATE, RERUN_CRATE_VERSION.into()),
        (key::LOG_EVERY, ctx.log_every.to_string()),
        (key::SCENE, ctx.config.name.clone()),
        (key::SCENE_TOML, cablesim_scenes::load::to_toml(ctx.config)),
        (key::STARTED, ctx.started_unix_ns.to_string()),
        (
            key::JACOBIAN_AGE,
            match ctx.config.numerics.inner.solver {
                cablesim_core::inner::InnerSolver::Newton { jacobian_age } => jacobian_age.to_string(),
                cablesim_core::inner::InnerSolver::Rk4 { .. } => "none".to_string(),
            },
        ),
    ]
}
