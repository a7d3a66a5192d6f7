//! The files of a report directory: `index.html` (a self-contained page: figures beside
//! it, no network needed), `report.md`, `figures/` (SVG and PNG), `tables/` (CSV) and
//! `manifest.json`, in the order they should be written (the manifest last).

use crate::figures::render_grid;
use crate::{Figure, Report, Table};
use std::fmt::Write as _;

/// One file of a report directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutFile {
    /// Its path relative to the report directory, with `/` separators (`figures/e2_nu.svg`).
    pub path: String,
    /// Its contents.
    pub bytes: Vec<u8>,
}

impl OutFile {
    /// A file at `path` (relative, `/`-separated) with `bytes`.
    pub fn new(path: String, bytes: impl Into<Vec<u8>>) -> OutFile {
        OutFile { path, bytes: bytes.into() }
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The inline markup of a paragraph or caption, as in Markdown: `**bold**`, `*emphasis*`
/// and `` `code` ``; `\*` is a literal asterisk, and so is any inside code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mark {
    Bold,
    Emphasis,
    Code,
}

/// Splits `s` into text and markup toggles.
fn marks(s: &str) -> Vec<Result<String, Mark>> {
    let mut out = Vec::new();
    let mut text = String::new();
    let mut code = false;
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        let next_is_star = chars.peek() == Some(&'*');
        let mark = match c {
            '`' => Mark::Code,
            '\\' if !code && next_is_star => {
                chars.next();
                text.push('*');
                continue;
            }
            '*' if !code && next_is_star => {
                chars.next();
                Mark::Bold
            }
            '*' if !code => Mark::Emphasis,
            _ => {
                text.push(c);
                continue;
            }
        };
        code ^= mark == Mark::Code;
        out.push(Ok(std::mem::take(&mut text)));
        out.push(Err(mark));
    }
    out.push(Ok(text));
    out
}

/// A paragraph as HTML.
fn inline_html(s: &str) -> String {
    let mut out = String::new();
    let mut open = [false; 3];
    for part in marks(s) {
        match part {
            Ok(text) => out.push_str(&html_escape(&text)),
            Err(m) => {
                let (k, tag) = match m {
                    Mark::Bold => (0, "strong"),
                    Mark::Emphasis => (1, "em"),
                    Mark::Code => (2, "code"),
                };
                out.push_str(&format!("<{}{tag}>", if open[k] { "/" } else { "" }));
                open[k] = !open[k];
            }
        }
    }
    out
}

/// A paragraph as plain text, for a terminal: the markup dropped, code kept as is.
pub fn plain(s: &str) -> String {
    marks(s).into_iter().filter_map(Result::ok).collect()
}

fn table_md(t: &Table) -> String {
    let mut s = format!("| {} |\n|{}\n", t.header.join(" | "), "---|".repeat(t.header.len()));
    for r in &t.rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

fn table_html(t: &Table) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in &t.header {
        let _ = write!(s, "<th>{}</th>", html_escape(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in &t.rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", html_escape(c));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1320px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{font-size:1.7em}h2{margin-top:2em;border-bottom:1px solid #ccc}figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}\
figcaption,.caption{color:#444;font-size:.92em;margin:.4em 0}table{border-collapse:collapse;font-size:.88em;margin:.6em 0 1.4em}\
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}\
code{background:#f4f4f4;padding:0 .2em}nav a{margin-right:1em}";

impl Figure {
    /// Renders the figure: `NAME.svg` and `NAME.png`, paths relative to where they go.
    pub fn files(&self) -> [OutFile; 2] {
        let r = render_grid(&self.panels, self.columns);
        [OutFile::new(format!("{}.svg", self.name), r.svg), OutFile::new(format!("{}.png", self.name), r.png)]
    }
}

impl Report {
    /// Every file of the report directory, in writing order: figures and tables as they
    /// come, then `report.md`, `index.html` and, last, `manifest.json`.
    pub fn files(&self) -> Vec<OutFile> {
        write_report(self)
    }
}

/// Rows of a table not shown in full above which `index.html` does not hold them at all
/// (under "Show all rows") but points to the CSV, as `report.md` does: a large colony's
/// per-robot tables would make the page tens of megabytes.
pub const SHOWN_ROWS_LIMIT: usize = 2000;

fn write_report(report: &Report) -> Vec<OutFile> {
    let mut files = Vec::new();
    let mut md = format!("# {}\n\n", report.title);
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n",
        html_escape(&report.title),
        html_escape(&report.title)
    );
    for p in &report.intro {
        let _ = writeln!(md, "{p}\n");
        let _ = writeln!(html, "<p>{}</p>", inline_html(p));
    }
    html.push_str("<nav>");
    for s in &report.sections {
        let _ = write!(html, "<a href=\"#{}\">{}</a>", s.id, html_escape(&s.title));
    }
    html.push_str("</nav>\n");
    for s in &report.sections {
        let _ = writeln!(md, "## {}\n", s.title);
        let _ = writeln!(html, "<h2 id=\"{}\">{}</h2>", s.id, html_escape(&s.title));
        for p in &s.paragraphs {
            let _ = writeln!(md, "{p}\n");
            let _ = writeln!(html, "<p>{}</p>", inline_html(p));
        }
        for f in &s.figures {
            for mut file in f.files() {
                file.path = format!("figures/{}", file.path);
                files.push(file);
            }
            let _ = writeln!(
                md,
                "![{}](figures/{}.png)\n\n*Figure {}:* {} ([SVG](figures/{}.svg))\n",
                f.name, f.name, f.name, f.caption, f.name
            );
            let _ = writeln!(
                html,
                "<figure><img src=\"figures/{0}.svg\" alt=\"{0}\"><figcaption><strong>{0}</strong>: {1} (<a href=\"figures/{0}.png\">PNG</a>)</figcaption></figure>",
                f.name,
                inline_html(&f.caption)
            );
        }
        for t in &s.tables {
            files.push(OutFile::new(format!("tables/{}.csv", t.name), t.csv()));
            let _ = writeln!(md, "*Table {}* ([CSV](tables/{}.csv)): {}\n", t.name, t.name, t.caption);
            let _ = writeln!(
                html,
                "<p class=\"caption\"><strong>Table {0}</strong> (<a href=\"tables/{0}.csv\">CSV</a>): {1}</p>",
                t.name,
                inline_html(&t.caption)
            );
            if t.inline {
                let _ = writeln!(md, "{}", table_md(t));
                let _ = writeln!(html, "{}", table_html(t));
            } else {
                let _ = writeln!(md, "({} rows: see the CSV.)\n", t.rows.len());
                if t.rows.len() <= SHOWN_ROWS_LIMIT {
                    let _ = writeln!(
                        html,
                        "<details><summary>Show all {} rows</summary>{}</details>",
                        t.rows.len(),
                        table_html(t)
                    );
                } else {
                    let _ = writeln!(html, "<p>({} rows: see the CSV.)</p>", t.rows.len());
                }
            }
        }
    }
    html.push_str("</body></html>\n");
    files.push(OutFile::new("report.md".into(), md));
    files.push(OutFile::new("index.html".into(), html));
    let mut m = serde_json::to_string_pretty(&report.manifest).expect("JSON values serialise");
    m.push('\n');
    files.push(OutFile::new("manifest.json".into(), m));
    files
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Section;

    #[test]
    fn inline_markup_renders_bold_emphasis_and_code_and_plain_text_drops_it() {
        let p = "The *thesis* set **T_L = 228 s**; P\\* = 3; see `a*b` & <this>.";
        assert_eq!(
            inline_html(p),
            "The <em>thesis</em> set <strong>T_L = 228 s</strong>; P* = 3; see <code>a*b</code> &amp; &lt;this&gt;."
        );
        assert_eq!(plain(p), "The thesis set T_L = 228 s; P* = 3; see a*b & <this>.");
    }

    #[test]
    fn a_long_table_is_left_to_its_csv_but_a_shorter_one_can_be_shown_whole() {
        let table = |rows: usize| {
            let mut t = Table::new("t", "A table.", &["k"], false);
            for k in 0..rows {
                t.push(vec![format!("row{k}")]);
            }
            t
        };
        let page = |rows: usize| {
            let section = Section {
                id: "s".into(),
                title: "S".into(),
                paragraphs: vec![],
                tables: vec![table(rows)],
                figures: vec![],
            };
            let report =
                Report { title: "R".into(), intro: vec![], sections: vec![section], manifest: serde_json::json!({}) };
            let files = write_report(&report);
            let text =
                |name: &str| String::from_utf8(files.iter().find(|f| f.path == name).unwrap().bytes.clone()).unwrap();
            let csv = text("tables/t.csv");
            (text("index.html"), text("report.md"), csv.lines().count())
        };
        let (html, md, csv) = page(SHOWN_ROWS_LIMIT);
        assert!(html.contains(&format!("Show all {SHOWN_ROWS_LIMIT} rows")) && html.contains("row1999"));
        assert!(md.contains(&format!("({SHOWN_ROWS_LIMIT} rows: see the CSV.)")) && !md.contains("row1"));
        assert_eq!(csv, SHOWN_ROWS_LIMIT + 1);
        let n = SHOWN_ROWS_LIMIT + 1;
        let (html, md, csv) = page(n);
        assert!(html.contains(&format!("({n} rows: see the CSV.)")) && !html.contains("row1"), "{html}");
        assert!(md.contains(&format!("({n} rows: see the CSV.)")));
        assert_eq!(csv, n + 1, "the CSV holds every row");
    }
}
