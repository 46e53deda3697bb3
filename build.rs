//! Link options of the `cablesim` binary; nothing else.
//!
//! Linux: the binary is a position-independent executable (its image placed at a random
//! address, like its libraries, stack and heap: it parses files from anywhere through C
//! libraries), with its relative relocations packed (`-z pack-relative-relocs`, DT_RELR):
//! tens of thousands of them, applied by the dynamic loader at every start, are stored as
//! bitmaps instead of one table entry each.  The start-up cost against
//! the position-dependent link it replaces is measured side by side in `bench/results/`
//! ("address randomisation").

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-Wl,-z,pack-relative-relocs");
    }
}
