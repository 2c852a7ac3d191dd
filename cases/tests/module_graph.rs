//! The files of `cases/src` import each other without cycles, and so do its directories (the
//! layout of `cases/src/lib.rs`: a module imports only from the roles above it).
//!
//! Each file is a module (`scene/mod.rs` is `scene`, `run/runner.rs` is `run::runner`). An edge
//! `a → b` is a path to `b` in `a`'s code outside its `#[cfg(test)]` part and outside comments:
//! `crate::b::…`, `super::…` and, in a `mod.rs`, a `use` of one of its own submodules. A path is
//! resolved to the longest module it names (`crate::run::runner::run` is `run::runner`).
//! Declaring a submodule (`pub mod x;`) is not an edge.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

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

/// `run/runner.rs` → ["run", "runner"]; `scene/mod.rs` → ["scene"]; `lib.rs` → [].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().to_string())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

/// The code of a file without comments and without its `#[cfg(test)]` part.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    text.lines()
        .map(|l| match l.find("//") {
            // A `//` inside a string ("http://") is rare in these files; a line comment is not.
            Some(k) if !l[..k].contains('"') => &l[..k],
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every `a::b::c` path that starts at `prefix` ("crate::", "super::") in `code`.
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find(prefix) {
        let before = rest[..k].chars().last();
        rest = &rest[k + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let mut parts = Vec::new();
        let mut s = rest;
        loop {
            let n = s
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(s.len());
            if n == 0 {
                break;
            }
            parts.push(s[..n].to_string());
            if s[n..].starts_with("::") {
                s = &s[n + 2..];
            } else {
                break;
            }
        }
        // `crate::{a, b::c}`: each name of the group.
        if s.starts_with('{') || (parts.is_empty() && rest.starts_with('{')) {
            let group = &s[1..s.find('}').unwrap_or(s.len())];
            for item in group.split(',') {
                let mut p = parts.clone();
                p.extend(
                    item.trim()
                        .split("::")
                        .map(|x| x.trim().to_string())
                        .filter(|x| !x.is_empty()),
                );
                out.push(p);
            }
        } else {
            out.push(parts);
        }
    }
    out
}

/// The longest module of `modules` that `path` names.
fn resolve(path: &[String], modules: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| modules.contains(p))
}

fn graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.retain(|f| !f.starts_with(src.join("bin")));
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut g = BTreeMap::new();
    for f in &files {
        let me = module_of(&src, f);
        let is_dir_module = matches!(
            f.file_name().and_then(|n| n.to_str()),
            Some("mod.rs" | "lib.rs")
        );
        let c = code(&std::fs::read_to_string(f).unwrap());
        let mut deps = BTreeSet::new();
        for p in paths_after(&c, "crate::") {
            deps.extend(resolve(&p, &modules));
        }
        // `super::x` from a file module is its directory's module (+ x); from a mod.rs, the
        // parent of that directory.
        let parent: Vec<String> = if is_dir_module {
            me[..me.len().saturating_sub(1)].to_vec()
        } else {
            me[..me.len() - 1].to_vec()
        };
        for p in paths_after(&c, "super::") {
            let mut full = parent.clone();
            full.extend(p);
            deps.extend(resolve(&full, &modules));
        }
        if is_dir_module {
            for line in c.lines() {
                let l = line.trim_start();
                let Some(rest) = l
                    .strip_prefix("use ")
                    .or_else(|| l.strip_prefix("pub use "))
                else {
                    continue;
                };
                let first: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let mut child = me.clone();
                child.push(first);
                if modules.contains(&child) {
                    deps.insert(child);
                }
            }
        }
        deps.remove(&me);
        deps.remove(&Vec::<String>::new()); // lib.rs helpers (process_seconds, …)
        g.insert(me, deps);
    }
    g
}

/// The modules `node` reaches.
fn reach(
    g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    node: &Vec<String>,
) -> BTreeSet<Vec<String>> {
    let mut seen = BTreeSet::new();
    let mut todo: Vec<Vec<String>> = g.get(node).into_iter().flatten().cloned().collect();
    while let Some(n) = todo.pop() {
        if seen.insert(n.clone()) {
            todo.extend(g.get(&n).into_iter().flatten().cloned());
        }
    }
    seen
}

#[test]
fn the_files_of_cases_import_each_other_without_cycles() {
    let g = graph();
    assert!(g.len() > 20, "found only {} modules", g.len());
    // The checker sees the edges it should: the runner imports the outputs, the stepper the runner.
    let m = |s: &str| s.split("::").map(String::from).collect::<Vec<_>>();
    assert!(
        g[&m("run::runner")].contains(&m("outputs::files")),
        "{:?}",
        g[&m("run::runner")]
    );
    assert!(g[&m("run::stepper")].contains(&m("run::runner")));
    // The groups of modules that reach each other (strongly connected), each with its edges.
    let reached: BTreeMap<_, _> = g.keys().map(|n| (n.clone(), reach(&g, n))).collect();
    let mut cycles: BTreeSet<String> = BTreeSet::new();
    for (n, r) in &reached {
        if r.contains(n) {
            let group: BTreeSet<&Vec<String>> =
                r.iter().filter(|o| reached[*o].contains(n)).collect();
            let edges: Vec<String> = group
                .iter()
                .flat_map(|a| {
                    g[*a]
                        .iter()
                        .filter(|b| group.contains(b))
                        .map(move |b| format!("{} → {}", a.join("::"), b.join("::")))
                })
                .collect();
            cycles.insert(edges.join(", "));
        }
    }
    let cycles: Vec<String> = cycles.into_iter().collect();
    assert!(
        cycles.is_empty(),
        "import cycles in cases/src:\n{}",
        cycles.join("\n")
    );
}

/// The directories of `cases/src` (the roles of `cases/src/lib.rs`: `scene`, `adapters`,
/// `outputs`, `system`, `run`, `commands`, and the single-file `error` and `turek_hron`) import
/// each other without cycles either: each file's edges, read at the level of the directory
/// it lies in.
#[test]
fn the_directories_of_cases_import_each_other_without_cycles() {
    let g = graph();
    let mut dirs: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (a, deps) in &g {
        let Some(top) = a.first() else { continue };
        let entry = dirs.entry(vec![top.clone()]).or_default();
        for b in deps {
            if let Some(other) = b.first().filter(|o| *o != top) {
                entry.insert(vec![other.clone()]);
            }
        }
    }
    let m = |s: &str| vec![s.to_string()];
    assert!(dirs.len() >= 8, "found only {:?}", dirs.keys());
    // The checker sees the edges it should: the loop imports the outputs and the build.
    assert!(
        dirs[&m("run")].contains(&m("outputs")),
        "{:?}",
        dirs[&m("run")]
    );
    assert!(
        dirs[&m("run")].contains(&m("system")),
        "{:?}",
        dirs[&m("run")]
    );
    let mut cycles = Vec::new();
    for d in dirs.keys() {
        if reach(&dirs, d).contains(d) {
            let back: Vec<String> = dirs[d]
                .iter()
                .filter(|o| reach(&dirs, o).contains(d))
                .map(|o| format!("{} → {}", d[0], o[0]))
                .collect();
            cycles.push(back.join(", "));
        }
    }
    assert!(
        cycles.is_empty(),
        "import cycles between the directories of cases/src:\n{}",
        cycles.join("\n")
    );
}
