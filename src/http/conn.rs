//! Connections served by hand over hyper's HTTP/1, for what `axum::serve` leaves unbounded: a
//! client that sends its headers slowly, holds a keep-alive connection open doing nothing, or
//! opens connections without end. Each connection is watched: headers must arrive within
//! `header` (a new connection's first request's, and a request's from its first byte), an idle
//! keep-alive connection is closed after `idle` (the body's own bound is
//! read by [`super::input::Body`] as [`BodyTimeout`]); beyond `max_connections` a new
//! connection is answered 503 at once and closed. Stopping closes idle and half-sent
//! connections at once and gives requests in flight [`DRAIN`] to finish. A request hyper
//! cannot parse is answered in the JSON error form, as every other error.

use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use std::io;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tokio::time::Instant;
use tower::ServiceExt;

/// Largest request head (start line and headers), bytes: more is 431. Above hyper's longest
/// URI (64 KiB, 414), so that a start line too long is still told apart.
pub const MAX_HEADER_BYTES: usize = 96 << 10;

/// How long requests in flight may take to finish once the server stops.
pub const DRAIN: Duration = Duration::from_secs(3);

/// The bounds on every connection.
#[derive(Clone, Copy, Debug)]
pub struct ConnLimits {
    pub header: Duration,
    pub body: Duration,
    pub idle: Duration,
    pub max_connections: usize,
}

/// The body's time bound, as the request's extension.
#[derive(Clone, Copy, Debug)]
pub struct BodyTimeout(pub Duration);

/// Where a connection is: waiting for a request, reading one's headers, or answering
/// (requests in flight).
#[derive(Clone, Copy, Debug)]
enum Phase {
    Idle(Instant),
    Head(Instant),
    Busy(usize),
}

/// A connection's phase, and a wake-up for its watcher when a request's first bytes arrive:
/// the deadline is then the header's, not the idle one it was sleeping on.
struct Watch {
    phase: Mutex<Phase>,
    begun: tokio::sync::Notify,
}

type Shared = Arc<Watch>;

fn phase(p: &Shared) -> std::sync::MutexGuard<'_, Phase> {
    p.phase.lock().unwrap_or_else(|e| e.into_inner())
}

/// A TCP stream that notes when a request's first bytes arrive, and gives hyper's own error
/// answers (a request it cannot parse) the JSON error form.
struct Watched {
    tcp: TcpStream,
    phase: Shared,
    /// A rewritten answer still to send, from `.1` on.
    pending: Option<(Vec<u8>, usize)>,
}

impl Watched {
    /// Sends what is left of a rewritten answer.
    fn drain(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        while let Some((bytes, at)) = &mut self.pending {
            if *at == bytes.len() {
                self.pending = None;
                break;
            }
            match Pin::new(&mut self.tcp).poll_write(cx, &bytes[*at..]) {
                Poll::Ready(Ok(0)) => return Poll::Ready(Err(io::ErrorKind::WriteZero.into())),
                Poll::Ready(Ok(n)) => *at += n,
                Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                Poll::Pending => return Poll::Pending,
            }
        }
        Poll::Ready(Ok(()))
    }
}

/// The answer hyper writes itself to a request it cannot parse (a bad request line, header or
/// Content-Length, a URI or headers too long) has no body and none of the app's headers: the
/// same answer in the JSON error form. None for any other write.
fn own_error_answer(written: &[u8]) -> Option<Vec<u8>> {
    let head = std::str::from_utf8(written).ok()?;
    let status: u16 = head.strip_prefix("HTTP/1.1 ")?.get(..3)?.parse().ok()?;
    let lower = head.to_ascii_lowercase();
    if !(400..600).contains(&status)
        || !lower.ends_with("\r\n\r\n")
        || !lower.contains("\r\ncontent-length: 0\r\n")
        || lower.contains("\r\nx-request-id:")
    {
        return None;
    }
    let (code, message) = match status {
        414 => ("too_large", "the request's URI is too long"),
        431 => ("too_large", "the request's headers are too large"),
        505 => ("bad_request", "only HTTP/1.0 and HTTP/1.1 are served"),
        _ => {
            ("bad_request", "the request cannot be read as HTTP/1.1 (its request line, a header or its Content-Length)")
        }
    };
    let reason = head.lines().next()?.get(13..).unwrap_or_default();
    Some(error_answer(&format!("{status} {reason}"), code, message, ""))
}

/// A whole HTTP/1.1 answer in the JSON error form, that closes the connection.
fn error_answer(status_line: &str, code: &'static str, message: &str, headers: &str) -> Vec<u8> {
    let body = serde_json::to_vec(&super::error::ErrorBody {
        error: super::error::ErrorDetail { code, message: message.to_string(), field: None },
    })
    .unwrap_or_default();
    let head = format!(
        "HTTP/1.1 {status_line}\r\ncontent-type: application/json\r\ncontent-length: {}\r\n{headers}connection: close\r\n\r\n",
        body.len()
    );
    [head.into_bytes(), body].concat()
}

impl AsyncRead for Watched {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let read = Pin::new(&mut self.tcp).poll_read(cx, buf);
        if matches!(read, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            let mut p = phase(&self.phase);
            if let Phase::Idle(_) = *p {
                *p = Phase::Head(Instant::now());
                drop(p);
                self.phase.begun.notify_one();
            }
        }
        read
    }
}

impl AsyncWrite for Watched {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        std::task::ready!(self.drain(cx))?;
        if let Some(answer) = own_error_answer(buf) {
            self.pending = Some((answer, 0));
            // Taken whole: what is left goes out on the next write or flush.
            return match self.drain(cx) {
                Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
                _ => Poll::Ready(Ok(buf.len())),
            };
        }
        Pin::new(&mut self.tcp).poll_write(cx, buf)
    }
    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        std::task::ready!(self.drain(cx))?;
        Pin::new(&mut self.tcp).poll_flush(cx)
    }
    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        std::task::ready!(self.drain(cx))?;
        Pin::new(&mut self.tcp).poll_shutdown(cx)
    }
}

/// A request in flight; dropped (answered, or the client gone) it is no longer.
struct InFlight(Shared);

impl InFlight {
    fn begin(p: &Shared) -> InFlight {
        let mut g = phase(p);
        *g = match *g {
            Phase::Busy(n) => Phase::Busy(n + 1),
            _ => Phase::Busy(1),
        };
        InFlight(p.clone())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut g = phase(&self.0);
        *g = match *g {
            Phase::Busy(n) if n > 1 => Phase::Busy(n - 1),
            _ => Phase::Idle(Instant::now()),
        };
    }
}

/// When the connection must next be looked at, and whether it is due to close then.
fn deadline(p: &Shared, limits: &ConnLimits, stopping: bool) -> (Instant, bool) {
    let now = Instant::now();
    match *phase(p) {
        Phase::Idle(_) | Phase::Head(_) if stopping => (now, true),
        Phase::Idle(since) => (since + limits.idle, true),
        Phase::Head(since) => (since + limits.header, true),
        Phase::Busy(_) => (now + Duration::from_millis(if stopping { 50 } else { 1000 }), false),
    }
}

/// Accepts and serves connections until `stopped` is set, then lets them finish (at most
/// [`DRAIN`]) and returns.
pub async fn serve(listener: TcpListener, app: Router, limits: ConnLimits, stopped: watch::Receiver<bool>) {
    let permits = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let mut tasks = tokio::task::JoinSet::new();
    let mut stop = stopped.clone();
    loop {
        tokio::select! {
            _ = until(&mut stop) => break,
            accepted = listener.accept() => match accepted {
                Ok((tcp, _)) => {
                    let _ = tcp.set_nodelay(true);
                    match permits.clone().try_acquire_owned() {
                        Ok(permit) => {
                            let (app, stopped) = (app.clone(), stopped.clone());
                            tasks.spawn(async move {
                                connection(tcp, app, limits, stopped).await;
                                drop(permit);
                            });
                        }
                        Err(_) => {
                            tasks.spawn(refuse(tcp, limits.max_connections));
                        }
                    }
                }
                // Out of file descriptors, or a connection reset before it was taken: the
                // listener itself is fine.
                Err(e) => {
                    tracing::warn!("accept: {}", crate::error::io_message(&e));
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
            },
            Some(_) = tasks.join_next(), if !tasks.is_empty() => {}
        }
    }
    drop(listener);
    let _ = tokio::time::timeout(DRAIN, async { while tasks.join_next().await.is_some() {} }).await;
    tasks.shutdown().await;
}

/// Until the server stops (the watch's guard is not held across awaits: it is not Send).
async fn until(stopped: &mut watch::Receiver<bool>) {
    let _ = stopped.wait_for(|s| *s).await;
}

/// 503 at once to a connection over the cap.
async fn refuse(mut tcp: TcpStream, cap: usize) {
    let answer = error_answer(
        "503 Service Unavailable",
        "busy",
        &format!("the server has {cap} connections open, its most; try again shortly"),
        "retry-after: 1\r\n",
    );
    let _ = tokio::time::timeout(Duration::from_secs(1), async {
        tcp.write_all(&answer).await?;
        tcp.shutdown().await
    })
    .await;
}

async fn connection(tcp: TcpStream, app: Router, limits: ConnLimits, mut stopped: watch::Receiver<bool>) {
    // A new connection owes its first request's headers: the header bound holds from the start.
    let shared: Shared =
        Arc::new(Watch { phase: Mutex::new(Phase::Head(Instant::now())), begun: tokio::sync::Notify::new() });
    let io = TokioIo::new(Watched { tcp, phase: shared.clone(), pending: None });
    let in_service = shared.clone();
    let service = hyper::service::service_fn(move |mut req: hyper::Request<Incoming>| {
        let (app, flight) = (app.clone(), InFlight::begin(&in_service));
        req.extensions_mut().insert(BodyTimeout(limits.body));
        async move {
            let response = app.oneshot(req.map(axum::body::Body::new)).await;
            drop(flight);
            response
        }
    });
    let mut builder = hyper::server::conn::http1::Builder::new();
    // The header bound is kept here, where it can differ from the idle one.
    builder.timer(TokioTimer::new()).header_read_timeout(None);
    // Checked as the headers arrive: bounded by the read buffer alone (400 KiB), a 500 KB
    // header that came in one read was parsed and answered.
    builder.max_header_size(MAX_HEADER_BYTES);
    let conn = builder.serve_connection(io, service);
    tokio::pin!(conn);
    let mut stopping = *stopped.borrow();
    loop {
        let (at, closes) = deadline(&shared, &limits, stopping);
        tokio::select! {
            _ = conn.as_mut() => return,
            _ = shared.begun.notified() => {}
            _ = until(&mut stopped), if !stopping => {
                stopping = true;
                conn.as_mut().graceful_shutdown();
            }
            _ = tokio::time::sleep_until(at) => {
                let (again, _) = deadline(&shared, &limits, stopping);
                if closes && again <= Instant::now() {
                    return;
                }
            }
        }
    }
}
