//! `hubwatch fleet …`: the wind farm on Zenoh — a site router, its access-control file, the
//! fleet's status and live watch, raw data on demand into an MCAP file, the N-hub simulation
//! and the scale bench. What each computes is in [`crate::fleet`]; these files parse, call and
//! print (`live`: status, watch, query; `sim`: simulate, bench, plot).

mod live;
mod serve;
mod sim;

use std::io::Write;

use clap::{Args, Subcommand};

pub use live::{QueryArgs, StatusArgs, WatchArgs};
pub use sim::{BenchArgs, PlotArgs, SimulateArgs};

use crate::fleet::keys::HubId;
use crate::fleet::session::{Endpoints, run_router};
use crate::fleet::simulate::{stop_flag, synthetic_ids};

/// `hubwatch fleet …`
#[derive(Debug, Subcommand)]
pub enum FleetCommand {
    /// Run a Zenoh router for a site (the zenoh crate in router mode).
    Router(RouterArgs),
    /// Print the router's access-control file for a site's hubs and fleet clients.
    Acl(AclArgs),
    /// Every hub once: alive, lights, tip window, process health, open alarms.
    Status(StatusArgs),
    /// The fleet live: a screen on a terminal (q quits), plain lines otherwise.
    Watch(WatchArgs),
    /// Raw acceleration of one hub's last seconds into an MCAP file that `replay` accepts.
    Query(QueryArgs),
    /// N hubs against one router: K real process sets, the rest synthetic.
    Simulate(SimulateArgs),
    /// The scale table: router, simulator and a fleet client per hub count, measured here.
    Bench(BenchArgs),
    /// The scale figure (latency and bytes/s per hub against the hub count) and the table, from
    /// the rows of `bench --json`.
    Plot(PlotArgs),
    /// The control-room web page: farm, hub and alarms views, JSON API, live updates.
    Serve(serve::ServeArgs),
}

/// Where the router is, and the TLS files to reach it.
#[derive(Debug, Clone, Args)]
pub struct ConnectArgs {
    /// Router endpoint (tcp/HOST:PORT or tls/HOST:PORT).
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub connect: String,
    /// TLS: the CA certificate that signed the router's (PEM).
    #[arg(long)]
    pub tls_ca: Option<String>,
    /// TLS: this client's certificate (PEM, mutual TLS).
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<String>,
    /// TLS: this client's key (PEM).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<String>,
}

impl ConnectArgs {
    pub(super) fn endpoints(&self) -> anyhow::Result<Endpoints> {
        if let Some(why) = crate::config::fleet::endpoint_error(&self.connect) {
            anyhow::bail!("--connect {}: {why}", self.connect);
        }
        if self.connect.starts_with("tls/") && self.tls_ca.is_none() {
            anyhow::bail!("--connect {}: a tls/ endpoint needs --tls-ca", self.connect);
        }
        Ok(Endpoints {
            connect: vec![self.connect.clone()],
            tls_root_ca: self.tls_ca.clone(),
            tls_cert: self.tls_cert.clone(),
            tls_key: self.tls_key.clone(),
            ..Default::default()
        })
    }
}

/// `hubwatch fleet router`
#[derive(Debug, Args)]
pub struct RouterArgs {
    /// Endpoint to listen on (tcp/HOST:PORT or tls/HOST:PORT); repeatable.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub listen: Vec<String>,
    /// TLS: the CA certificate that signs the clients' certificates (PEM).
    #[arg(long)]
    pub tls_ca: Option<String>,
    /// TLS: the router's certificate (PEM); with --tls-ca, clients must present one signed by
    /// that CA (mutual TLS).
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<String>,
    /// TLS: the router's key (PEM).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<String>,
    /// Zenoh access-control file (JSON5: the `access_control` object; `fleet acl` writes one).
    #[arg(long)]
    pub acl: Option<String>,
}

impl RouterArgs {
    /// Runs the router until SIGINT/SIGTERM.
    ///
    /// # Errors
    /// A bad endpoint, a port in use, unreadable TLS or ACL files.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        for e in &self.listen {
            if let Some(why) = crate::config::fleet::endpoint_error(e) {
                anyhow::bail!("--listen {e}: {why}");
            }
            if e.starts_with("tls/") && self.tls_cert.is_none() {
                anyhow::bail!("--listen {e}: a tls/ endpoint needs --tls-cert and --tls-key");
            }
        }
        let ends = Endpoints {
            listen: self.listen.clone(),
            tls_root_ca: self.tls_ca.clone(),
            tls_cert: self.tls_cert.clone(),
            tls_key: self.tls_key.clone(),
            acl_file: self.acl.clone(),
            ..Default::default()
        };
        let stop = stop_flag()?;
        let mut said = Ok(());
        run_router(&ends, &stop, || {
            said = writeln!(out, "fleet router: listening on {}", self.listen.join(", "))
                .and_then(|()| out.flush());
        })?;
        said?;
        writeln!(out, "fleet router: stopped")?;
        Ok(())
    }
}

/// `hubwatch fleet acl`
#[derive(Debug, Args)]
pub struct AclArgs {
    /// The site.
    #[arg(long)]
    pub site: String,
    /// The site's hubs, comma-separated (their certificates' common names are HUB.SITE).
    #[arg(long, value_delimiter = ',')]
    pub hubs: Vec<String>,
    /// Also the N synthetic hubs of `fleet simulate` (syn-000, syn-001, …).
    #[arg(long, default_value_t = 0)]
    pub synthetic: usize,
    /// Common names of the fleet clients' certificates (may subscribe and query; publish only alarm acknowledgements).
    #[arg(long, value_delimiter = ',', default_value = "fleet")]
    pub clients: Vec<String>,
}

impl AclArgs {
    /// Prints the file.
    ///
    /// # Errors
    /// A site or hub name that is not one key chunk.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let chunk = |flag: &str, n: &str| match crate::config::fleet::chunk_error(n) {
            Some(why) => Err(anyhow::anyhow!("{flag} {n}: {why}")),
            None => Ok(()),
        };
        chunk("--site", &self.site)?;
        let mut ids = Vec::new();
        for h in &self.hubs {
            chunk("--hubs", h)?;
            ids.push(HubId::new(&self.site, h));
        }
        ids.extend(synthetic_ids(&self.site, self.synthetic));
        anyhow::ensure!(!ids.is_empty(), "give --hubs or --synthetic");
        write!(out, "{}", crate::fleet::acl::file_text(&ids, &self.clients))?;
        Ok(())
    }
}

pub(super) fn check_secs(flag: &str, s: f64) -> anyhow::Result<()> {
    if !(s > 0.0 && s.is_finite()) {
        anyhow::bail!("{flag} {s}: give a positive number of seconds");
    }
    Ok(())
}

impl FleetCommand {
    /// Runs the subcommand.
    ///
    /// # Errors
    /// Whatever it reports.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            FleetCommand::Router(a) => a.run(out),
            FleetCommand::Acl(a) => a.run(out),
            FleetCommand::Status(a) => a.run(out),
            FleetCommand::Watch(a) => a.run(out),
            FleetCommand::Query(a) => a.run(out),
            FleetCommand::Simulate(a) => a.run(out),
            FleetCommand::Bench(a) => a.run(out),
            FleetCommand::Plot(a) => a.run(out),
            FleetCommand::Serve(a) => a.run(out),
        }
    }
}
