//! Ctrl-C: count SIGINTs instead of dying, so the host can stop the print safely.

use std::sync::atomic::{AtomicU32, Ordering};

static PRESSES: AtomicU32 = AtomicU32::new(0);

extern "C" fn on_sigint(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    PRESSES.fetch_add(1, Ordering::SeqCst);
}

/// Install the SIGINT handler (idempotent).
pub fn install() {
    // SAFETY: `on_sigint` only touches an atomic, which is async-signal-safe; the handler stays
    // valid for the life of the process.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_sigint as *const () as libc::sighandler_t;
        sa.sa_flags = 0; // no SA_RESTART: a blocked read returns and the host looks at the flag
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
    }
}

/// Number of Ctrl-C presses so far.
pub fn presses() -> u32 {
    PRESSES.load(Ordering::SeqCst)
}
