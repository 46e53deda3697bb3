//! Link options of the `cablesim` binary; nothing else.
//!
//! Linux: the binary is linked as a position-dependent executable (`-no-pie`).  As a PIE its
//! 30,444 relative relocations (R_X86_64_RELATIVE, 735 KB of `.rela.dyn`) were applied by
//! the dynamic loader at every start: 54 % of the instructions of `cablesim --version`
//! (638k of 1.17M, `valgrind --tool=callgrind`) and about 100 copy-on-write page faults of
//! `.data.rel.ro`.  Linked at a fixed address it needs none: 0.78M instructions and 149
//! page faults instead of 254 (`perf stat -r 100 cablesim --version`).  The price: the
//! executable's own image is not placed at a random address (its libraries, stack and heap
//! still are).  Packed relative relocations (`-z pack-relative-relocs`) keep the PIE but
//! still write every relocated page: 1.10M instructions, 249 faults.  The test binaries
//! stay PIE (the option is for binaries only).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-no-pie");
    }
}
