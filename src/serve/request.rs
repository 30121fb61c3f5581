//! What a request carries, read as this server reads it: path segments, query parameters and
//! the values in them, each failure a 400 (or 404) page that says which value was wrong and what
//! is valid.

use super::error::PageError;
use crate::ids::{robot_id_layout, split_robot_id};
use axum::extract::path::ErrorKind;
use axum::extract::rejection::PathRejection;
use axum::extract::{FromRequestParts, Path, Query};
use axum::http::request::Parts;

/// Parses a path or query value, or says which value was wrong and what is valid.
pub fn parse<T: std::str::FromStr>(what: &str, value: &str, valid: &str) -> Result<T, PageError> {
    value.parse().map_err(|_| {
        PageError::bad_request(format!("{what} {value:?} is not valid: {what} is {valid}"))
    })
}

/// Parses a robot id path segment (`robots.id`, which packs run, generation and slot).
pub fn robot_id(raw: &str) -> Result<i64, PageError> {
    let id: i64 = parse(
        "robot id",
        raw.trim(),
        &format!("a positive integer (robots.id: {})", robot_id_layout()),
    )?;
    if split_robot_id(id).is_none() {
        return Err(PageError::bad_request(format!(
            "robot id {id} is not valid: robot ids are {}",
            robot_id_layout()
        )));
    }
    Ok(id)
}

/// The `page` query value (0-based), checked against the number of pages.
pub fn page_of(raw: Option<&str>, pages: usize) -> Result<usize, PageError> {
    let Some(raw) = raw else { return Ok(0) };
    let p: usize = parse("page", raw, "a page number from 1")?;
    if p == 0 || p > pages.max(1) {
        return Err(PageError::not_found(format!(
            "page {p} does not exist; there {}",
            match pages.max(1) {
                1 => "is 1 page".to_string(),
                n => format!("are {n} pages"),
            }
        )));
    }
    Ok(p - 1)
}

/// The path's `{…}` segments, as [`axum::extract::Path`] reads them, but a segment that is
/// not valid UTF-8 after percent-decoding gets this server's 400 page, not a bare text.
pub struct Segments<T>(pub T);

impl<S: Send + Sync, T: serde::de::DeserializeOwned + Send> FromRequestParts<S> for Segments<T> {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, PageError> {
        match Path::<T>::from_request_parts(parts, state).await {
            Ok(Path(t)) => Ok(Segments(t)),
            // Every segment is read as text, so the one way to fail is a segment whose
            // %-escapes are not UTF-8; axum's own text would name the route's internal
            // parameter (`Invalid UTF-8 in `d``).
            Err(PathRejection::FailedToDeserializePathParams(e))
                if matches!(e.kind(), ErrorKind::InvalidUtf8InPathParam { .. }) =>
            {
                Err(PageError::bad_request(format!(
                    "the path {} is not valid: one of its segments is not UTF-8 text once its \
                     %-escapes are decoded",
                    parts.uri.path()
                )))
            }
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
