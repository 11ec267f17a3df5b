//! SIGINT and SIGTERM stop a run or a sweep cleanly instead of killing it: the command
//! installs [`install`], the episode loop and the sweep's workers poll [`interrupted`] and
//! stop. A sweep then keeps every finished row (written once more before it returns); a run
//! writes nothing, so its earlier folder stays as it was, and its lock and staging folder are
//! removed on the way out. Without [`install`] (the library in a program of one's own, the
//! tests) nothing changes.
//!
//! The handler only sets a flag (an atomic store is async-signal-safe). `libc` is the one
//! crate for it: the well-known alternatives wrap the same call and more.

use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Routes SIGINT and SIGTERM to the flag. Call once, from `main`.
pub fn install() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// Whether SIGINT or SIGTERM arrived since [`install`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}
