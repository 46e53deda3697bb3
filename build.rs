//! Link options of the `cablesim` binary; nothing else.
//!
//! Linux: the binary is linked as a position-dependent executable (`-no-pie`).  As a PIE its
//! tens of thousands of relative relocations were applied by the dynamic loader at every
//! start (most of the instructions of `cablesim --version`) and their pages copied on write;
//! linked at a fixed address it needs none (`bench/results/`, "position-dependent binary").
//! The price: the executable's own image is not placed at a random address (its libraries,
//! stack and heap still are).  Packed relative relocations (`-z pack-relative-relocs`) keep
//! the PIE but still write every relocated page.  The test binaries stay PIE (the option is
//! for binaries only).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-no-pie");
    }
}
