//! `cablesim`: the command line.  Parse, convert the flags once into validated typed
//! configurations ([`cli::convert`]), run, report ([`cli::report`]).  Exit codes: 0
//! completed, 1 diverged or failed (damaged data, a failing output), 2 bad input, 130
//! interrupted.

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    // A closed pipe (`cablesim scenes --schema | head`) ends the process quietly, as it does
    // any Unix filter, instead of a panic in `println!` (Rust ignores SIGPIPE by default).
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::args::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
