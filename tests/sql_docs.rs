//! Every SQL query the documentation shows runs against a fresh database of the tiny scenario
//! and returns the columns its SELECT list names and at least one row. The queries are read
//! from README.md and docs/schema.md when the test runs (```sql fences, and `sqlite3 DB '...'`
//! lines in shell fences), so a query added to the documentation is tested without touching
//! this file; where the documentation shows a query's output table, its header must match too.

use sqlx::{Column, Row};
use std::path::Path;

use crate::common;
use common::*;

/// One query found in a document.
#[derive(Debug)]
struct DocQuery {
    /// "README.md:170" (file and line of the fence or command).
    origin: String,
    sql: String,
    /// The header of the output table shown right after the query, if any.
    shown_header: Option<Vec<String>>,
}

/// The fenced blocks of a Markdown text: (info string, first line number, body).
fn fences(text: &str) -> Vec<(String, usize, String)> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            match open.take() {
                None => open = Some((info.trim().to_string(), i + 1, String::new())),
                Some(block) => out.push(block),
            }
        } else if let Some((_, _, body)) = open.as_mut() {
            body.push_str(line);
            body.push('\n');
        }
    }
    assert!(open.is_none(), "an unclosed ``` fence");
    out
}

/// The queries of one document, in order.
fn doc_queries(file: &str) -> Vec<DocQuery> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let blocks = fences(&text);
    let mut out = Vec::new();
    for (k, (info, line, body)) in blocks.iter().enumerate() {
        match info.as_str() {
            "sql" => {
                // An output table directly after the query: a plain fence whose second line is
                // the dashes `sqlite3 -header -column` prints under the header.
                let shown_header = blocks.get(k + 1).and_then(|(info, _, next)| {
                    let mut lines = next.lines();
                    let (head, rule) = (lines.next()?, lines.next()?);
                    (info.is_empty() && rule.trim_start().starts_with("--"))
                        .then(|| head.split_whitespace().map(str::to_string).collect())
                });
                out.push(DocQuery {
                    origin: format!("{file}:{line}"),
                    sql: body.clone(),
                    shown_header,
                });
            }
            "sh" | "bash" | "console" => {
                for (j, l) in body.lines().enumerate() {
                    let Some(rest) = l.trim_start().strip_prefix("sqlite3 ") else {
                        continue;
                    };
                    let start = rest.find('\'').expect("sqlite3 DB '<query>'");
                    let end = rest.rfind('\'').unwrap();
                    assert!(end > start, "{file}:{}: unterminated query", line + j + 1);
                    out.push(DocQuery {
                        origin: format!("{file}:{}", line + j + 1),
                        sql: rest[start + 1..end].to_string(),
                        shown_header: None,
                    });
                }
            }
            _ => {}
        }
    }
    out
}

/// Byte ranges of `sql` at parenthesis depth 0 where the keyword `word` starts (as a whole
/// word, any case, outside string literals).
fn top_level_keyword(sql: &str, word: &str) -> Vec<usize> {
    let b = sql.as_bytes();
    let (mut depth, mut quoted) = (0i32, false);
    let mut out = Vec::new();
    let is_word = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    for i in 0..b.len() {
        match b[i] {
            b'\'' => quoted = !quoted,
            b'(' if !quoted => depth += 1,
            b')' if !quoted => depth -= 1,
            _ if quoted || depth != 0 => {}
            _ => {
                let end = i + word.len();
                if end <= b.len()
                    && sql[i..end].eq_ignore_ascii_case(word)
                    && (i == 0 || !is_word(b[i - 1]))
                    && (end == b.len() || !is_word(b[end]))
                {
                    out.push(i);
                }
            }
        }
    }
    out
}

/// The column names SQLite gives the result of `sql`, read from its outermost SELECT list: an
/// item's alias (`... AS name`), else a column reference's column (`r.fitness` → `fitness`),
/// else the expression as written (SQLite names an unaliased expression by its text).
fn select_list_names(sql: &str) -> Vec<String> {
    let select = *top_level_keyword(sql, "select")
        .last()
        .expect("a SELECT at the top level");
    let from = top_level_keyword(sql, "from")
        .into_iter()
        .find(|&f| f > select)
        .unwrap_or(sql.len());
    let list = &sql[select + "select".len()..from];
    let list = list.trim_start();
    let list = list
        .strip_prefix("DISTINCT ")
        .or_else(|| list.strip_prefix("distinct "))
        .unwrap_or(list);
    // Split at commas of depth 0 outside string literals.
    let (mut items, mut depth, mut start, mut quoted) = (Vec::new(), 0i32, 0, false);
    for (i, c) in list.char_indices() {
        match c {
            '\'' => quoted = !quoted,
            _ if quoted => {}
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&list[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&list[start..]);
    items
        .iter()
        .map(|item| {
            let item = item.split_whitespace().collect::<Vec<_>>().join(" ");
            if let Some(&at) = top_level_keyword(&item, "as").last() {
                return item[at + 2..].trim().to_string();
            }
            let simple = item
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
            if simple {
                item.rsplit('.').next().unwrap().to_string()
            } else {
                item
            }
        })
        .collect()
}

#[test]
fn the_select_list_parser_names_columns_the_way_sqlite_does() {
    assert_eq!(
        select_list_names(
            "WITH x AS (SELECT a FROM t) SELECT r.id, count(*), avg(f) AS mean, 0 FROM x r"
        ),
        ["id", "count(*)", "mean", "0"]
    );
    assert_eq!(
        select_list_names("SELECT (SELECT max(a) FROM t) AS best, 'a,b' || x AS s FROM t"),
        ["best", "s"]
    );
}

#[test]
fn every_documented_query_returns_its_columns_and_at_least_one_row() {
    let mut queries = doc_queries("README.md");
    let in_readme = queries.len();
    queries.extend(doc_queries("docs/schema.md"));
    // A floor on what the documents held when this test was written (3 + 1 in README.md,
    // 8 in docs/schema.md), so a broken extraction cannot pass by finding nothing.
    assert!(
        in_readme >= 4 && queries.len() >= 12,
        "found only {in_readme} + {} queries: {queries:#?}",
        queries.len() - in_readme
    );

    assert!(
        queries.iter().any(|q| q.shown_header.is_some()),
        "no documented output table found (docs/schema.md shows the ancestry query's)"
    );

    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lamarck.db");
    run_ok(&["run", TINY, "--db", s(&db), "--threads", "2"]);

    let mut failures = Vec::new();
    rt().block_on(async {
        let pool = read_only_pool(&db).await;
        for q in &queries {
            let expected = select_list_names(&q.sql);
            let rows = match sqlx::query(sqlx::AssertSqlSafe(q.sql.clone()))
                .fetch_all(&pool)
                .await
            {
                Ok(rows) => rows,
                Err(e) => {
                    failures.push(format!("{}: {e}\n{}", q.origin, q.sql));
                    continue;
                }
            };
            let Some(first) = rows.first() else {
                failures.push(format!("{}: no rows\n{}", q.origin, q.sql));
                continue;
            };
            let got: Vec<String> = first
                .columns()
                .iter()
                .map(|c| c.name().to_string())
                .collect();
            if got != expected {
                failures.push(format!(
                    "{}: columns {got:?}, the SELECT list names {expected:?}",
                    q.origin
                ));
            }
            if let Some(shown) = &q.shown_header
                && shown != &got
            {
                failures.push(format!(
                    "{}: the documented output has columns {shown:?}, the query gives {got:?}",
                    q.origin
                ));
            }
            println!("{}: {} row(s), columns {got:?}", q.origin, rows.len());
        }
        pool.close().await;
    });
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
