//! `cablesim`: the command line.  Parse, convert the flags once into validated typed
//! configurations ([`cli::convert`]), run, report ([`cli::report`]).  Exit codes: 0
//! completed, 1 diverged or failed (damaged data, a failing output), 2 bad input, 130
//! interrupted.

use std::process::ExitCode;

use clap::Parser;

mod cli;

/// glibc's allocator keeps what the output threads free for their next allocations
/// instead of handing it back to the kernel at once.
///
/// By default a freed block over the (dynamic) mmap threshold is unmapped, and the top of a
/// thread's arena is trimmed (`MADV_DONTNEED`) once it exceeds twice that: the Rerun SDK's
/// file writer allocates and frees a fresh encoding buffer of up to a few MB per chunk, so
/// every chunk was faulted in again page by page (most of the page faults of the leapfrog's
/// main job: `bench/results/`, "allocator thresholds").  A fixed mmap threshold of 32 MB
/// (glibc's largest default) and a trim threshold of 128 MB keep those pages: the process
/// holds at most that much more memory it no longer uses, per arena.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets the allocator's parameters; called before any thread
    // starts.  A refused value (it returns 0) leaves glibc's default, which is correct too.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 << 20);
    }
}

fn main() -> ExitCode {
    // A closed pipe (`cablesim scenes --schema | head`) ends the process quietly, as it does
    // any Unix filter, instead of a panic in `println!` (Rust ignores SIGPIPE by default).
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    keep_freed_memory();
    let args = cli::args::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
