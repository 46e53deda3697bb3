//! Structure-aware mutation of TOML inputs (scene and study files, `--set` overrides): the
//! text is parsed, its tree changed where a user's mistake would change it (a value of
//! another type or at an edge of its range, a key misspelt, removed or added, a table
//! repeated), printed again, and sometimes damaged as text as well.

use crate::Rng;

/// Words the inputs use as values: every enum of the scene and study languages, and a few
/// that are not.
const WORDS: &[&str] = &[
    "hooke",
    "mooney-rivlin",
    "paper",
    "generalized-alpha",
    "leapfrog",
    "newton",
    "newton-exact",
    "rk4",
    "fixed",
    "free",
    "velocity",
    "path",
    "sinusoid",
    "steps",
    "time",
    "ramp",
    "table",
    "straight",
    "catenary",
    "points",
    "arc",
    "lz4",
    "zstd",
    "gzip",
    "none",
    "window",
    "loops",
    "exact",
    "",
    " ",
    "é",
    "pressure-impact",
    "free-end",
    "mms",
    "whip",
    "no-such-scene",
    "../x",
    "a/b",
    "\u{0}",
    "NaN",
];

/// Keys the inputs use, besides those of the seed files (found by walking them).
const KEYS: &[&str] = &[
    "adaptive",
    "tol",
    "dt_min",
    "dt_max",
    "t_end",
    "steps",
    "dt",
    "scheme",
    "inner",
    "max_iter",
    "jacobian_age",
    "dt_star",
    "rho_inf",
    "equilibrium",
    "gravity",
    "pressure",
    "magnitude",
    "center",
    "half_width",
    "half_width_cells",
    "profile",
    "first_step",
    "last_step",
    "start",
    "end",
    "table",
    "cells",
    "law",
    "beta",
    "mu",
    "shape",
    "from",
    "to",
    "points",
    "csv",
    "velocity",
    "velocities",
    "velocity_csv",
    "kind",
    "direction",
    "amplitude",
    "frequency",
    "reference",
    "replicas",
    "seed",
    "epsilon",
    "perturb",
    "set",
    "scene",
    "grid",
    "zip",
    "windows",
    "energy_at",
    "plots",
    "x",
    "y",
    "log_x",
    "log_every",
    "residuals",
    "loops",
    "rrd",
    "mcap",
    "mcap_compression",
    "name",
    "manufactured",
];

/// A value of some type, biased to the edges that break code: zero, signs, the limits of
/// the integer and float types, non-finite numbers, empty and nested containers.
pub fn value(rng: &mut Rng, depth: u32) -> toml::Value {
    use toml::Value as V;
    match rng.below(if depth > 2 { 4 } else { 7 }) {
        0 => V::Integer(
            *rng.pick(&[
                0,
                1,
                -1,
                2,
                3,
                4,
                7,
                10,
                500,
                1 << 20,
                1_000_000,
                1_000_001,
                i32::MAX as i64,
                i64::MAX,
                i64::MIN,
            ])
            .unwrap_or(&0),
        ),
        1 => V::Float(
            *rng.pick(&[
                0.0,
                -0.0,
                1.0,
                -1.0,
                0.5,
                1e-300,
                5e-324,
                1e300,
                f64::MAX,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                2.5e-4,
                1e-15,
                3000.0,
            ])
            .unwrap_or(&0.0),
        ),
        2 => V::String(rng.pick(WORDS).unwrap_or(&"").to_string()),
        3 => V::Boolean(rng.below(2) == 0),
        4 | 5 => {
            let n = rng.below(5) as usize;
            V::Array((0..n).map(|_| value(rng, depth + 1)).collect())
        }
        _ => {
            let mut t = toml::Table::new();
            for _ in 0..rng.below(3) {
                t.insert(rng.pick(KEYS).unwrap_or(&"k").to_string(), value(rng, depth + 1));
            }
            V::Table(t)
        }
    }
}

/// A number near `x`: scaled, shifted, negated, or at an edge.
fn perturb_number(rng: &mut Rng, v: &toml::Value) -> toml::Value {
    use toml::Value as V;
    match v {
        V::Integer(i) => V::Integer(match rng.below(5) {
            0 => i.wrapping_neg(),
            1 => i.wrapping_mul(1000),
            2 => i.wrapping_add(1),
            3 => i.wrapping_sub(1),
            _ => *i / 2,
        }),
        V::Float(x) => match rng.below(6) {
            0 => V::Float(-x),
            1 => V::Float(x * 1e6),
            2 => V::Float(x * 1e-6),
            3 => V::Integer(*x as i64),
            4 => V::Float(x.next_up()),
            _ => V::String(x.to_string()),
        },
        other => other.clone(),
    }
}

/// A misspelling of `key`: a character dropped, doubled, swapped or changed, or the case
/// or separator changed.
pub fn typo(rng: &mut Rng, key: &str) -> String {
    let mut c: Vec<char> = key.chars().collect();
    if c.is_empty() {
        return "x".into();
    }
    let i = rng.below(c.len() as u64) as usize;
    match rng.below(6) {
        0 => {
            c.remove(i);
        }
        1 => c.insert(i, c[i]),
        2 if i + 1 < c.len() => c.swap(i, i + 1),
        3 => c[i] = (b'a' + rng.below(26) as u8) as char,
        4 => return key.replace('_', "-").replace('.', "_"),
        _ => return key.to_uppercase(),
    }
    c.into_iter().collect()
}

/// Every key path of a tree (`cable.cells`, `loads.pressure.0.center`), tables and leaves.
pub fn paths(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    let join = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = join(k);
                out.push(p.clone());
                paths(x, &p, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                if x.is_table() {
                    let p = join(&i.to_string());
                    out.push(p.clone());
                    paths(x, &p, out);
                }
            }
        }
        _ => {}
    }
}

/// The node at `path`, for changing it.
fn node_mut<'a>(root: &'a mut toml::Value, path: &str) -> Option<&'a mut toml::Value> {
    let mut cur = root;
    for k in path.split('.') {
        cur = match cur {
            toml::Value::Table(t) => t.get_mut(k)?,
            toml::Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// One change to the tree at a random node.
fn mutate_tree(rng: &mut Rng, root: &mut toml::Value) {
    let mut all = Vec::new();
    paths(root, "", &mut all);
    let Some(path) = rng.pick(&all).cloned() else {
        if let toml::Value::Table(t) = root {
            t.insert(rng.pick(KEYS).unwrap_or(&"k").to_string(), value(rng, 0));
        }
        return;
    };
    let (parent, last) = match path.rsplit_once('.') {
        Some((p, l)) => (Some(p.to_string()), l.to_string()),
        None => (None, path.clone()),
    };
    let choice = rng.below(8);
    let parent_node = match &parent {
        Some(p) => node_mut(root, p),
        None => Some(root),
    };
    let Some(parent_node) = parent_node else { return };
    match parent_node {
        toml::Value::Table(t) => match choice {
            0 => {
                t.remove(&last);
            }
            1 => {
                if let Some(v) = t.remove(&last) {
                    t.insert(typo(rng, &last), v);
                }
            }
            2 => {
                t.insert(rng.pick(KEYS).unwrap_or(&"k").to_string(), value(rng, 0));
            }
            3 | 4 => {
                if let Some(v) = t.get_mut(&last) {
                    *v = perturb_number(rng, v);
                }
            }
            5 => {
                // An array of tables grows by a copy of one of its entries.
                if let Some(toml::Value::Array(a)) = t.get_mut(&last) {
                    if let Some(first) = a.first().cloned() {
                        a.push(first);
                    }
                }
            }
            _ => {
                t.insert(last, value(rng, 0));
            }
        },
        toml::Value::Array(a) => {
            if let Ok(i) = last.parse::<usize>() {
                if i < a.len() {
                    if choice < 3 {
                        a.remove(i);
                    } else {
                        a[i] = value(rng, 0);
                    }
                }
            }
        }
        _ => {}
    }
}

/// Text-level damage: a character changed, a line dropped or repeated, a bracket, quote
/// or equals sign inserted, the text cut.
pub fn damage_text(rng: &mut Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return "[".into();
    }
    let i = rng.below(lines.len() as u64) as usize;
    match rng.below(6) {
        0 => {
            lines.remove(i);
        }
        1 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        2 => {
            let l = &mut lines[i];
            let at = l.char_indices().map(|(k, _)| k).nth(rng.below(l.chars().count() as u64 + 1) as usize);
            let s = *rng
                .pick(&["[", "]", "\"", "=", "'", "{", "}", ",", "#", ".", "\\", "[[", "\u{feff}"])
                .unwrap_or(&"[");
            match at {
                Some(k) => l.insert_str(k, s),
                None => l.push_str(s),
            }
        }
        3 => {
            let cut = rng.below(text.len() as u64 + 1) as usize;
            let mut k = cut;
            while !text.is_char_boundary(k) {
                k -= 1;
            }
            return text[..k].to_string();
        }
        4 => lines[i] = format!("{} = {}", rng.pick(KEYS).unwrap_or(&"k"), rng.pick(WORDS).unwrap_or(&"")),
        _ => lines.insert(i, format!("[{}]", rng.pick(KEYS).unwrap_or(&"k"))),
    }
    lines.join("\n")
}

/// A mutated copy of the TOML `text`: 1 to 4 tree changes, printed, and one time in four
/// damaged as text too (or only damaged, where `text` does not parse).
pub fn mutate(rng: &mut Rng, text: &str) -> String {
    let Ok(table) = text.parse::<toml::Table>() else { return damage_text(rng, text) };
    let mut root = toml::Value::Table(table);
    for _ in 0..=rng.below(4) {
        mutate_tree(rng, &mut root);
    }
    let printed = toml::to_string(&root).unwrap_or_else(|_| text.to_string());
    if rng.below(4) == 0 {
        damage_text(rng, &printed)
    } else {
        printed
    }
}

/// A value as `--set` takes it (inline TOML).
fn inline(v: toml::Value) -> String {
    let mut t = toml::Table::new();
    t.insert("v".into(), v);
    toml::to_string(&t).map(|s| s.trim_start_matches("v = ").trim_end().to_string()).unwrap_or_default()
}

/// A `--set` override: half of them a plausible one (a key of the scene `base` and its own
/// value, or a number near it: so the overridden scene is reached, built and stepped), the
/// others a key path of the scene or a misspelt, extended or indexed one, and a value as the
/// command line gives it (TOML, or a bare word).
pub fn override_for(rng: &mut Rng, base: &toml::Value, scene_paths: &[String]) -> String {
    let mut path = rng.pick(scene_paths).cloned().unwrap_or_else(|| "cable.cells".into());
    let own = cablesim_studies::study::spec::lookup(base, &path);
    if let (Some(v), 0) = (own.filter(|v| !v.is_table()), rng.below(2)) {
        let v = if rng.below(3) == 0 { v.clone() } else { perturb_number(rng, v) };
        return format!("{path}={}", inline(v));
    }
    match rng.below(6) {
        0 => path = typo(rng, &path),
        1 => path = format!("{path}.{}", rng.pick(KEYS).unwrap_or(&"k")),
        2 => path = format!("{path}.{}", rng.below(12)),
        3 => {
            path = rng
                .pick(&["", ".", "a..b", "cable.", ".cable", "loads.pressure.99.center", "0"])
                .unwrap_or(&"")
                .to_string()
        }
        _ => {}
    }
    let raw = match rng.below(4) {
        0 => rng
            .pick(&[
                "",
                "=",
                "abc",
                "1e-4",
                "\"rk4\"",
                "[0, 1]",
                "[[1,2],[3]]",
                "{a = 1}",
                "nan",
                "-inf",
                "99999999999999999999",
                "0x10",
                "true",
                "1_000",
                "'x'",
                "[",
                "\"",
                "1 2",
            ])
            .unwrap_or(&"")
            .to_string(),
        _ => inline(value(rng, 0)),
    };
    if rng.below(20) == 0 {
        return path;
    }
    format!("{path}={raw}")
}
