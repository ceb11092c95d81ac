//! The repository stands alone (docs/design.md): the documentation a
//! reader clones is whole, points only inside the repository, and its
//! config reference is the embedded config's own comments.

mod common;
use common::{assert_ok, quadtune, stdout};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every file under `dir` (recursively) whose name ends in one of `exts`.
fn files(dir: &Path, exts: &[&str], out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, exts, out);
        } else if exts
            .iter()
            .any(|x| p.to_string_lossy().ends_with(&format!(".{x}")))
        {
            out.push(p);
        }
    }
}

fn markdown_files() -> Vec<PathBuf> {
    let mut v = vec![root().join("README.md"), root().join("python/README.md")];
    files(&root().join("docs"), &["md"], &mut v);
    v
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces
/// to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(md: &str) -> BTreeSet<String> {
    md.lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| slug(l.trim_start_matches('#')))
        .collect()
}

/// The text outside fenced code blocks.
fn prose(md: &str) -> String {
    md.split("```").step_by(2).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_config_reference_is_generated_from_the_embedded_config() {
    let o = quadtune(&["config", "--reference"]);
    assert_ok(&o);
    let committed = text(&root().join("docs/config.md"));
    assert!(
        stdout(&o) == committed,
        "docs/config.md is not what `quadtune config --reference` prints: regenerate it \
         (cargo run --release -- config --reference > docs/config.md)"
    );
    // Every key of the embedded config is in it.
    for line in text(&root().join("config/default.toml")).lines() {
        if let Some((key, _)) = line.split_once(" = ") {
            if !line.starts_with('#') && !line.starts_with('[') {
                assert!(
                    committed.contains(&format!("| `{}` |", key.trim())),
                    "{key} missing from docs/config.md"
                );
            }
        }
    }
}

#[test]
fn nothing_points_outside_the_repository() {
    let mut v = markdown_files();
    for dir in [
        "src", "shaders", "config", "python", "deploy", "scripts", "benches",
    ] {
        files(
            &root().join(dir),
            &["rs", "wgsl", "toml", "md", "py", "pyi", "sh", "in", "yaml"],
            &mut v,
        );
    }
    let mut bad = Vec::new();
    for p in &v {
        let t = text(p);
        for needle in ["SPEC §", "SPEC.md", "../shared"] {
            if t.contains(needle) {
                bad.push(format!("{}: {needle}", p.display()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "references outside the repository:\n{}",
        bad.join("\n")
    );
}

#[test]
fn every_relative_link_in_the_docs_resolves() {
    let mut bad = Vec::new();
    for md in markdown_files() {
        let t = prose(&text(&md));
        let dir = md.parent().unwrap();
        for part in t.split("](").skip(1) {
            let Some(end) = part.find(')') else { continue };
            let target = &part[..end];
            if target.starts_with("http") || target.contains(' ') {
                continue;
            }
            let (path, anchor) = target.split_once('#').unwrap_or((target, ""));
            let file = if path.is_empty() {
                md.clone()
            } else {
                dir.join(path)
            };
            if !file.exists() {
                bad.push(format!("{}: {target} (no such file)", md.display()));
            } else if !anchor.is_empty()
                && file.extension().is_some_and(|e| e == "md")
                && !anchors(&text(&file)).contains(anchor)
            {
                bad.push(format!("{}: {target} (no such heading)", md.display()));
            }
        }
    }
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

#[test]
fn the_readme_is_a_guide_with_the_two_commands_first() {
    let readme = text(&root().join("README.md"));
    let lines = readme.lines().count();
    assert!(
        lines <= 260,
        "README.md has {lines} lines; the long material goes in docs/"
    );
    let head: Vec<&str> = readme.lines().take(6).collect();
    assert!(head
        .iter()
        .any(|l| l.starts_with("cargo run --release -- tune")));
    assert!(head.iter().any(|l| l.starts_with("cargo test --release")));
    for doc in ["design.md", "measurements.md", "config.md"] {
        assert!(
            readme.contains(&format!("(docs/{doc}")),
            "README does not link docs/{doc}"
        );
    }
}
