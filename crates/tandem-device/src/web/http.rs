//! The station's HTTP side: one request head read within bounds (size and time), the page's
//! files answered from the embedded assets, and the WebSocket upgrade recognised.

use super::assets;
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// Largest request head read (a browser's is under 2 KiB).
pub const MAX_HEAD: usize = 16 * 1024;
/// How long a client may take to send its request head.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// What a request asks for.
#[derive(Debug, PartialEq, Eq)]
pub enum Request {
    /// A file of the page (the URL path, without its query).
    Get(String),
    /// The operator WebSocket (`GET /ws` with `Upgrade: websocket`).
    Upgrade,
    /// Anything else: answered with this status line and message.
    Bad(&'static str, &'static str),
}

/// Reads one request head from `stream` (without consuming anything after it) and says what
/// it asks for. `Err` only on an IO error or a time-out; a malformed head is `Request::Bad`.
pub fn read_request(stream: &mut TcpStream) -> io::Result<Request> {
    stream.set_read_timeout(Some(HEAD_TIMEOUT))?;
    let mut buf = [0u8; MAX_HEAD];
    let mut len = 0;
    let start = std::time::Instant::now();
    loop {
        if start.elapsed() > HEAD_TIMEOUT {
            return Err(io::ErrorKind::TimedOut.into());
        }
        // Peek so that the WebSocket handshake can read the same head again.
        let n = stream.peek(&mut buf)?;
        if n == 0 {
            return Err(io::ErrorKind::UnexpectedEof.into());
        }
        if n == len {
            // Nothing new yet: wait for more (bounded by the read time-out).
            std::thread::sleep(Duration::from_millis(2));
        }
        len = n;
        let mut headers = [httparse::EMPTY_HEADER; 64];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(&buf[..len]) {
            Ok(httparse::Status::Complete(_)) => return Ok(classify(&req)),
            Ok(httparse::Status::Partial) if len < MAX_HEAD => continue,
            Ok(httparse::Status::Partial) => {
                return Ok(Request::Bad(
                    "431 Request Header Fields Too Large",
                    "request head too large",
                ));
            }
            Err(_) => return Ok(Request::Bad("400 Bad Request", "malformed request")),
        }
    }
}

fn classify(req: &httparse::Request) -> Request {
    if req.method != Some("GET") {
        return Request::Bad("405 Method Not Allowed", "only GET is served");
    }
    let path = req.path.unwrap_or("/");
    let path = path.split(['?', '#']).next().unwrap_or("/");
    let upgrade = req.headers.iter().any(|h| {
        h.name.eq_ignore_ascii_case("upgrade")
            && std::str::from_utf8(h.value).is_ok_and(|v| v.eq_ignore_ascii_case("websocket"))
    });
    match (path, upgrade) {
        ("/ws", true) => Request::Upgrade,
        ("/ws", false) => Request::Bad("426 Upgrade Required", "this path is the WebSocket"),
        _ if path.split('/').any(|seg| seg == "..") => Request::Bad("400 Bad Request", "bad path"),
        _ => Request::Get(path.to_string()),
    }
}

/// Answers a non-WebSocket request on `stream` and closes it.
pub fn answer(mut stream: TcpStream, req: &Request) -> io::Result<()> {
    // Drain the head we peeked at (a browser sends no body with GET).
    let mut sink = [0u8; MAX_HEAD];
    let _ = stream.set_read_timeout(Some(Duration::from_millis(1)));
    let _ = stream.read(&mut sink);
    let (status, ctype, body): (&str, &str, &[u8]) = match req {
        Request::Get(path) => match assets::page_asset(path) {
            Some((bytes, ctype)) => ("200 OK", ctype, bytes),
            None => ("404 Not Found", "text/plain; charset=utf-8", b"not found"),
        },
        Request::Bad(status, msg) => (status, "text/plain; charset=utf-8", msg.as_bytes()),
        Request::Upgrade => (
            "400 Bad Request",
            "text/plain; charset=utf-8",
            b"unexpected upgrade",
        ),
    };
    stream.set_write_timeout(Some(HEAD_TIMEOUT))?;
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body)?;
    stream.flush()
}
