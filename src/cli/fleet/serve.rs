//! `hubwatch fleet serve`: parses the flags and calls [`crate::web::serve`].

use std::io::Write;
use std::net::SocketAddr;
use std::time::Duration;

use clap::Args;

use super::ConnectArgs;
use crate::fleet::simulate::stop_flag;
use crate::web::{ServeOptions, model::Limits, serve};

/// `hubwatch fleet serve`
#[derive(Debug, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    conn: ConnectArgs,
    /// HTTP address to serve the page and the API on (port 0: any free port, printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,
    /// How long a raw download waits for the hub's answer, s.
    #[arg(long, default_value_t = 10.0)]
    pub raw_timeout: f64,
}

impl ServeArgs {
    /// Serves until SIGINT/SIGTERM.
    ///
    /// # Errors
    /// No router, the address taken, a bad flag.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if !(self.raw_timeout > 0.0 && self.raw_timeout.is_finite()) {
            anyhow::bail!(
                "--raw-timeout {}: give a positive number of seconds",
                self.raw_timeout
            );
        }
        let o = ServeOptions {
            ends: self.conn.endpoints()?,
            http: self.http,
            limits: Limits::from_fleet(&crate::config::FleetConfig::default()),
            raw_timeout: Duration::from_secs_f64(self.raw_timeout),
        };
        let stop = stop_flag()?;
        serve(&o, stop, out)?;
        writeln!(out, "fleet serve: stopped")?;
        Ok(())
    }
}
