//! Termination requests. iceoryx2 catches SIGINT/SIGTERM and reports them once, to whichever
//! wait sees them first; this module latches that report so every loop and thread of the
//! process sees it, and offers a cheap check for busy loops.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use iceoryx2::prelude::{Node, ipc};

static STOP: AtomicBool = AtomicBool::new(false);

/// Records that a termination request was seen.
pub fn note_termination() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether a termination request was seen so far (no syscall).
pub fn stop_latched() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Sleeps on the node for `d`; returns true when the process has been asked to stop
/// (SIGINT/SIGTERM). An interruption by any other signal (SIGCONT after SIGSTOP, SIGCHLD) is
/// not a request to stop: it only ends the sleep early, and a real SIGINT that interrupted the
/// sleep is reported by the next call.
pub fn sleep(node: &Node<ipc::Service>, d: Duration) -> bool {
    if stop_latched() {
        return true;
    }
    match node.wait(d) {
        Ok(()) => false,
        Err(iceoryx2::node::NodeWaitFailure::TerminationRequest) => {
            note_termination();
            true
        }
        Err(_) => false,
    }
}

/// Whether the process has been asked to stop. Checks the latch, then asks iceoryx2, which
/// costs a `nanosleep(0)` syscall: busy loops call it every few milliseconds, not per sample.
pub fn stop_requested(node: &Node<ipc::Service>) -> bool {
    sleep(node, Duration::ZERO)
}
