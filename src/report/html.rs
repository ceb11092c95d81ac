//! `report.html`: one self-contained page a person opens in a browser — the
//! run's tables (its markdown, rendered) and its figures (PNG, inlined as
//! data URIs). No network, no external file, no external script; one small
//! inline script records on the page whether every figure decoded and
//! whether a script error happened, which the browser test reads back.

use anyhow::{Context, Result};
use std::path::Path;

/// A figure of the page.
pub struct Figure {
    pub caption: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline markup of one line of markdown: `**bold**` and `` `code` ``.
fn inline(s: &str) -> String {
    let mut out = String::new();
    let (mut bold, mut code) = (false, false);
    let text = escape(s);
    let mut rest = text.as_str();
    while let Some(c) = rest.chars().next() {
        if let Some(r) = rest.strip_prefix("**") {
            out += if bold { "</b>" } else { "<b>" };
            bold = !bold;
            rest = r;
        } else if let Some(r) = rest.strip_prefix('`') {
            out += if code { "</code>" } else { "<code>" };
            code = !code;
            rest = r;
        } else {
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    if code {
        out += "</code>";
    }
    if bold {
        out += "</b>";
    }
    out
}

fn cells(row: &str) -> Vec<&str> {
    let t = row.trim().trim_start_matches('|').trim_end_matches('|');
    t.split('|').map(str::trim).collect()
}

/// The markdown quadtune writes (headings, paragraphs, lists, pipe
/// tables) as HTML.
pub fn markdown_to_html(md: &str) -> String {
    let mut out = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    let mut para: Vec<&str> = Vec::new();
    let mut list = false;
    let close = |out: &mut String, para: &mut Vec<&str>, list: &mut bool| {
        if !para.is_empty() {
            *out += &format!("<p>{}</p>\n", inline(&para.join(" ")));
            para.clear();
        }
        if *list {
            *out += "</ul>\n";
            *list = false;
        }
    };
    while i < lines.len() {
        let l = lines[i].trim_end();
        if l.starts_with('|') {
            close(&mut out, &mut para, &mut list);
            out += "<table>\n<thead><tr>";
            for c in cells(l) {
                out += &format!("<th>{}</th>", inline(c));
            }
            out += "</tr></thead>\n<tbody>\n";
            i += 1;
            if i < lines.len() && lines[i].trim_start().starts_with("|-") {
                i += 1;
            }
            while i < lines.len() && lines[i].starts_with('|') {
                out += "<tr>";
                for c in cells(lines[i]) {
                    out += &format!("<td>{}</td>", inline(c));
                }
                out += "</tr>\n";
                i += 1;
            }
            out += "</tbody>\n</table>\n";
            continue;
        }
        let level = l.chars().take_while(|&c| c == '#').count();
        if level > 0 && l[level..].starts_with(' ') {
            close(&mut out, &mut para, &mut list);
            let h = (level + 1).min(6);
            out += &format!("<h{h}>{}</h{h}>\n", inline(l[level..].trim()));
        } else if let Some(item) = l.strip_prefix("- ") {
            if !para.is_empty() {
                close(&mut out, &mut para, &mut list);
            }
            if !list {
                out += "<ul>\n";
                list = true;
            }
            out += &format!("<li>{}</li>\n", inline(item));
        } else if l.trim().is_empty() {
            close(&mut out, &mut para, &mut list);
        } else {
            para.push(l.trim());
        }
        i += 1;
    }
    close(&mut out, &mut para, &mut list);
    out
}

/// Standard base64 (RFC 4648, padded), for the data URIs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

const STYLE: &str =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}\
th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right}\
th:first-child,td:first-child{text-align:left}thead{background:#eef}\
figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}\
figcaption{font-size:0.9em;color:#555}code{background:#f4f4f4}";

/// Records on the page (attributes of `<body>`) that every image decoded
/// and whether a script error happened: what a headless browser can read
/// back from the DOM.
const CHECK: &str = "<script>\
window.addEventListener('error',function(e){document.body.setAttribute('data-error',String(e.message||'resource'))},true);\
window.addEventListener('load',function(){var m=document.images,k=0;\
for(var i=0;i<m.length;i++){if(m[i].complete&&m[i].naturalWidth>0)k++}\
document.body.setAttribute('data-images-loaded',k+'/'+m.length)});\
</script>";

/// The whole page: `title`, the tables (`tables_md`), the figures.
pub fn page(title: &str, intro: &str, tables_md: &str, figures: &[Figure]) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n{CHECK}\n</head>\n<body>\n<h1>{}</h1>\n<p>{}</p>\n",
        escape(title),
        escape(title),
        inline(intro)
    );
    s += &markdown_to_html(tables_md);
    if !figures.is_empty() {
        s += "<h2>Figures</h2>\n";
    }
    for f in figures {
        s += &format!(
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>\n",
            escape(&f.caption),
            base64(&f.png)
        );
    }
    s + "</body>\n</html>\n"
}

/// Reads a figure written by this run.
pub fn figure(path: &Path, caption: impl Into<String>) -> Result<Figure> {
    Ok(Figure {
        caption: caption.into(),
        png: std::fs::read(path).with_context(|| format!("reading {}", path.display()))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn tables_headings_lists_and_escapes_render() {
        let h = markdown_to_html(
            "# T\n\nsome **b** <x>\n\n| a | b |\n|---|---|\n| 1 | `2` |\n\n- one\n- two\n",
        );
        assert!(h.contains("<h2>T</h2>"), "{h}");
        assert!(h.contains("<p>some <b>b</b> &lt;x&gt;</p>"), "{h}");
        assert!(h.contains("<th>a</th><th>b</th>"), "{h}");
        assert!(h.contains("<td>1</td><td><code>2</code></td>"), "{h}");
        assert!(h.contains("<ul>\n<li>one</li>\n<li>two</li>\n</ul>"), "{h}");
    }
}
