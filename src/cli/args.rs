//! The command line: flag types (clap).  Every value is checked in [`super::convert`].

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use cablesim::core::scheme::DEFAULT_RHO_INF;
use cablesim::run::{CHECKPOINT_EVERY, DEFAULT_FLUSH_EVERY};

#[derive(Parser, Debug)]
#[command(
    name = "cablesim",
    version,
    about = "Nonlinear dynamics of a 2D elastic cable (implicit 5-level scheme)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// List the built-in scenes and their files (`--schema`: the scene-file reference).
    Scenes {
        /// Print the scene-file reference (every key, its unit and valid range).
        #[arg(long)]
        schema: bool,
    },
    /// Run a scene.
    Run(Box<RunArgs>),
    /// The largest finite-time Lyapunov exponent of a scene's run (Benettin's method, twin runs
    /// renormalised every few steps) and its predictability horizon: OUT/NAME.lyapunov.json
    /// and .png.  Takes the run's scene and flags.
    Lyapunov(Box<LyapunovArgs>),
    /// Rebuild the Rerun recording of a run from its MCAP archive alone.
    Replay(ReplayArgs),
    /// Two or more archived runs in one Rerun recording: their cables overlaid, the distance
    /// of each from the first (max and L2 over the nodes, on the material coordinate, at
    /// their common times), their series side by side, their loop events on one timeline.
    Compare(CompareArgs),
    /// Validate against the exact transverse-impact solution on a ladder of grids.
    Validate(ValidateArgs),
    /// Write the paper's figures (PNG) into OUT/figures.
    Figures {
        /// Output folder (figures go to OUT/figures).
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Many-run studies: plan a study file into a folder, run it (locally or as a Slurm job
    /// array), merge the results (`docs/studies.md`).
    Study {
        #[command(subcommand)]
        what: StudyCommand,
    },
    /// Looping study of the pressure impact against viscosity (a shorthand for a study of one
    /// run per mu, planned, run and merged into OUT/sweep/).
    Sweep {
        /// Viscosities.
        #[arg(long, value_delimiter = ',', default_value = "1e-4,1.5e-4,2.5e-4,5e-4,1e-3")]
        mu: Vec<f64>,
        /// Steps of each run (default: the paper's horizon).
        #[arg(long, default_value_t = 100_000)]
        steps: u64,
        /// Output folder: the study in OUT/sweep/, the plot as OUT/sweep.png.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Growth rates of a compressed cable's transverse modes, measured against linear theory
    /// (Hooke with compression, Voigt viscosity): growth.json and growth.png.
    Growth {
        /// Cells.
        #[arg(long, default_value_t = 100)]
        cells: usize,
        /// The chord stretch the ends hold, in (0, 1).
        #[arg(long, default_value_t = 0.9)]
        lambda0: f64,
        /// Output folder for growth.json and growth.png.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Amplification factors of the integrators and the inner-iteration contraction.
    Stability {
        /// Time step of the inner-iteration report.
        #[arg(long, default_value_t = 5e-4)]
        dt: f64,
        /// Cells of the inner-iteration report.
        #[arg(long, default_value_t = 500)]
        cells: usize,
        /// Viscosity (the table uses mu/dt).
        #[arg(long, default_value_t = 2.5e-4)]
        mu: f64,
        /// Pinned pseudo-time step to examine (the paper's).
        #[arg(long, default_value_t = 1.25e-7)]
        dt_star: f64,
        /// Output folder for stability.json and stability.png.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Benchmarks: work-precision study, throughput, kernel micro-benchmarks, peer rows.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Print what an MCAP archive holds and a residual-convergence report.
    Inspect {
        /// The archive.
        file: PathBuf,
    },
    /// Continue a run from its MCAP archive (e.g. of a killed run): from the archive's last
    /// checkpoint, with the scene stored in it, bit for bit what the run would have computed;
    /// the run's archive, recording and summary are rewritten whole.
    Resume(ResumeArgs),
    /// Finish an unfinished or damaged MCAP archive: read it up to its last complete record
    /// or chunk and write a finished, indexed copy with an outcome entry saying where and why
    /// it was cut.
    Recover(RecoverArgs),
}

#[derive(Args, Debug)]
pub struct ResumeArgs {
    /// The run's archive (`OUT/NAME.mcap`); the recording and the summary are written beside
    /// it (`NAME.rrd`, `NAME.summary.json`).
    pub file: PathBuf,
    /// No human summary on standard output, no progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Do not write the recording (`NAME.rrd`).
    #[arg(long)]
    pub no_rrd: bool,
    /// Close an MCAP chunk and write the wall-time checkpoint beside the archive at least
    /// every SECONDS of wall time (0.01 ..= 3600): what a killed run loses at most, about.
    #[arg(long, default_value_t = DEFAULT_FLUSH_EVERY.as_secs_f64(), value_name = "SECONDS")]
    pub flush_every: f64,
    /// A restart checkpoint every STEPS steps as well (default: the run's own cadence).
    #[arg(long, value_name = "STEPS")]
    pub checkpoint_every: Option<u64>,
}

#[derive(Args, Debug)]
pub struct RecoverArgs {
    /// The archive (e.g. of a killed run).
    pub file: PathBuf,
    /// The finished archive to write (default: FILE's stem with `.recovered.mcap`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Cells of the rungs.
    #[arg(long, value_delimiter = ',', default_value = "125,250,500,1000,2000")]
    pub cells: Vec<usize>,
    /// End speeds.
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1")]
    pub speeds: Vec<f64>,
    /// Courant number dt/dS.
    #[arg(long, default_value_t = 0.25)]
    pub courant: f64,
    /// Viscosity on the first rung (scaled with dS unless --fixed-mu).
    #[arg(long, default_value_t = 1e-3)]
    pub mu: f64,
    /// Keep mu fixed on every rung (the errors then stall at the viscous model error).
    #[arg(long)]
    pub fixed_mu: bool,
    /// Time integrator.
    #[arg(long, value_enum, default_value = "paper")]
    pub scheme: SchemeArg,
    /// Generalized-alpha spectral radius at infinity.
    #[arg(long, default_value_t = DEFAULT_RHO_INF)]
    pub rho_inf: f64,
    /// Output folder for validate.json and validate.png.
    #[arg(long, default_value = "recordings")]
    pub out: PathBuf,
}

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Error against wall time for every scheme x inner solver (transverse impact, MMS).
    WorkPrecision {
        /// The full profile (minutes) instead of the short one (seconds, for CI).
        #[arg(long)]
        full: bool,
        /// Output folder for work_precision.json and the PNGs.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// The paper's run per inner solver, logging off and default.
    Throughput {
        /// Steps (the paper's 100,000 by default).
        #[arg(long, default_value_t = 100_000)]
        steps: u64,
        /// Repeats (median).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Output folder (the logged runs' files go to a temporary folder).
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Micro-benchmarks of the hot kernels on a state of the paper's run.
    Kernels {
        /// Steps of the paper's run before timing (4093: second interaction, loops alive).
        #[arg(long, default_value_t = 4093)]
        steps_before: u64,
    },
    /// Hooke transverse-impact rows for the peer comparison (bench/peers/compare.py).
    Peer {
        /// Cells.
        #[arg(long, value_delimiter = ',', default_value = "25,50,100,200,400,800,1600")]
        cells: Vec<usize>,
        /// End speed.
        #[arg(long, default_value_t = 0.5)]
        speed: f64,
        /// Comparison time.
        #[arg(long, default_value_t = 0.4)]
        t_end: f64,
        /// Repeats (median).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Newton tolerance (position-equivalent residual; 1e-15 ..= 1e-3).  The default 1e-7
        /// moves the L1 errors of the rows by at most 0.11 % against a 1e-10 solve.
        #[arg(long, default_value_t = 1e-7)]
        tol: f64,
        /// JSON output.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The MCAP archives written by `cablesim run` (the first is the reference).
    #[arg(required = true, num_args = 2..)]
    pub files: Vec<PathBuf>,
    /// The recording to write (default: OUT/<A>-vs-<B>.compare.rrd after the first two
    /// runs' names, in `recordings`); the report goes beside it as .json.
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// The distance, cable lengths (largest over the nodes), whose first crossing is
    /// reported and marked on the timeline.
    #[arg(long, default_value_t = 1e-2)]
    pub threshold: f64,
    /// Compare runs of different problems too (another law, initial shape, load list): the
    /// keys in which they differ are listed.
    #[arg(long)]
    pub any_scene: bool,
    /// Compare from this time on (the steps, shapes and events before it are skipped).
    #[arg(long, default_value_t = 0.0)]
    pub from: f64,
    /// Compare up to this time (reading each archive stops there).
    #[arg(long)]
    pub until: Option<f64>,
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The MCAP archive written by `cablesim run`.
    pub file: PathBuf,
    /// The recording to write (default: the archive's path with `.replay.rrd`).
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Do not write a file (stream only).
    #[arg(long)]
    pub no_rrd: bool,
    /// Also stream to a spawned Rerun viewer.
    #[arg(long)]
    pub spawn: bool,
    /// The address the spawned viewer listens on: 127.0.0.1 (this machine only) unless
    /// given; 0.0.0.0 or :: shares the live run with the network, on purpose.
    #[arg(long, requires = "spawn", value_name = "IP")]
    pub bind: Option<std::net::IpAddr>,
    /// Also stream to a Rerun viewer at this URL.
    #[arg(long)]
    pub connect: Option<String>,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum LawArg {
    Hooke,
    MooneyRivlin,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum SchemeArg {
    Paper,
    GeneralizedAlpha,
    Leapfrog,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum CompressionArg {
    Lz4,
    Zstd,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum InnerArg {
    Rk4,
    Newton,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// A scene file (`.toml`, see `cablesim scenes --schema`) or a built-in scene's name
    /// (see `cablesim scenes`).
    pub scene: String,
    /// Override any key of the scene: `--set cable.mu=1e-3`, `--set loads.pressure.0.center=0.3`
    /// (repeatable; applied before the shorthand flags below).
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub sets: Vec<String>,
    /// Print the fully resolved scene as TOML (a scene file that reproduces the run) and exit.
    #[arg(long)]
    pub print_scene: bool,
    /// Number of cells N.
    #[arg(long)]
    pub cells: Option<usize>,
    /// Time step.
    #[arg(long, conflicts_with = "courant")]
    pub dt: Option<f64>,
    /// Time step as a fraction of the leapfrog's stability limit at the start (wave speeds,
    /// viscosity and pressure of the first step; dS/1 for an inviscid cable at rest), for
    /// any scheme; the horizon is kept.
    #[arg(long)]
    pub courant: Option<f64>,
    /// Simulated duration (rounded to whole steps).
    #[arg(long, conflicts_with = "steps")]
    pub t_end: Option<f64>,
    /// Number of steps.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Voigt loss coefficient mu.
    #[arg(long)]
    pub mu: Option<f64>,
    /// Constitutive law.
    #[arg(long, value_enum)]
    pub law: Option<LawArg>,
    /// Mooney–Rivlin beta (with --law mooney-rivlin).
    #[arg(long)]
    pub beta: Option<f64>,
    /// End speed of the transverse impact.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Pressure magnitude |p| (pressure-impact) or amplitude (mms).
    #[arg(long)]
    pub pressure: Option<f64>,
    /// Pressure patch half-width k in cells (pressure-impact).
    #[arg(long)]
    pub pressure_half_width: Option<usize>,
    /// Pressure duration n in steps (pressure-impact).
    #[arg(long)]
    pub pressure_steps: Option<u64>,
    /// Inner solver.
    #[arg(long, value_enum)]
    pub inner: Option<InnerArg>,
    /// Time integrator: the paper's 5-level formula, generalized-alpha, or the explicit
    /// leapfrog (no inner solver; stopped if dt exceeds its stability limit).
    #[arg(long, value_enum)]
    pub scheme: Option<SchemeArg>,
    /// Generalized-alpha spectral radius at infinity, 0..=1 (default 0.8).
    #[arg(long)]
    pub rho_inf: Option<f64>,
    /// Inner tolerance on the position-equivalent residual.
    #[arg(long)]
    pub tol: Option<f64>,
    /// Inner iteration cap.
    #[arg(long)]
    pub max_inner: Option<u32>,
    /// Newton only: steps a factorised Newton matrix is reused for (default 20; 0: the
    /// exact Jacobian at every iterate, Newton's method proper).
    #[arg(long)]
    pub jacobian_age: Option<u32>,
    /// Pin the pseudo-time step of the RK inner solver (paper: 1.25e-7).
    #[arg(long)]
    pub dt_star: Option<f64>,
    /// RK stage coefficients a1,a2,a3,a4 (default Jameson's 0.25,0.3333,0.5,1).
    #[arg(long, value_delimiter = ',')]
    pub rk_alpha: Option<Vec<f64>>,
    /// Turn loop (self-intersection) detection off.
    #[arg(long)]
    pub no_loops: bool,
    /// Output folder.
    #[arg(long, default_value = "recordings")]
    pub out: PathBuf,
    /// Run name (file stem); derived from scene and overrides by default.
    #[arg(long)]
    pub name: Option<String>,
    /// Also write the summary JSON here (it is always written to OUT/NAME.summary.json).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// No human summary on standard output.
    #[arg(long)]
    pub quiet: bool,
    /// Do not write OUT/NAME.rrd.
    #[arg(long)]
    pub no_rrd: bool,
    /// Do not write OUT/NAME.mcap.
    #[arg(long)]
    pub no_mcap: bool,
    /// Compression of the archive's chunks (default: the scene's `outputs.mcap_compression`,
    /// lz4 unless it says otherwise; zstd: a smaller file, more CPU).
    #[arg(long, value_enum)]
    pub mcap_compression: Option<CompressionArg>,
    /// Also stream to a spawned Rerun viewer (needs `rerun` on PATH).
    #[arg(long)]
    pub spawn: bool,
    /// The address the spawned viewer listens on: 127.0.0.1 (this machine only) unless
    /// given; 0.0.0.0 or :: shares the live run with the network, on purpose.
    #[arg(long, requires = "spawn", value_name = "IP")]
    pub bind: Option<std::net::IpAddr>,
    /// Also stream to a Rerun viewer at this URL (rerun+http://HOST:PORT/proxy).
    #[arg(long)]
    pub connect: Option<String>,
    /// Log the cable shape every K steps (scalar series and events are never decimated;
    /// default: the scene's `outputs.log_every`, 50 unless it says otherwise).
    #[arg(long)]
    pub log_every: Option<u64>,
    /// Close an MCAP chunk and write the wall-time checkpoint beside the archive at least
    /// every SECONDS of wall time (0.01 ..= 3600): what a killed run loses at most, about.
    #[arg(long, default_value_t = DEFAULT_FLUSH_EVERY.as_secs_f64(), value_name = "SECONDS")]
    pub flush_every: f64,
    /// A restart checkpoint (`cablesim resume` continues from the last one) every STEPS steps,
    /// besides the start and the end (1 ..= 10^12); the last flushed step's is kept beside
    /// the archive.
    #[arg(long, default_value_t = CHECKPOINT_EVERY, value_name = "STEPS")]
    pub checkpoint_every: u64,
}

#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Plan a study: write DIR/manifest.jsonl (one fully resolved run per line) and a copy of
    /// the study file.  Planning twice gives the same manifest.
    Plan {
        /// The study file (TOML, see docs/studies.md).
        file: PathBuf,
        /// The study folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the runs of a planned study that are not published yet.
    Run {
        /// The study folder.
        dir: PathBuf,
        /// Runs at once (default: the cores of this machine).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only the run of this manifest index (0-based; a Slurm array task's id).
        #[arg(long, conflicts_with = "shard")]
        index: Option<usize>,
        /// Only shard I of N (0-based): the runs whose index is I modulo N.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// No progress bar and no line per run.
        #[arg(long)]
        quiet: bool,
    },
    /// The convergence of every merged statistic along one varied key (the grid, in a
    /// refinement study): trend, verdict and Richardson limit, into DIR/merged/convergence.json.
    Converge {
        /// The study folder (merged).
        dir: PathBuf,
        /// The varied key the levels are along, e.g. cable.cells.
        #[arg(long)]
        along: String,
        /// The levels refine as the key decreases (numerics.dt), not as it increases.
        #[arg(long)]
        decreasing: bool,
        /// Quantities to print (default: the per-window loop probability and count).
        #[arg(long, value_delimiter = ',')]
        show: Vec<String>,
    },
    /// Write a Slurm job-array script (one task per run) and a merge script into DIR/slurm/;
    /// with --submit, submit both (the merge after the array, --dependency=afterany).
    Slurm {
        /// The study folder.
        dir: PathBuf,
        /// Partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (Slurm syntax, e.g. 00:10:00).
        #[arg(long)]
        time: Option<String>,
        /// Memory per task (e.g. 1G).
        #[arg(long)]
        mem: Option<String>,
        /// Array tasks running at once (the array's %K).
        #[arg(long)]
        max_parallel: Option<usize>,
        /// Array tasks (default: one per run, at most 1000; fewer tasks run shards).
        #[arg(long)]
        tasks: Option<usize>,
        /// Submit with sbatch and print the job ids.
        #[arg(long)]
        submit: bool,
    },
    /// Merge a study folder: table (Parquet, CSV), failures, statistics, plots in DIR/merged/.
    Merge {
        /// The study folder.
        dir: PathBuf,
    },
    /// One Rerun recording of the ensemble: per point (a tab each), every replica's cable at
    /// once with the mean shape, the loops each replica formed, the ensemble's mean and 95 %
    /// interval over time and, once merged, the per-window statistics with their intervals.
    View {
        /// The study folder (its runs with their archives).
        dir: PathBuf,
        /// The recording to write (default: DIR/merged/ensemble.rrd).
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Nodes per replica's strip in the fan, at most (2 ..= 100000; the mean keeps all).
        #[arg(long, default_value_t = 256)]
        max_nodes: usize,
        /// Draw every K-th logged shape (1 ..= 100000).
        #[arg(long, default_value_t = 1)]
        every: usize,
    },
}

/// `cablesim lyapunov`: the run's scene and flags, and the measurement's.
#[derive(Debug, clap::Args)]
pub struct LyapunovArgs {
    /// The run.
    #[command(flatten)]
    pub run: RunArgs,
    /// The free twin's displacement, cable lengths (max-norm over the nodes): the horizon's
    /// start.
    #[arg(long, default_value_t = 1e-12)]
    pub eps: f64,
    /// The renormalised twin's displacement (the exponent's): far above the inner tolerance,
    /// far below nonlinearity.
    #[arg(long, default_value_t = 1e-7)]
    pub tangent_eps: f64,
    /// Steps between renormalisations of the twin.
    #[arg(long, default_value_t = 10)]
    pub every: u64,
    /// The free twin's separation that ends the predictability horizon, cable lengths.
    #[arg(long, default_value_t = 1e-2)]
    pub horizon_of: f64,
}
