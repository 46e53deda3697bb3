//! What a user reads when a scene is refused: the deserializer's messages in the scene's
//! words, and where in the file a key path is.

/// The rule a Rust type stands for, in the scene's words.
fn rule(expected: &str) -> String {
    let e = expected.trim();
    match e {
        "usize" | "u64" | "u32" | "u16" | "u8" => "a whole number (0 or more)".into(),
        "i64" | "i32" => "a whole number".into(),
        "f64" | "f32" => "a number".into(),
        "a boolean" | "bool" => "true or false".into(),
        "a string" | "a borrowed string" => "a string in quotes".into(),
        "a sequence" => "an array [...]".into(),
        "a map" => "a table".into(),
        _ if e.starts_with("struct ") => "a table".into(),
        _ if e.starts_with("an array of length") || e.starts_with("a tuple of size") => {
            format!("an array of {} numbers", e.rsplit(' ').next().unwrap_or("2"))
        }
        _ => e.to_string(),
    }
}

/// What was given, in the scene's words (`floating point `200.0`` -> `200.0`).
fn given(what: &str) -> String {
    let w = what.trim();
    let inner = |s: &str| s.split('`').nth(1).unwrap_or(s).to_string();
    if let Some(r) = w.strip_prefix("floating point ") {
        inner(r)
    } else if let Some(r) = w.strip_prefix("integer ") {
        inner(r)
    } else if let Some(r) = w.strip_prefix("boolean ") {
        inner(r)
    } else if let Some(r) = w.strip_prefix("string ") {
        r.to_string()
    } else if w == "sequence" {
        "an array".into()
    } else if w == "map" {
        "a table".into()
    } else {
        w.to_string()
    }
}

/// The names of a serde "expected one of `a`, `b`" (or "`a` or `b`") list.
pub fn listed(message: &str) -> Vec<String> {
    let Some(list) = message.split("expected").nth(1) else { return Vec::new() };
    list.split('`').skip(1).step_by(2).map(str::to_string).collect()
}

/// A deserializer's message in the scene's words: types as rules ("a whole number"),
/// fields as keys, variants as the names a key takes.
pub fn scene_words(message: &str) -> String {
    let m = message.trim();
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        if let Some((what, expected)) = rest.split_once(", expected ") {
            return format!("expected {}, got {}", rule(expected), given(what));
        }
    }
    if let Some(rest) = m.strip_prefix("invalid value: ") {
        if let Some((what, expected)) = rest.split_once(", expected ") {
            return format!("expected {}, got {}", rule(expected), given(what));
        }
    }
    if let Some(rest) = m.strip_prefix("unknown variant ") {
        let got = rest.split('`').nth(1).unwrap_or("");
        let names: Vec<String> = listed(m).iter().map(|n| format!("\"{n}\"")).collect();
        return format!("\"{got}\" is not one of {}", names.join(", "));
    }
    if let Some(rest) = m.strip_prefix("unknown field ") {
        let key = rest.split('`').nth(1).unwrap_or("");
        return format!("unknown key `{key}`");
    }
    if let Some(rest) = m.strip_prefix("missing field ") {
        let key = rest.split('`').nth(1).unwrap_or("");
        return format!("missing key `{key}`");
    }
    if let Some(rest) = m.strip_prefix("invalid length ") {
        if let Some((n, expected)) = rest.split_once(", expected ") {
            return format!("expected {}, got {n} entries", rule(expected));
        }
    }
    m.to_string()
}

/// A key as TOML writes it: bare, or its quotes removed.
fn unquote(k: &str) -> String {
    k.trim().trim_matches('"').trim_matches('\'').to_string()
}

/// The 1-based line and column where the key path `path` (`cable.cells`,
/// `loads.pressure.0.center`) is written in `text`; for a path the text does not hold, the
/// nearest table that holds it.  Reads headers (`[a.b]`, `[[a.b]]`, counted for the index)
/// and `key = value` lines, dotted keys included; a multi-line value's inner lines are not
/// keys.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let mut table = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut best: Option<(usize, (usize, usize))> = None;
    let mut depth = 0i32;
    let consider = |full: &str, at: (usize, usize), best: &mut Option<(usize, (usize, usize))>| {
        if full == path {
            *best = Some((usize::MAX, at));
        } else if path.starts_with(&format!("{full}.")) {
            let n = full.len();
            if best.is_none_or(|(b, _)| b < n) {
                *best = Some((n, at));
            }
        }
    };
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let col = line.len() - t.len() + 1;
        if depth > 0 {
            depth += t.matches('[').count() as i32 - t.matches(']').count() as i32;
            continue;
        }
        if t.starts_with('#') || t.is_empty() {
            continue;
        }
        if let Some(h) = t.strip_prefix("[[") {
            let name: String =
                h.split("]]").next().unwrap_or("").split('.').map(unquote).collect::<Vec<_>>().join(".");
            let k = counts.entry(name.clone()).or_insert(0);
            table = format!("{name}.{k}");
            *k += 1;
            consider(&name, (i + 1, col), &mut best);
            consider(&table, (i + 1, col), &mut best);
            continue;
        }
        if let Some(h) = t.strip_prefix('[') {
            table = h.split(']').next().unwrap_or("").split('.').map(unquote).collect::<Vec<_>>().join(".");
            consider(&table, (i + 1, col), &mut best);
            continue;
        }
        let Some((key, value)) = t.split_once('=') else { continue };
        let key: Vec<String> = key.split('.').map(unquote).collect();
        let full = if table.is_empty() { key.join(".") } else { format!("{table}.{}", key.join(".")) };
        consider(&full, (i + 1, col), &mut best);
        // An array value that goes on past its line.
        let v = value.trim_start();
        if v.starts_with('[') {
            depth = v.matches('[').count() as i32 - v.matches(']').count() as i32;
        }
        if best.is_some_and(|(n, _)| n == usize::MAX) {
            break;
        }
    }
    best.map(|(_, at)| at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rust_types_become_the_scene_s_rules() {
        let cases = [
            (
                "invalid type: floating point `200.0`, expected usize",
                "expected a whole number (0 or more), got 200.0",
            ),
            ("invalid type: string \"abc\", expected f64", "expected a number, got \"abc\""),
            ("invalid value: integer `-1`, expected usize", "expected a whole number (0 or more), got -1"),
            ("unknown variant `gzip`, expected `lz4` or `zstd`", "\"gzip\" is not one of \"lz4\", \"zstd\""),
            ("unknown field `lawz`, expected one of `cells`, `law`", "unknown key `lawz`"),
            ("missing field `cells`", "missing key `cells`"),
        ];
        for (rust, scene) in cases {
            assert_eq!(scene_words(rust), scene, "{rust}");
        }
    }

    #[test]
    fn key_paths_are_found_on_their_lines() {
        let text = "name = \"x\"\n[cable]\n  cells = 3\nmu = [\n  1,\n]\n[[loads.pressure]]\ncenter = 1\n\
                    [[loads.pressure]]\ncenter = 2\n[numerics]\nadaptive.tol = 1e-8\n";
        assert_eq!(locate(text, "cable.cells"), Some((3, 3)));
        assert_eq!(locate(text, "cable.mu"), Some((4, 1)));
        assert_eq!(locate(text, "loads.pressure.1.center"), Some((10, 1)));
        assert_eq!(locate(text, "loads.pressure.0"), Some((7, 1)));
        assert_eq!(locate(text, "numerics.adaptive.tol"), Some((12, 1)));
        // Not in the text: the nearest table that would hold it.
        assert_eq!(locate(text, "cable.law"), Some((2, 1)));
        assert_eq!(locate(text, "outputs.rrd"), None);
    }
}
