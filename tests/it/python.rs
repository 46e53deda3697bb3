//! The Python package (issue 33), as a user installs it: built from the checkout into the
//! external readers' environment with the workspace's build cache (`pip install
//! --no-build-isolation ./python`, maturin from that environment), then its pytest suite
//! (`python/tests`: the package against the command line, bit-for-bit stepping, checkpoints,
//! errors, cut archives, Ctrl-C) and the notebook example, which must write its figure.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::archive::venv_bin;
use crate::cli::tempdir;

fn ok(what: &str, out: std::process::Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what} failed:\n{text}");
    text
}

#[test]
fn the_python_package_installs_and_its_tests_and_notebook_pass() {
    let bin = venv_bin();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cli = PathBuf::from(env!("CARGO_BIN_EXE_cablesim"));
    // The binary sits in TARGET/release: the same cache builds the extension.
    let target = cli.parent().and_then(Path::parent).expect("TARGET/release/cablesim");
    ok(
        "pip install ./python",
        Command::new(bin.join("pip"))
            .args(["install", "--quiet", "--disable-pip-version-check", "--no-build-isolation"])
            .arg(root.join("python"))
            .env("CARGO_TARGET_DIR", target)
            // maturin's build hook runs the `maturin` of the environment's bin folder.
            .env(
                "PATH",
                std::env::join_paths(
                    std::iter::once(bin.to_path_buf())
                        .chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
                )
                .unwrap(),
            )
            .output()
            .unwrap(),
    );
    let text = ok(
        "pytest python/tests",
        Command::new(bin.join("python"))
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root.join("python/tests"))
            .env("CABLESIM_BIN", &cli)
            .output()
            .unwrap(),
    );
    assert!(text.contains(" passed") && !text.contains("skipped"), "{text}");
    let dir = tempdir("python-notebook");
    let text = ok(
        "examples/python/cable_notebook.py",
        Command::new(bin.join("python"))
            .arg(root.join("examples/python/cable_notebook.py"))
            .arg(&dir)
            .output()
            .unwrap(),
    );
    assert!(text.contains("mean nodal distance to the exact solution"), "{text}");
    let png = std::fs::metadata(dir.join("cable_notebook.png")).expect("the notebook writes its figure");
    assert!(png.len() > 10_000, "{} bytes", png.len());
}
