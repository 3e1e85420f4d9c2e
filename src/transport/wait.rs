//! The three ways a consumer waits for data: `spin` (busy poll), `block` (event service +
//! WaitSet) and `hybrid` (spin for a bounded time, then block).

use std::time::Duration;

/// How a process waits for its next message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaitMode {
    /// Busy-poll `receive()`: lowest latency, burns a whole core. At most one spinner per free
    /// core (on a 2-core machine, one).
    Spin,
    /// Sleep on the event service through a WaitSet: tens of µs to wake up, no CPU burn.
    Block,
    /// Spin for [`HYBRID_SPIN`] after the last message, then block.
    Hybrid,
}

impl WaitMode {
    /// The lowercase config name.
    pub fn as_str(self) -> &'static str {
        match self {
            WaitMode::Spin => "spin",
            WaitMode::Block => "block",
            WaitMode::Hybrid => "hybrid",
        }
    }

    /// Whether publishers must notify the event service for a consumer in this mode.
    pub fn needs_notification(self) -> bool {
        !matches!(self, WaitMode::Spin)
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "spin" => Ok(WaitMode::Spin),
            "block" => Ok(WaitMode::Block),
            "hybrid" => Ok(WaitMode::Hybrid),
            other => Err(format!("unknown wait mode `{other}` (spin, block, hybrid)")),
        }
    }
}

/// How long a hybrid waiter spins after its last message before it blocks. 200 µs covers the
/// gap between samples at 5 kHz and above, so a fast stream never pays the kernel wake-up.
pub const HYBRID_SPIN: Duration = Duration::from_micros(200);
