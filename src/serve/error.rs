//! Errors: [`ServeError`] stops the server (it could not start), [`PageError`] is one
//! request's answer, a page that says what was wrong.

use super::layout;
use crate::exit::{Exit, ExitClass};
use crate::report::ReportError;
use crate::store::StoreError;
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

impl ExitClass for ServeError {
    fn exit_class(&self) -> Exit {
        match self {
            ServeError::NoDatabase | ServeError::Duplicate(_) | ServeError::BadBind { .. } => {
                Exit::Usage
            }
            ServeError::Open(e) => e.exit_class(),
            ServeError::Bind { .. } | ServeError::Serve(_) => Exit::Runtime,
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
