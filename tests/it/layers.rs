//! The workspace's layering: each layer is a crate, and cargo refuses a `use` of a crate that
//! is not a declared dependency, so the layering is the crates' declared dependencies.  These
//! tests pin those declarations (read with `cargo metadata`): a layer depends only on the
//! layers below it, and the core on no I/O crate.  The binary stays a thin edge.

use std::collections::BTreeMap;
use std::path::Path;

/// The layers, lowest first, and the crates each may use besides the layers below it.
const LAYERS: [(&str, &[&str]); 6] = [
    ("cablesim-core", &["nalgebra", "serde", "thiserror"]),
    ("cablesim-scenes", &["serde", "serde_path_to_error", "thiserror", "toml"]),
    ("cablesim-run", &["serde", "thiserror"]),
    (
        "cablesim-archive",
        &["crc32fast", "lz4", "mcap", "prost", "prost-types", "serde", "serde_json", "thiserror", "zstd"],
    ),
    ("cablesim-output", &["indicatif", "plotters", "rerun", "serde", "serde_json", "thiserror"]),
    (
        "cablesim-studies",
        &[
            "arrow-array",
            "arrow-schema",
            "libc",
            "nalgebra",
            "parquet",
            "serde",
            "serde_json",
            "serde_path_to_error",
            "sha2",
            "thiserror",
            "toml",
        ],
    ),
];

/// Each workspace package's normal (not dev or build) dependencies, by name.
fn declared() -> BTreeMap<String, Vec<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut map = BTreeMap::new();
    for p in v["packages"].as_array().unwrap() {
        let deps = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null())
            .map(|d| d["name"].as_str().unwrap().to_string())
            .collect();
        map.insert(p["name"].as_str().unwrap().to_string(), deps);
    }
    map
}

/// What `package` declares beyond what its layer allows (the layers below it and its own
/// list): empty when the layering holds.
fn against_the_layering(package: &str, deps: &[String]) -> Vec<String> {
    let k = LAYERS.iter().position(|(p, _)| *p == package).expect("a layer");
    let allowed = |d: &str| LAYERS[..k].iter().any(|(p, _)| *p == d) || LAYERS[k].1.contains(&d);
    deps.iter().filter(|d| !allowed(d)).cloned().collect()
}

#[test]
fn each_layer_depends_only_on_the_layers_below_it_and_the_core_on_no_io_crate() {
    let declared = declared();
    for (package, _) in LAYERS {
        let deps = declared.get(package).unwrap_or_else(|| panic!("{package} is not in the workspace"));
        let wrong = against_the_layering(package, deps);
        assert!(wrong.is_empty(), "{package} depends on {wrong:?}, against the layering (ARCHITECTURE.md)");
    }
    // The binary's package may use every layer.
    let bin = &declared["cablesim"];
    for (package, _) in LAYERS {
        assert!(bin.iter().any(|d| d == package), "cablesim does not depend on {package}");
    }
    // The fuzzer sits beside the stack: nothing depends on it.
    for (p, deps) in &declared {
        assert!(!deps.iter().any(|d| d == "cablesim-fuzz"), "{p} depends on cablesim-fuzz");
    }
}

#[test]
fn the_check_sees_an_upward_dependency_and_an_io_crate_in_the_core() {
    // The check on made-up declarations: it must find what it is there to find.
    let core = ["nalgebra".to_string(), "rerun".to_string()];
    assert_eq!(against_the_layering("cablesim-core", &core), ["rerun"]);
    let run = ["cablesim-core".to_string(), "cablesim-output".to_string()];
    assert_eq!(against_the_layering("cablesim-run", &run), ["cablesim-output"]);
    let studies = ["cablesim-output".to_string(), "cablesim-scenes".to_string()];
    assert!(against_the_layering("cablesim-studies", &studies).is_empty());
    // The archive below the Rerun crate: a reader of archives builds no viewer.
    let archive = ["cablesim-run".to_string(), "rerun".to_string(), "cablesim-output".to_string()];
    assert_eq!(against_the_layering("cablesim-archive", &archive), ["rerun", "cablesim-output"]);
}

#[test]
fn the_binary_is_a_thin_edge() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let main = std::fs::read_to_string(src.join("main.rs")).unwrap();
    assert!(main.lines().count() < 100, "main.rs has {} lines", main.lines().count());
    // Flag checks live in the conversion module only: nothing else in the binary builds a
    // ConfigError or exits with 2 on its own.
    for f in ["main.rs", "cli/mod.rs", "cli/args.rs", "cli/report.rs"] {
        let text = std::fs::read_to_string(src.join(f)).unwrap();
        assert!(!text.contains("bad(") && !text.contains("check_range"), "{f} checks flags");
    }
}
