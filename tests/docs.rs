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

/// The TOML table each config struct is read from.
const SECTIONS: &[(&str, &str, &str)] = &[
    ("src/config/plant.rs", "PlantConfig", "plant"),
    ("src/config/plant.rs", "TruthConfig", "truth"),
    ("src/config/disturbance.rs", "WindConfig", "wind"),
    ("src/config/disturbance.rs", "NoiseConfig", "noise"),
    ("src/config/flight.rs", "SimConfig", "sim"),
    ("src/config/flight.rs", "PayloadConfig", "payload"),
    ("src/config/flight.rs", "EnvelopeConfig", "envelope"),
    ("src/config/flight.rs", "ReferenceConfig", "reference"),
    ("src/config/controller.rs", "ControllerConfig", "controller"),
    ("src/config/controller.rs", "PidConfig", "pid"),
    ("src/config/controller.rs", "AnfisConfig", "anfis"),
    ("src/config/cost.rs", "ChannelWeights", "cost.weights"),
    ("src/config/tune.rs", "TuneConfig", "tune"),
    ("src/config/ensemble.rs", "EnsembleConfig", "ensemble"),
    ("src/config/ensemble.rs", "MiningConfig", "ensemble.mining"),
    ("src/config/space.rs", "SpaceConfig", "space"),
    ("src/config/space.rs", "StudyConfig", "study"),
    ("src/swarm/pso.rs", "PsoSettings", "pso"),
    ("src/swarm/cmaes.rs", "CmaesSettings", "cmaes"),
];

/// (field, its doc comment) of `pub struct NAME { … }` in `src`.
fn documented_fields(src: &str, name: &str) -> Vec<(String, String)> {
    let start = src
        .find(&format!("pub struct {name} {{"))
        .unwrap_or_else(|| panic!("no struct {name}"));
    let body = &src[start..start + src[start..].find("\n}").unwrap()];
    let (mut out, mut doc) = (Vec::new(), String::new());
    for line in body.lines().skip(1).map(str::trim) {
        if let Some(d) = line.strip_prefix("///") {
            doc += d;
            doc.push(' ');
        } else if let Some(f) = line.strip_prefix("pub ").and_then(|l| l.split(':').next()) {
            out.push((f.trim().to_string(), std::mem::take(&mut doc)));
        } else if !line.starts_with("#[") {
            doc.clear();
        }
    }
    out
}

/// What a doc comment says is the default: the phrase after "default " up
/// to its closing parenthesis or semicolon, when it begins with a number,
/// `true`/`false` or a `code` string ("0.65, Table 3", "0.10 and 0.15", "`pso`").
fn stated_default(doc: &str) -> Option<String> {
    let at = doc
        .find("(default ")
        .map(|i| i + 9)
        .or_else(|| doc.find("; default ").map(|i| i + 10))?;
    let phrase = doc[at..].split([')', ';']).next()?.trim();
    let first = phrase.split([' ', ',', ':']).next()?.trim_end_matches('.');
    let code = first.starts_with('`') && first.ends_with('`') && first.len() > 2;
    (first.parse::<f64>().is_ok() || ["true", "false"].contains(&first) || code)
        .then(|| phrase.to_string())
}

/// Whether the stated phrase says `v`: a scalar is the phrase's first word;
/// a vector is every number of the phrase in order, or its one number for
/// every element ("default 0" of [0, 0, 0]).
fn matches(phrase: &str, v: &toml::Value) -> bool {
    let first = phrase
        .split([' ', ',', ':'])
        .next()
        .unwrap()
        .trim_end_matches('.');
    let number = |x: f64| first.parse::<f64>() == Ok(x);
    match v {
        toml::Value::Float(x) => number(*x),
        toml::Value::Integer(i) => number(*i as f64),
        toml::Value::Boolean(b) => first == b.to_string(),
        toml::Value::String(s) => first.trim_matches('`') == s,
        toml::Value::Array(a) => {
            // The leading run of numbers ("0.10 and 0.15, paper Fig. 12" → 0.10, 0.15).
            let stated: Vec<f64> = phrase
                .split([' ', ','])
                .map(|w| w.trim_end_matches(['.', ':']))
                .filter(|w| !w.is_empty() && *w != "and")
                .map_while(|w| w.parse().ok())
                .collect();
            let values: Vec<f64> = a
                .iter()
                .filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                .collect();
            values.len() == a.len()
                && !a.is_empty()
                && (stated == values
                    || (stated.len() == 1 && values.iter().all(|x| *x == stated[0])))
        }
        _ => true,
    }
}

/// The rustdoc of every config field that states a default states the
/// embedded config/default.toml's value (docs/config.md is generated from
/// that file, so the TOML, the rustdoc and the reference cannot drift).
#[test]
fn every_default_the_rustdoc_states_is_the_embedded_configs() {
    let defaults: toml::Value = toml::from_str(&text(&root().join("config/default.toml"))).unwrap();
    let (mut checked, mut wrong) = (0, Vec::new());
    for (file, name, section) in SECTIONS {
        let src = text(&root().join(file));
        let table = section.split('.').fold(&defaults, |t, k| &t[k]);
        for (field, doc) in documented_fields(&src, name) {
            let Some(stated) = stated_default(&doc) else {
                continue;
            };
            let Some(value) = table.get(&field) else {
                wrong.push(format!("{section}.{field}: not in default.toml"));
                continue;
            };
            checked += 1;
            if !matches(&stated, value) {
                wrong.push(format!(
                    "{section}.{field}: the rustdoc says \"default {stated}\", default.toml {value}"
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "rustdoc defaults that drifted:\n{}",
        wrong.join("\n")
    );
    assert!(
        checked >= 70,
        "only {checked} stated defaults found: is the parser still reading the docs?"
    );
}
