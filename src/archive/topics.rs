//! Names shared by the writers and the readers, defined once: MCAP topics and schemas, the
//! run metadata record and its keys (also the Rerun recording properties), versions.

/// Full state of a logged step (`cablesim.CableState`).
pub const STATE: &str = "/cable/state";
/// Restart checkpoint: a state with its older levels (`cablesim.CableState`).
pub const CHECKPOINT: &str = "/cable/checkpoint";
/// Foxglove 3D scene of the cable (`foxglove.SceneUpdate`).
pub const SCENE: &str = "/cable/scene";
/// Every step's figures (`cablesim.StepDiagnostics`).
pub const DIAGNOSTICS: &str = "/diagnostics";
/// Every inner iteration's residual (`cablesim.InnerResidual`).
pub const RESIDUAL: &str = "/solver/residual";
/// Loop events (`cablesim.LoopEvent`).
pub const LOOP_EVENTS: &str = "/loops/events";
/// Text log: loop events and the run's outcome (`foxglove.Log`).
pub const EVENTS: &str = "/events";

/// Schema names.
pub mod schema {
    /// `cablesim.CableState`.
    pub const CABLE_STATE: &str = "cablesim.CableState";
    /// `cablesim.StepDiagnostics`.
    pub const STEP_DIAGNOSTICS: &str = "cablesim.StepDiagnostics";
    /// `cablesim.InnerResidual`.
    pub const INNER_RESIDUAL: &str = "cablesim.InnerResidual";
    /// `cablesim.LoopEvent`.
    pub const LOOP_EVENT: &str = "cablesim.LoopEvent";
    /// `foxglove.SceneUpdate`.
    pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
    /// `foxglove.Log`.
    pub const LOG: &str = "foxglove.Log";
}

/// The run metadata record of the archive.
pub const RUN_METADATA: &str = "cablesim.run";
/// The outcome metadata record, the archive's last record before its summary (keys in
/// [`outcome_key`]; `recover` appends another with its note: the last one counts).  Absent from an archive cut before its run ended, and from archives of
/// format 1, whose outcome is only the text of the outcome entry on [`EVENTS`].
pub const OUTCOME_METADATA: &str = "cablesim.outcome";
/// The archive format this build writes, in the run metadata's [`key::FORMAT_VERSION`]:
///
/// * 1 (no `format_version` key): every archive before the key, whatever else it lacks
///   (each later addition is read with its own default: [`key::STARTED`],
///   [`key::LOG_TIME_BASE`], [`key::JACOBIAN_AGE`], checkpoints' restart state);
/// * 2: the run's outcome as a typed record ([`OUTCOME_METADATA`]).
///
/// A reader reads every format up to its own and refuses a newer one.
pub const ARCHIVE_FORMAT: u32 = 2;
/// The `name` of the outcome entries on [`EVENTS`] (loop events use [`LOOPS_LOG_NAME`]).
pub const OUTCOME_LOG_NAME: &str = "cablesim";
/// The `name` of the loop-event entries on [`EVENTS`].
pub const LOOPS_LOG_NAME: &str = "cablesim.loops";
/// Rerun application id, and the recording-property archetype name.
pub const APPLICATION_ID: &str = "cablesim";

/// Keys of the [`OUTCOME_METADATA`] record.
pub mod outcome_key {
    /// How the run ended: `completed`, `diverged`, `interrupted` or `output-failed`.
    pub const STATUS: &str = "status";
    /// Steps accepted.
    pub const STEPS: &str = "steps";
    /// Simulated time of the last accepted level.
    pub const TIME: &str = "time";
    /// What stopped it (empty for a completed run).
    pub const ERROR: &str = "error";
}

/// Keys of the run properties (Rerun recording properties and MCAP run metadata).
pub mod key {
    /// Run name.
    pub const NAME: &str = "name";
    /// The configuration as JSON.
    pub const CONFIG: &str = "config";
    /// cablesim version.
    pub const VERSION: &str = "cablesim_version";
    /// Version of the rerun crate.
    pub const RERUN_CRATE: &str = "rerun_crate";
    /// Shape decimation.
    pub const LOG_EVERY: &str = "log_every";
    /// Scene name.
    pub const SCENE: &str = "scene";
    /// The resolved scene as a TOML scene file (it reproduces the run).
    pub const SCENE_TOML: &str = "scene_toml";
    /// Wall-clock start of the run, ns since the Unix epoch (the Rerun recording's start
    /// time; archived so that a replay has it).
    pub const STARTED: &str = "started_unix_ns";
    /// The Newton matrix's lag the run used (`numerics.jacobian_age`, resolved).  An
    /// archive without it was written before the lag existed: its Newton runs used the exact
    /// Jacobian, which a scene without the key would no longer mean (unless its checkpoints
    /// carry a Newton matrix: the builds 7d3197e..b2543cd lagged it by the default before
    /// they archived this key).
    pub const JACOBIAN_AGE: &str = "newton_jacobian_age";
    /// MCAP only: the archive format ([`super::ARCHIVE_FORMAT`]; absent in format 1).
    pub const FORMAT_VERSION: &str = "format_version";
    /// MCAP only: the mcap crate's version.
    pub const MCAP_CRATE: &str = "mcap_crate";
    /// MCAP only: steps between restart checkpoints (besides the start and the end;
    /// archives of earlier builds also hold one at every flushed step).
    pub const CHECKPOINT_EVERY: &str = "checkpoint_every";
    /// MCAP only: steps planned.
    pub const STEPS_PLANNED: &str = "steps_planned";
    /// MCAP only: a resumed run's archive: the checkpoint step it continued from, and the
    /// archive it was read from.
    pub const RESUMED_FROM: &str = "resumed_from_step";
    /// MCAP only: what every message's log time is offset by, ns since the Unix epoch (the
    /// run's `started_unix_ns`): log time = this + simulated time in ns.  Archives written before
    /// it was archived have log time = simulated time (read as a base of 0).
    pub const LOG_TIME_BASE: &str = "log_time_base_ns";
    /// MCAP only: the reference solution, where the scene has one.
    pub const REFERENCE: &str = "reference";
    /// The keys both files carry, in order.
    pub const COMMON: [&str; 8] = [NAME, CONFIG, VERSION, RERUN_CRATE, LOG_EVERY, SCENE, SCENE_TOML, STARTED];
}

/// Version of the rerun crate the recordings are written with.
pub const RERUN_CRATE_VERSION: &str = "0.36.3";
/// Version of the mcap crate the archives are written with.
pub const MCAP_CRATE_VERSION: &str = "0.25";
/// cablesim's version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
