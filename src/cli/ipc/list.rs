//! `hubwatch list`: the services that exist now under the set's prefix, with type, pattern
//! and port counts (like `iox2 service list`, `ros2 topic list -v`).

use std::io::Write;

use clap::Args;

use crate::cli::common::SetArgs;
use crate::transport::list::{ServiceInfo, filter_by_name, list_services};

/// `hubwatch list`
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Only services whose name starts with this (e.g. `hubwatch/accel`).
    #[arg(value_name = "NAME_PREFIX")]
    pub name: Option<String>,
    /// One JSON array instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

fn count(v: Option<usize>) -> String {
    v.map_or("?".to_string(), |n| n.to_string())
}

/// The table: one line per service, the columns labelled.
pub fn render(prefix: &str, all: &[ServiceInfo]) -> String {
    let mut o = format!("prefix {prefix}: {} service(s)\n", all.len());
    if all.is_empty() {
        o.push_str("(none: is a set running with this prefix? `hubwatch up`, or --prefix)\n");
        return o;
    }
    let w = all.iter().map(|s| s.name.len()).max().unwrap_or(0).max(7);
    o.push_str(&format!(
        "{:<w$}  {:<17}  {:>4} {:>4}  {:>5}  type\n",
        "service", "pattern", "pub", "sub", "nodes"
    ));
    for s in all {
        let (p, c, ty) = match s.pattern {
            "event" => (
                count(s.notifiers),
                count(s.listeners),
                "(notifiers / listeners)".to_string(),
            ),
            _ => {
                let mut ty = s.payload_type.clone().unwrap_or_default();
                if s.slice == Some(true) {
                    ty = format!("[{ty}]");
                }
                if let Some(b) = s.payload_bytes {
                    ty.push_str(&format!(" ({b} B)"));
                }
                if let Some(h) = &s.header_type {
                    ty.push_str(&format!(", header {h}"));
                }
                (count(s.publishers), count(s.subscribers), ty)
            }
        };
        o.push_str(&format!(
            "{:<w$}  {:<17}  {:>4} {:>4}  {:>5}  {ty}\n",
            s.name, s.pattern, p, c, s.nodes
        ));
    }
    o
}

impl ListArgs {
    /// Lists the services.
    ///
    /// # Errors
    /// A bad configuration or prefix, or iceoryx2 failing to list.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let prefix = &cfg.global.prefix;
        let node = crate::cli::common::tool_node(&cfg, "list")?;
        let all = filter_by_name(list_services(&node, prefix)?, self.name.as_deref());
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&all)?)?;
        } else {
            out.write_all(render(prefix, &all).as_bytes())?;
        }
        Ok(())
    }
}
