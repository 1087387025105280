//! What an engine compiles when it depends on the library alone
//! (`default-features = false`): none of the binary's, the accuracy report's
//! or the viewer's crates. serde and serde_json remain because gltf itself
//! needs them; the library depends on serde_json directly for the glTF
//! extension objects it reads, and on serde not at all.
use std::process::Command;

/// The crates of `cargo tree -e normal --no-default-features` for this
/// package, `depth` levels deep (all of them with None).
fn crates(depth: Option<u32>) -> Vec<String> {
    let mut cmd = Command::new(env!("CARGO"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args([
        "tree",
        "--offline",
        "-e",
        "normal",
        "--no-default-features",
        "-p",
        "vk-denoise",
        "--prefix",
        "none",
        "--format",
        "{p}",
    ]);
    if let Some(d) = depth {
        cmd.args(["--depth", &d.to_string()]);
    }
    let out = cmd.output().expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect();
    names.sort();
    names.dedup();
    names
}

#[test]
fn the_library_alone_compiles_none_of_the_binarys_report_or_viewer_crates() {
    let all = crates(None);
    println!(
        "library without default features: {} crates: {}",
        all.len(),
        all.join(" ")
    );
    for name in [
        "clap",
        "indicatif",
        "anyhow",
        "plotters",
        "epaint_default_fonts",
        "egui",
        "winit",
        "ash-window",
    ] {
        assert!(
            !all.iter().any(|c| c == name),
            "{name} is compiled into the library alone"
        );
    }
    let direct = crates(Some(1));
    assert!(
        !direct.iter().any(|c| c == "serde"),
        "serde is a direct dependency of the library alone: {direct:?}"
    );
    // The checker sees the crates it checks for: the default build has them.
    assert!(all.iter().any(|c| c == "gltf") && all.iter().any(|c| c == "serde"));
}
