//! Counting what the Foxglove SDK drops for a slow client. When a client's outbox
//! (`foxglove.client_backlog` messages) is full the SDK drops that client's oldest messages and
//! says so only in a log event, `outbox for client ADDR full` (foxglove 0.30.3,
//! `websocket/connected_client/send_lossy.rs`), at most once per 30 s per process, without a
//! count. [`OverflowReports`] is a `tracing` layer that counts those events whatever the log
//! filter; the bridge puts the count in its report and says when it grows. A count of N means
//! "at least N overflows", each one or more messages lost for some client, never "N messages".

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// The SDK's words for a client whose outbox overflowed.
pub const OUTBOX_FULL: &str = "outbox for client";

static REPORTS: AtomicU64 = AtomicU64::new(0);

/// Overflow reports the SDK has made in this process so far.
pub fn client_overflow_reports() -> u64 {
    REPORTS.load(Ordering::Relaxed)
}

/// The layer that counts them (installed by `services::log::init`).
#[derive(Debug, Default, Clone, Copy)]
pub struct OverflowReports;

/// Whether the event's `message` field starts with [`OUTBOX_FULL`].
struct IsOverflow(bool);

impl Visit for IsOverflow {
    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            // Formatting only happens for the SDK's own (rare, throttled) events.
            self.0 = format!("{value:?}").starts_with(OUTBOX_FULL);
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.starts_with(OUTBOX_FULL);
        }
    }
}

impl<S: Subscriber> Layer<S> for OverflowReports {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        if !event.metadata().target().starts_with("foxglove") {
            return;
        }
        let mut v = IsOverflow(false);
        event.record(&mut v);
        if v.0 {
            REPORTS.fetch_add(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn only_the_sdks_outbox_full_events_are_counted() {
        let sub = tracing_subscriber::registry().with(OverflowReports);
        let before = client_overflow_reports();
        tracing::subscriber::with_default(sub, || {
            let addr = "127.0.0.1:50000";
            // What the SDK emits (same target, same words), twice.
            tracing::info!(
                target: "foxglove::websocket::connected_client::send_lossy",
                "outbox for client {addr} full"
            );
            tracing::info!(
                target: "foxglove::websocket::connected_client::send_lossy",
                "outbox for client {addr} full"
            );
            // Other SDK events, and the same words from elsewhere, are not overflows.
            tracing::info!(target: "foxglove::websocket", "client {addr} connected");
            tracing::warn!(target: "hubwatch::tools", "outbox for client {addr} full");
        });
        // No other test of this binary fills a client's outbox: exactly the two.
        assert_eq!(client_overflow_reports() - before, 2);
    }
}
