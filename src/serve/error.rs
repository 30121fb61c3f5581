//! Errors: [`ServeError`] stops the server (it could not start), [`PageError`] is one
//! request's answer, a page that says what was wrong.

use super::layout;
use crate::report::ReportError;
use crate::store::StoreError;
use axum::extract::{FromRequestParts, Path, Query};
use axum::http::request::Parts;
use axum::http::{StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use maud::html;
use thiserror::Error;

/// Why `lamarck serve` could not start or stopped.
#[derive(Debug, Error)]
pub enum ServeError {
    /// No `--db` was given.
    #[error("give at least one database: --db FILE (repeat it for several)")]
    NoDatabase,
    /// The same file was given twice (its runs would show twice).
    #[error("--db {0} is given twice; give each database once")]
    Duplicate(String),
    /// A database could not be opened read-only.
    #[error(transparent)]
    Open(#[from] StoreError),
    /// `--bind` is not an address to listen on.
    #[error(
        "--bind {bind} is not an address to listen on: {why}; give HOST:PORT with an IP \
         address or localhost, e.g. 127.0.0.1:8080"
    )]
    BadBind {
        /// The `--bind` value.
        bind: String,
        /// What is wrong with it.
        why: String,
    },
    /// The address could not be listened on (in use, not this machine's, not permitted): a
    /// runtime failure, not a wrong flag.
    #[error("cannot listen on {addr}: {}", bind_advice(cause, *addr))]
    Bind {
        /// The address.
        addr: std::net::SocketAddr,
        /// Why (in the message, so not also a `source` that would print it twice).
        cause: std::io::Error,
    },
    /// The server failed while running.
    #[error("the web server failed: {0}")]
    Serve(std::io::Error),
}

impl ServeError {
    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    pub fn is_usage(&self) -> bool {
        match self {
            ServeError::NoDatabase | ServeError::Duplicate(_) | ServeError::BadBind { .. } => true,
            ServeError::Open(e) => e.is_usage(),
            ServeError::Bind { .. } | ServeError::Serve(_) => false,
        }
    }
}

/// What to say about a failed listen.
fn bind_advice(cause: &std::io::Error, addr: std::net::SocketAddr) -> String {
    match cause.kind() {
        std::io::ErrorKind::AddrInUse => format!(
            "the address is already in use (another lamarck serve, or another program, \
             listens on port {}); stop it, or give another port with --bind {}:PORT",
            addr.port(),
            addr.ip()
        ),
        std::io::ErrorKind::AddrNotAvailable => format!(
            "{} is not an address of this machine; give one of its addresses, e.g. 127.0.0.1",
            addr.ip()
        ),
        std::io::ErrorKind::PermissionDenied => {
            format!("not permitted ({cause}); ports below 1024 need privileges, give a higher port")
        }
        _ => cause.to_string(),
    }
}

/// A request that cannot be answered with the page asked for: the status and a message
/// naming the value that was wrong and what is valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PageError {
    /// HTTP status (4xx for the request's fault, 500 for the server's).
    pub status: StatusCode,
    /// What was wrong, for a person.
    pub message: String,
}

impl PageError {
    /// 400: a malformed value.
    pub fn bad_request(message: impl Into<String>) -> PageError {
        PageError {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
        }
    }

    /// 404: a well-formed id that names nothing.
    pub fn not_found(message: impl Into<String>) -> PageError {
        PageError {
            status: StatusCode::NOT_FOUND,
            message: message.into(),
        }
    }

    /// 500: the database could not be read as expected.
    pub fn internal(message: impl Into<String>) -> PageError {
        PageError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: message.into(),
        }
    }
}

impl From<StoreError> for PageError {
    fn from(e: StoreError) -> PageError {
        match e {
            StoreError::NotFound { .. } => PageError::not_found(e.to_string()),
            _ => PageError::internal(e.to_string()),
        }
    }
}

impl From<ReportError> for PageError {
    fn from(e: ReportError) -> PageError {
        if e.is_usage() {
            PageError::bad_request(e.to_string())
        } else {
            PageError::internal(e.to_string())
        }
    }
}

impl From<sqlx::Error> for PageError {
    fn from(e: sqlx::Error) -> PageError {
        PageError::internal(format!("reading the database: {e}"))
    }
}

/// The page of an error: its status as the title, and what was wrong.
pub fn error_page(status: StatusCode, message: &str) -> String {
    let title = format!(
        "{} {}",
        status.as_u16(),
        status.canonical_reason().unwrap_or("error")
    );
    let body = html! {
        h1 { (title) }
        p.error { (message) }
        p { a href="/" { "Back to the study" } }
    };
    layout::page(&title, body, false).into_string()
}

impl IntoResponse for PageError {
    fn into_response(self) -> Response {
        (
            self.status,
            [(axum::http::header::CONTENT_TYPE, "text/html; charset=utf-8")],
            error_page(self.status, &self.message),
        )
            .into_response()
    }
}

/// The fallback for paths that are no route.
pub async fn not_found(uri: Uri) -> PageError {
    PageError::not_found(format!(
        "there is no page at {}; the pages are /, /compare/ENVIRONMENT, /db/D/run/RUN, \
         /db/D/run/RUN/gen/G, /db/D/robot/ID and /sql (D is the database's position in \
         --db, from 0)",
        uri.path()
    ))
}

/// The answer to a method other than GET (or HEAD) on a page.
pub async fn method_not_allowed(method: axum::http::Method, uri: Uri) -> PageError {
    PageError {
        status: StatusCode::METHOD_NOT_ALLOWED,
        message: format!(
            "{method} {} is not served: every page here is read with GET (the server only reads)",
            uri.path()
        ),
    }
}

/// Parses a path or query value, or says which value was wrong and what is valid.
pub fn parse<T: std::str::FromStr>(what: &str, value: &str, valid: &str) -> Result<T, PageError> {
    value.parse().map_err(|_| {
        PageError::bad_request(format!("{what} {value:?} is not valid: {what} is {valid}"))
    })
}

/// The path's `{…}` segments, as [`axum::extract::Path`] reads them, but a segment that is
/// not valid UTF-8 after percent-decoding gets this server's 400 page, not a bare text.
pub struct Segments<T>(pub T);

impl<S: Send + Sync, T: serde::de::DeserializeOwned + Send> FromRequestParts<S> for Segments<T> {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, PageError> {
        match Path::<T>::from_request_parts(parts, state).await {
            Ok(Path(t)) => Ok(Segments(t)),
            Err(e) => Err(PageError::bad_request(format!(
                "the path {} is not valid: {}",
                parts.uri.path(),
                e.body_text()
            ))),
        }
    }
}

/// The query string as (name, value) pairs in order, with this server's 400 page for one
/// that cannot be decoded. A name may repeat (the compare view's condition checkboxes).
pub struct Params(pub Vec<(String, String)>);

impl Params {
    /// The first value of `name`.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// Every value of `name`, in order.
    pub fn all(&self, name: &str) -> Vec<&str> {
        self.0
            .iter()
            .filter(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
            .collect()
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Params {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, PageError> {
        match Query::<Vec<(String, String)>>::from_request_parts(parts, state).await {
            Ok(Query(q)) => Ok(Params(q)),
            Err(e) => Err(PageError::bad_request(format!(
                "the query string {:?} is not valid: {}",
                parts.uri.query().unwrap_or_default(),
                e.body_text()
            ))),
        }
    }
}
