//! The operator station's server: one TCP port serving the page and one operator WebSocket.
//!
//! Threads, none of them the session's:
//! - the **acceptor** takes connections (at most [`MAX_CONNECTIONS`] handled at once; more
//!   are closed at once) and gives each its own short-lived thread;
//! - a connection reads one request head ([`super::http`]): a file of the page is answered and
//!   closed; `GET /ws` becomes the **operator** if no page drives the station yet, else it is
//!   told `refused` and closed;
//! - the operator's **reader** thread turns its frames into [`StationEvent`]s on a bounded channel
//!   (full: the frame is dropped and counted, so a flooding page can neither grow memory nor
//!   hold up the session), and its **writer** thread sends what the session hands it
//!   ([`Outgoing`], also a bounded channel that the session never waits on).
//!
//! The session side ([`super::WebDevice`]) only receives events and queues outgoing frames.

use super::http::{self, Request};
use super::messages::{MAX_RTT_SAMPLES, PageMsg, ServerMsg, StateMsg};
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Bytes, Message, WebSocket};

/// Connections handled at once (page files and sockets); more are closed unanswered.
pub const MAX_CONNECTIONS: usize = 32;
/// Largest WebSocket message or frame accepted, bytes; a larger one closes the connection.
pub const MAX_MESSAGE: usize = 16 * 1024;
/// Events queued for the session (about 2.8 s of poses at 90 Hz); more are dropped.
pub const EVENT_QUEUE: usize = 256;
/// Frames queued for the page; more are dropped (the page is not reading).
pub const OUT_QUEUE: usize = 256;

/// What the operator page did, for the session.
#[derive(Debug)]
pub enum StationEvent {
    /// A binary frame (a pose packet, or not) from connection `conn`.
    Frame {
        /// Connection.
        conn: u64,
        /// Its bytes.
        bytes: Bytes,
    },
    /// A control message from connection `conn`.
    Page {
        /// Connection.
        conn: u64,
        /// The message.
        msg: PageMsg,
    },
    /// Connection `conn` closed.
    Closed {
        /// Connection.
        conn: u64,
    },
}

/// What the session sends to the page.
#[derive(Debug)]
pub enum Outgoing {
    /// A guidance packet.
    Guidance([u8; crate::protocol::GUIDANCE_PACKET_LEN]),
    /// A JSON control message.
    Text(String),
    /// A state message (serialised on the writer thread).
    State(Box<StateMsg>),
}

/// Counters of the station (all monotone).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StationStats {
    /// Operator connections accepted.
    pub connections: u64,
    /// Second pages refused while one drives the station.
    pub refused_peers: u64,
    /// Text frames that are no control message.
    pub bad_control: u64,
    /// Frames dropped because the session's queue was full (a flooding page).
    pub flood_dropped: u64,
    /// Connections closed for a frame over [`MAX_MESSAGE`] or a protocol error.
    pub protocol_closed: u64,
    /// Frames for the page dropped because its queue was full.
    pub send_dropped: u64,
    /// Connections closed unanswered because [`MAX_CONNECTIONS`] were being handled.
    pub busy_closed: u64,
}

#[derive(Default)]
struct Counters {
    connections: AtomicU64,
    refused_peers: AtomicU64,
    bad_control: AtomicU64,
    flood_dropped: AtomicU64,
    protocol_closed: AtomicU64,
    send_dropped: AtomicU64,
    busy_closed: AtomicU64,
}

/// The operator connection, as the station publishes to it.
struct Operator {
    conn: u64,
    peer: SocketAddr,
    out: SyncSender<Outgoing>,
}

/// What a page that connects is told first.
#[derive(Default)]
struct Published {
    operator: Option<Operator>,
    /// The `trial` message of the trial waiting or running.
    trial: Option<String>,
    /// The `done` message once the session is over.
    done: Option<String>,
}

struct Shared {
    published: Mutex<Published>,
    events: SyncSender<StationEvent>,
    next_conn: AtomicU64,
    handling: AtomicUsize,
    counters: Counters,
}

/// The operator station: an HTTP + WebSocket server for one operator page, shared by the
/// trials of a session or a study.
pub struct WebStation {
    addr: SocketAddr,
    shared: Arc<Shared>,
    events: Mutex<Receiver<StationEvent>>,
}

impl std::fmt::Debug for WebStation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebStation")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

fn ws_config() -> WebSocketConfig {
    WebSocketConfig::default()
        .read_buffer_size(4 * 1024)
        .write_buffer_size(0)
        .max_message_size(Some(MAX_MESSAGE))
        .max_frame_size(Some(MAX_MESSAGE))
}

impl WebStation {
    /// Binds `addr` (loopback unless asked otherwise; port 0 picks a free one) and starts
    /// serving.
    pub fn bind(addr: SocketAddr) -> io::Result<Arc<WebStation>> {
        let listener = TcpListener::bind(addr)?;
        let addr = listener.local_addr()?;
        let (tx, rx) = sync_channel(EVENT_QUEUE);
        let shared = Arc::new(Shared {
            published: Mutex::new(Published::default()),
            events: tx,
            next_conn: AtomicU64::new(1),
            handling: AtomicUsize::new(0),
            counters: Counters::default(),
        });
        let acceptor = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("tandem-web-accept".into())
            .spawn(move || accept_loop(&listener, &acceptor))?;
        Ok(Arc::new(WebStation {
            addr,
            shared,
            events: Mutex::new(rx),
        }))
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Counters so far.
    pub fn stats(&self) -> StationStats {
        let c = &self.shared.counters;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        StationStats {
            connections: get(&c.connections),
            refused_peers: get(&c.refused_peers),
            bad_control: get(&c.bad_control),
            flood_dropped: get(&c.flood_dropped),
            protocol_closed: get(&c.protocol_closed),
            send_dropped: get(&c.send_dropped),
            busy_closed: get(&c.busy_closed),
        }
    }

    /// Publishes the `trial` message (sent now to the page, and to any page that connects
    /// later) and forgets a previous `done`.
    pub fn publish_trial(&self, json: String) {
        let mut p = self.shared.lock();
        p.done = None;
        if let Some(op) = &p.operator {
            self.shared.queue(op, Outgoing::Text(json.clone()));
        }
        p.trial = Some(json);
    }

    /// Tells the page the trial ended; it stays published as ended (no `trial` is resent).
    pub fn trial_ended(&self, msg: &ServerMsg<'_>) {
        let mut p = self.shared.lock();
        p.trial = None;
        if let Some(op) = &p.operator {
            self.shared.queue(op, Outgoing::Text(msg.to_json()));
        }
    }

    /// Tells the page (and any page that connects later) that the session is over.
    pub fn done(&self, message: &str) {
        let json = ServerMsg::Done { message }.to_json();
        let mut p = self.shared.lock();
        p.trial = None;
        if let Some(op) = &p.operator {
            self.shared.queue(op, Outgoing::Text(json.clone()));
        }
        p.done = Some(json);
    }

    /// Queues `out` for the operator page if it is connection `conn` (never waits).
    pub fn send(&self, conn: u64, out: Outgoing) {
        let p = self.shared.lock();
        if let Some(op) = p.operator.as_ref().filter(|op| op.conn == conn) {
            self.shared.queue(op, out);
        }
    }

    /// The operator connection now (id and peer address), if a page is connected.
    pub fn operator(&self) -> Option<(u64, SocketAddr)> {
        self.shared
            .lock()
            .operator
            .as_ref()
            .map(|op| (op.conn, op.peer))
    }

    /// Waits up to `timeout` for the next event. `None` on time-out.
    pub fn next_event(&self, timeout: Duration) -> Option<StationEvent> {
        let rx = self.events.lock().unwrap_or_else(|e| e.into_inner());
        // Disconnected cannot happen (the station holds a sender): like a time-out.
        rx.recv_timeout(timeout).ok()
    }

    /// Drops every queued event (a new trial starts from a clean queue).
    pub fn drain_events(&self) {
        let rx = self.events.lock().unwrap_or_else(|e| e.into_inner());
        while rx.try_recv().is_ok() {}
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Published> {
        self.published.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn queue(&self, op: &Operator, out: Outgoing) {
        if let Err(TrySendError::Full(_)) = op.out.try_send(out) {
            self.counters.send_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn event(&self, e: StationEvent) {
        if let Err(TrySendError::Full(_)) = self.events.try_send(e) {
            self.counters.flood_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        if shared.handling.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            shared.handling.fetch_sub(1, Ordering::SeqCst);
            shared.counters.busy_closed.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        let mine = Arc::clone(shared);
        let spawned = std::thread::Builder::new()
            .name("tandem-web-conn".into())
            .spawn(move || {
                let _ = handle(stream, &mine);
                mine.handling.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            // The thread could not start: the connection (moved into the closure) is closed,
            // and the count it would have released is released here.
            shared.handling.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// One connection: a file of the page, or the operator socket.
fn handle(mut stream: TcpStream, shared: &Arc<Shared>) -> io::Result<()> {
    let _ = stream.set_nodelay(true);
    let req = http::read_request(&mut stream)?;
    if req != Request::Upgrade {
        return http::answer(stream, &req);
    }
    let peer = stream.peer_addr()?;
    stream.set_read_timeout(Some(http::HEAD_TIMEOUT))?;
    let mut ws = tungstenite::accept_with_config(stream, Some(ws_config()))
        .map_err(|e| io::Error::other(e.to_string()))?;
    ws.get_mut().set_read_timeout(None)?;
    let conn = shared.next_conn.fetch_add(1, Ordering::Relaxed);
    let (tx, rx) = sync_channel(OUT_QUEUE);
    {
        let mut p = shared.lock();
        if p.operator.is_some() {
            drop(p);
            shared
                .counters
                .refused_peers
                .fetch_add(1, Ordering::Relaxed);
            let reason = "Another operator page is already connected to this Tandem session. \
                          Close this tab, or close the other one and reload this page.";
            let _ = ws.send(Message::text(ServerMsg::Refused { reason }.to_json()));
            let _ = ws.close(None);
            let _ = ws.flush();
            return Ok(());
        }
        shared.counters.connections.fetch_add(1, Ordering::Relaxed);
        let op = Operator {
            conn,
            peer,
            out: tx,
        };
        shared.queue(
            &op,
            Outgoing::Text(ServerMsg::Welcome { protocol: 1 }.to_json()),
        );
        for json in [&p.trial, &p.done].into_iter().flatten() {
            shared.queue(&op, Outgoing::Text(json.clone()));
        }
        p.operator = Some(op);
    }
    let writer_stream = ws.get_ref().try_clone()?;
    std::thread::Builder::new()
        .name("tandem-web-write".into())
        .spawn(move || write_loop(writer_stream, &rx))?;
    read_loop(&mut ws, conn, shared);
    {
        let mut p = shared.lock();
        if p.operator.as_ref().is_some_and(|op| op.conn == conn) {
            // Dropping the sender ends the writer thread.
            p.operator = None;
        }
    }
    let _ = ws.get_ref().shutdown(std::net::Shutdown::Both);
    shared.event(StationEvent::Closed { conn });
    Ok(())
}

/// Reads the operator's frames until it closes or breaks the protocol.
fn read_loop(ws: &mut WebSocket<TcpStream>, conn: u64, shared: &Shared) {
    loop {
        match ws.read() {
            Ok(Message::Binary(bytes)) => shared.event(StationEvent::Frame { conn, bytes }),
            Ok(Message::Text(text)) => match serde_json::from_str::<PageMsg>(&text) {
                Ok(mut msg) => {
                    if let PageMsg::Rtt { samples_ms } = &mut msg {
                        samples_ms.truncate(MAX_RTT_SAMPLES);
                    }
                    shared.event(StationEvent::Page { conn, msg });
                }
                Err(_) => {
                    shared.counters.bad_control.fetch_add(1, Ordering::Relaxed);
                }
            },
            Ok(Message::Close(_)) => return,
            Ok(_) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return;
            }
            Err(tungstenite::Error::Io(_)) => return,
            Err(_) => {
                shared
                    .counters
                    .protocol_closed
                    .fetch_add(1, Ordering::Relaxed);
                return;
            }
        }
    }
}

/// Sends what the session queues, until the operator's sender is dropped. This is the only
/// thread that writes frames to the socket (the reader answers a close frame at the very
/// end, after which nothing is written).
fn write_loop(stream: TcpStream, rx: &Receiver<Outgoing>) {
    let mut ws = WebSocket::from_raw_socket(stream, Role::Server, Some(ws_config()));
    while let Ok(out) = rx.recv() {
        let msg = match out {
            Outgoing::Guidance(bytes) => Message::Binary(Bytes::copy_from_slice(&bytes)),
            Outgoing::Text(json) => Message::text(json),
            Outgoing::State(state) => Message::text(ServerMsg::State(&state).to_json()),
        };
        if ws.send(msg).is_err() {
            return;
        }
    }
}
