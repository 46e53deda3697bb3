//! The source tree's architecture: the folders of `src/` are layers whose dependencies point
//! one way (command line -> studies / output -> run -> scenes -> core), and no two modules
//! depend on each other, directly or through others.  Read from the source text (unit-test
//! modules left out): every `crate::` path, every `super::` path and every relative `use` of
//! a module's own children.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first; a layer may use itself and the layers before it.  `output` and
/// `studies` share a level (studies draw plots and time the file outputs; output never runs
/// a study).
const LAYERS: [(&str, u8); 5] = [("core", 0), ("scenes", 1), ("run", 2), ("output", 3), ("studies", 4)];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every library source file under the layer folders, by module path (`core::scheme::alpha`).
fn modules() -> BTreeMap<String, String> {
    fn walk(dir: &Path, prefix: &str, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                walk(&p, &format!("{prefix}::{stem}"), out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let path = if stem == "mod" { prefix.to_string() } else { format!("{prefix}::{stem}") };
                out.insert(path, std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    for (layer, _) in LAYERS {
        walk(&src().join(layer), layer, &mut out);
    }
    out
}

/// The longest module path that is a prefix of `segments`.
fn resolve(mods: &BTreeMap<String, String>, segments: &[&str]) -> Option<String> {
    (1..=segments.len()).rev().map(|k| segments[..k].join("::")).find(|p| mods.contains_key(p))
}

fn ident_path(text: &str) -> Vec<&str> {
    let end = text.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(text.len());
    text[..end].split("::").filter(|s| !s.is_empty()).collect()
}

/// The modules `module` (with source `text`) depends on.
fn dependencies(
    mods: &BTreeMap<String, String>,
    module: &str,
    is_mod_rs: bool,
    text: &str,
) -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    let here: Vec<&str> = module.split("::").collect();
    // The module a `super::` path starts from: a mod.rs file is its own folder's module.
    let parent: Vec<&str> = here[..here.len() - 1].to_vec();
    // Unit tests (`#[cfg(test)] mod tests`, last in each file) are not part of the layout.
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    for line in text.lines().map(str::trim_start).filter(|l| !l.starts_with("//")) {
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let segs = ident_path(&rest[i + 7..]);
            if let Some(m) = resolve(mods, &segs) {
                deps.insert(m);
            }
            rest = &rest[i + 7..];
        }
        let mut rest = line;
        while let Some(i) = rest.find("super::") {
            let segs = ident_path(&rest[i + 7..]);
            let mut full: Vec<&str> = parent.clone();
            full.extend(segs.iter().copied().filter(|s| *s != "super"));
            if let Some(m) = resolve(mods, &full) {
                deps.insert(m);
            }
            rest = &rest[i + 7..];
        }
        // `use child::...` / `pub use child::...` in a folder's mod.rs: a dependency on the child.
        if is_mod_rs {
            for kw in ["pub use ", "use "] {
                if let Some(r) = line.strip_prefix(kw) {
                    let segs = ident_path(r);
                    if let Some(first) = segs.first() {
                        let full: Vec<&str> = here.iter().copied().chain(std::iter::once(*first)).collect();
                        if let Some(m) = resolve(mods, &full) {
                            if m != module {
                                deps.insert(m);
                            }
                        }
                    }
                }
            }
        }
    }
    deps.remove(module);
    deps
}

fn level(module: &str) -> u8 {
    let top = module.split("::").next().unwrap();
    LAYERS.iter().find(|(l, _)| *l == top).map(|(_, k)| *k).unwrap()
}

#[test]
fn dependencies_point_one_way_and_no_modules_form_a_cycle() {
    let mods = modules();
    assert!(mods.len() > 30, "found only {} modules", mods.len());
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for (m, text) in &mods {
        let is_mod_rs = src().join(m.replace("::", "/")).join("mod.rs").exists();
        let deps = dependencies(&mods, m, is_mod_rs, text);
        for d in &deps {
            let (a, b) = (level(m), level(d));
            // output and studies share a level; output must not use studies.
            if b > a || (m.starts_with("output") && d.starts_with("studies")) {
                wrong.push(format!("{m} -> {d}"));
            }
        }
        graph.insert(m.clone(), deps);
    }
    assert!(wrong.is_empty(), "dependencies against the layering:\n{}", wrong.join("\n"));
    // A cycle: depth-first search with the path on the stack.
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        m: &str,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(m) {
            Some(1) => {
                let i = path.iter().position(|p| p == m).unwrap();
                let mut cycle = path[i..].to_vec();
                cycle.push(m.to_string());
                return Some(cycle);
            }
            Some(2) => return None,
            _ => {}
        }
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for d in g.get(m).into_iter().flatten() {
            if let Some(c) = visit(g, d, state, path) {
                return Some(c);
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        if let Some(c) = visit(&graph, m, &mut state, &mut Vec::new()) {
            panic!("import cycle: {}", c.join(" -> "));
        }
    }
}

#[test]
fn the_checker_sees_a_cycle_and_a_wrong_direction() {
    // The checker on a made-up tree: it must find what it is there to find.
    let mut mods = BTreeMap::new();
    mods.insert("core::a".to_string(), "use crate::core::b::X;".to_string());
    mods.insert("core::b".to_string(), "use crate::core::a::Y;\nuse crate::run::Z;".to_string());
    mods.insert("run".to_string(), String::new());
    let a = dependencies(&mods, "core::a", false, &mods["core::a"]);
    let b = dependencies(&mods, "core::b", false, &mods["core::b"]);
    assert!(a.contains("core::b") && b.contains("core::a"), "{a:?} {b:?}");
    assert!(b.iter().any(|d| level(d) > level("core::b")), "{b:?}");
}

#[test]
fn the_binary_is_a_thin_edge() {
    let main = std::fs::read_to_string(src().join("main.rs")).unwrap();
    assert!(main.lines().count() < 100, "main.rs has {} lines", main.lines().count());
    // Flag checks live in the conversion module only: nothing else in the binary builds a
    // ConfigError or exits with 2 on its own.
    for f in ["main.rs", "cli/mod.rs", "cli/args.rs", "cli/report.rs"] {
        let text = std::fs::read_to_string(src().join(f)).unwrap();
        assert!(!text.contains("bad(") && !text.contains("check_range"), "{f} checks flags");
    }
}
