//! The viewer's HTTP layer: a small HTTP/1.1 server with hard limits, and the guard that
//! lets in only the viewer's own page and user.
//!
//! Each connection carries one request and is closed after its response. A request's head
//! (request line and headers) is read up to [`MAX_HEAD`] bytes and its body up to
//! [`MAX_BODY`]; a client that sends neither within [`IO_TIMEOUT`] is dropped. So no
//! request, however large or slow, holds more than a bounded buffer and a worker for a
//! bounded time.

#![warn(missing_docs)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::time::Duration;

/// The largest request head (request line and headers) read, in bytes.
pub const MAX_HEAD: usize = 16 * 1024;
/// The most headers a request may have.
pub const MAX_HEADERS: usize = 64;
/// The largest request body read, in bytes.
pub const MAX_BODY: usize = 4096;
/// How long a client may take to send its request, or to take a response.
pub const IO_TIMEOUT: Duration = Duration::from_secs(5);

/// A request, read whole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Request {
    /// The method (`GET`, `POST`).
    pub method: String,
    /// The request target: a path and perhaps a query (`/api/history?since=3`).
    pub target: String,
    /// The headers, names as sent.
    pub headers: Vec<(String, String)>,
    /// The body (empty without `Content-Length`).
    pub body: Vec<u8>,
}

impl Request {
    /// The value of header `name` (case-insensitive), if sent once; a header sent twice is
    /// refused when the request is read, so there is no doubt which one counts.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v.as_str())
    }

    /// The path, without the query.
    pub fn path(&self) -> &str {
        self.target.split('?').next().unwrap_or("")
    }

    /// The value of `key` in the query, if given, both decoded as a browser's
    /// `URLSearchParams` encodes them: `+` is a space and `%XX` the byte XX, the bytes then
    /// read as UTF-8 (a sequence that is not UTF-8 becomes U+FFFD, and a `%` not followed by
    /// two hexadecimal digits stays as it is). So `?robot=r%C3%A9+1` gives `ré 1`.
    pub fn query(&self, key: &str) -> Option<String> {
        let q = self.target.split_once('?')?.1;
        q.split('&')
            .filter_map(|kv| kv.split_once('='))
            .find(|(k, _)| form_decode(k) == key)
            .map(|(_, v)| form_decode(v))
    }
}

/// One name or value of a query, decoded as [`Request::query`] says.
fn form_decode(text: &str) -> String {
    let hex = |b: u8| (b as char).to_digit(16).map(|d| d as u8);
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        match (bytes[k], bytes.get(k + 1).copied().and_then(hex), bytes.get(k + 2).copied().and_then(hex)) {
            (b'%', Some(hi), Some(lo)) => {
                out.push(hi << 4 | lo);
                k += 3;
            }
            (b'+', _, _) => {
                out.push(b' ');
                k += 1;
            }
            (b, _, _) => {
                out.push(b);
                k += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A response.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Response {
    /// The status code.
    pub status: u16,
    /// The content type.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

impl Response {
    /// A response of `status` with a body of `content_type`.
    pub fn new(status: u16, content_type: &'static str, body: impl Into<Vec<u8>>) -> Response {
        Response { status, content_type, body: body.into() }
    }

    /// A JSON error: `{"error": message}`.
    pub fn error(status: u16, message: &str) -> Response {
        let body = serde_json::json!({ "error": message }).to_string();
        Response::new(status, "application/json", body)
    }

    /// Writes the response, closing the connection after it.
    pub fn write_to(&self, w: &mut impl Write) -> std::io::Result<()> {
        write!(
            w,
            "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
            self.status,
            reason(self.status),
            self.content_type,
            self.body.len()
        )?;
        w.write_all(&self.body)?;
        w.flush()
    }
}

/// The reason phrase of a status code.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        501 => "Not Implemented",
        503 => "Service Unavailable",
        _ => "",
    }
}

/// Why a request was not read: the response to send instead.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// The status code.
    pub status: u16,
    /// What was wrong.
    pub message: &'static str,
}

fn refuse(status: u16, message: &'static str) -> Refusal {
    Refusal { status, message }
}

/// Reads one request from `r`, within the limits; `Ok(None)` if the client closed the
/// connection before sending anything.
pub fn read_request(r: &mut impl BufRead) -> Result<Option<Request>, Refusal> {
    let mut head = Vec::new();
    loop {
        let before = head.len();
        // Never more than the rest of the allowance, so a line without an end stops there.
        let n = r
            .by_ref()
            .take((MAX_HEAD + 1 - head.len()) as u64)
            .read_until(b'\n', &mut head)
            .map_err(|_| refuse(408, "the request did not arrive in time"))?;
        if n == 0 {
            return if head.is_empty() { Ok(None) } else { Err(refuse(400, "the request ended inside its head")) };
        }
        if head.len() > MAX_HEAD {
            return Err(refuse(431, "the request's head is larger than 16 KiB"));
        }
        let line = &head[before..];
        if line == b"\r\n" || line == b"\n" {
            if before == 0 {
                // Blank lines before a request line are allowed (RFC 9112 §2.2).
                head.clear();
                continue;
            }
            break;
        }
    }
    let (method, target, headers) = parse_head(&head)?;
    let mut req = Request { method, target, headers, body: Vec::new() };
    let length = match (req.header("Content-Length"), req.header("Transfer-Encoding")) {
        (_, Some(_)) => return Err(refuse(501, "chunked bodies are not taken: send a Content-Length")),
        (None, None) => 0,
        (Some(v), None) => v.trim().parse::<usize>().map_err(|_| refuse(400, "Content-Length is not a number"))?,
    };
    if length > MAX_BODY {
        return Err(refuse(413, "the body is larger than 4 KiB"));
    }
    req.body = vec![0; length];
    r.read_exact(&mut req.body).map_err(|_| refuse(400, "the body is shorter than its Content-Length"))?;
    Ok(Some(req))
}

/// The request line and headers of a head that ends with its blank line.
type Head = (String, String, Vec<(String, String)>);

/// Parses a request head: the request line, then `Name: value` lines.
pub fn parse_head(head: &[u8]) -> Result<Head, Refusal> {
    let text = std::str::from_utf8(head).map_err(|_| refuse(400, "the request's head is not UTF-8"))?;
    let mut lines = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l));
    let request_line = lines.next().unwrap_or_default();
    let mut parts = request_line.split(' ');
    let (method, target, version) = match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(m), Some(t), Some(v), None) => (m, t, v),
        _ => return Err(refuse(400, "the request line is not `METHOD TARGET HTTP/1.1`")),
    };
    if !matches!(version, "HTTP/1.1" | "HTTP/1.0") {
        return Err(refuse(400, "only HTTP/1.0 and HTTP/1.1 are spoken"));
    }
    if method.is_empty() || !method.bytes().all(|b| b.is_ascii_uppercase()) {
        return Err(refuse(400, "the method is not a word in capitals"));
    }
    if !target.starts_with('/') || target.bytes().any(|b| b.is_ascii_control()) {
        return Err(refuse(400, "the target must be a path starting with /"));
    }
    let mut headers: Vec<(String, String)> = Vec::new();
    for line in lines.take_while(|l| !l.is_empty()) {
        let (name, value) = line.split_once(':').ok_or(refuse(400, "a header line has no `:`"))?;
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_".contains(&b)) {
            return Err(refuse(400, "a header's name is not a token"));
        }
        if value.bytes().any(|b| b.is_ascii_control() && b != b'\t') {
            return Err(refuse(400, "a header's value has a control character"));
        }
        if headers.iter().any(|(k, _)| k.eq_ignore_ascii_case(name)) {
            return Err(refuse(400, "a header is sent twice"));
        }
        if headers.len() == MAX_HEADERS {
            return Err(refuse(431, "more than 64 headers"));
        }
        headers.push((name.to_string(), value.trim().to_string()));
    }
    Ok((method.to_string(), target.to_string(), headers))
}

/// Who may use the viewer: its port, and the session's token.
pub struct Guard {
    port: u16,
    /// The session's token, which the served page carries and every control must send
    /// back as `X-Preyswarm-Token`.
    pub token: String,
}

impl Guard {
    /// A guard for a server on `port`, with a fresh unguessable token.
    pub fn new(port: u16) -> Guard {
        use std::hash::{BuildHasher, Hasher};
        // Two keys of the standard library's randomly seeded hasher: 128 unguessable bits.
        let part = |k: u64| {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_u64(k ^ std::process::id() as u64);
            h.finish()
        };
        Guard::with_token(port, format!("{:016x}{:016x}", part(1), part(2)))
    }

    /// A guard with a given token (for tests).
    pub fn with_token(port: u16, token: String) -> Guard {
        Guard { port, token }
    }

    /// Why `req` is refused, if it is: a `Host` other than the loopback address served
    /// (DNS rebinding); for a `POST`, another `Origin`, a body that is not JSON, or a
    /// missing or wrong token.
    pub fn refuse(&self, req: &Request) -> Option<&'static str> {
        let p = self.port;
        let loopback = [format!("127.0.0.1:{p}"), format!("localhost:{p}"), format!("[::1]:{p}")];
        match req.header("Host") {
            Some(h) if loopback.iter().any(|l| l.eq_ignore_ascii_case(h)) => {}
            _ => return Some("this server answers only to its loopback address (Host)"),
        }
        if req.method != "POST" {
            return None;
        }
        let origins = [format!("http://127.0.0.1:{p}"), format!("http://localhost:{p}"), format!("http://[::1]:{p}")];
        if let Some(o) = req.header("Origin")
            && !origins.iter().any(|x| x.eq_ignore_ascii_case(o))
        {
            return Some("controls are taken only from the viewer's own page (Origin)");
        }
        if !req.header("Content-Type").is_some_and(|c| c.starts_with("application/json")) {
            return Some("a control is JSON (Content-Type: application/json)");
        }
        if req.header("X-Preyswarm-Token") != Some(self.token.as_str()) {
            return Some("a control must carry the session's token, which the viewer's page holds");
        }
        None
    }
}

/// Serves `listener` with `workers` threads until the process ends: each reads a request
/// within the limits, lets `guard` refuse it (403), and answers it with `handle`.
pub fn serve<H>(listener: TcpListener, workers: usize, guard: Guard, handle: H) -> std::io::Result<()>
where
    H: Fn(&Request) -> Response + Send + Sync + 'static,
{
    let (guard, handle) = (Arc::new(guard), Arc::new(handle));
    let mut threads = Vec::new();
    for _ in 0..workers.max(1) {
        let (listener, guard, handle) = (listener.try_clone()?, guard.clone(), handle.clone());
        threads.push(std::thread::spawn(move || {
            for stream in listener.incoming().flatten() {
                connection(stream, &guard, &*handle);
            }
        }));
    }
    for t in threads {
        let _ = t.join();
    }
    Ok(())
}

/// Answers the one request of a connection.
fn connection(stream: TcpStream, guard: &Guard, handle: &dyn Fn(&Request) -> Response) {
    if stream.set_read_timeout(Some(IO_TIMEOUT)).is_err() || stream.set_write_timeout(Some(IO_TIMEOUT)).is_err() {
        return;
    }
    let Ok(mut out) = stream.try_clone() else { return };
    let mut reader = BufReader::new(stream);
    let (response, refused) = match read_request(&mut reader) {
        Ok(None) => return,
        Ok(Some(req)) => match guard.refuse(&req) {
            Some(why) => (Response::error(403, why), false),
            None => (handle(&req), false),
        },
        Err(r) => (Response::error(r.status, r.message), true),
    };
    let _ = response.write_to(&mut out);
    let _ = out.shutdown(std::net::Shutdown::Write);
    if refused {
        // The client may still be sending what was refused. Closing with it unread would
        // reset the connection and could lose the answer before the client reads it, so
        // read and discard a bounded amount more of it (never kept: memory stays bounded),
        // for at most a second, then close.
        let _ = reader.get_ref().set_read_timeout(Some(Duration::from_millis(200)));
        let until = std::time::Instant::now() + Duration::from_secs(1);
        let mut left = DRAIN_AFTER_REFUSAL;
        let mut buf = [0u8; 8192];
        while left > 0 && std::time::Instant::now() < until {
            match reader.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => left = left.saturating_sub(n as u64),
            }
        }
    }
}

/// How much more of a refused request is read and discarded before its connection closes.
const DRAIN_AFTER_REFUSAL: u64 = 16 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    fn read(bytes: &[u8]) -> Result<Option<Request>, Refusal> {
        read_request(&mut std::io::Cursor::new(bytes))
    }

    #[test]
    fn a_request_is_read_with_its_headers_query_and_body() {
        let r = read(b"POST /api/control?x=1&y=2 HTTP/1.1\r\nHost: 127.0.0.1:8\r\nContent-Length: 4\r\n\r\nabcdEXTRA")
            .unwrap()
            .unwrap();
        assert_eq!(
            (r.method.as_str(), r.path(), r.query("y").as_deref(), r.query("z")),
            ("POST", "/api/control", Some("2"), None)
        );
        assert_eq!(r.header("host"), Some("127.0.0.1:8"));
        assert_eq!(r.body, b"abcd");
        assert_eq!(read(b"").unwrap(), None);
    }

    #[test]
    fn a_query_s_names_and_values_are_decoded_as_a_browser_encodes_them() {
        let q = |target: &str, key: &str| {
            Request { method: "GET".into(), target: target.into(), headers: vec![], body: vec![] }.query(key)
        };
        // What encodeURIComponent makes of a space, a plus, a comma and an accented letter.
        assert_eq!(q("/t?robot=r%201%2B2%2Cx%C3%A9", "robot").as_deref(), Some("r 1+2,xé"));
        assert_eq!(q("/t?robot=a+b", "robot").as_deref(), Some("a b"));
        // A name is decoded before it is compared.
        assert_eq!(q("/t?x=1&ro%62ot=Mind3", "robot").as_deref(), Some("Mind3"));
        // A `%` without two hexadecimal digits after it stays; bytes that are not UTF-8
        // become U+FFFD; the upper and lower case digits read the same.
        assert_eq!(q("/t?robot=%zz%4", "robot").as_deref(), Some("%zz%4"));
        assert_eq!(q("/t?robot=%FFa%2f%2F", "robot").as_deref(), Some("\u{FFFD}a//"));
        assert_eq!(q("/t?robot=", "robot").as_deref(), Some(""));
        assert_eq!(q("/t?robots=1", "robot"), None);
        assert_eq!(q("/t", "robot"), None);
    }

    #[test]
    fn heads_and_bodies_beyond_the_limits_are_refused_without_reading_them_whole() {
        let mut big = b"GET / HTTP/1.1\r\nX-A: ".to_vec();
        big.extend(std::iter::repeat_n(b'a', 300_000));
        // The reader stops at the limit: what follows the allowance is never read.
        let mut cursor = std::io::Cursor::new(&big[..]);
        assert_eq!(read_request(&mut cursor).unwrap_err().status, 431);
        assert!(cursor.position() as usize <= MAX_HEAD + 1);
        let many: String = (0..65).map(|i| format!("X-{i}: v\r\n")).collect();
        assert_eq!(read(format!("GET / HTTP/1.1\r\n{many}\r\n").as_bytes()).unwrap_err().status, 431);
        assert_eq!(read(b"POST / HTTP/1.1\r\nContent-Length: 5000\r\n\r\n").unwrap_err().status, 413);
        assert_eq!(read(b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n").unwrap_err().status, 501);
        assert_eq!(read(b"POST / HTTP/1.1\r\nContent-Length: 9\r\n\r\nabc").unwrap_err().status, 400);
    }

    #[test]
    fn malformed_heads_are_refused() {
        for bad in [
            &b"GET /\r\n\r\n"[..],
            b"GET / HTTP/2\r\n\r\n",
            b"get / HTTP/1.1\r\n\r\n",
            b"GET x HTTP/1.1\r\n\r\n",
            b"GET / HTTP/1.1\r\nNo colon\r\n\r\n",
            b"GET / HTTP/1.1\r\nHost: a\r\nhost: b\r\n\r\n",
            b"GET / HTTP/1.1\r\nX: a\x01b\r\n\r\n",
            b"GET / HTTP/1.1\r\nX: \xff\r\n\r\n",
            b"GET / HTTP/1.1\r\nHost: a",
        ] {
            assert_eq!(read(bad).unwrap_err().status, 400, "{}", String::from_utf8_lossy(bad));
        }
    }

    #[test]
    fn the_guard_admits_only_the_loopback_host_and_controls_from_the_page() {
        let g = Guard::with_token(8000, "t0k".into());
        let req = |method: &str, headers: &[(&str, &str)]| Request {
            method: method.into(),
            target: "/api/control".into(),
            headers: headers.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
            body: Vec::new(),
        };
        assert_eq!(g.refuse(&req("GET", &[("Host", "localhost:8000")])), None);
        assert!(g.refuse(&req("GET", &[("Host", "evil.example:8000")])).is_some());
        assert!(g.refuse(&req("GET", &[])).is_some());
        let ok = [("Host", "127.0.0.1:8000"), ("Content-Type", "application/json"), ("X-Preyswarm-Token", "t0k")];
        assert_eq!(g.refuse(&req("POST", &ok)), None);
        let mut foreign = ok.to_vec();
        foreign.push(("Origin", "http://evil.example"));
        assert!(g.refuse(&req("POST", &foreign)).unwrap().contains("Origin"));
        let plain = [ok[0], ("Content-Type", "text/plain"), ok[2]];
        assert!(g.refuse(&req("POST", &plain)).unwrap().contains("JSON"));
        assert!(g.refuse(&req("POST", &ok[..2])).unwrap().contains("token"));
        assert!(g.refuse(&req("POST", &[ok[0], ok[1], ("X-Preyswarm-Token", "t0K")])).is_some());
    }

    #[test]
    fn a_response_states_its_length_and_closes() {
        let mut out = Vec::new();
        Response::new(200, "text/plain", "hi").write_to(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("HTTP/1.1 200 OK\r\n") && text.contains("Content-Length: 2\r\n"), "{text}");
        assert!(text.contains("Connection: close\r\n") && text.ends_with("\r\n\r\nhi"), "{text}");
    }
}
