//! `hubwatch fleet …`: the wind farm on Zenoh — a site router, its access-control file, the
//! fleet's status and live watch, raw data on demand into an MCAP file, the N-hub simulation
//! and the scale bench. What each computes is in [`crate::fleet`]; this file parses, calls and
//! prints.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};

use crate::fleet::client::{Fleet, query_to_mcap};
use crate::fleet::keys::HubId;
use crate::fleet::session::{Endpoints, run_router};
use crate::fleet::simulate::{self, SimulateOptions, stop_flag, synthetic_ids};
use crate::fleet::synth::{Loosen, SynthPlan};
use crate::fleet::text::hubs_table;
use crate::fleet::watch::{WatchOptions, watch};
use crate::latency::now_ns;
use crate::plot::fleet::ScalePoint;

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
}

/// `hubwatch fleet bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Hub counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,10,100")]
    pub hubs: Vec<usize>,
    /// Measurement window per count, s.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Print JSON rows instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
}

impl BenchArgs {
    /// Measures every count and prints the table.
    ///
    /// # Errors
    /// A count that could not be measured.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--seconds", self.seconds)?;
        let exe = std::env::current_exe()?;
        let rows = crate::fleet::bench::measure_all(&exe, &self.hubs, self.seconds, |r| {
            eprintln!("fleet bench: {} hubs measured", r.hubs);
        })?;
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&rows)?)?;
        } else {
            write!(out, "{}", crate::fleet::bench::markdown(&rows))?;
        }
        Ok(())
    }
}

/// `hubwatch fleet plot`
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The rows of `hubwatch fleet bench --json`.
    pub bench_json: PathBuf,
    /// The directory the figure goes to.
    #[arg(long, default_value = "docs/figures")]
    pub out: PathBuf,
}

impl PlotArgs {
    /// Draws the figure.
    ///
    /// # Errors
    /// An unreadable or malformed file, a figure that cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let p = &self.bench_json;
        let text = std::fs::read_to_string(p)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", p.display()))?;
        let rows: Vec<crate::fleet::bench::BenchRow> = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!("{}: not the rows of `fleet bench --json`: {e}", p.display())
        })?;
        let pts: Vec<ScalePoint> = rows
            .iter()
            .map(|r| ScalePoint {
                hubs: r.hubs,
                tip_p50_ms: r.tip_p50_ms,
                tip_p99_ms: r.tip_p99_ms,
                alarm_p50_ms: r.alarm_p50_ms,
                alarm_p99_ms: r.alarm_p99_ms,
                bytes_per_s_per_hub: r.bytes_per_s_per_hub,
            })
            .collect();
        let f = crate::plot::fleet::scale(&self.out, &pts)?;
        // The table of the same rows, so the figure and the table in the docs agree.
        write!(out, "{}", crate::fleet::bench::markdown(&rows))?;
        writeln!(out, "\n![scale]({})", f.display())?;
        Ok(())
    }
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
    fn endpoints(&self) -> anyhow::Result<Endpoints> {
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
    /// Common names of the fleet clients' certificates (may subscribe and query, not publish).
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

/// `hubwatch fleet status`
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    conn: ConnectArgs,
    /// Listen this long before printing, s (health comes once a second).
    #[arg(long, default_value_t = 1.5)]
    pub wait: f64,
    /// Print the view as JSON.
    #[arg(long)]
    pub json: bool,
}

fn check_secs(flag: &str, s: f64) -> anyhow::Result<()> {
    if !(s > 0.0 && s.is_finite()) {
        anyhow::bail!("{flag} {s}: give a positive number of seconds");
    }
    Ok(())
}

impl StatusArgs {
    /// Listens for `--wait` seconds and prints every hub.
    ///
    /// # Errors
    /// No router reachable.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--wait", self.wait)?;
        let mut f = Fleet::connect(&self.conn.endpoints()?)?;
        f.pump(
            Instant::now() + Duration::from_secs_f64(self.wait),
            |_, _| {},
        );
        if self.json {
            writeln!(out, "{}", f.view.to_json())?;
        } else {
            write!(out, "{}", hubs_table(&f.view, now_ns()))?;
        }
        Ok(())
    }
}

/// `hubwatch fleet watch`
#[derive(Debug, Args)]
pub struct WatchArgs {
    #[command(flatten)]
    conn: ConnectArgs,
    /// One JSON object per line (alarms, liveliness, and the view every `--every` s).
    #[arg(long)]
    pub json: bool,
    /// Plain lines even on a terminal.
    #[arg(long)]
    pub plain: bool,
    /// Print the hubs this often (plain lines), s.
    #[arg(long, default_value_t = 2.0)]
    pub every: f64,
    /// Stop after this long, s (default: until q or Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

impl WatchArgs {
    /// Watches: the screen on a terminal, lines otherwise.
    ///
    /// # Errors
    /// No router reachable, or output failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--every", self.every)?;
        if let Some(d) = self.duration {
            check_secs("--duration", d)?;
        }
        let stop = stop_flag()?;
        let mut f = Fleet::connect(&self.conn.endpoints()?)?;
        let o = WatchOptions {
            json: self.json,
            every_s: self.every,
            duration_s: self.duration,
            screen: !self.json && !self.plain && std::io::stdout().is_terminal(),
            title: self.conn.connect.clone(),
        };
        watch(&mut f, &o, &stop, out)
    }
}

/// `hubwatch fleet query`
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The hub, SITE/HUB.
    pub hub: String,
    /// Seconds of raw data (the gateway keeps `fleet.raw_ring_s`).
    #[arg(long)]
    pub seconds: f64,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The sensor.
    #[arg(long, default_value_t = 0)]
    pub sensor: u32,
    /// How long to wait for the answer, s.
    #[arg(long, default_value_t = 10.0)]
    pub timeout: f64,
    #[command(flatten)]
    conn: ConnectArgs,
}

impl QueryArgs {
    /// Asks the hub and writes the file.
    ///
    /// # Errors
    /// A bad hub name, no answer, an error answer, an unwritable file.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let id = HubId::parse_cli(&self.hub)
            .ok_or_else(|| anyhow::anyhow!("{}: write SITE/HUB (A–Z, a–z, 0–9, _, -)", self.hub))?;
        check_secs("--seconds", self.seconds)?;
        check_secs("--timeout", self.timeout)?;
        let t = Duration::from_secs_f64(self.timeout);
        let ends = self.conn.endpoints()?;
        let r = query_to_mcap(&ends, &id, self.sensor, self.seconds, t, &self.out)?;
        writeln!(
            out,
            "{}: {} samples of {id} sensor {} ({:.3} s) → {}",
            self.hub,
            r.samples,
            self.sensor,
            r.span_s,
            self.out.display()
        )?;
        Ok(())
    }
}

/// `hubwatch fleet simulate`
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Hubs in all.
    #[arg(long)]
    pub hubs: usize,
    /// Of which real process sets (`hubwatch up`, own prefixes, with gateways).
    #[arg(long, default_value_t = 0)]
    pub real: usize,
    /// The site name.
    #[arg(long, default_value = "sim")]
    pub site: String,
    /// Stop after this long, s (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Loosen a synthetic hub's bolt: HUB:BOLT:SECONDS (index, bolt id, when); yellow, red 2 s
    /// later. Repeatable.
    #[arg(long)]
    pub loosen: Vec<Loosen>,
    /// Every synthetic hub's bolt 1 toggles yellow/green this often, s (alarm load).
    #[arg(long, default_value_t = 0.0)]
    pub flap: f64,
    /// Seed of the synthetic tip signals.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    conn: ConnectArgs,
}

impl SimulateArgs {
    /// Runs the simulation.
    ///
    /// # Errors
    /// Bad arguments, no router, a real set that cannot start.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if let Some(why) = crate::config::fleet::chunk_error(&self.site) {
            anyhow::bail!("--site {}: {why}", self.site);
        }
        if let Some(d) = self.duration {
            check_secs("--duration", d)?;
        }
        let o = SimulateOptions {
            hubs: self.hubs,
            real: self.real,
            site: self.site.clone(),
            ends: self.conn.endpoints()?,
            duration_s: self.duration,
            plan: SynthPlan::with_defaults(self.loosen.clone(), self.flap, self.seed),
            exe: std::env::current_exe()?,
            dir: simulate::default_dir(),
        };
        let stop = stop_flag()?;
        let r = simulate::simulate(&o, &stop);
        simulate::remove_dir(&o.dir);
        writeln!(out, "{}", serde_json::to_string(&r?)?)?;
        Ok(())
    }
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
        }
    }
}
