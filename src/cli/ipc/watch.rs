//! `hubwatch echo` and `hubwatch hz`: typed views of any contract service. What a message
//! looks like is [`crate::tools::echo`]; rates and loss per publisher are [`crate::tools::hz`].

use std::io::Write;
use std::time::Duration;

use clap::Args;

use crate::cli::common::{SetArgs, TOOL_WAIT, attach_retry, tool_node};
use crate::latency::now_ns;
use crate::tools::{echo, hz::HzMeter};
use crate::transport::run::{Activity, Wake};
use crate::transport::{Inputs, run_loop};

/// `hubwatch echo`
#[derive(Debug, Args)]
pub struct EchoArgs {
    /// Service name, e.g. hubwatch/accel/0, hubwatch/tip, hubwatch/impedance/4, hubwatch/stats.
    pub service: String,
    /// Stop after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
    /// One JSON object per line (sweeps include every point).
    #[arg(long)]
    pub json: bool,
    /// Give up after this many seconds (waiting for the service included).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 3600.0)]
    pub timeout_s: f64,
    #[command(flatten)]
    set: SetArgs,
}

/// `hubwatch hz`
#[derive(Debug, Args)]
pub struct HzArgs {
    /// Service name, e.g. hubwatch/accel/0.
    pub service: String,
    /// Measure for this long, s (default: until Ctrl-C), printing a line per second.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub seconds: Option<f64>,
    /// Print the final report as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    set: SetArgs,
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s.clamp(0.0, 1e9))
}

impl EchoArgs {
    /// Prints messages as they arrive.
    ///
    /// # Errors
    /// Not a contract service, a bad configuration, transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let node = tool_node(&cfg, "echo")?;
        let deadline = now_ns() + secs(self.timeout_s).as_nanos() as u64;
        let sub = attach_retry(&node, &self.service, secs(self.timeout_s))?;
        let inputs = sub.wake_on(Inputs::new());
        let limit = self.count.unwrap_or(u64::MAX);
        let mut n = 0u64;
        run_loop(
            &node,
            TOOL_WAIT,
            &inputs,
            Duration::from_millis(100),
            |wake| {
                if wake == Wake::Tick {
                    let late = now_ns() > deadline;
                    return Ok(if late { Activity::Stop } else { Activity::Idle });
                }
                let mut a = Activity::Idle;
                while n < limit {
                    let Some(line) = sub.receive_with(|m, _| echo::line(&m, self.json))? else {
                        break;
                    };
                    writeln!(out, "{line}")?;
                    n += 1;
                    a = Activity::Busy;
                }
                Ok::<_, anyhow::Error>(if n >= limit { Activity::Stop } else { a })
            },
        )?;
        out.flush()?;
        echo_verdict(self.count, n, self.timeout_s)
    }
}

/// `echo --count N` succeeds only when `N` messages arrived (the timeout or a signal ended it
/// before).
fn echo_verdict(asked: Option<u64>, got: u64, timeout_s: f64) -> anyhow::Result<()> {
    match asked {
        Some(want) if got < want => {
            anyhow::bail!(
                "received {got} of the {want} messages asked for (--timeout-s {timeout_s})"
            )
        }
        _ => Ok(()),
    }
}

impl HzArgs {
    /// Measures the service until `--seconds` pass or Ctrl-C.
    ///
    /// # Errors
    /// Not a contract service, a bad configuration, transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let node = tool_node(&cfg, "hz")?;
        let wait = self.seconds.map_or(3600.0, |s| s.max(1.0));
        let sub = attach_retry(&node, &self.service, secs(wait))?;
        let inputs = sub.wake_on(Inputs::new());
        let t0 = now_ns();
        let end = self.seconds.map(|s| t0 + secs(s).as_nanos() as u64);
        let mut meter = HzMeter::default();
        let mut next_print = t0 + 1_000_000_000;
        let elapsed_s = |now: u64| now.saturating_sub(t0) as f64 * 1e-9;
        run_loop(
            &node,
            TOOL_WAIT,
            &inputs,
            Duration::from_millis(100),
            |wake| {
                if wake == Wake::Data {
                    let n = sub.drain(|m, origin| {
                        meter.observe(&m, origin, now_ns());
                        Ok::<_, anyhow::Error>(())
                    })?;
                    return Ok(if n > 0 {
                        Activity::Busy
                    } else {
                        Activity::Idle
                    });
                }
                let now = now_ns();
                if now >= next_print && !self.json {
                    next_print += 1_000_000_000;
                    for l in meter.report(&self.service, elapsed_s(now)).lines() {
                        writeln!(out, "{l}")?;
                    }
                }
                let done = end.is_some_and(|e| now >= e);
                Ok::<_, anyhow::Error>(if done { Activity::Stop } else { Activity::Idle })
            },
        )?;
        let report = meter.report(&self.service, elapsed_s(now_ns()));
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
        } else {
            writeln!(out, "final:")?;
            for l in report.lines() {
                writeln!(out, "{l}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::echo_verdict;

    #[test]
    fn echo_fails_when_fewer_messages_came_than_asked() {
        let e = echo_verdict(Some(1), 0, 3.0).unwrap_err().to_string();
        assert_eq!(e, "received 0 of the 1 messages asked for (--timeout-s 3)");
        assert!(echo_verdict(Some(5), 4, 3.0).is_err());
        assert!(echo_verdict(Some(5), 5, 3.0).is_ok());
        assert!(echo_verdict(None, 0, 3.0).is_ok());
    }
}
