//! Termination requests. iceoryx2 catches SIGINT/SIGTERM and reports them once, to whichever
//! wait sees them first; this module latches that report so every loop and thread of the
//! process sees it, and offers a cheap check for busy loops.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::node::IoxNode;

static STOP: AtomicBool = AtomicBool::new(false);

/// Records that a termination request was seen.
pub fn note_termination() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether a termination request was seen so far (no syscall).
pub fn stop_latched() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Whether the process has been asked to stop. Checks the latch, then asks iceoryx2, which
/// costs a `nanosleep(0)` syscall: busy loops call it every few milliseconds, not per sample.
pub fn stop_requested(node: &IoxNode) -> bool {
    if stop_latched() {
        return true;
    }
    if node.wait(Duration::ZERO).is_err() {
        note_termination();
        return true;
    }
    false
}
