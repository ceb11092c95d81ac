//! The config reference (docs/config.md), generated from the embedded
//! default config's own comments: the TOML file is the one place where each
//! key's default, unit and meaning are written, so the reference cannot
//! drift from it (tests/docs.rs regenerates the page and compares).

/// One `key = value  # comment` line.
struct Entry<'a> {
    key: &'a str,
    value: &'a str,
    comment: &'a str,
}

/// Splits a TOML line at its comment (a `#` outside a string).
fn split_comment(line: &str) -> (&str, &str) {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '#' if !quoted => return (line[..i].trim_end(), line[i + 1..].trim()),
            _ => {}
        }
    }
    (line.trim_end(), "")
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The markdown reference of every key of `toml` (a commented config in
/// the embedded default's shape: `[section]  # what it is`, then
/// `key = value  # unit, meaning`; comment-only lines are prose).
pub fn markdown(toml: &str) -> String {
    let mut out = String::from(
        "# Configuration reference\n\n\
         Every key of quadtune's embedded configuration with its default, unit and meaning. \
         This page is generated from `config/default.toml` (`quadtune config --reference`), \
         the file `quadtune config` prints and `--config FILE` merges over: a partial file \
         sets only the keys it names. SI units throughout (m, s, rad, kg, N).\n",
    );
    let mut rows: Vec<Entry> = Vec::new();
    let mut prose: Vec<&str> = Vec::new();
    let flush = |out: &mut String, rows: &mut Vec<Entry>| {
        if rows.is_empty() {
            return;
        }
        out.push_str("\n| key | default | unit and meaning |\n|---|---|---|\n");
        for e in rows.drain(..) {
            out.push_str(&format!(
                "| `{}` | `{}` | {} |\n",
                e.key,
                cell(e.value),
                cell(e.comment)
            ));
        }
    };
    let mut in_header = true;
    for line in toml.lines() {
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if let Some(c) = t.strip_prefix('#') {
            if !in_header {
                prose.push(c.trim());
            }
            continue;
        }
        in_header = false;
        let (code, comment) = split_comment(t);
        if code.starts_with('[') {
            flush(&mut out, &mut rows);
            out.push_str(&format!("\n## `{code}`\n"));
            if !comment.is_empty() {
                out.push_str(&format!("\n{}.\n", capitalised(comment)));
            }
        } else if let Some((key, value)) = code.split_once('=') {
            if !prose.is_empty() {
                flush(&mut out, &mut rows);
                out.push_str(&format!("\n{}\n", prose.join(" ")));
                prose.clear();
            }
            rows.push(Entry {
                key: key.trim(),
                value: value.trim(),
                comment,
            });
        }
    }
    flush(&mut out, &mut rows);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_values_and_comments_land_in_their_section() {
        let md = markdown(
            "# head\n[a]  # the a part\nx = \"p#q\"  # m, a length\n# prose\ny = [1, 2]\n",
        );
        assert!(md.contains("## `[a]`\n\nThe a part.\n"), "{md}");
        assert!(md.contains("| `x` | `\"p#q\"` | m, a length |"), "{md}");
        assert!(md.contains("\nprose\n"), "{md}");
        assert!(md.contains("| `y` | `[1, 2]` |  |"), "{md}");
        assert!(!md.contains("head"), "{md}");
    }
}
