//! `report.html`: a bake's report as one page that opens from disk, with no server and no
//! script. It shows, in this order:
//! - the headline: scene, method, quality, seed, total time, peak memory, warnings;
//! - the atlas previews of each method (`photon/total.png`, `radiosity/total.png` and their
//!   further pages), and `render.png` when `kiln render` wrote one into the folder;
//! - the comparison maps of a `--method both` bake (`compare/*.png`) with the photon /
//!   radiosity ratios of `compare/summary.json`;
//! - plots, as inline SVG drawn from the report's own numbers: the radiosity residual per
//!   iteration, and the photon-map error against photon count;
//! - the stages with their time and peak memory, the photon statistics, the map-quality figures
//!   per method, and every other field of `report.json` (the settings among them) as nested
//!   tables.
//!
//! Images are linked by relative path, so the page reads the files beside it; it is rewritten
//! whenever the folder gains some (`kiln compare`, `kiln render` into the bake folder).

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use super::png::write_file;
use super::{OutputError, Plot};

/// Methods whose light maps a bake folder may hold, each in a folder of its name.
const METHODS: [&str; 2] = ["photon", "radiosity"];

/// What report.html shows of a bake, besides the images it finds in the folder.
pub struct ReportPage<'a> {
    /// The scene's name, the page's title.
    pub scene: &'a str,
    pub method: &'a str,
    pub quality: &'a str,
    pub seed: u64,
    /// Wall time of the bake in seconds.
    pub seconds: f64,
    pub peak_memory_mib: f64,
    pub source: &'a Path,
    pub warnings: &'a [String],
    /// Drawn under "Convergence", side by side.
    pub plots: Vec<Plot>,
    /// The stage timings, then every other section of the report, each as nested tables
    /// under its heading, in this order.
    pub tables: Vec<Table>,
}

/// A section of the report shown as nested tables: an object as key/value rows, an array of
/// objects as one row each under the union of their keys, any other array (up to 32 items)
/// inline.
pub struct Table {
    pub heading: String,
    pub value: Value,
}

/// Writes `dir/report.html` for the bake in `dir`, linking the images found in `dir`;
/// replaces an earlier one in one rename.
pub fn write_report_html(dir: &Path, report: &ReportPage) -> Result<(), OutputError> {
    let mut page = Page::default();
    page.headline(report);
    page.light_maps(dir);
    page.comparison(dir);
    page.plots(&report.plots)?;
    for table in &report.tables {
        page.heading(&table.heading);
        page.table(&table.value);
    }
    // Written beside and renamed over, so a reader never sees half a page.
    let path = dir.join("report.html");
    let partial = dir.join(format!(".report.html.tmp-{}", std::process::id()));
    write_file(&partial, page.finish(report.scene).as_bytes())?;
    std::fs::rename(&partial, &path).map_err(|source| {
        let _ = std::fs::remove_file(&partial);
        OutputError::Io { path, source }
    })
}

/// The page's body as it is built.
#[derive(Default)]
struct Page {
    body: String,
}

impl Page {
    fn heading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
    }

    fn headline(&mut self, report: &ReportPage) {
        let _ = writeln!(
            self.body,
            "<h1>kiln bake: {}</h1>\n<p>method <b>{}</b>, quality <b>{}</b>, seed {}; {} s in all, \
             peak memory {} MiB; source <code>{}</code></p>",
            escape(report.scene),
            escape(report.method),
            escape(report.quality),
            report.seed,
            format_args!("{:.2}", report.seconds),
            format_args!("{:.0}", report.peak_memory_mib),
            escape(&report.source.display().to_string()),
        );
        if !report.warnings.is_empty() {
            self.body.push_str("<ul class=\"warn\">\n");
            for w in report.warnings {
                let _ = writeln!(self.body, "<li>{}</li>", escape(w));
            }
            self.body.push_str("</ul>\n");
        }
    }

    /// The atlas previews of each method, page by page, and `render.png`.
    fn light_maps(&mut self, dir: &Path) {
        self.heading("Light maps (tone-mapped previews of total irradiance; EXR beside them)");
        let mut any = false;
        for method in METHODS {
            let pages = files(&dir.join(method), "total", ".png");
            if pages.is_empty() {
                continue;
            }
            any = true;
            let _ = writeln!(self.body, "<h3>{method}</h3>\n<div class=\"row\">");
            for name in pages {
                self.figure(&format!("{method}/{name}"), &name);
            }
            self.body.push_str("</div>\n");
        }
        if !any {
            self.body
                .push_str("<p>No light-map previews in this folder.</p>\n");
        }
        if dir.join("render.png").is_file() {
            self.body.push_str("<h3>render</h3>\n<div class=\"row\">\n");
            self.figure("render.png", "kiln render (render.exr beside it)");
            self.body.push_str("</div>\n");
        }
    }

    /// `compare/`'s images and its summary table, when the folder has them.
    fn comparison(&mut self, dir: &Path) {
        let compare = dir.join("compare");
        let images = files(&compare, "", ".png");
        if images.is_empty() {
            return;
        }
        self.heading("Photon against radiosity (kiln compare)");
        self.body.push_str("<div class=\"row\">\n");
        for name in images {
            self.figure(&format!("compare/{name}"), &name);
        }
        self.body.push_str("</div>\n");
        let summary = std::fs::read(compare.join("summary.json"))
            .ok()
            .and_then(|bytes| serde_json::from_slice::<Value>(&bytes).ok());
        if let Some(summary) = summary {
            self.body.push_str("<h3>compare/summary.json</h3>\n");
            self.table(&summary);
        }
    }

    /// The plots side by side under "Convergence", when there are any.
    fn plots(&mut self, plots: &[Plot]) -> Result<(), OutputError> {
        if plots.is_empty() {
            return Ok(());
        }
        self.heading("Convergence");
        self.body.push_str("<div class=\"row\">\n");
        for plot in plots {
            let _ = writeln!(
                self.body,
                "<figure>{}<figcaption>{}</figcaption></figure>",
                plot.to_svg()?,
                escape(&plot.caption)
            );
        }
        self.body.push_str("</div>\n");
        Ok(())
    }

    fn figure(&mut self, src: &str, caption: &str) {
        let _ = writeln!(
            self.body,
            "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a><figcaption>{1}</figcaption></figure>",
            escape(src),
            escape(caption)
        );
    }

    fn table(&mut self, value: &Value) {
        self.body.push_str(&html_value(value));
        self.body.push('\n');
    }

    fn finish(self, scene: &str) -> String {
        let title = escape(scene);
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <title>kiln bake: {title}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{}\
             </body>\n</html>\n",
            self.body
        )
    }
}

const STYLE: &str = "body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222}\
table{border-collapse:collapse;margin:.3em 0}td,th{border:1px solid #ccc;padding:2px 6px;\
vertical-align:top;text-align:left}th{background:#f3f3f3}td.n{text-align:right;\
font-variant-numeric:tabular-nums}.row{display:flex;flex-wrap:wrap;gap:12px}\
figure{margin:0}img{max-width:420px;max-height:420px;image-rendering:pixelated;\
border:1px solid #ccc}.warn{color:#a40}code{font-size:90%}";

/// The names in `dir` that start with `prefix` and end with `suffix`, in natural page order
/// (`total.png`, `total-1.png`, `total-2.png`, …, `total-10.png`).
fn files(dir: &Path, prefix: &str, suffix: &str) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with(prefix) && n.ends_with(suffix))
        .collect();
    names.sort_by_key(|n| {
        let digits: String = n.chars().filter(char::is_ascii_digit).collect();
        (n.len(), digits.parse::<u64>().unwrap_or(0), n.clone())
    });
    names
}

/// `value` as HTML (see [`Page::table`]).
fn html_value(value: &Value) -> String {
    match value {
        Value::Object(map) if !map.is_empty() => {
            let mut html = String::from("<table>");
            for (k, v) in map {
                let class = if v.is_number() { " class=\"n\"" } else { "" };
                let _ = write!(
                    html,
                    "<tr><th>{}</th><td{class}>{}</td></tr>",
                    escape(k),
                    html_value(v)
                );
            }
            html.push_str("</table>");
            html
        }
        Value::Array(items) if !items.is_empty() && items.iter().all(Value::is_object) => {
            let mut keys: Vec<&String> = Vec::new();
            for item in items.iter().filter_map(Value::as_object) {
                for k in item.keys() {
                    if !keys.contains(&k) {
                        keys.push(k);
                    }
                }
            }
            let mut html = String::from("<table><tr>");
            for k in &keys {
                let _ = write!(html, "<th>{}</th>", escape(k));
            }
            html.push_str("</tr>");
            for item in items {
                html.push_str("<tr>");
                for k in &keys {
                    let v = &item[k.as_str()];
                    let class = if v.is_number() { " class=\"n\"" } else { "" };
                    let _ = write!(html, "<td{class}>{}</td>", html_value(v));
                }
                html.push_str("</tr>");
            }
            html.push_str("</table>");
            html
        }
        Value::Array(items) if items.len() > 32 => {
            format!("({} values)", items.len())
        }
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(html_value).collect();
            format!("[{}]", parts.join(", "))
        }
        Value::Null => String::new(),
        other => escape(&plain(other)),
    }
}

/// A scalar as text: strings without quotes, numbers with up to 4 decimals.
fn plain(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(x)) if x == 0.0 || x.abs() >= 1e-3 => format!("{x:.4}"),
            (None, Some(x)) => format!("{x:.3e}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// `text` with HTML's special characters escaped.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}
