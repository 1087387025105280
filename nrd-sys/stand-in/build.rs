//! Compiles the stand-in's compute shaders to SPIR-V with glslc (as
//! vk-denoise's build script does); the library embeds them.
use std::path::PathBuf;
use std::process::Command;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("OUT_DIR"));
    println!("cargo:rerun-if-changed=shaders");
    let shaders = [
        ("clear", "clear.comp", None),
        ("temporal", "temporal.comp", None),
        ("temporal_mv_storage", "temporal.comp", Some("-DMV_STORAGE")),
        ("blur", "blur.comp", None),
        ("report", "report.comp", None),
    ];
    for (name, file, define) in shaders {
        let mut cmd = Command::new("glslc");
        cmd.args(["--target-env=vulkan1.2", "-O", "-Ishaders"])
            .arg(format!("shaders/{file}"))
            .arg("-o")
            .arg(out.join(format!("{name}.spv")));
        if let Some(d) = define {
            cmd.arg(d);
        }
        let status = cmd
            .status()
            .unwrap_or_else(|e| panic!("cannot run glslc ({e}); install glslc (Debian: glslc)"));
        assert!(status.success(), "glslc failed on shaders/{file}");
    }
}
