//! Levelled logging of the service processes (and of `hubwatch` itself) through `tracing`:
//! `HUBWATCH_LOG`, else `RUST_LOG`, sets the filter (`debug`, `warn`, `hubwatch=debug`, …),
//! default `info`; lines go to stderr, which `hubwatch up` timestamps into the run's log files
//! and the dashboard's log pane, so they carry the level but no clock of their own. Logging is
//! for start, stop, state changes and failures: never per sample.

use std::fmt;

use tracing::{Event, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::layer::{Layer, SubscriberExt};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;

/// The variable read first for the filter.
pub const LOG_VAR: &str = "HUBWATCH_LOG";
/// The variable read when [`LOG_VAR`] is unset.
pub const RUST_LOG_VAR: &str = "RUST_LOG";

/// Where the filter came from and what it says.
fn filter_text() -> (String, Option<&'static str>) {
    for var in [LOG_VAR, RUST_LOG_VAR] {
        if let Ok(v) = std::env::var(var)
            && !v.trim().is_empty()
        {
            return (v, Some(var));
        }
    }
    ("info".to_string(), None)
}

/// One line per event: `LEVEL message fields`, no padding, no clock, no target (the launcher
/// stamps each line and knows the process).
struct Line;

impl<S, N> FormatEvent<S, N> for Line
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        write!(w, "{} ", event.metadata().level())?;
        ctx.field_format().format_fields(w.by_ref(), event)?;
        writeln!(w)
    }
}

/// Installs the stderr subscriber once for this process; a second call does nothing. A filter
/// that does not parse is reported (naming the variable) and `info` is used instead.
pub fn init() {
    let (text, var) = filter_text();
    let (filter, bad) = match EnvFilter::try_new(&text) {
        Ok(f) => (f, None),
        Err(e) => (EnvFilter::new("info"), Some(e)),
    };
    // The filter applies to the lines only: the Foxglove SDK's overflow reports are counted
    // whatever it lets through (`foxglove::overflow`).
    let lines = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .event_format(Line)
        .with_filter(filter);
    let ok = tracing_subscriber::registry()
        .with(lines)
        .with(crate::foxglove::overflow::OverflowReports)
        .try_init()
        .is_ok();
    if ok && let (Some(e), Some(var)) = (bad, var) {
        tracing::warn!("{var}=`{text}`: not a log filter ({e}); logging at info");
    }
}

#[cfg(test)]
mod tests {
    use tracing_subscriber::EnvFilter;

    #[test]
    fn the_documented_filters_parse() {
        for f in ["info", "debug", "warn", "hubwatch=debug,info", "off"] {
            assert!(EnvFilter::try_new(f).is_ok(), "{f}");
        }
        assert!(EnvFilter::try_new("hubwatch=loud").is_err());
    }
}
