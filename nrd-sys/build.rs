//! Links a user-supplied NRD build. Never downloads or builds NRD.
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=NRD_DIR");
    println!("cargo:rerun-if-env-changed=NRD_LIB_DIR");
    println!("cargo::rustc-check-cfg=cfg(nrd_linked)");
    let lib_dir = std::env::var_os("NRD_LIB_DIR")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("NRD_DIR").map(|d| PathBuf::from(d).join("Lib")));
    match lib_dir {
        Some(dir) if dir.exists() => {
            println!("cargo:rustc-link-search=native={}", dir.display());
            println!("cargo:rustc-link-lib=dylib=NRD");
            println!("cargo:rustc-cfg=nrd_linked");
            println!("cargo:linked=1");
            // vk-denoise's build script puts it on its binaries' run path.
            println!("cargo:lib_dir={}", dir.display());
        }
        Some(dir) => {
            println!(
                "cargo:warning=NRD_DIR/NRD_LIB_DIR points at {}, which does not exist; building without NRD",
                dir.display()
            );
        }
        None => {
            println!(
                "cargo:warning=building without NVIDIA NRD; set NRD_DIR (SDK with Include/ and Lib/) or NRD_LIB_DIR to link it"
            );
        }
    }
}
