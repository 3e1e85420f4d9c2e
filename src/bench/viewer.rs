//! A stand-in Foxglove viewer for the observer bench: a synchronous WebSocket client
//! (`tungstenite`) that speaks the Foxglove protocol (`foxglove.sdk.v1`), subscribes to every
//! channel the server advertises and reads (and counts) the messages until it is stopped, as
//! a Foxglove window would. Without a subscriber the bridge would send nothing, and measure
//! nothing.

use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// The subprotocol the SDK's server speaks (inline schemas in advertisements).
pub const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// A connected viewer reading on its own thread.
pub struct Viewer {
    stop: Arc<AtomicBool>,
    received: Arc<AtomicU64>,
    thread: Option<JoinHandle<anyhow::Result<()>>>,
    /// Channels it subscribed to.
    pub channels: usize,
}

fn subscribe_all(ws: &mut WebSocket<TcpStream>) -> anyhow::Result<usize> {
    loop {
        let Message::Text(t) = ws.read().context("reading the advertisements")? else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(t.as_str())?;
        if v["op"] != "advertise" {
            continue;
        }
        let ids: Vec<u64> = v["channels"]
            .as_array()
            .map(|a| a.iter().filter_map(|c| c["id"].as_u64()).collect())
            .unwrap_or_default();
        let subs: Vec<serde_json::Value> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| serde_json::json!({"id": i + 1, "channelId": id}))
            .collect();
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        ws.send(Message::text(msg.to_string()))?;
        return Ok(ids.len());
    }
}

/// The Foxglove handshake on a connected `tcp` (to `127.0.0.1:port`), then a subscription to
/// every advertised channel; the socket and how many channels. Nothing is read after that:
/// a caller that never reads is a stalled viewer (`tests/foxglove.rs`).
///
/// # Errors
/// A refused handshake, or no advertisement.
pub fn subscribed(tcp: TcpStream, port: u16) -> anyhow::Result<(WebSocket<TcpStream>, usize)> {
    let url = format!("ws://127.0.0.1:{port}");
    let mut req = url.as_str().into_client_request()?;
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse()?);
    let (mut ws, _) = tungstenite::client(req, tcp).map_err(|e| anyhow::anyhow!("{url}: {e}"))?;
    let channels = subscribe_all(&mut ws)?;
    Ok((ws, channels))
}

impl Viewer {
    /// Connects to `ws://127.0.0.1:port`, subscribes to everything advertised, and reads.
    ///
    /// # Errors
    /// No server, a refused handshake, or no advertisement.
    pub fn connect(port: u16) -> anyhow::Result<Self> {
        let tcp = TcpStream::connect(("127.0.0.1", port))
            .with_context(|| format!("ws://127.0.0.1:{port}"))?;
        tcp.set_read_timeout(Some(Duration::from_secs(10)))?;
        let (mut ws, channels) = subscribed(tcp, port)?;
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_millis(100)))?;
        let stop = Arc::new(AtomicBool::new(false));
        let received = Arc::new(AtomicU64::new(0));
        let (s, r) = (stop.clone(), received.clone());
        let thread = std::thread::Builder::new()
            .name("bench-viewer".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    match ws.read() {
                        Ok(Message::Binary(_)) => {
                            r.fetch_add(1, Ordering::Relaxed);
                        }
                        Ok(_) => {}
                        Err(tungstenite::Error::Io(e))
                            if matches!(
                                e.kind(),
                                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                            ) => {}
                        Err(tungstenite::Error::ConnectionClosed)
                        | Err(tungstenite::Error::AlreadyClosed) => return Ok(()),
                        Err(e) => return Err(e.into()),
                    }
                }
                let _ = ws.close(None);
                Ok(())
            })?;
        Ok(Viewer {
            stop,
            received,
            thread: Some(thread),
            channels,
        })
    }

    /// Messages received so far.
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::Relaxed)
    }

    /// Stops reading and closes the connection; returns the messages received.
    ///
    /// # Errors
    /// The connection failed while reading.
    pub fn finish(mut self) -> anyhow::Result<u64> {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join()
                .map_err(|_| anyhow::anyhow!("the viewer thread panicked"))??;
        }
        Ok(self.received())
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
