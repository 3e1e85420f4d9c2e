//! The HTTP side of `fleet serve` (axum on a one-thread tokio runtime): the page and its two
//! assets (embedded with `include_str!`, nothing fetched from elsewhere), the JSON API under
//! `/api/` (docs/scale-out.md), Server-Sent Events with every snapshot, and the raw download:
//! the hub's raw queryable asked for the last N seconds, written as an MCAP that `replay` reads.

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use crossbeam_channel::Sender;
use futures_util::stream::Stream;
use serde::Deserialize;
use tokio::sync::{oneshot, watch};

use super::link::{Request, Snapshot};
use crate::fleet::client::{query_raw, write_mcap};
use crate::fleet::keys::HubId;

const INDEX: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const APP_CSS: &str = include_str!("page/app.css");

/// The longest raw download, s (the hub answers only what its ring holds).
pub const MAX_RAW_S: f64 = 600.0;

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    /// The latest snapshot.
    pub snap: watch::Receiver<Snapshot>,
    /// Questions to the Zenoh thread.
    pub req: Sender<Request>,
    /// The fleet session (raw queries).
    pub session: zenoh::Session,
    /// How long a raw query may take.
    pub raw_timeout: Duration,
}

type Shared = Arc<AppState>;

fn text(code: StatusCode, msg: impl Into<String>) -> Response {
    let mut m = msg.into();
    m.push('\n');
    (
        code,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        m,
    )
        .into_response()
}

fn json(body: impl Into<String>) -> Response {
    let b: String = body.into();
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        b,
    )
        .into_response()
}

fn asset(ct: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, ct),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

fn hub_id(site: &str, hub: &str) -> Result<HubId, Response> {
    HubId::parse_cli(&format!("{site}/{hub}")).ok_or_else(|| {
        text(
            StatusCode::BAD_REQUEST,
            format!("{site}/{hub}: not a hub name (A–Z, a–z, 0–9, _, -)"),
        )
    })
}

async fn ask<T>(s: &AppState, r: Request, rx: oneshot::Receiver<T>) -> Result<T, Response> {
    let gone = || {
        text(
            StatusCode::SERVICE_UNAVAILABLE,
            "the fleet link has stopped",
        )
    };
    s.req.send(r).map_err(|_| gone())?;
    rx.await.map_err(|_| gone())
}

/// The routes.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", INDEX) }),
        )
        .route(
            "/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/app.css",
            get(|| async { asset("text/css; charset=utf-8", APP_CSS) }),
        )
        .route("/api/farm", get(farm))
        .route("/api/alarms", get(alarms))
        .route("/api/events", get(events))
        .route("/api/hubs/{site}/{hub}", get(hub))
        .route("/api/hubs/{site}/{hub}/raw", get(raw))
        .route(
            "/api/hubs/{site}/{hub}/alarms/{run_ns}/{seq}/ack",
            post(ack),
        )
        .fallback(|| async { text(StatusCode::NOT_FOUND, "no such page or API path") })
        .with_state(Arc::new(state))
}

async fn farm(State(s): State<Shared>) -> Response {
    let f = s.snap.borrow().farm.clone();
    json(f.to_string())
}

#[derive(Deserialize)]
struct AlarmsQuery {
    hub: Option<String>,
    limit: Option<usize>,
}

async fn alarms(State(s): State<Shared>, Query(q): Query<AlarmsQuery>) -> Response {
    let (tx, rx) = oneshot::channel();
    let limit = q.limit.unwrap_or(500).min(super::model::ALARM_LOG);
    match ask(&s, Request::Alarms(q.hub, limit, tx), rx).await {
        Ok(j) => json(j),
        Err(r) => r,
    }
}

async fn hub(State(s): State<Shared>, Path((site, hub)): Path<(String, String)>) -> Response {
    let id = match hub_id(&site, &hub) {
        Ok(id) => id,
        Err(r) => return r,
    };
    let (tx, rx) = oneshot::channel();
    match ask(&s, Request::Hub(id.to_string(), tx), rx).await {
        Ok(Some(j)) => json(j),
        Ok(None) => text(StatusCode::NOT_FOUND, format!("{id}: no such hub seen")),
        Err(r) => r,
    }
}

#[derive(Deserialize)]
struct AckQuery {
    by: Option<String>,
}

async fn ack(
    State(s): State<Shared>,
    Path((site, hub, run_ns, seq)): Path<(String, String, String, String)>,
    Query(q): Query<AckQuery>,
) -> Response {
    let id = match hub_id(&site, &hub) {
        Ok(id) => id,
        Err(r) => return r,
    };
    let (Ok(run_ns), Ok(seq)) = (run_ns.parse::<u64>(), seq.parse::<u64>()) else {
        return text(
            StatusCode::BAD_REQUEST,
            format!("run {run_ns} seq {seq}: both must be unsigned integers"),
        );
    };
    let by = q.by.unwrap_or_else(|| "operator".into());
    let (tx, rx) = oneshot::channel();
    let r = Request::Ack {
        hub: id,
        run_ns,
        seq,
        by,
        reply: tx,
    };
    match ask(&s, r, rx).await {
        Ok(Ok(new)) => json(format!("{{\"acknowledged\":true,\"new\":{new}}}")),
        Ok(Err(why)) => text(StatusCode::NOT_FOUND, why),
        Err(r) => r,
    }
}

#[derive(Deserialize)]
struct RawQuery {
    seconds: Option<String>,
    sensor: Option<String>,
}

async fn raw(
    State(s): State<Shared>,
    Path((site, hub)): Path<(String, String)>,
    Query(q): Query<RawQuery>,
) -> Response {
    let id = match hub_id(&site, &hub) {
        Ok(id) => id,
        Err(r) => return r,
    };
    let secs = q.seconds.as_deref().unwrap_or("10");
    let seconds: f64 = match secs.parse() {
        Ok(x) if x > 0.0 && x <= MAX_RAW_S => x,
        _ => {
            return text(
                StatusCode::BAD_REQUEST,
                format!("seconds={secs}: give a number of seconds in (0, {MAX_RAW_S}]"),
            );
        }
    };
    let sensor: u32 = match q.sensor.as_deref().unwrap_or("0").parse() {
        Ok(x) => x,
        Err(_) => {
            return text(
                StatusCode::BAD_REQUEST,
                "sensor: give a sensor id (0, 1, …)",
            );
        }
    };
    let st = s.clone();
    let id2 = id.clone();
    let job = tokio::task::spawn_blocking(move || -> anyhow::Result<Vec<u8>> {
        let samples = query_raw(&st.session, &id2, sensor, seconds, st.raw_timeout)?;
        let f = tempfile::Builder::new()
            .prefix("hubwatch-raw-")
            .suffix(".mcap")
            .tempfile()?;
        write_mcap(f.path(), sensor, &samples)?;
        Ok(std::fs::read(f.path())?)
    });
    match job.await {
        Ok(Ok(bytes)) => {
            let name = format!("{}-{}-sensor{sensor}-{seconds}s.mcap", id.site, id.hub);
            (
                [
                    (header::CONTENT_TYPE, "application/octet-stream".to_string()),
                    (
                        header::CONTENT_DISPOSITION,
                        format!("attachment; filename=\"{name}\""),
                    ),
                ],
                bytes,
            )
                .into_response()
        }
        Ok(Err(e)) => text(StatusCode::BAD_GATEWAY, format!("raw data of {id}: {e}")),
        Err(e) => text(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("raw query task: {e}"),
        ),
    }
}

/// Every snapshot as an SSE `farm` event, and an `alarms` event when the alarms changed.
async fn events(
    State(s): State<Shared>,
) -> Sse<impl Stream<Item = Result<Event, std::convert::Infallible>>> {
    let rx = s.snap.clone();
    let stream = futures_util::stream::unfold((rx, None::<u64>, true), |st| async move {
        let (mut rx, mut alarms_seen, first) = st;
        if !first && rx.changed().await.is_err() {
            return None;
        }
        let snap = rx.borrow_and_update().clone();
        let mut evs = vec![Ok(Event::default().event("farm").data(&*snap.farm))];
        if alarms_seen != Some(snap.alarms_version) {
            alarms_seen = Some(snap.alarms_version);
            evs.push(Ok(Event::default().event("alarms").data(&*snap.alarms)));
        }
        Some((futures_util::stream::iter(evs), (rx, alarms_seen, false)))
    });
    use futures_util::StreamExt;
    Sse::new(stream.flatten()).keep_alive(KeepAlive::default())
}
