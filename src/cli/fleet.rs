//! `hubwatch fleet …`: the wind farm on Zenoh — a site router, the fleet's status and live
//! watch, raw data on demand into an MCAP file, and the N-hub simulation. What each computes
//! is in [`crate::fleet`]; this file parses, calls and prints.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};

use crate::fleet::client::{Fleet, query_raw, write_mcap};
use crate::fleet::keys::HubId;
use crate::fleet::session::{Endpoints, open};
use crate::fleet::simulate::{self, SimulateOptions, stop_flag};
use crate::fleet::synth::{Loosen, SynthPlan};
use crate::fleet::view::{Event, FleetView};

/// `hubwatch fleet …`
#[derive(Debug, Subcommand)]
pub enum FleetCommand {
    /// Run a Zenoh router for a site (the zenoh crate in router mode).
    Router(RouterArgs),
    /// Every hub once: alive, lights, tip window, process health, open alarms.
    Status(StatusArgs),
    /// The fleet live: alarms and liveliness as they happen, the hubs every few seconds.
    Watch(WatchArgs),
    /// Raw acceleration of one hub's last seconds into an MCAP file that `replay` accepts.
    Query(QueryArgs),
    /// N hubs against one router: K real process sets, the rest synthetic.
    Simulate(SimulateArgs),
    /// The scale table: router, simulator and a fleet client per hub count, measured here.
    Bench(BenchArgs),
    /// The control-room web page: farm, hub and alarms views, JSON API, live updates.
    Serve(crate::cli::fleet_serve::ServeArgs),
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
        let mut rows = Vec::new();
        for &n in &self.hubs {
            anyhow::ensure!(n > 0, "--hubs: counts must be positive");
            let r = crate::fleet::bench::measure(&exe, n, self.seconds)?;
            eprintln!("fleet bench: {n} hubs measured");
            rows.push(r);
        }
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&rows)?)?;
        } else {
            write!(out, "{}", crate::fleet::bench::markdown(&rows))?;
        }
        Ok(())
    }
}

/// Where the router is, and the TLS files to reach it.
#[derive(Debug, Clone, Args)]
pub struct ConnectArgs {
    /// Router endpoint (tcp/HOST:PORT or tls/HOST:PORT).
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub connect: String,
    /// TLS: the CA certificate (PEM).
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
    pub(crate) fn endpoints(&self) -> anyhow::Result<Endpoints> {
        if let Some(why) = crate::config::fleet::endpoint_error(&self.connect) {
            anyhow::bail!("--connect {}: {why}", self.connect);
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
    /// Endpoint to listen on; repeatable.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub listen: Vec<String>,
    /// TLS: the CA certificate that signs the clients' certificates (PEM).
    #[arg(long)]
    pub tls_ca: Option<String>,
    /// TLS: the router's certificate (PEM); with it, clients must present one too (mutual TLS).
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<String>,
    /// TLS: the router's key (PEM).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<String>,
    /// Zenoh access-control file (JSON5: the `access_control` object); docs/scale-out.md.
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
        let session = open("router", &ends)?;
        writeln!(out, "fleet router: listening on {}", self.listen.join(", "))?;
        out.flush()?;
        while !stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = zenoh::Wait::wait(session.close());
        writeln!(out, "fleet router: stopped")?;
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

fn text(v: &FleetView, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<24} {:<5} {:<28} {:>9} {:>6} {:>5}",
        "hub", "alive", "lights", "peak m", "procs", "alarms"
    )?;
    for (name, h) in &v.hubs {
        let lights: Vec<String> = h
            .lights
            .iter()
            .map(|(b, l)| format!("{b}:{}", &l.light[..1]))
            .collect();
        let peak = h
            .tip
            .map_or("-".to_string(), |t| format!("{:.3}", t.peak_m));
        let stale = h.processes.values().filter(|p| p.stale).count();
        let procs = format!("{}{}", h.processes.len(), if stale > 0 { "!" } else { "" });
        writeln!(
            out,
            "{:<24} {:<5} {:<28} {:>9} {:>6} {:>5}",
            name,
            if h.alive { "yes" } else { "no" },
            lights.join(" "),
            peak,
            procs,
            h.open_alarms.len()
        )?;
        for a in &h.open_alarms {
            let subject = if a.name.is_empty() {
                format!("bolt {}", a.alarm.subject)
            } else {
                a.name.clone()
            };
            writeln!(
                out,
                "    alarm #{} {} {} (severity {})",
                a.alarm.seq, a.kind, subject, a.alarm.severity
            )?;
        }
    }
    Ok(())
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
            text(&f.view, out)?;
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
    /// Print the hubs this often, s.
    #[arg(long, default_value_t = 2.0)]
    pub every: f64,
    /// Stop after this long, s (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

fn event_line(v: &FleetView, ev: &Event, json: bool) -> Option<String> {
    let Event::Alarm(id, a, dup) = ev else {
        return None;
    };
    let kind = crate::contract::alarm_kind::name(a.kind);
    if json {
        let j = serde_json::json!({
            "event": "alarm", "hub": id.to_string(), "seq": a.seq, "run_ns": a.run_ns,
            "kind": kind, "subject": a.subject, "value": a.value, "name": a.name_str(),
            "t_ns": a.t_ns, "t_pub_ns": a.t_pub_ns,
            "duplicate": dup, "alive": v.hubs.get(&id.to_string()).is_some_and(|h| h.alive),
        });
        return Some(j.to_string());
    }
    let d = if *dup { " (again)" } else { "" };
    Some(format!(
        "alarm {id} #{} {kind} subject {} value {}{d}",
        a.seq, a.subject, a.value
    ))
}

impl WatchArgs {
    /// Prints alarms and liveliness changes as they come, the hubs every `--every` s.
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
        let start = Instant::now();
        let end = self.duration.map(|d| start + Duration::from_secs_f64(d));
        let mut alive: std::collections::BTreeMap<String, bool> = Default::default();
        while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e) {
            let until = Instant::now() + Duration::from_secs_f64(self.every);
            let mut lines = Vec::new();
            f.pump(until, |v, ev| {
                lines.extend(event_line(v, ev, self.json));
                for (k, h) in &v.hubs {
                    if alive.insert(k.clone(), h.alive) != Some(h.alive) {
                        lines.push(if self.json {
                            serde_json::json!({"event": "alive", "hub": k, "alive": h.alive})
                                .to_string()
                        } else {
                            format!("hub {k} {}", if h.alive { "up" } else { "gone" })
                        });
                    }
                }
                // Flush per event so a reader sees it at once.
            });
            for l in lines {
                writeln!(out, "{l}")?;
            }
            if self.json {
                let j = serde_json::json!({"event": "view", "view": &f.view});
                writeln!(out, "{j}")?;
            } else {
                text(&f.view, out)?;
            }
            out.flush()?;
        }
        Ok(())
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
        let session = open("client", &self.conn.endpoints()?)?;
        let t = Duration::from_secs_f64(self.timeout);
        let samples = query_raw(&session, &id, self.sensor, self.seconds, t)?;
        write_mcap(&self.out, self.sensor, &samples)?;
        let span = match (samples.first(), samples.last()) {
            (Some(a), Some(b)) => (b.t_acq_ns - a.t_acq_ns) as f64 * 1e-9,
            _ => 0.0,
        };
        writeln!(
            out,
            "{}: {} samples of {id} sensor {} ({span:.3} s) → {}",
            self.hub,
            samples.len(),
            self.sensor,
            self.out.display()
        )?;
        let _ = zenoh::Wait::wait(session.close());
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
        let fleet = crate::config::FleetConfig::default();
        let o = SimulateOptions {
            hubs: self.hubs,
            real: self.real,
            site: self.site.clone(),
            ends: self.conn.endpoints()?,
            duration_s: self.duration,
            plan: SynthPlan {
                rate_hz: crate::config::StreamConfig::default().accel_rate_hz,
                summary_period_s: fleet.summary_period_s,
                bolts_every_s: fleet.bolts_every_s,
                stats_period_s: fleet.stats_period_s,
                ring_s: fleet.raw_ring_s,
                loosen: self.loosen.clone(),
                flap_s: self.flap,
                seed: self.seed,
            },
            exe: std::env::current_exe()?,
            dir: simulate::default_dir(),
        };
        let stop = stop_flag()?;
        let r = simulate::simulate(&o, &stop);
        simulate::remove_dir(&o.dir);
        let r = r?;
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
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
            FleetCommand::Status(a) => a.run(out),
            FleetCommand::Watch(a) => a.run(out),
            FleetCommand::Query(a) => a.run(out),
            FleetCommand::Simulate(a) => a.run(out),
            FleetCommand::Bench(a) => a.run(out),
            FleetCommand::Serve(a) => a.run(out),
        }
    }
}
