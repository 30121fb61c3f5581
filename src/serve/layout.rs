//! The page shell every page shares (style, navigation, script), and number formatting.

use axum::http::header;
use axum::response::IntoResponse;
use maud::{DOCTYPE, Markup, PreEscaped, html};

/// Inline style: small enough to send with every page, so a page is one request.
const STYLE: &str = r#"
body{font-family:"DejaVu Sans",sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#263238;color:#eee;padding:.5em 1em}
header a{color:#cfe8fc;margin-right:1.2em;text-decoration:none}
header form{display:inline;margin-left:1em}header input{width:9em}
.downloads{font-size:.85em;margin-left:.6em}.downloads a{color:#1565c0}
form.options label{margin-right:1.2em;white-space:nowrap}
.replay-controls{margin:.3em 0}.replay-controls input[type=range]{width:30em;max-width:80%;vertical-align:middle}
main{padding:.5em 1.5em 2em}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:1.6em}h3{font-size:1em}
table{border-collapse:collapse;margin:.4em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right}
th{background:#eceff1}td.l,th.l{text-align:left}
tr.running td{background:#fff8e1}
.error{color:#b00020;font-weight:bold}.ok{color:#1b5e20;font-weight:bold}
.muted{color:#777}
.chart svg{width:100%;max-width:1100px;height:auto;background:#fff}
.grid{display:flex;flex-wrap:wrap;gap:.5em}
.card{background:#fff;border:1px solid #ccc;padding:.3em;width:10em;font-size:.8em}
.card.parent{border:2px solid #2e7d32}
.card svg{display:block;margin:auto}
.chain{display:flex;flex-wrap:wrap;gap:.3em;align-items:flex-end}
.chain .card{width:6.5em}
.replay svg{max-width:100%;height:auto;border:1px solid #ccc}
textarea{width:100%;max-width:60em;font-family:monospace}
pre{background:#eee;padding:.4em;white-space:pre-wrap}
nav.pages a{margin-right:.6em}
"#;

/// The page script: live refresh of pages marked `data-live` (the `main` element is
/// re-fetched every 5 s while runs write, and the refreshing stops once nothing runs),
/// on-demand loading of `[data-src]` blocks (replays, which take longer than a page should),
/// and the replay's controls: pause/play and a step slider over its frames. A replay is an
/// animated SVG whose `<animate>` elements step through `values` (one per frame) in `dur`;
/// the slider pauses it and sets its clock to the middle of the frame chosen. The page's
/// address may name a frame (`#frame=N`), so a moment of a replay can be linked.
const SCRIPT: &str = r#""use strict";
function replayControls(root) {
  root.querySelectorAll(".replay").forEach(function (box) {
    var svg = box.querySelector("svg");
    var anim = svg && svg.querySelector("animate");
    var panel = box.querySelector(".replay-controls");
    if (!svg || !anim || !panel || panel.dataset.ready) { return; }
    panel.dataset.ready = "1";
    var frames = anim.getAttribute("values").split(";").length;
    var dur = parseFloat(anim.getAttribute("dur"));
    var button = panel.querySelector("button");
    var slider = panel.querySelector("input");
    var label = panel.querySelector("output");
    slider.max = String(frames - 1);
    function show(i) {
      label.textContent = "frame " + (i + 1) + " of " + frames;
      panel.dataset.frame = String(i);
    }
    function seek(i) {
      svg.pauseAnimations();
      svg.setCurrentTime((i + 0.5) * dur / frames);
      slider.value = String(i);
      button.textContent = "Play";
      panel.dataset.paused = "1";
      show(i);
    }
    button.addEventListener("click", function () {
      if (svg.animationsPaused()) {
        svg.unpauseAnimations();
        button.textContent = "Pause";
        panel.dataset.paused = "0";
      } else {
        seek(Math.min(frames - 1, Math.floor((svg.getCurrentTime() % dur) / dur * frames)));
      }
    });
    slider.addEventListener("input", function () { seek(parseInt(slider.value, 10)); });
    var asked = /#frame=(\d+)/.exec(location.hash);
    if (asked) { seek(Math.min(frames - 1, parseInt(asked[1], 10))); } else { show(0); }
    panel.hidden = false;
  });
}
function loadFragments(root) {
  root.querySelectorAll("[data-src]").forEach(function (el) {
    fetch(el.dataset.src).then(function (r) {
      return r.text().then(function (t) { el.innerHTML = t; replayControls(el); });
    }).catch(function (e) { el.textContent = "could not load: " + e; });
  });
}
function refresh() {
  fetch(location.href).then(function (r) { return r.text(); }).then(function (t) {
    var doc = new DOMParser().parseFromString(t, "text/html");
    var fresh = doc.querySelector("main");
    var old = document.querySelector("main");
    if (fresh && old) { old.replaceWith(fresh); }
    if (doc.body.dataset.live === "1") { setTimeout(refresh, 5000); }
    else { document.body.dataset.live = "0"; }
  }).catch(function () { setTimeout(refresh, 15000); });
}
document.addEventListener("DOMContentLoaded", function () {
  loadFragments(document);
  replayControls(document);
  if (document.body.dataset.live === "1") { setTimeout(refresh, 5000); }
});
"#;

/// `GET /app.js`.
pub async fn script() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        SCRIPT,
    )
}

/// A whole page: `live` pages refresh themselves while runs are writing.
pub fn page(title: &str, body: Markup, live: bool) -> Markup {
    html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta name="viewport" content="width=device-width, initial-scale=1";
                title { (title) " · lamarck" }
                style { (PreEscaped(STYLE)) }
                script src="/app.js" defer {}
            }
            body data-live=(if live { "1" } else { "0" }) {
                header {
                    a href="/" { "lamarck · study" }
                    a href="/sql" { "SQL" }
                    form method="get" action="/robot" {
                        label { "Robot id " input type="text" name="id" inputmode="numeric" placeholder=(format!("e.g. {}", crate::ids::FIRST_ROBOT)) required; }
                        " " button type="submit" { "Go" }
                    }
                }
                main { (body) }
            }
        }
    }
}

/// A fitness (voxel lengths) for a table cell.
pub fn fit(x: f64) -> String {
    format!("{x:.3}")
}

/// An optional fitness; a dash when absent.
pub fn fit_opt(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), fit)
}

/// Links to the pages of a paginated list: `href(page)` gives each page's URL.
pub fn pager(page: usize, pages: usize, href: impl Fn(usize) -> String) -> Markup {
    html! {
        @if pages > 1 {
            nav.pages {
                "Page: "
                @for p in 0..pages {
                    @if p == page { strong { (p + 1) } " " } @else { a href=(href(p)) { (p + 1) } }
                }
            }
        }
    }
}

/// "1 row", "3 rows": a count with its noun in the right number.
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A duration in words, to the minute above an hour ("2 h 05 min", "4 min 10 s", "12 s");
/// "?" for a value that is not one.
pub fn duration(secs: f64) -> String {
    if !secs.is_finite() || secs < 0.0 {
        return "?".into();
    }
    let s = secs.round() as u64;
    let (h, m, sec) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h} h {m:02} min")
    } else if m > 0 {
        format!("{m} min {sec:02} s")
    } else {
        format!("{sec} s")
    }
}
