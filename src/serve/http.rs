//! The connections: HTTP/1.1 over TCP with hyper, one request per connection, each request's
//! head read and checked by [`Gate`] before hyper sees it.
//!
//! Why not `axum::serve`: hyper answers a request it cannot take (an address over 64 KB, too
//! many or too long headers, bytes that are not HTTP) itself, with an empty body and no way
//! to add one, and docs/serve.md promises a page that says what was wrong for every 4xx. The
//! gate reads the head first, answers those cases with such a page (400, 408, 414, 431), and
//! hands every other request to hyper unchanged. One request per connection (no keep-alive)
//! keeps that simple: a connection's first head is its only one. On loopback a new
//! connection costs some 50 µs.

use super::error::error_page;
use axum::Router;
use axum::http::StatusCode;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll, ready};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};

/// The longest request line taken, bytes: below hyper's own limit on the address (65 534),
/// so hyper never refuses one with its empty answer.
pub const MAX_REQUEST_LINE: usize = 65_000;

/// The longest request head (request line and headers) taken, bytes.
pub const MAX_HEAD: usize = 128 << 10;

/// Headers taken at most (hyper's default).
pub const MAX_HEADERS: usize = 100;

/// How long a client may take to send its request head.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);

/// How long, and how many bytes, a refused request's remaining bytes are read and dropped
/// before the connection closes: closing with unread bytes would reset the connection and
/// could throw away the page before the client reads it.
const DRAIN: (Duration, usize) = (Duration::from_secs(2), 4 << 20);

/// What a head in the making says.
#[derive(Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The head is not complete yet.
    More,
    /// A complete, well-formed head of `len` bytes: hand it to hyper.
    Pass,
    /// Answer with this status and message instead.
    Refuse(StatusCode, String),
}

/// The check of the bytes of a request received so far (see the module doc), and how far a
/// head in the making has been searched, so that a chunk costs the gate only its own bytes:
/// rescanning the whole buffer on every chunk made a 60 KB head sent one byte at a time cost
/// the server 2.3 s of CPU (0.5-1.0 s now, nearly all of it the read calls).
#[derive(Debug, Default)]
pub struct Scan {
    /// Where the request line ends (its `\n`), once seen.
    line_end: Option<usize>,
    /// Bytes searched for the first `\n`, or, once the line has ended, the offset from which
    /// the end of the head is still to be searched.
    searched: usize,
}

impl Scan {
    /// The verdict on `buf`, given that every earlier call of this scan saw a prefix of it
    /// and answered [`Verdict::More`].
    pub fn check(&mut self, buf: &[u8]) -> Verdict {
        if self.line_end.is_none() {
            self.line_end = buf[self.searched..]
                .iter()
                .position(|&b| b == b'\n')
                .map(|i| i + self.searched);
            // A head's end holds a `\n`, so it cannot begin before the line's end minus 1.
            self.searched = match self.line_end {
                Some(at) => at.saturating_sub(1),
                None => buf.len(),
            };
        }
        let line_len = self.line_end.unwrap_or(buf.len());
        if line_len > MAX_REQUEST_LINE {
            return Verdict::Refuse(
                StatusCode::URI_TOO_LONG,
                format!(
                    "the request's address is longer than {MAX_REQUEST_LINE} bytes; an SQL \
                     statement is at most {} bytes, and no page needs a longer address",
                    super::lockdown::MAX_SQL
                ),
            );
        }
        if self.line_end.is_none() {
            return Verdict::More;
        }
        let from = self.searched;
        let end = find(&buf[from..], b"\r\n\r\n")
            .map(|i| from + i + 4)
            .or_else(|| find(&buf[from..], b"\n\n").map(|i| from + i + 2));
        let Some(end) = end else {
            if buf.len() > MAX_HEAD {
                return Verdict::Refuse(
                    StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                    format!("the request's headers are longer than {MAX_HEAD} bytes in all"),
                );
            }
            // An end straddling this chunk and the next starts at most 3 bytes back.
            self.searched = buf.len().saturating_sub(3).max(from);
            return Verdict::More;
        };
        if end > MAX_HEAD {
            return Verdict::Refuse(
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                format!("the request's headers are longer than {MAX_HEAD} bytes in all"),
            );
        }
        let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(&buf[..end]) {
            Ok(httparse::Status::Complete(_)) => content_length(req.headers),
            Ok(httparse::Status::Partial) => Verdict::More,
            Err(httparse::Error::TooManyHeaders) => Verdict::Refuse(
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                format!("the request has more than {MAX_HEADERS} headers"),
            ),
            Err(e) => Verdict::Refuse(
                StatusCode::BAD_REQUEST,
                format!("the request is not HTTP/1.1 this server can read ({e})"),
            ),
        }
    }
}

/// A complete head passes unless its `Content-Length` is one hyper would refuse with its bare
/// 400: not a decimal number, or given twice with different values (RFC 9112 §6.3).
fn content_length(headers: &[httparse::Header<'_>]) -> Verdict {
    let mut seen: Option<&[u8]> = None;
    for h in headers
        .iter()
        .filter(|h| h.name.eq_ignore_ascii_case("content-length"))
    {
        let v = h.value.trim_ascii();
        if v.is_empty() || v.len() > 19 || !v.iter().all(u8::is_ascii_digit) {
            return Verdict::Refuse(
                StatusCode::BAD_REQUEST,
                format!(
                    "the request's Content-Length {:?} is not a number of bytes; the pages are \
                     read with GET, which needs no body",
                    String::from_utf8_lossy(h.value)
                ),
            );
        }
        if seen.is_some_and(|s| s != v) {
            return Verdict::Refuse(
                StatusCode::BAD_REQUEST,
                "the request has two Content-Length headers that differ".into(),
            );
        }
        seen = Some(v);
    }
    Verdict::Pass
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// A complete HTTP/1.1 answer of `status` with the error page for `message`, carrying the
/// same four security headers as every page the router answers (guard.rs).
fn refusal(status: StatusCode, message: &str) -> Vec<u8> {
    let body = error_page(status, message);
    let mut out = format!(
        "HTTP/1.1 {} {}\r\ncontent-type: text/html; charset=utf-8\r\ncontent-length: {}\r\n\
         connection: close\r\nx-frame-options: DENY\r\nx-content-type-options: nosniff\r\n\
         referrer-policy: same-origin\r\ncross-origin-resource-policy: same-origin\r\n\r\n",
        status.as_u16(),
        status.canonical_reason().unwrap_or("Error"),
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(body.as_bytes());
    out
}

enum State {
    /// Reading the head.
    Head(Vec<u8>, Scan),
    /// Handing the checked head (and anything read after it) to hyper.
    Replay(Vec<u8>, usize),
    /// Reads go straight to the socket.
    Open,
    /// Writing a refusal.
    Refuse(Vec<u8>, usize),
    /// Reading and dropping what the refused client still sends (`usize`: bytes left).
    Drain(usize),
    /// Done: reads end.
    Closed,
}

/// A connection whose request head is read and checked before hyper reads it (see the
/// module doc). Writes pass straight through.
pub struct Gate<IO> {
    io: IO,
    state: State,
    deadline: Pin<Box<tokio::time::Sleep>>,
}

impl<IO> Gate<IO> {
    /// A gate in front of `io`.
    pub fn new(io: IO) -> Gate<IO> {
        Gate {
            io,
            state: State::Head(Vec::new(), Scan::default()),
            deadline: Box::pin(tokio::time::sleep(HEAD_TIMEOUT)),
        }
    }
}

impl<IO: AsyncRead + AsyncWrite + Unpin> Gate<IO> {
    fn refuse(&mut self, status: StatusCode, message: &str) {
        self.state = State::Refuse(refusal(status, message), 0);
    }
}

impl<IO: AsyncRead + AsyncWrite + Unpin> AsyncRead for Gate<IO> {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        out: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        loop {
            match &mut me.state {
                State::Head(buf, scan) => {
                    if me.deadline.as_mut().poll(cx).is_ready() {
                        me.refuse(
                            StatusCode::REQUEST_TIMEOUT,
                            &format!(
                                "the request's head did not arrive within {} s",
                                HEAD_TIMEOUT.as_secs()
                            ),
                        );
                        continue;
                    }
                    let mut chunk = [0u8; 8192];
                    let mut rb = ReadBuf::new(&mut chunk);
                    ready!(Pin::new(&mut me.io).poll_read(cx, &mut rb))?;
                    if rb.filled().is_empty() {
                        // The client closed early: hyper sees what there is, then the end.
                        let rest = std::mem::take(buf);
                        me.state = State::Replay(rest, 0);
                        continue;
                    }
                    buf.extend_from_slice(rb.filled());
                    match scan.check(buf) {
                        Verdict::More => {}
                        Verdict::Pass => {
                            let head = std::mem::take(buf);
                            me.state = State::Replay(head, 0);
                        }
                        Verdict::Refuse(status, message) => me.refuse(status, &message),
                    }
                }
                State::Replay(buf, at) => {
                    if *at >= buf.len() {
                        me.state = State::Open;
                        continue;
                    }
                    let n = (buf.len() - *at).min(out.remaining());
                    out.put_slice(&buf[*at..*at + n]);
                    *at += n;
                    return Poll::Ready(Ok(()));
                }
                State::Open => return Pin::new(&mut me.io).poll_read(cx, out),
                State::Refuse(answer, at) => {
                    while *at < answer.len() {
                        let n = ready!(Pin::new(&mut me.io).poll_write(cx, &answer[*at..]))?;
                        if n == 0 {
                            return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
                        }
                        *at += n;
                    }
                    ready!(Pin::new(&mut me.io).poll_flush(cx))?;
                    me.deadline
                        .as_mut()
                        .reset(tokio::time::Instant::now() + DRAIN.0);
                    me.state = State::Drain(DRAIN.1);
                }
                State::Drain(left) => {
                    if me.deadline.as_mut().poll(cx).is_ready() || *left == 0 {
                        me.state = State::Closed;
                        continue;
                    }
                    let mut chunk = [0u8; 8192];
                    let mut rb = ReadBuf::new(&mut chunk);
                    match ready!(Pin::new(&mut me.io).poll_read(cx, &mut rb)) {
                        Ok(()) if !rb.filled().is_empty() => {
                            *left = left.saturating_sub(rb.filled().len());
                        }
                        _ => me.state = State::Closed,
                    }
                }
                State::Closed => return Poll::Ready(Ok(())),
            }
        }
    }
}

impl<IO: AsyncWrite + Unpin> AsyncWrite for Gate<IO> {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_shutdown(cx)
    }
}

/// How long answers in flight (a replay takes seconds) may finish after the stop signal.
const FINISH: Duration = Duration::from_secs(5);

/// Serves `app` on `listener` until `stop` resolves, then lets the answers in flight finish
/// (for at most [`FINISH`]).
pub async fn serve(listener: TcpListener, app: Router, stop: impl Future<Output = ()>) {
    let mut tasks = tokio::task::JoinSet::new();
    tokio::pin!(stop);
    loop {
        tokio::select! {
            () = &mut stop => break,
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => {
                    tasks.spawn(connection(stream, app.clone()));
                }
                // Out of file descriptors and the like: wait for connections to end.
                Err(_) => tokio::time::sleep(Duration::from_millis(50)).await,
            },
            Some(_) = tasks.join_next(), if !tasks.is_empty() => {}
        }
    }
    let _ =
        tokio::time::timeout(FINISH, async { while tasks.join_next().await.is_some() {} }).await;
}

/// One connection: one request, checked by the gate, answered by `app`.
async fn connection(stream: TcpStream, app: Router) {
    let _ = stream.set_nodelay(true);
    let io = TokioIo::new(Gate::new(stream));
    let _ = hyper::server::conn::http1::Builder::new()
        .keep_alive(false)
        .max_buf_size(MAX_HEAD + 8192)
        .serve_connection(io, TowerToHyperService::new(app))
        .await;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A whole buffer checked at once.
    fn check_head(buf: &[u8]) -> Verdict {
        Scan::default().check(buf)
    }

    #[test]
    fn a_refusal_is_a_whole_answer_with_every_security_header() {
        let answer = String::from_utf8(refusal(StatusCode::URI_TOO_LONG, "too long")).unwrap();
        let (head, body) = answer.split_once("\r\n\r\n").unwrap();
        assert!(head.starts_with("HTTP/1.1 414 URI Too Long\r\n"), "{head}");
        for h in [
            "x-frame-options: DENY",
            "x-content-type-options: nosniff",
            "referrer-policy: same-origin",
            "cross-origin-resource-policy: same-origin",
            &format!("content-length: {}", body.len()),
        ] {
            assert!(head.lines().any(|l| l == h), "{h} missing in {head}");
        }
        assert!(body.contains("too long"), "{body}");
    }

    #[test]
    fn a_head_checked_chunk_by_chunk_gets_the_verdict_of_the_whole() {
        let long_line = format!(
            "GET /{} HTTP/1.1\r\nHost: x\r\n\r\n",
            "x".repeat(MAX_REQUEST_LINE)
        );
        let many: String = (0..=MAX_HEADERS).map(|i| format!("h{i}: v\r\n")).collect();
        let many = format!("GET / HTTP/1.1\r\n{many}\r\n");
        let big = format!("GET / HTTP/1.1\r\nx: {}\r\n\r\n", "y".repeat(MAX_HEAD));
        let heads: Vec<&[u8]> = vec![
            b"GET / HTTP/1.1\r\nHost: x\r\n\r\n",
            b"GET / HTTP/1.1\nHost: x\n\n",
            b"GET / HTTP/1.1\r\n\r\n",
            b"GET / HTTP/1.1\n\nrest",
            b"\r\n\r\n",
            b"\n\n",
            b"GET / HTTP/1.1\r\nHost\x01: x\r\n\r\n",
            long_line.as_bytes(),
            many.as_bytes(),
            big.as_bytes(),
        ];
        for head in heads {
            // The whole-buffer check below is quadratic in chunks: small chunks for short heads.
            let chunks: &[usize] = if head.len() < 4096 {
                &[1, 2, 3, 5, 4096]
            } else {
                &[997, 4096]
            };
            for &chunk in chunks {
                let mut scan = Scan::default();
                let mut at = 0;
                let verdict = loop {
                    at = (at + chunk).min(head.len());
                    let v = scan.check(&head[..at]);
                    if v != Verdict::More || at == head.len() {
                        break (at, v);
                    }
                };
                // The first prefix the whole-buffer check does not wait on, and its verdict.
                let whole = (1..=head.len())
                    .filter(|n| n % chunk == 0 || *n == head.len())
                    .map(|n| (n, check_head(&head[..n])))
                    .find(|(n, v)| *v != Verdict::More || *n == head.len())
                    .unwrap();
                assert_eq!(
                    verdict,
                    whole,
                    "{:?} in chunks of {chunk}",
                    String::from_utf8_lossy(&head[..head.len().min(40)])
                );
            }
        }
    }

    #[test]
    fn heads_pass_wait_or_are_refused_with_a_status() {
        assert_eq!(check_head(b"GET / HTTP/1.1\r\nHost: x\r\n"), Verdict::More);
        assert_eq!(
            check_head(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n"),
            Verdict::Pass
        );
        assert_eq!(check_head(b"GET /"), Verdict::More);
        let long = format!("GET /sql?q={} HTTP/1.1", "x".repeat(MAX_REQUEST_LINE));
        assert!(matches!(
            check_head(long.as_bytes()),
            Verdict::Refuse(StatusCode::URI_TOO_LONG, _)
        ));
        // At the limits exactly, a request passes; one byte or one header more is refused.
        let line_of = |len: usize| {
            let pad = len - "GET / HTTP/1.1\r".len();
            format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "x".repeat(pad))
        };
        assert_eq!(
            check_head(line_of(MAX_REQUEST_LINE).as_bytes()),
            Verdict::Pass
        );
        assert!(matches!(
            check_head(line_of(MAX_REQUEST_LINE + 1).as_bytes()),
            Verdict::Refuse(StatusCode::URI_TOO_LONG, _)
        ));
        let headers = |n: usize| -> String { (0..n).map(|i| format!("h{i}: v\r\n")).collect() };
        assert_eq!(
            check_head(format!("GET / HTTP/1.1\r\n{}\r\n", headers(MAX_HEADERS)).as_bytes()),
            Verdict::Pass
        );
        let many = headers(MAX_HEADERS + 1);
        assert!(matches!(
            check_head(format!("GET / HTTP/1.1\r\n{many}\r\n").as_bytes()),
            Verdict::Refuse(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE, _)
        ));
        let big = format!("GET / HTTP/1.1\r\nx: {}\r\n", "y".repeat(MAX_HEAD));
        assert!(matches!(
            check_head(big.as_bytes()),
            Verdict::Refuse(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE, _)
        ));
        assert!(matches!(
            check_head(b"\x16\x03\x01 binary\r\n\r\n"),
            Verdict::Refuse(StatusCode::BAD_REQUEST, _)
        ));
        for bad in ["abc", "-1", "", "1 2", "99999999999999999999"] {
            let head = format!("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: {bad}\r\n\r\n");
            assert!(
                matches!(check_head(head.as_bytes()), Verdict::Refuse(StatusCode::BAD_REQUEST, ref m) if m.contains("Content-Length")),
                "{bad:?}"
            );
        }
        let two = |a: &str, b: &str| {
            format!(
                "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: {a}\r\ncontent-length: {b}\r\n\r\n"
            )
        };
        assert!(matches!(
            check_head(two("1", "2").as_bytes()),
            Verdict::Refuse(StatusCode::BAD_REQUEST, _)
        ));
        assert_eq!(check_head(two("0", "0").as_bytes()), Verdict::Pass);
        assert_eq!(
            check_head(b"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 12\r\n\r\n"),
            Verdict::Pass
        );
    }
}
