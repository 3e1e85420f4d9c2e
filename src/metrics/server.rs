//! The metrics endpoint: a `std::net` listener on its own thread answering `GET /metrics` (and
//! `GET /`) with the snapshot's OpenMetrics text; anything else gets 404 or 400. Requests are
//! read with a time limit and at most 8 KiB, one connection at a time.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::Duration;

use anyhow::Context;

use super::Shared;

const MAX_REQUEST: usize = 8192;

/// Content type of the answer.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Binds `addr` and serves `shared` until the process exits; returns the bound address (port 0
/// picks a free one).
///
/// # Errors
/// The address cannot be bound (in use, not local, no permission); the message names it.
pub fn serve(addr: SocketAddr, shared: Shared) -> anyhow::Result<SocketAddr> {
    let l = TcpListener::bind(addr).with_context(|| format!("--metrics {addr}: cannot listen"))?;
    let bound = l.local_addr()?;
    std::thread::Builder::new()
        .name("metrics".into())
        .spawn(move || {
            for s in l.incoming().flatten() {
                let _ = answer(s, &shared);
            }
        })?;
    Ok(bound)
}

/// Reads one request head (bounded in size and time) and answers it.
fn answer(mut s: TcpStream, shared: &Shared) -> std::io::Result<()> {
    s.set_read_timeout(Some(Duration::from_secs(2)))?;
    s.set_write_timeout(Some(Duration::from_secs(2)))?;
    let mut buf = Vec::with_capacity(512);
    let mut chunk = [0u8; 512];
    while !buf.windows(4).any(|w| w == b"\r\n\r\n") && buf.len() < MAX_REQUEST {
        let n = s.read(&mut chunk)?;
        if n == 0 {
            break;
        }
        buf.extend_from_slice(&chunk[..n]);
    }
    let line = String::from_utf8_lossy(&buf);
    let first = line.lines().next().unwrap_or("");
    let mut parts = first.split(' ');
    let (method, path) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let (status, ctype, body) = match (method, path) {
        ("GET", "/metrics" | "/") => ("200 OK", CONTENT_TYPE, shared.text()),
        ("GET", _) => (
            "404 Not Found",
            "text/plain",
            "not found: try /metrics\n".into(),
        ),
        _ => (
            "400 Bad Request",
            "text/plain",
            "GET /metrics only\n".into(),
        ),
    };
    write!(
        s,
        "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    s.flush()
}

/// Keeps the process (and so the endpoint) alive for `seconds` after the set stopped, or
/// until SIGINT, SIGTERM or SIGHUP.
///
/// # Errors
/// A signal handler cannot be installed.
pub fn linger(seconds: f64) -> anyhow::Result<()> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let end = std::time::Instant::now() + Duration::from_secs_f64(seconds.clamp(0.0, 3600.0));
    while std::time::Instant::now() < end && !stop.load(std::sync::atomic::Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{ProcMetrics, Snapshot};

    fn get(addr: SocketAddr, req: &str) -> String {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(req.as_bytes()).unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    }

    #[test]
    fn it_serves_the_snapshot_and_refuses_the_rest() {
        let shared = Shared::default();
        shared.set(Snapshot {
            procs: vec![ProcMetrics {
                name: "estimator".into(),
                received: 12345,
                ..Default::default()
            }],
            ..Default::default()
        });
        let addr = serve("127.0.0.1:0".parse().unwrap(), shared).unwrap();
        let ok = get(addr, "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(ok.starts_with("HTTP/1.1 200 OK"), "{ok}");
        assert!(
            ok.contains("hubwatch_process_received_total{process=\"estimator\"} 12345"),
            "{ok}"
        );
        assert!(ok.trim_end().ends_with("# EOF"), "{ok}");
        assert!(get(addr, "GET /x HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 404"));
        assert!(get(addr, "POST /metrics HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 400"));
    }
}
