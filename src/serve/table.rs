//! Downloads: every table a page shows, as CSV or JSON, and every figure as SVG, from the
//! numbers the page was drawn from (full precision, not the page's rounded text).
//!
//! A page offers them through its own URL: `?format=csv` or `?format=json` with `table=NAME`
//! (default: the page's first table), and `?figure=NAME` for a figure. So a download always
//! holds what the page shows for the same query, and needs no route of its own.

use super::error::PageError;
use super::request::Params;
use crate::report::csv_num;
use crate::store::csv_field;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use maud::{Markup, html};

/// One cell of a data table.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// No value (SQL NULL, a before-learning fitness that does not exist, …).
    Null,
    /// An integer.
    Int(i64),
    /// A float (written in its shortest round-trip form).
    Real(f64),
    /// Text.
    Text(String),
    /// A BLOB, by its size: its bytes are never sent.
    Blob(usize),
}

impl Value {
    /// An optional float.
    pub fn real(x: Option<f64>) -> Value {
        x.map_or(Value::Null, Value::Real)
    }

    /// An optional integer.
    pub fn int(x: Option<i64>) -> Value {
        x.map_or(Value::Null, Value::Int)
    }

    /// Text.
    pub fn text(s: impl Into<String>) -> Value {
        Value::Text(s.into())
    }

    /// The CSV field (empty for NULL).
    fn csv(&self) -> String {
        match self {
            Value::Null => String::new(),
            Value::Int(i) => i.to_string(),
            Value::Real(x) => csv_num(*x),
            Value::Text(s) => csv_field(s),
            Value::Blob(n) => csv_field(&blob_text(*n)),
        }
    }

    /// The JSON value (a BLOB is `{"blob_bytes": n}`; a non-finite float is `null`).
    fn json(&self) -> serde_json::Value {
        match self {
            Value::Null => serde_json::Value::Null,
            Value::Int(i) => (*i).into(),
            Value::Real(x) => serde_json::Number::from_f64(*x)
                .map_or(serde_json::Value::Null, serde_json::Value::Number),
            Value::Text(s) => s.clone().into(),
            Value::Blob(n) => serde_json::json!({ "blob_bytes": n }),
        }
    }
}

/// Column names made unique as JSON keys: a name seen before gets `:2`, `:3`, ... (`SELECT
/// r.id, ru.id` has two columns named `id`, and a JSON object keeps one value per key, so the
/// robot's id was lost). The first of each name keeps it, so single names read as before.
fn unique_names(columns: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(columns.len());
    for c in columns {
        let mut name = c.clone();
        let mut k = 2;
        while out.contains(&name) {
            name = format!("{c}:{k}");
            k += 1;
        }
        out.push(name);
    }
    out
}

/// How a BLOB is shown: its size, not its bytes.
pub fn blob_text(n: usize) -> String {
    format!("BLOB, {n} bytes")
}

/// A table of a page, as data.
#[derive(Clone, Debug, PartialEq)]
pub struct DataTable {
    /// Its name: the `table=` value and the download's file name.
    pub name: String,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<Value>>,
    /// Rows were left out (a limit was reached); said in the JSON and in a header.
    pub truncated: bool,
}

impl DataTable {
    /// An empty table with these columns.
    pub fn new(name: impl Into<String>, columns: &[&str]) -> DataTable {
        DataTable {
            name: name.into(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
            truncated: false,
        }
    }

    /// The same table under another name.
    pub fn renamed(mut self, name: &str) -> DataTable {
        self.name = name.into();
        self
    }

    /// Adds a row.
    pub fn push(&mut self, row: Vec<Value>) {
        debug_assert_eq!(row.len(), self.columns.len(), "{}", self.name);
        self.rows.push(row);
    }

    /// RFC 4180 CSV: a header line, then one line per row.
    pub fn csv(&self) -> String {
        let mut s = self
            .columns
            .iter()
            .map(|c| csv_field(c))
            .collect::<Vec<_>>()
            .join(",");
        s.push('\n');
        for r in &self.rows {
            s.push_str(&r.iter().map(Value::csv).collect::<Vec<_>>().join(","));
            s.push('\n');
        }
        s
    }

    /// `{"columns": [...], "rows": [{column: value, ...}, ...], "truncated": bool}`.
    pub fn json(&self) -> serde_json::Value {
        let keys = unique_names(&self.columns);
        let rows: Vec<serde_json::Value> = self
            .rows
            .iter()
            .map(|r| {
                serde_json::Value::Object(
                    keys.iter()
                        .cloned()
                        .zip(r.iter().map(Value::json))
                        .collect(),
                )
            })
            .collect();
        serde_json::json!({
            "table": self.name,
            "columns": keys,
            "rows": rows,
            "truncated": self.truncated,
        })
    }
}

/// A download format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// CSV.
    Csv,
    /// JSON.
    Json,
}

/// What a page's query string asks of it besides the page itself.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ask {
    /// The HTML page.
    Page,
    /// A table in a format (`None`: the page's first table).
    Table(Format, Option<String>),
    /// A figure as SVG.
    Figure(String),
}

impl Ask {
    /// Reads `format`, `table` and `figure` from the query string.
    pub fn of(q: &Params) -> Result<Ask, PageError> {
        if let Some(f) = q.get("figure") {
            return Ok(Ask::Figure(f.to_string()));
        }
        let format = match q.get("format") {
            None => return Ok(Ask::Page),
            Some("csv") => Format::Csv,
            Some("json") => Format::Json,
            Some(other) => {
                return Err(PageError::bad_request(format!(
                    "format {other:?} is not valid: format is csv or json"
                )));
            }
        };
        Ok(Ask::Table(format, q.get("table").map(str::to_string)))
    }
}

/// The download of `name` (or the first) of `tables` in `format`, or a 404 naming the tables
/// there are.
pub fn download(
    tables: &[DataTable],
    format: Format,
    name: Option<&str>,
    stem: &str,
) -> Result<Response, PageError> {
    let table = match name {
        None => tables.first(),
        Some(n) => tables.iter().find(|t| t.name == n),
    }
    .ok_or_else(|| {
        PageError::not_found(format!(
            "this page has no table {:?}; its tables are: {}",
            name.unwrap_or_default(),
            names(tables.iter().map(|t| t.name.as_str()))
        ))
    })?;
    let file = format!("{stem}-{}", table.name);
    let mut res = match format {
        Format::Csv => (
            [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
            table.csv(),
        )
            .into_response(),
        Format::Json => (
            [(header::CONTENT_TYPE, "application/json")],
            format!("{:#}\n", table.json()),
        )
            .into_response(),
    };
    let ext = match format {
        Format::Csv => "csv",
        Format::Json => "json",
    };
    disposition(&mut res, "attachment", &format!("{file}.{ext}"));
    if table.truncated {
        res.headers_mut().insert(
            "x-lamarck-truncated",
            HeaderValue::from_static("rows were left out: a limit was reached"),
        );
    }
    Ok(res)
}

/// The figure `name` of `figures` (name, SVG text) as an SVG file, or a 404 naming them.
pub fn figure(figures: &[(String, String)], name: &str, stem: &str) -> Result<Response, PageError> {
    let (_, svg) = figures.iter().find(|(n, _)| n == name).ok_or_else(|| {
        PageError::not_found(format!(
            "this page has no figure {name:?}; its figures are: {}",
            names(figures.iter().map(|(n, _)| n.as_str()))
        ))
    })?;
    let mut res = ([(header::CONTENT_TYPE, "image/svg+xml")], svg.clone()).into_response();
    disposition(&mut res, "inline", &format!("{stem}-{name}.svg"));
    Ok(res)
}

/// Sets `Content-Disposition` with a file name made of safe characters only.
pub fn disposition(res: &mut Response, kind: &str, file: &str) {
    let safe: String = file
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if let Ok(v) = HeaderValue::from_str(&format!("{kind}; filename=\"{safe}\"")) {
        res.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = it.collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// A page with its tables and figures as data: answered as the page, or as the download
/// its query string asks for ([`Ask`]).
pub struct Answer {
    /// The page's title.
    pub title: String,
    /// The page's content.
    pub body: Markup,
    /// The page refreshes itself while runs write.
    pub live: bool,
    /// Its tables.
    pub tables: Vec<DataTable>,
    /// Its figures: (name, SVG text).
    pub figures: Vec<(String, String)>,
    /// The downloads' file name stem, e.g. `db0-run1`.
    pub stem: String,
}

impl Answer {
    /// The answer to `ask`.
    pub fn respond(self, ask: &Ask) -> Result<Response, PageError> {
        match ask {
            Ask::Page => Ok(super::layout::page(&self.title, self.body, self.live).into_response()),
            Ask::Table(format, name) => {
                download(&self.tables, *format, name.as_deref(), &self.stem)
            }
            Ask::Figure(name) => figure(&self.figures, name, &self.stem),
        }
    }
}

/// "CSV · JSON" links to a table of the page at `base` (a URL with or without a query).
pub fn links(base: &str, table: &str) -> Markup {
    let sep = if base.contains('?') { '&' } else { '?' };
    html! {
        span.downloads {
            a href=(format!("{base}{sep}format=csv&table={table}")) download { "CSV" }
            " · "
            a href=(format!("{base}{sep}format=json&table={table}")) download { "JSON" }
        }
    }
}

/// The "SVG" link of a figure of the page at `base`.
pub fn figure_link(base: &str, figure: &str) -> Markup {
    let sep = if base.contains('?') { '&' } else { '?' };
    html! {
        span.downloads { a href=(format!("{base}{sep}figure={figure}")) download { "SVG" } }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_column_names_keep_every_value_in_json() {
        let mut t = DataTable::new("result", &["id", "id", "b", "id:2"]);
        t.rows.push(vec![
            Value::Int(7),
            Value::Int(1),
            Value::Int(3),
            Value::Int(9),
        ]);
        let j = t.json();
        assert_eq!(
            j["columns"],
            serde_json::json!(["id", "id:2", "b", "id:2:2"])
        );
        let row = &j["rows"][0];
        assert_eq!(
            (&row["id"], &row["id:2"], &row["b"], &row["id:2:2"]),
            (&7.into(), &1.into(), &3.into(), &9.into())
        );
        assert_eq!(row.as_object().unwrap().len(), 4);
        // CSV keeps the names as SQLite gave them.
        assert!(t.csv().starts_with("id,id,b,id:2\n"), "{}", t.csv());
    }

    #[test]
    fn csv_and_json_carry_full_precision_nulls_and_blob_sizes() {
        let mut t = DataTable::new("x", &["id", "fitness", "note", "genome"]);
        t.push(vec![
            Value::Int(7),
            Value::Real(0.1 + 0.2),
            Value::text("a,\"b\""),
            Value::Blob(2568),
        ]);
        t.push(vec![
            Value::Null,
            Value::real(None),
            Value::Null,
            Value::Null,
        ]);
        let csv = t.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "id,fitness,note,genome");
        assert_eq!(
            lines[1],
            "7,0.30000000000000004,\"a,\"\"b\"\"\",\"BLOB, 2568 bytes\""
        );
        assert_eq!(lines[2], ",,,");
        let j = t.json();
        assert_eq!(j["rows"][0]["fitness"], 0.30000000000000004);
        assert_eq!(j["rows"][0]["genome"]["blob_bytes"], 2568);
        assert!(j["rows"][1]["fitness"].is_null());
        assert_eq!(j["columns"][3], "genome");
    }

    #[test]
    fn file_names_keep_only_safe_characters() {
        let mut res = ().into_response();
        disposition(&mut res, "attachment", "run 1/\"x\".csv");
        assert_eq!(
            res.headers()[header::CONTENT_DISPOSITION],
            "attachment; filename=\"run_1__x_.csv\""
        );
    }
}
