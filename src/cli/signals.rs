//! The stop flag of a run or a study: set by SIGINT (Ctrl-C), SIGTERM (a scheduler's
//! cancel, `timeout`) and SIGHUP (a closed terminal); the run loop reads it between steps
//! and ends the run as interrupted, with its files finished and resumable.
//!
//! A plain signal handler storing into a static atomic (async-signal-safe), not the `ctrlc`
//! crate, which starts a thread of its own at installation to run its closure: for setting
//! a flag a thread's start and exit are wasted, and a short run (the peer benchmark's runs
//! last milliseconds as a process) pays them at every start.

use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;

static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_stop(_signal: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// Installs the handler (again, harmlessly, for a second run in one process) and returns the
/// flag it sets.
#[cfg(unix)]
pub fn stop_flag() -> anyhow::Result<&'static AtomicBool> {
    for (signal, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM"), (libc::SIGHUP, "SIGHUP")] {
        // SAFETY: a zeroed `sigaction` is a valid value (empty mask, no flags) before the
        // fields are set; the handler only stores into an atomic, which is async-signal-safe.
        let installed = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop as extern "C" fn(libc::c_int) as libc::sighandler_t;
            // Restart interrupted system calls: a write in progress completes, the loop stops
            // at the next step.
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(signal, &sa, std::ptr::null_mut()) == 0
        };
        if !installed {
            return Err(std::io::Error::last_os_error())
                .with_context(|| format!("installing the {name} handler"));
        }
    }
    Ok(&STOP)
}

/// Without Unix signals: the flag alone (a run stops at its end).
#[cfg(not(unix))]
pub fn stop_flag() -> anyhow::Result<&'static AtomicBool> {
    Ok(&STOP)
}
