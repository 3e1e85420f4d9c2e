//! The SDK side of the bridge: a Foxglove WebSocket server (`foxglove::WebSocketServer`) in
//! its own context, with one raw channel per [`BridgeTopic`] (encoding `cdr`, schema
//! `ros2msg`). Whether any client subscribes to a channel decides whether the bridge
//! subscribes to its service at all ([`LiveServer::wanted`]). Sending never blocks: the SDK
//! queues each message for each subscribed client (`foxglove.client_backlog` deep) and drops
//! the oldest for a client that falls behind, so a slow viewer cannot stall the bridge.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use super::channels::BridgeTopic;

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The SDK refused a channel (a topic twice, a bad schema).
    #[error("foxglove channel {topic}: {why}")]
    Channel {
        /// The topic.
        topic: String,
        /// The SDK's message.
        why: String,
    },
    /// The address could not be bound (in use, not an address of this host).
    #[error("foxglove server on {host}:{port}: {why}")]
    Bind {
        /// Host asked for.
        host: String,
        /// Port asked for.
        port: u16,
        /// The SDK's message.
        why: String,
    },
}

/// Counts clients and subscriptions, and says so on stderr (the launcher's log of the
/// process): connects, subscribes and unsubscribes are rare events, never per message.
#[derive(Default)]
struct Events {
    name: String,
    clients: AtomicU64,
    subscribes: AtomicU64,
}

impl ServerListener for Events {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        self.subscribes.fetch_add(1, Ordering::Relaxed);
        eprintln!(
            "{}: client {} subscribed to {}",
            self.name,
            u32::from(client.id()),
            channel.topic()
        );
    }

    fn on_unsubscribe(&self, client: Client, channel: ChannelView) {
        eprintln!(
            "{}: client {} unsubscribed from {}",
            self.name,
            u32::from(client.id()),
            channel.topic()
        );
    }

    fn on_client_connect(&self) {
        let n = self.clients.fetch_add(1, Ordering::Relaxed) + 1;
        eprintln!("{}: a client connected ({n} so far)", self.name);
    }

    fn on_client_disconnect(&self) {
        eprintln!("{}: a client disconnected", self.name);
    }
}

/// A running server and its channels, in [`BridgeTopic`] order.
pub struct LiveServer {
    handle: Option<foxglove::WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    events: Arc<Events>,
    port: u16,
    // Dropped last: the channels belong to it.
    _context: Arc<Context>,
}

impl LiveServer {
    /// Starts the server on `host:port` (port 0: any free one) named `name`, with one channel
    /// per topic, each client queueing up to `backlog` messages.
    ///
    /// # Errors
    /// A channel the SDK refuses, or an address it cannot bind.
    pub fn start(
        name: &str,
        host: &str,
        port: u16,
        topics: &[BridgeTopic],
        backlog: usize,
    ) -> Result<Self, ServerError> {
        let context = Context::new();
        let mut channels = Vec::with_capacity(topics.len());
        for t in topics {
            let schema = Schema::new(
                t.schema_name.clone(),
                t.schema_encoding,
                t.schema.clone().into_bytes(),
            );
            let ch = context
                .channel_builder(t.topic.clone())
                .message_encoding(t.message_encoding)
                .schema(schema)
                .metadata(t.metadata())
                .build_raw()
                .map_err(|e| ServerError::Channel {
                    topic: t.topic.clone(),
                    why: e.to_string(),
                })?;
            channels.push(ch);
        }
        let events = Arc::new(Events {
            name: name.to_string(),
            ..Events::default()
        });
        let handle = WebSocketServer::new()
            .name(format!("hubwatch {name}"))
            .context(&context)
            .bind(host, port)
            .message_backlog_size(backlog)
            .listener(events.clone())
            .start_blocking()
            .map_err(|e| ServerError::Bind {
                host: host.to_string(),
                port,
                why: e.to_string(),
            })?;
        let port = handle.port();
        Ok(LiveServer {
            handle: Some(handle),
            channels,
            events,
            port,
            _context: context,
        })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Clients connected so far (since start).
    pub fn clients_seen(&self) -> u64 {
        self.events.clients.load(Ordering::Relaxed)
    }

    /// Subscriptions made so far (since start, all channels).
    pub fn subscriptions_seen(&self) -> u64 {
        self.events.subscribes.load(Ordering::Relaxed)
    }

    /// Whether any client subscribes to channel `i` now.
    pub fn wanted(&self, i: usize) -> bool {
        self.channels.get(i).is_some_and(|c| c.has_sinks())
    }

    /// Sends one encoded message on channel `i`, stamped `log_time_ns` (ns since the Unix
    /// epoch: the viewer's timeline). Never blocks.
    pub fn send(&self, i: usize, cdr: &[u8], log_time_ns: u64) {
        if let Some(c) = self.channels.get(i) {
            c.log_with_meta(
                cdr,
                PartialMetadata {
                    log_time: Some(log_time_ns),
                },
            );
        }
    }

    /// Closes every connection and waits for the server's tasks to end.
    pub fn stop(mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().detach_all();
        }
    }
}
