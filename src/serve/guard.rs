//! Who may ask: the checks every request passes before a page is made, against the ways a
//! web page the researcher has open elsewhere could reach a server on loopback.
//!
//! - **DNS rebinding.** On a loopback address the `Host` must name loopback (`localhost`,
//!   `127.x.y.z`, `[::1]`, with or without a port), parsed strictly ([`parse_host`]): a name
//!   re-pointed at 127.0.0.1 arrives with that name, and `127.0.0.1:80@evil.com` is no host.
//! - **Cross-site requests.** A page of another site can make the browser send GETs here
//!   (`<img src>`, a link, a form) even though it cannot read the answers. Browsers say where a
//!   request comes from in `Sec-Fetch-Site` (sent to `localhost` and `127.0.0.1`, which are
//!   potentially trustworthy origins) and, for some requests, in `Origin`: `cross-site`, or an
//!   `Origin` that is not this server's, gets a 403 for every page ([`guard`]). The SQL page,
//!   replays and GIFs cost seconds of CPU each, so they answer only requests from this
//!   server's own pages or typed in directly (`same-origin`, `none`, or no header, as from
//!   curl): [`same_origin_only`].
//!
//! Every answer also tells the browser not to frame the pages elsewhere, not to guess
//! content types, and not to hand our resources to other origins.

use super::error::PageError;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::net::{Ipv4Addr, Ipv6Addr};

/// The host part of a `Host` header.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum HostName {
    /// A registered name (letters, digits, `-`, `.`), lower-cased.
    Name(String),
    /// An IPv4 literal (four decimal octets).
    V4(Ipv4Addr),
    /// An IPv6 literal (in brackets in the header).
    V6(Ipv6Addr),
}

/// Parses a `Host` header value strictly: `host [":" port]` where host is a registered name
/// of letters, digits, `-` and `.` (neither first nor last a `.`), four decimal octets, or an
/// IPv6 literal in brackets, and port is 1 to 5 digits naming 1-65535. Anything else (a user
/// part with `@`, a path, spaces, an empty port) is `None`.
pub fn parse_host(value: &str) -> Option<(HostName, Option<u16>)> {
    let (host, port) = if let Some(rest) = value.strip_prefix('[') {
        let (inside, after) = rest.split_once(']')?;
        let ip: Ipv6Addr = inside.parse().ok()?;
        (HostName::V6(ip), after)
    } else {
        let (name, after) = match value.find(':') {
            Some(i) => (&value[..i], &value[i..]),
            None => (value, ""),
        };
        let valid = !name.is_empty()
            && name.len() <= 253
            && name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'.')
            && !name.starts_with('.')
            && !name.ends_with('.');
        if !valid {
            return None;
        }
        let host = if name.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
            // All digits and dots: it must be an IPv4 literal (`127.1` is not one).
            HostName::V4(name.parse().ok()?)
        } else {
            HostName::Name(name.to_ascii_lowercase())
        };
        (host, after)
    };
    let port = match port {
        "" => None,
        p => {
            let digits = p.strip_prefix(':')?;
            if digits.is_empty() || digits.len() > 5 || !digits.bytes().all(|b| b.is_ascii_digit())
            {
                return None;
            }
            let n: u16 = digits.parse().ok()?;
            if n == 0 {
                return None;
            }
            Some(n)
        }
    };
    Some((host, port))
}

/// Whether a `Host` header value names this machine's loopback (see [`parse_host`]).
pub fn is_loopback_host(value: &str) -> bool {
    match parse_host(value) {
        Some((HostName::Name(n), _)) => n == "localhost",
        Some((HostName::V4(ip), _)) => ip.is_loopback(),
        Some((HostName::V6(ip), _)) => ip.is_loopback(),
        None => false,
    }
}

/// What the guard knows of the server.
#[derive(Clone, Copy, Debug)]
pub struct Listening {
    /// Bound to a loopback address (then the `Host` must name loopback).
    pub loopback: bool,
}

fn forbidden(message: String) -> Response {
    PageError {
        status: StatusCode::FORBIDDEN,
        message,
    }
    .into_response()
}

fn header_str<'a>(headers: &'a HeaderMap, name: &header::HeaderName) -> Option<&'a str> {
    headers.get(name).map(|v| v.to_str().unwrap_or("\u{fffd}"))
}

/// The answer that refuses a request failing the checks of [`guard`], if it fails one.
fn refusal(at: &Listening, uri: &Uri, headers: &HeaderMap) -> Option<Response> {
    // RFC 9112 §3.2: more than one Host is a 400. Checking only the first would let a second,
    // unchecked one reach whatever reads the last.
    let hosts = headers.get_all(header::HOST).iter().count();
    if hosts > 1 {
        return Some(
            PageError::bad_request(format!(
                "the request has {hosts} Host headers; HTTP/1.1 allows exactly one \
                 (e.g. Host: localhost:8080)"
            ))
            .into_response(),
        );
    }
    let host = header_str(headers, &header::HOST);
    // An absolute-form target (`GET http://name/ HTTP/1.1`, sent to proxies) names the host
    // that RFC 9112 §3.2.2 says wins over `Host`; one that names another host than `Host`
    // would pass the checks below under a name they never saw.
    if let Some(authority) = uri.authority()
        && host != Some(authority.as_str())
    {
        return Some(
            PageError::bad_request(format!(
                "the request target {uri} names the host {:?}, but its Host header is {}; \
                 send the path alone (GET {} HTTP/1.1)",
                authority.as_str(),
                host.map_or("missing".to_string(), |h| format!("{h:?}")),
                uri.path_and_query().map_or("/", |p| p.as_str()),
            ))
            .into_response(),
        );
    }
    if at.loopback {
        match host {
            None => {
                return Some(PageError::bad_request(
                    "the request has no Host header; HTTP/1.1 requires one (e.g. Host: localhost:8080)",
                )
                .into_response());
            }
            Some(h) if parse_host(h).is_none() => {
                return Some(
                    PageError::bad_request(format!(
                        "the Host header {h:?} is not a host name or address with an optional \
                     port (e.g. localhost:8080 or 127.0.0.1:8080)"
                    ))
                    .into_response(),
                );
            }
            Some(h) if !is_loopback_host(h) => {
                return Some(forbidden(format!(
                    "this server listens on loopback and answers only to localhost, \
                     127.0.0.1 or [::1], not to Host {h:?} (a guard against DNS rebinding)"
                )));
            }
            Some(_) => {}
        }
    }
    if header_str(headers, &SEC_FETCH_SITE) == Some("cross-site") {
        return Some(forbidden(
            "this request was sent by a page of another site (Sec-Fetch-Site: cross-site); \
             the server answers only its own pages and addresses opened directly: open the \
             address in the browser's address bar"
                .into(),
        ));
    }
    if let Some(origin) = header_str(headers, &header::ORIGIN) {
        let own = host.map(|h| format!("http://{h}"));
        if own.as_deref() != Some(origin) {
            return Some(forbidden(format!(
                "this request comes from {origin:?}, not from this server's own pages ({}); \
                 requests of other origins are refused",
                own.as_deref().unwrap_or("unknown")
            )));
        }
    }
    None
}

/// The checks of every request (see the module doc), and the headers of every answer.
pub async fn guard(State(at): State<Listening>, req: Request, next: Next) -> Response {
    // A refusal carries the headers too: it is a page like any other.
    let mut res = match refusal(&at, req.uri(), req.headers()) {
        Some(refused) => refused,
        None => next.run(req).await,
    };
    let h = res.headers_mut();
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("same-origin"),
    );
    h.insert(
        CROSS_ORIGIN_RESOURCE_POLICY,
        HeaderValue::from_static("same-origin"),
    );
    res
}

const SEC_FETCH_SITE: header::HeaderName = header::HeaderName::from_static("sec-fetch-site");
const CROSS_ORIGIN_RESOURCE_POLICY: header::HeaderName =
    header::HeaderName::from_static("cross-origin-resource-policy");

/// For the costly answers (the SQL page, replays): only requests from this server's own
/// pages (`Sec-Fetch-Site: same-origin`), typed or bookmarked (`none`), or from a client that
/// sends no such header (curl, scripts).
pub async fn same_origin_only(req: Request, next: Next) -> Response {
    match header_str(req.headers(), &SEC_FETCH_SITE) {
        None | Some("same-origin") | Some("none") => next.run(req).await,
        Some(other) => forbidden(format!(
            "{} runs queries or simulations, so it answers only this server's own pages and \
             addresses opened directly, not a request sent by another page \
             (Sec-Fetch-Site: {other}); open the address in the browser's address bar",
            req.uri().path()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_hosts_pass_the_rebinding_guard() {
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST",
            "[::1]:8080",
            "[::1]",
            "127.1.2.3",
            "127.0.0.1:65535",
        ] {
            assert!(is_loopback_host(ok), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "192.168.1.5:8080",
            "",
            "[::2]:80",
            "127.0.0.1:80@evil.com",
            "localhost@evil.com",
            "evil.com#@127.0.0.1",
            "127.0.0.1:8080/x",
            "127.0.0.1:",
            "127.0.0.1:0",
            "127.0.0.1:65536",
            "127.0.0.1:123456",
            "127.1",
            "localhost.",
            " localhost",
            "localhost:80:80",
            "[::1]x",
            "[::ffff:127.0.0.1]",
        ] {
            assert!(!is_loopback_host(bad), "{bad:?} passed");
        }
    }

    #[test]
    fn hosts_parse_into_name_address_and_port() {
        assert_eq!(
            parse_host("Example.ORG:81"),
            Some((HostName::Name("example.org".into()), Some(81)))
        );
        assert_eq!(
            parse_host("10.0.0.1"),
            Some((HostName::V4(Ipv4Addr::new(10, 0, 0, 1)), None))
        );
        assert_eq!(parse_host("a b"), None);
        assert_eq!(parse_host("a:b"), None);
        assert_eq!(parse_host("999.0.0.1"), None);
    }
}
