//! The architecture as a test: every `crate::…` path in a module points to
//! its own top-level module or to a layer below it (the table in src/lib.rs
//! and the README), and no two files import each other in a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules, bottom layer first (keep in sync with src/lib.rs).
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["fsutil", "rng", "channels", "limits", "keyed"],
    &["anfis", "swarm"],
    &["config"],
    &["kernel", "model", "ensemble"],
    &["sim", "backend"],
    &["controllers", "report"],
    &["tune", "identify"],
    &["export"],
    &["engine"],
    &["cli"],
];

/// `#[macro_export]` macros live at the crate root but belong to the module
/// that defines them.
const MACROS: &[(&str, &str)] = &[("__wgsl_struct", "kernel")];

fn home_of(module: &str) -> &str {
    MACROS
        .iter()
        .find(|(m, _)| *m == module)
        .map_or(module, |(_, home)| home)
}

fn layer_of(module: &str) -> usize {
    let module = home_of(module);
    LAYERS
        .iter()
        .position(|l| l.contains(&module))
        .unwrap_or_else(|| panic!("module `{module}` is in no layer of tests/layers.rs"))
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The file's code without comments (so docs may name any module) and
/// without its `#[cfg(test)]` tail.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) if !l[..i].contains('"') => &l[..i],
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Module path of a file: src/kernel/flight.rs → ["kernel", "flight"];
/// src/kernel/mod.rs → ["kernel"].
fn module_path(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src()).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The file that defines module `path` (the longest prefix that is a file).
fn file_of(path: &[String], files: &BTreeMap<Vec<String>, PathBuf>) -> Option<PathBuf> {
    (1..=path.len())
        .rev()
        .find_map(|n| files.get(&path[..n]).cloned())
}

/// Paths that follow `prefix` (`crate::`, `super::`, or a child module's
/// name), with `{a, b}` groups expanded one level.
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut from = 0;
    while let Some(i) = code[from..].find(prefix) {
        let start = from + i;
        from = start + prefix.len();
        let boundary = start == 0 || {
            let c = bytes[start - 1] as char;
            !(c.is_alphanumeric() || c == '_' || c == ':')
        };
        if !boundary {
            continue;
        }
        let mut rest = &code[from..];
        let mut path = Vec::new();
        loop {
            let n = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            if n == 0 {
                break;
            }
            path.push(rest[..n].to_string());
            rest = &rest[n..];
            if !rest.starts_with("::") {
                break;
            }
            rest = &rest[2..];
            if rest.starts_with('{') {
                let end = rest.find('}').unwrap_or(rest.len());
                for item in rest[1..end].split(',') {
                    let name: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        let mut p = path.clone();
                        p.push(name);
                        out.push(p);
                    }
                }
                path.clear();
                break;
            }
        }
        if !path.is_empty() {
            out.push(path);
        }
    }
    out
}

struct Tree {
    files: BTreeMap<Vec<String>, PathBuf>,
    /// file → files it uses.
    edges: BTreeMap<PathBuf, BTreeSet<PathBuf>>,
    /// (file, the `crate::` path it names).
    crate_paths: Vec<(PathBuf, Vec<String>)>,
}

fn tree() -> Tree {
    let mut list = Vec::new();
    rust_files(&src(), &mut list);
    let files: BTreeMap<Vec<String>, PathBuf> =
        list.iter().map(|f| (module_path(f), f.clone())).collect();
    let mut edges: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    let mut crate_paths = Vec::new();
    for file in &list {
        let here = module_path(file);
        if here.is_empty() || here == ["main"] || here == ["lib"] {
            continue;
        }
        let code = code(file);
        let mut targets: Vec<Vec<String>> = Vec::new();
        for p in paths_after(&code, "crate::") {
            crate_paths.push((file.clone(), p.clone()));
            targets.push(p);
        }
        // `super::` is the enclosing module: for src/a/mod.rs the crate root,
        // for src/a/b.rs module a.
        let sup = here[..here.len() - 1].to_vec();
        for p in paths_after(&code, "super::") {
            targets.push([sup.clone(), p].concat());
        }
        // Children named by `mod x;` and used as `x::…`.
        for line in code.lines() {
            let l = line.trim();
            if let Some(name) = l
                .strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("mod "))
                .and_then(|r| r.strip_suffix(';'))
            {
                for p in paths_after(&code, &format!("{name}::")) {
                    targets.push([here.clone(), vec![name.to_string()], p].concat());
                }
            }
        }
        for t in targets {
            if let Some(f) = file_of(&t, &files) {
                if &f != file {
                    edges.entry(file.clone()).or_default().insert(f);
                }
            }
        }
    }
    Tree {
        files,
        edges,
        crate_paths,
    }
}

#[test]
fn imports_point_down_the_layers() {
    let t = tree();
    let mut wrong = Vec::new();
    for (file, path) in &t.crate_paths {
        let own = &module_path(file)[0];
        let target = home_of(&path[0]);
        if target != own && layer_of(target) >= layer_of(own) {
            wrong.push(format!(
                "{}: crate::{} (layer {} → {})",
                file.strip_prefix(src()).unwrap().display(),
                path.join("::"),
                layer_of(own),
                layer_of(target)
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "imports that do not point down:\n{}",
        wrong.join("\n")
    );
    // Every top-level module of src/ is placed in a layer.
    for (path, _) in &t.files {
        if path.len() >= 1 && path[0] != "main" && path[0] != "lib" {
            layer_of(&path[0]);
        }
    }
}

#[test]
fn no_two_files_import_each_other_in_a_circle() {
    let t = tree();
    // Depth-first search for a back edge.
    fn visit(
        f: &PathBuf,
        edges: &BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        state: &mut BTreeMap<PathBuf, u8>,
        stack: &mut Vec<PathBuf>,
    ) -> Option<Vec<PathBuf>> {
        state.insert(f.clone(), 1);
        stack.push(f.clone());
        for g in edges.get(f).into_iter().flatten() {
            match state.get(g).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|x| x == g).unwrap();
                    let mut cycle = stack[i..].to_vec();
                    cycle.push(g.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(g, edges, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(f.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for f in t.files.values() {
        if state.get(f).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(f, &t.edges, &mut state, &mut Vec::new()) {
                let names: Vec<String> = c
                    .iter()
                    .map(|p| p.strip_prefix(src()).unwrap().display().to_string())
                    .collect();
                panic!("files import each other: {}", names.join(" → "));
            }
        }
    }
    // The scan sees the imports it should (guards against a scanner that
    // finds nothing and so passes vacuously).
    let flight = src().join("kernel/flight.rs");
    assert!(t.edges[&flight].contains(&src().join("kernel/params.rs")));
    assert!(t.edges[&src().join("tune/search.rs")].contains(&src().join("swarm/executor.rs")));
}

/// The Python package is a front end like the CLI: it reaches the library
/// through `engine` alone (what it needs is re-exported there).
#[test]
fn the_python_package_imports_nothing_below_the_engine() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/src");
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    assert!(files.len() >= 5, "python/src read: {files:?}");
    let mut seen = 0;
    let mut wrong = Vec::new();
    for file in &files {
        for path in paths_after(&code(file), "quadtune::") {
            seen += 1;
            if path[0] != "engine" {
                wrong.push(format!(
                    "{}: quadtune::{}",
                    file.strip_prefix(&dir).unwrap().display(),
                    path.join("::")
                ));
            }
        }
    }
    assert!(seen > 10, "the scan found only {seen} quadtune:: paths");
    assert!(
        wrong.is_empty(),
        "python/src imports below the engine:\n{}",
        wrong.join("\n")
    );
}

/// A controller or optimiser key is spelled in its catalogue entry and
/// nowhere else in the code (src/ and python/src, comments aside): every
/// other place reads the catalogue. The spaces share two spellings with
/// controllers (`pid`, `anfis`), which the space catalogue may spell.
#[test]
fn catalogue_keys_are_spelled_only_in_their_catalogues() {
    use quadtune::config::{OptimizerKind, SpaceKind};
    use quadtune::controllers::CONTROLLERS;
    use quadtune::keyed::Keyed;
    let mut keys: Vec<(String, &[&str])> = Vec::new();
    for e in &CONTROLLERS {
        // `pid` is also the config's `[pid]` table, which an airframe file
        // may hold (config/airframe.rs names the tables it may).
        let homes: &[&str] = if e.key == "pid" {
            &[
                "controllers/catalogue.rs",
                "config/space.rs",
                "config/airframe.rs",
            ]
        } else if e.key == "crazyflie" || e.key == "px4" {
            // Also the cascade's key and the config's `[crazyflie]` or
            // `[px4]` table (which merge.rs opens and an airframe file may
            // hold).
            &[
                "controllers/catalogue.rs",
                "config/space.rs",
                "config/controller.rs",
                "config/merge.rs",
                "config/airframe.rs",
            ]
        } else {
            &["controllers/catalogue.rs", "config/space.rs"]
        };
        keys.push((e.key.to_string(), homes));
    }
    for o in OptimizerKind::ALL {
        keys.push((o.key().to_string(), &["config/optimizers.rs"]));
    }
    let spaces: Vec<&str> = SpaceKind::ALL.iter().map(|s| s.key()).collect();
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    rust_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("python/src"),
        &mut files,
    );
    let mut wrong = Vec::new();
    for file in &files {
        let text = code(file);
        let name = file.to_string_lossy().replace('\\', "/");
        for (key, homes) in &keys {
            let home = homes.iter().any(|h| {
                name.ends_with(h) && (*h != "config/space.rs" || spaces.contains(&key.as_str()))
            });
            if !home && text.contains(&format!("\"{key}\"")) {
                wrong.push(format!("{name}: \"{key}\""));
            }
        }
    }
    assert!(
        keys.len() >= 8 && files.len() > 100,
        "{} keys, {} files",
        keys.len(),
        files.len()
    );
    assert!(
        wrong.is_empty(),
        "keys spelled outside their catalogue:\n{}",
        wrong.join("\n")
    );
}
