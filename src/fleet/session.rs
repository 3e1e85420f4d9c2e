//! Opening Zenoh sessions the fleet way: a client of the site router(s) (gateways, `fleet`
//! commands, synthetic hubs) or a router, multicast scouting off (a site is configured, not
//! discovered), reconnection after a router outage quick, TLS from PEM files. Everything Zenoh
//! needs from the outside is in [`Endpoints`]; `Config` errors name the key that was refused.

use std::time::Duration;

use zenoh::{Session, Wait};

/// Where a session connects and listens, and its TLS files.
#[derive(Debug, Clone, Default)]
pub struct Endpoints {
    /// Endpoints to connect to (`tcp/HOST:PORT`, `tls/HOST:PORT`).
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// PEM of the CA that signs the peers' certificates.
    pub tls_root_ca: Option<String>,
    /// Our certificate (mutual TLS), PEM.
    pub tls_cert: Option<String>,
    /// Our private key, PEM.
    pub tls_key: Option<String>,
    /// A Zenoh access-control file (JSON5, the `access_control` object) for a router.
    pub acl_file: Option<String>,
}

impl Endpoints {
    /// Connect to `e` only.
    pub fn connect_to(e: &str) -> Self {
        Endpoints {
            connect: vec![e.to_string()],
            ..Default::default()
        }
    }

    /// The endpoints and TLS files of a `[fleet]` section.
    pub fn from_fleet(f: &crate::config::FleetConfig) -> Self {
        Endpoints {
            connect: f.connect.clone(),
            listen: f.listen.clone(),
            tls_root_ca: f.tls_root_ca.clone(),
            tls_cert: f.tls_cert.clone(),
            tls_key: f.tls_key.clone(),
            acl_file: None,
        }
    }
}

/// Why a session could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Zenoh refused a configuration value.
    #[error("zenoh configuration {key} = {value}: {why}")]
    Config {
        /// The Zenoh key.
        key: String,
        /// The value.
        value: String,
        /// Zenoh's reason.
        why: String,
    },
    /// A file named in the configuration could not be read.
    #[error("reading {path}: {why}")]
    File {
        /// The file.
        path: String,
        /// The reason.
        why: String,
    },
    /// Opening failed (no router reachable, a listen port taken, TLS refused).
    #[error("opening a zenoh {mode} session ({endpoints}): {why}")]
    Open {
        /// client or router.
        mode: &'static str,
        /// The endpoints tried.
        endpoints: String,
        /// Zenoh's reason.
        why: String,
    },
}

fn set(c: &mut zenoh::Config, key: &str, value: &str) -> Result<(), SessionError> {
    c.insert_json5(key, value)
        .map_err(|e| SessionError::Config {
            key: key.to_string(),
            value: value.to_string(),
            why: e.to_string(),
        })
}

fn json_list(v: &[String]) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "[]".into())
}

/// The Zenoh configuration of a session in `mode` (`client` or `router`).
///
/// # Errors
/// A value Zenoh refuses, or an unreadable access-control file.
pub fn config(mode: &'static str, e: &Endpoints) -> Result<zenoh::Config, SessionError> {
    let mut c = zenoh::Config::default();
    set(&mut c, "mode", &format!("\"{mode}\""))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "connect/endpoints", &json_list(&e.connect))?;
    set(&mut c, "listen/endpoints", &json_list(&e.listen))?;
    // After an outage, try the router again every 0.5 s (Zenoh's default backs off to 4 s).
    set(
        &mut c,
        "connect/retry",
        "{period_init_ms: 500, period_max_ms: 1000, period_increase_factor: 2.0}",
    )?;
    let s = |p: &str| serde_json::to_string(p).unwrap_or_default();
    for (what, f) in [
        ("TLS CA certificate", &e.tls_root_ca),
        ("TLS certificate", &e.tls_cert),
        ("TLS private key", &e.tls_key),
    ] {
        if let Some(f) = f {
            readable(what, f)?;
        }
    }
    if let Some(ca) = &e.tls_root_ca {
        set(&mut c, "transport/link/tls/root_ca_certificate", &s(ca))?;
    }
    if let (Some(cert), Some(key)) = (&e.tls_cert, &e.tls_key) {
        let (ck, kk) = if mode == "router" {
            ("listen_certificate", "listen_private_key")
        } else {
            ("connect_certificate", "connect_private_key")
        };
        set(&mut c, &format!("transport/link/tls/{ck}"), &s(cert))?;
        set(&mut c, &format!("transport/link/tls/{kk}"), &s(key))?;
        set(&mut c, "transport/link/tls/enable_mtls", "true")?;
    }
    if let Some(f) = &e.acl_file {
        let text = std::fs::read_to_string(f).map_err(|err| SessionError::File {
            path: f.clone(),
            why: err.to_string(),
        })?;
        set(&mut c, "access_control", &text)?;
    }
    Ok(c)
}

fn readable(what: &str, path: &str) -> Result<(), SessionError> {
    std::fs::File::open(path)
        .map(drop)
        .map_err(|err| SessionError::File {
            path: format!("{what} {path}"),
            why: err.to_string(),
        })
}

/// What to add to Zenoh's reason when a client could not open: a TLS endpoint without our own
/// certificate is refused by a router that requires mutual TLS, and Zenoh only says it could
/// not connect.
fn hint(mode: &str, e: &Endpoints) -> &'static str {
    let tls = e.connect.iter().any(|c| c.starts_with("tls/"));
    if mode != "client" || !tls {
        ""
    } else if e.tls_cert.is_none() {
        " (no client certificate given: a router with mutual TLS refuses the connection; \
         pass --tls-cert/--tls-key or [fleet] tls_cert/tls_key)"
    } else {
        " (check that the router's certificate is signed by the CA given, names the host \
         connected to, and that the router's CA signed ours)"
    }
}

/// Opens a session once.
///
/// # Errors
/// As [`config`], or Zenoh failing to open (no router reachable for a client).
pub fn open(mode: &'static str, e: &Endpoints) -> Result<Session, SessionError> {
    let c = config(mode, e)?;
    zenoh::open(c).wait().map_err(|why| SessionError::Open {
        mode,
        endpoints: if mode == "router" {
            e.listen.join(",")
        } else {
            e.connect.join(",")
        },
        why: format!("{why}{}", hint(mode, e)),
    })
}

/// Opens a client session, trying again every `retry` until it works or `give_up()` says stop
/// (a gateway starts whether or not its router is up). Returns `None` when it gave up.
pub fn open_client_retrying(
    e: &Endpoints,
    retry: Duration,
    mut give_up: impl FnMut() -> bool,
) -> Result<Option<Session>, SessionError> {
    let mut warned = false;
    loop {
        match open("client", e) {
            Ok(s) => return Ok(Some(s)),
            Err(SessionError::Open { why, .. }) => {
                if !warned {
                    tracing::warn!(
                        "gateway: no router at {} yet ({why}); retrying",
                        e.connect.join(",")
                    );
                    warned = true;
                }
            }
            Err(other) => return Err(other),
        }
        if give_up() {
            return Ok(None);
        }
        std::thread::sleep(retry);
    }
}

/// Runs a router on `e` until `stop`; `listening` is called once it listens.
///
/// # Errors
/// As [`open`]: a port in use, unreadable TLS or ACL files, an ACL Zenoh refuses.
pub fn run_router(
    e: &Endpoints,
    stop: &std::sync::atomic::AtomicBool,
    listening: impl FnOnce(),
) -> Result<(), SessionError> {
    let session = open("router", e)?;
    listening();
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = session.close().wait();
    Ok(())
}
