//! The live view: an HTTP and WebSocket server (axum, on the tokio runtime) that serves the
//! page embedded in the binary, streams the fleet's snapshots to it, and turns its controls
//! into MAVLink frames on a link of its own, so that the page commands the vehicle by the
//! path and checks every ground station goes through.
//!
//! Safe by default: it listens where it is told (loopback unless an address is given),
//! refuses requests whose Host is not the address it serves (DNS rebinding) or whose Origin is
//! not the page's own (scheme and Host, exactly), and leaves the page read-only while the
//! vehicle requires signed MAVLink unless `--web-control` lets it sign with `--signing-key`;
//! served beyond loopback with `--web-control`, only a page that shows the view's control
//! token ([`token`]) commands. It reaches the vehicles through
//! [`crate::server::links`] (its link) and [`crate::mavlink`]'s codec and dialect, draws what
//! [`crate::vehicle`]'s read-only accessors show, and replays [`crate::scenario`] traces; the
//! simulation thread knows only [`feed::Camera`].
//!
//! Depends on: textfile, params, control, vehicle, mavlink, server, scenario.

mod assets;
pub mod control;
pub mod feed;
mod hub;
pub mod replay;
mod token;

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{RawQuery, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use feed::{Feed, Viewer};
use hub::Hub;
use serde_json::json;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

/// The default port of instance 0's view; instance N serves on this + N.
pub const DEFAULT_PORT: u16 = 8080;

/// Largest message a page may send, bytes: a control is a short JSON object.
const MAX_REQUEST_BYTES: usize = 16 * 1024;

/// What a view shows.
pub enum Source {
    /// The running fleet.
    Live {
        /// Its snapshots.
        feed: Arc<Feed>,
        /// Its link.
        hub: Arc<Hub>,
        /// `--web-control`: the page may command a vehicle that requires signing.
        control_when_signed: bool,
        /// When given, only a page that shows it may command (see [`control_token`]).
        token: Option<ControlToken>,
    },
    /// A recorded run: the replay message, sent once to each page.
    Replay(Arc<str>),
}

struct App {
    source: Source,
    /// The address served.
    addr: SocketAddr,
}

pub use hub::start_hub;
pub use token::{ControlToken, TokenError};

/// The line svquad prints once the view listens: the page's address, with the control token
/// when commanding needs one.
pub fn banner(addr: SocketAddr, token: Option<&ControlToken>) -> String {
    match token {
        None => format!("svquad: view at http://{}/", url_host(addr)),
        Some(t) => format!(
            "svquad: view at http://{}/?{}={} (the token lets a page command the vehicle; from \
             another machine, put this machine's address in place of the host)",
            url_host(addr),
            token::QUERY_KEY,
            t.as_str()
        ),
    }
}

/// The token a page needs to command through a view served at `addr`: with `--web-control`
/// (`control`) beyond loopback always (`given`, else a fresh one); `given` on loopback too.
/// Without `--web-control` the view signs nothing, and nothing is asked.
pub fn control_token(
    addr: SocketAddr,
    control: bool,
    given: Option<ControlToken>,
) -> Option<ControlToken> {
    if !control {
        return None;
    }
    match given {
        Some(t) => Some(t),
        None if addr.ip().is_loopback() => None,
        None => Some(ControlToken::generate()),
    }
}

fn url_host(addr: SocketAddr) -> String {
    let ip = if addr.ip().is_unspecified() {
        IpAddr::from([127, 0, 0, 1])
    } else {
        addr.ip()
    };
    SocketAddr::new(ip, addr.port()).to_string()
}

/// Binds the view's socket; a port in use is an error for the caller to report.
pub async fn bind(addr: SocketAddr) -> std::io::Result<tokio::net::TcpListener> {
    tokio::net::TcpListener::bind(addr).await
}

/// Serves `source` on `listener` until the process ends.
pub fn spawn(listener: tokio::net::TcpListener, source: Source) -> std::io::Result<SocketAddr> {
    let addr = listener.local_addr()?;
    let app = Arc::new(App { source, addr });
    let router = axum::Router::new()
        .route("/ws", axum::routing::get(websocket))
        .fallback(axum::routing::get(asset))
        .layer(axum::middleware::from_fn_with_state(app.clone(), guard))
        .with_state(app);
    tokio::spawn(async move {
        if let Err(e) = axum::serve(listener, router).await {
            tracing::warn!("the view stopped serving: {e}");
        }
    });
    Ok(addr)
}

/// `svquad view PATH`: serves the replay of the run at `path` at `addr` until SIGINT or
/// SIGTERM.
pub fn serve_replay(path: &std::path::Path, addr: &str) -> anyhow::Result<()> {
    let at: SocketAddr = addr
        .parse()
        .map_err(|_| anyhow::anyhow!("--web: '{addr}' is not an address like 127.0.0.1:8080"))?;
    let replay: Arc<str> = replay::load(path)?.into();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let listener = bind(at)
            .await
            .map_err(|e| anyhow::anyhow!("--web {at}: cannot listen: {e}"))?;
        let served = spawn(listener, Source::Replay(replay))?;
        println!("{} (replay of {})", banner(served, None), path.display());
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
        Ok(())
    })
}

/// True when a request's Host names the address served: on loopback, 127.0.0.1, localhost or
/// [::1]; on every address (0.0.0.0), any IP literal or localhost; else that address. A name
/// other than localhost is what a DNS-rebinding page sends, and is refused.
fn host_allowed(served: SocketAddr, host: &str) -> bool {
    let Some((name, port)) = host.rsplit_once(':') else {
        return false;
    };
    if port.parse::<u16>().ok() != Some(served.port()) {
        return false;
    }
    let literal = name
        .trim_start_matches('[')
        .trim_end_matches(']')
        .parse::<IpAddr>()
        .ok();
    let ip = served.ip();
    if name.eq_ignore_ascii_case("localhost") {
        return ip.is_loopback() || ip.is_unspecified();
    }
    match literal {
        Some(l) if ip.is_unspecified() => l.is_ipv4() == ip.is_ipv4() || l.is_loopback(),
        Some(l) if ip.is_loopback() => l.is_loopback(),
        Some(l) => l == ip,
        None => false,
    }
}

/// True when a request's Origin is the page's own: the view's scheme and the request's Host,
/// exactly (a host's name has no case). On an address that answers several Hosts (0.0.0.0),
/// an Origin naming another of them is another site's page.
fn same_origin(origin: &str, host: &str) -> bool {
    origin
        .strip_prefix("http://")
        .is_some_and(|h| h.eq_ignore_ascii_case(host))
}

/// Refuses a request whose Host or Origin is not the address served, and marks every answer
/// as the page's own (no cache, no sniffing, nothing loaded from elsewhere).
async fn guard(State(app): State<Arc<App>>, req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    let origin = req
        .headers()
        .get(header::ORIGIN)
        .and_then(|h| h.to_str().ok());
    let served = format!("http://{}/", url_host(app.addr));
    if !host_allowed(app.addr, host) {
        let text = format!(
            "svquad: refused: Host '{host}' is not the address this view serves (a guard against \
             DNS rebinding); open {served}\n"
        );
        return (StatusCode::FORBIDDEN, text).into_response();
    }
    if let Some(o) = origin
        && !same_origin(o, host)
    {
        let text = format!(
            "svquad: refused: Origin '{o}' is not this view's; only the page served at {served} \
             may use it\n"
        );
        return (StatusCode::FORBIDDEN, text).into_response();
    }
    let mut res = next.run(req).await;
    let h = res.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; \
             connect-src 'self'",
        ),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    res
}

async fn asset(req: Request) -> Response {
    let path = req.uri().path();
    match assets::find(path) {
        Some((mime, body)) => ([(header::CONTENT_TYPE, mime)], body).into_response(),
        None => (
            StatusCode::NOT_FOUND,
            format!("svquad: no such page: {path}\n"),
        )
            .into_response(),
    }
}

async fn websocket(
    State(app): State<Arc<App>>,
    RawQuery(query): RawQuery,
    headers: axum::http::HeaderMap,
    ws: WebSocketUpgrade,
) -> Response {
    // A page commands unless the view asks for a token that it did not show.
    let may_command = match &app.source {
        Source::Live { token: Some(t), .. } => t.shown_by(
            query.as_deref(),
            headers
                .get(header::AUTHORIZATION)
                .and_then(|h| h.to_str().ok()),
        ),
        _ => true,
    };
    ws.max_message_size(MAX_REQUEST_BYTES)
        .max_frame_size(MAX_REQUEST_BYTES)
        .on_upgrade(move |socket| session(socket, app, may_command))
}

async fn send(socket: &mut WebSocket, v: serde_json::Value) -> bool {
    socket
        .send(Message::Text(v.to_string().into()))
        .await
        .is_ok()
}

fn error(id: u64, text: impl Into<String>) -> serde_json::Value {
    json!({"type": "error", "id": id, "error": text.into()})
}

/// One page's connection; `may_command`: it showed the token, or none is needed.
async fn session(mut socket: WebSocket, app: Arc<App>, may_command: bool) {
    match &app.source {
        Source::Replay(replay) => {
            let hello = json!({"type": "hello", "mode": "replay", "control": false});
            if !send(&mut socket, hello).await
                || socket
                    .send(Message::Text(replay.to_string().into()))
                    .await
                    .is_err()
            {
                return;
            }
            while let Some(Ok(msg)) = socket.recv().await {
                if let Message::Text(_) | Message::Binary(_) = msg {
                    let e = error(0, "this is a replay: there is no vehicle to command");
                    if !send(&mut socket, e).await {
                        return;
                    }
                }
            }
        }
        Source::Live {
            feed,
            hub,
            control_when_signed,
            ..
        } => {
            let access = Access {
                control_when_signed: *control_when_signed,
                may_command,
            };
            live(socket, feed, hub, access).await
        }
    }
}

/// What one page may do.
#[derive(Clone, Copy)]
struct Access {
    /// `--web-control`: command a vehicle that requires signing.
    control_when_signed: bool,
    /// Command at all: it showed the view's token, or the view needs none.
    may_command: bool,
}

async fn live(mut socket: WebSocket, feed: &Arc<Feed>, hub: &Arc<Hub>, access: Access) {
    let mut viewer = feed.subscribe();
    let (answers_tx, mut answers) = tokio::sync::mpsc::unbounded_channel::<serde_json::Value>();
    let mut texts = hub.texts();
    let hello = json!({
        "type": "hello",
        "mode": "live",
        "vehicles": feed.vehicles(),
        "control_when_signed": access.control_when_signed,
        "may_command": access.may_command,
        "can_sign": hub.can_sign(),
        "ops": control::Op::commands(),
    });
    if !send(&mut socket, hello).await {
        return;
    }
    loop {
        tokio::select! {
            msg = socket.recv() => {
                let Some(Ok(msg)) = msg else { return };
                let reply = match msg {
                    Message::Text(t) => request(t.as_str(), &mut viewer, hub, access, &answers_tx),
                    Message::Binary(_) => Some(error(0, "binary messages are not understood: send a JSON object such as {\"op\":\"arm\"}")),
                    Message::Close(_) => return,
                    _ => None,
                };
                if let Some(r) = reply && !send(&mut socket, r).await {
                    return;
                }
            }
            changed = viewer.rx.changed() => {
                if changed.is_err() {
                    return;
                }
                // Serialised here, off the simulation thread; while the page is slow to
                // take it, newer snapshots replace this one in the feed.
                let snap = viewer.rx.borrow_and_update().clone();
                let mut v = serde_json::to_value(&*snap).unwrap_or_default();
                v["type"] = json!("snapshot");
                v["selected"] = json!(viewer.selected());
                if !send(&mut socket, v).await {
                    return;
                }
            }
            Some(a) = answers.recv() => {
                if !send(&mut socket, a).await {
                    return;
                }
            }
            t = texts.recv() => match t {
                Ok(t) => if !send(&mut socket, t).await { return },
                Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => {}
                Err(_) => return,
            },
        }
    }
}

/// Handles one request of a page; returns what to answer at once (a command's answer comes
/// later, through `answers`, when the vehicle's COMMAND_ACK arrives).
fn request(
    text: &str,
    viewer: &mut Viewer,
    hub: &Arc<Hub>,
    access: Access,
    answers: &tokio::sync::mpsc::UnboundedSender<serde_json::Value>,
) -> Option<serde_json::Value> {
    let r = match control::Request::parse(text) {
        Ok(r) => r,
        Err(refused) => return Some(error(refused.id, format!("{refused}; nothing was done"))),
    };
    if let control::Op::Select { vehicle } = r.op {
        return Some(match viewer.select(vehicle) {
            Ok(()) => json!({"type": "ack", "id": r.id, "op": "select", "result": "ACCEPTED"}),
            Err(e) => error(r.id, e),
        });
    }
    if !access.may_command {
        return Some(error(
            r.id,
            "read-only: this view is served beyond loopback with --web-control, and only a page \
             opened at the address svquad printed at start (with its ?token=) may command",
        ));
    }
    let index = viewer.selected();
    let snap = viewer.rx.borrow().clone();
    let Some(d) = snap.details.iter().find(|d| d.index == index) else {
        return Some(error(
            r.id,
            format!("no state of vehicle {index} has reached the view yet; try again"),
        ));
    };
    if let Some(twin) = snap
        .poses
        .iter()
        .enumerate()
        .find(|&(i, p)| i != index && p.sysid == d.sysid)
    {
        return Some(error(
            r.id,
            format!(
                "vehicle {index} shares system id {} with vehicle {} (past 254 the ids start again \
                 at 1), so a command to it would reach both; --count 254 or fewer gives each \
                 vehicle its own",
                d.sysid, twin.0
            ),
        ));
    }
    if d.signing_required && !access.control_when_signed {
        return Some(error(
            r.id,
            "read-only: the vehicle requires signed MAVLink, and the page may command it only \
             when svquad was started with --web-control",
        ));
    }
    if d.signing_required && !hub.can_sign() {
        return Some(error(
            r.id,
            "read-only: the vehicle requires signed MAVLink and the view has no key to sign \
             with (start svquad with --signing-key FILE --web-control)",
        ));
    }
    let [lat, lon, alt] = d.origin_geo;
    let target = control::Target {
        sysid: d.sysid,
        home_alt_m: d.home_geo[2],
        origin: crate::vehicle::geo::GeoPoint {
            lat_deg: lat,
            lon_deg: lon,
            alt_amsl_m: alt,
        },
        alt_amsl_m: alt - snap.poses.get(index).map_or(0.0, |p| f64::from(p.ned[2])),
    };
    match control::order(&r.op, &target) {
        Ok(order) => {
            hub.send(order, r.id, r.op.name(), d.sysid, answers.clone());
            None
        }
        Err(e) => Some(error(r.id, format!("{e}; nothing was done"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_served_address_is_a_host_the_view_answers() {
        let lo: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        for ok in ["127.0.0.1:8080", "localhost:8080", "[::1]:8080"] {
            assert!(host_allowed(lo, ok), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "127.0.0.1:8081",
            "127.0.0.1",
            "192.168.1.2:8080",
            "",
        ] {
            assert!(!host_allowed(lo, bad), "{bad}");
        }
        let any: SocketAddr = "0.0.0.0:9000".parse().unwrap();
        assert!(host_allowed(any, "192.168.1.2:9000"));
        assert!(!host_allowed(any, "rebind.example:9000"));
        let one: SocketAddr = "10.0.0.5:9000".parse().unwrap();
        assert!(host_allowed(one, "10.0.0.5:9000"));
        assert!(!host_allowed(one, "10.0.0.6:9000"));
        assert_eq!(
            banner("0.0.0.0:9000".parse().unwrap(), None),
            "svquad: view at http://127.0.0.1:9000/"
        );
    }

    #[test]
    fn only_the_pages_own_origin_may_open_the_socket() {
        assert!(same_origin("http://127.0.0.1:9000", "127.0.0.1:9000"));
        assert!(same_origin("http://LOCALHOST:9000", "localhost:9000"));
        // Served on 0.0.0.0 the Host is allowed, but the page is another address's.
        assert!(!same_origin("http://203.0.113.9:9000", "127.0.0.1:9000"));
        assert!(!same_origin("https://127.0.0.1:9000", "127.0.0.1:9000"));
        assert!(!same_origin("http://127.0.0.1:9001", "127.0.0.1:9000"));
        assert!(!same_origin("http://127.0.0.1:9000/", "127.0.0.1:9000"));
        assert!(!same_origin("null", "127.0.0.1:9000"));
    }

    #[test]
    fn web_control_beyond_loopback_needs_a_token() {
        let any: SocketAddr = "0.0.0.0:9000".parse().unwrap();
        let lo: SocketAddr = "127.0.0.1:9000".parse().unwrap();
        assert!(control_token(any, true, None).is_some());
        assert!(control_token(lo, true, None).is_none());
        assert!(control_token(any, false, None).is_none());
        let given = ControlToken::parse("0123456789abcdef").unwrap();
        assert_eq!(control_token(lo, true, Some(given.clone())), Some(given));
        let t = control_token(any, true, None).unwrap();
        let line = banner(any, Some(&t));
        assert!(
            line.starts_with(&format!(
                "svquad: view at http://127.0.0.1:9000/?token={}",
                t.as_str()
            )),
            "{line}"
        );
    }
}
