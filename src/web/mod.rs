//! `hubwatch fleet serve`: the control-room web page (issue 16). A server joins the fleet
//! through Zenoh with the fleet client ([`crate::fleet::client`]), keeps the page's model
//! ([`model`]) on one thread ([`link`]) and serves one self-contained page, a JSON API and
//! live updates over Server-Sent Events ([`server`]). Floor 5½: it uses `fleet`, `config`,
//! `contract` and `latency`; only the CLI imports it.

pub mod link;
pub mod model;
pub mod server;

use std::io::Write;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::fleet::client::Fleet;
use crate::fleet::session::Endpoints;

/// What `fleet serve` needs.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Where the router is.
    pub ends: Endpoints,
    /// The HTTP address (port 0: any free port, printed).
    pub http: SocketAddr,
    /// When hubs and bolts count as stale.
    pub limits: model::Limits,
    /// How long a raw download may wait for the hub.
    pub raw_timeout: Duration,
}

/// Joins the fleet, serves until `stop` is raised. Prints `fleet serve: http://ADDR/` once
/// listening.
///
/// # Errors
/// No router reachable, the HTTP address taken, the runtime failing to start.
pub fn serve(o: &ServeOptions, stop: Arc<AtomicBool>, out: &mut dyn Write) -> anyhow::Result<()> {
    let fleet = Fleet::connect(&o.ends)?;
    let session = fleet.session().clone();
    let (snap, req, link) = link::start(fleet, model::WebModel::new(o.limits), stop.clone())?;
    let state = server::AppState {
        snap,
        req,
        session: session.clone(),
        raw_timeout: o.raw_timeout,
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("starting the HTTP runtime: {e}"))?;
    let r = rt.block_on(async {
        let l = tokio::net::TcpListener::bind(o.http)
            .await
            .map_err(|e| anyhow::anyhow!("--http {}: {e}", o.http))?;
        let addr = l.local_addr()?;
        writeln!(
            out,
            "fleet serve: http://{addr}/ (fleet via {})",
            o.ends.connect.join(",")
        )?;
        out.flush()?;
        let s2 = stop.clone();
        axum::serve(l, server::router(state))
            .with_graceful_shutdown(async move {
                while !s2.load(Ordering::Relaxed) {
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("HTTP server: {e}"))
    });
    stop.store(true, Ordering::Relaxed);
    let _ = link.join();
    let _ = zenoh::Wait::wait(session.close());
    r
}
