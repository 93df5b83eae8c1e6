//! The house rules of the source tree (issue 45), checked on the files themselves: no import
//! loop between the files of a crate, and no source file longer than `MAX_LINES` outside the
//! allow-list below (each entry says why it is there and what would split it).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longest source file, in lines.
const MAX_LINES: usize = 450;

/// Files above `MAX_LINES` that are known, with the concept that would split each.
const LONG_FILES: &[(&str, &str)] = &[
    ("crates/weave-mpc/src/solvers/structured/parse.rs", "the plan of a pattern and the stage reader"),
    ("crates/weave-mpc/src/solvers/structured/mod.rs", "settings, objective helpers, the plan cache and the row loop"),
    ("crates/weave-control/tests/mpc_exits.rs", "scenarios of seeking, claims and courtesy: one test file per rule"),
];

/// Import loops between files that are known (module paths of one crate, joined by " -> "),
/// each to be broken by moving the shared items to a file of their own.
const KNOWN_LOOPS: &[&str] = &[];

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "target" || n == "node_modules") {
                continue;
            }
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_longer_than_the_limit_outside_the_allow_list() {
    let root = workspace();
    let mut files = Vec::new();
    for top in ["crates", "python/src"] {
        rust_files(&root.join(top), &mut files);
    }
    assert!(files.len() > 100, "found only {} files under {}", files.len(), root.display());
    let mut long = Vec::new();
    for f in &files {
        let lines = std::fs::read_to_string(f).unwrap().lines().count();
        let rel = f.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
        let allowed = LONG_FILES.iter().any(|(p, _)| *p == rel);
        if lines > MAX_LINES && !allowed {
            long.push(format!("{rel}: {lines} lines"));
        }
    }
    assert!(long.is_empty(), "files above {MAX_LINES} lines (split them by concept): {long:#?}");
    for (p, _) in LONG_FILES {
        let lines = std::fs::read_to_string(root.join(p)).map(|t| t.lines().count()).unwrap_or(0);
        assert!(lines > MAX_LINES, "{p} ({lines} lines) is no longer long: take it off the allow-list");
    }
}

/// The module path of a source file of a crate (`src/a/b.rs` and `src/a/b/mod.rs` -> a::b).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
        parts.push(stem.to_string());
    }
    parts
}

/// The paths the `use` declarations of the file of module `me` name, resolved to module paths
/// of the crate (`crate::a::b::C` -> a::b::C; from a::b, `super::x` -> a::x, `self::x` and a
/// bare `x::y` -> a::b::x; a bare name that is no module of the crate, an extern crate, resolves
/// to `me` itself and is dropped by the caller).
fn used_paths(text: &str, me: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // Join each `use` declaration onto one line (they may span several).
    let mut decls = Vec::new();
    let mut cur: Option<String> = None;
    for line in text.lines() {
        let t = line.trim();
        if cur.is_none() && (t.starts_with("use ") || t.starts_with("pub use ") || t.starts_with("pub(crate) use ")) {
            cur = Some(String::new());
        }
        if let Some(c) = cur.as_mut() {
            c.push_str(t);
            c.push(' ');
            if t.ends_with(';') {
                decls.push(cur.take().unwrap());
            }
        }
    }
    for d in decls {
        let body = d.split_once("use ").unwrap().1.trim().trim_end_matches(';').trim();
        for path in expand(body) {
            let segs: Vec<&str> = path.split("::").map(str::trim).filter(|s| !s.is_empty()).collect();
            let Some(&first) = segs.first() else { continue };
            let here: Vec<String> = me.to_vec();
            let resolved: Option<Vec<String>> = match first {
                "crate" => Some(segs[1..].iter().map(|s| s.to_string()).collect()),
                "self" => Some(here.iter().cloned().chain(segs[1..].iter().map(|s| s.to_string())).collect()),
                "super" => {
                    let mut base = here.clone();
                    let mut rest = &segs[..];
                    while rest.first() == Some(&"super") {
                        base.pop();
                        rest = &rest[1..];
                    }
                    Some(base.into_iter().chain(rest.iter().map(|s| s.to_string())).collect())
                }
                // A child module of this module, or an extern crate.
                other if !other.chars().next().is_some_and(char::is_uppercase) => {
                    Some(here.iter().cloned().chain(segs.iter().map(|s| s.to_string())).collect())
                }
                _ => None,
            };
            if let Some(r) = resolved {
                out.push(r);
            }
        }
    }
    out
}

/// `a::{b, c::{d, e}}` -> `a::b`, `a::c::d`, `a::c::e` (aliases dropped).
fn expand(body: &str) -> Vec<String> {
    let body = body.trim();
    match body.find('{') {
        None => vec![body.split(" as ").next().unwrap().trim().to_string()],
        Some(i) => {
            let prefix = &body[..i];
            let inner = &body[i + 1..body.rfind('}').unwrap()];
            let mut parts = Vec::new();
            let (mut depth, mut start) = (0, 0);
            for (k, ch) in inner.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        parts.push(&inner[start..k]);
                        start = k + 1;
                    }
                    _ => {}
                }
            }
            parts.push(&inner[start..]);
            parts
                .into_iter()
                .filter(|p| !p.trim().is_empty())
                .flat_map(|p| expand(p.trim()).into_iter().map(|s| format!("{prefix}{s}")))
                .collect()
        }
    }
}

/// The loops of a directed graph (one per strongly connected component of two or more nodes).
fn loops(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Tarjan's algorithm.
    struct St<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut St<'a>, v: &'a str) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        s.on.insert(v);
        if let Some(ws) = s.edges.get(v) {
            for w in ws {
                let w = w.as_str();
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let lw = s.low[w];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if s.on.contains(w) {
                    let iw = s.index[w];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = St {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v.as_str());
        }
    }
    s.out
}

/// The file-level import graph of the crate at `src`: an edge from each file to every file whose
/// module a `use` names (the longest module prefix of the path that is a file), leaving out a
/// module's uses of its ancestors and of its descendants (a parent re-exporting its children and
/// children reading their parent's items are one concept).
fn import_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> = files.iter().map(|f| (module_of(src, f), f.clone())).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (me, file) in &modules {
        let text = std::fs::read_to_string(file).unwrap();
        for path in used_paths(&text, me) {
            let target = (0..=path.len()).rev().map(|n| path[..n].to_vec()).find(|p| modules.contains_key(p));
            let Some(target) = target else { continue };
            let related = target.starts_with(me) || me.starts_with(&target);
            if target != *me && !related {
                edges.entry(me.join("::")).or_default().insert(target.join("::"));
            }
        }
        edges.entry(me.join("::")).or_default();
    }
    edges
}

#[test]
fn no_crate_has_an_import_loop_between_its_files() {
    let root = workspace();
    let mut found = Vec::new();
    let mut crates: Vec<PathBuf> =
        std::fs::read_dir(root.join("crates")).unwrap().flatten().map(|e| e.path().join("src")).collect();
    crates.push(root.join("python/src"));
    crates.sort();
    for src in crates.iter().filter(|s| s.is_dir()) {
        let name = src.parent().unwrap().file_name().unwrap().to_string_lossy().into_owned();
        for l in loops(&import_graph(src)) {
            let text = format!("{name}: {}", l.join(" -> "));
            if !KNOWN_LOOPS.contains(&text.as_str()) {
                found.push(text);
            }
        }
    }
    assert!(found.is_empty(), "import loops between files (move the shared items to a file of their own): {found:#?}");
}

#[test]
fn the_loop_finder_finds_a_hand_built_loop() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    g.entry("c".into()).or_default().insert("a".into());
    g.entry("d".into()).or_default().insert("a".into());
    assert_eq!(loops(&g), vec![vec!["a".to_string(), "b".into(), "c".into()]]);
    assert_eq!(expand("a::{b, c::{d, e as f}}"), ["a::b", "a::c::d", "a::c::e"]);
    let me = vec!["mpc".to_string(), "controller".into()];
    let used = used_paths("use super::exits::{plan, Gap};\nuse crate::upper::CellWeights;\nuse std::fmt;\n", &me);
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(
        used,
        vec![
            s(&["mpc", "exits", "plan"]),
            s(&["mpc", "exits", "Gap"]),
            s(&["upper", "CellWeights"]),
            s(&["mpc", "controller", "std", "fmt"])
        ]
    );
}
