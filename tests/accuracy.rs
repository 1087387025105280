//! `vk-denoise accuracy`: the report's internal consistency, its metrics
//! recomputed independently from the images it keeps, the time-to-target
//! claim that denoising exists for, and its refusals of bad input.
mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use vk_denoise::image_io::{read_exr, write_exr, RgbImage};
use vk_denoise::metrics;

/// The sweeps time their own GPU work, and on lavapipe the GPU is these CPU
/// cores: tests of this file run one at a time.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
}

fn run_ok(args: &[&str], out: &Path) -> String {
    let r = bin()
        .arg("accuracy")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run vk-denoise");
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(r.status.success(), "accuracy failed:\n{stderr}");
    assert!(
        !stderr.contains("[vulkan validation error]"),
        "validation errors:\n{stderr}"
    );
    stderr
}

type Row = HashMap<String, String>;

fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("accuracy.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "row {l}");
            header
                .iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect()
        })
        .collect()
}

fn f(row: &Row, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

/// The "All points" table of accuracy.md: id → cells.
fn read_markdown_points(path: &Path) -> HashMap<usize, Vec<String>> {
    let text = std::fs::read_to_string(path).expect("accuracy.md");
    let table = text
        .split("## All points")
        .nth(1)
        .expect("an All points section");
    table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| id"))
        .map(|l| {
            let cells: Vec<String> = l
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect();
            (cells[0].parse().expect("id"), cells)
        })
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30)
}

fn reference_in(dir: &Path) -> PathBuf {
    std::fs::read_dir(dir)
        .expect("out dir")
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("reference_"))
                && p.extension().is_some_and(|e| e == "exr")
        })
        .expect("the cached reference")
}

#[test]
fn small_sweep_report_is_consistent_and_its_metrics_are_reproducible() {
    let _serial = serial();
    let dir = common::temp_dir("accuracy-sweep");
    let stderr = run_ok(
        &[
            "--size",
            "64x64",
            "--reference-spp",
            "1024",
            "--sweep",
            "spp=1..64",
            "--sweep",
            "denoiser=none,relax",
            "--sweep",
            "frames=1,4,8",
            "--sweep",
            "bounces=1,64",
            "--sweep",
            "taa=on,off",
            "--sweep",
            "scale=0.5",
            "--fixed-spp",
            "8",
            "--fixed-frames",
            "4",
            "--keep-images",
        ],
        &dir,
    );
    assert!(
        stderr.contains("rendered"),
        "the report says it rendered its reference:\n{stderr}"
    );
    for name in [
        "accuracy.csv",
        "accuracy.json",
        "accuracy.md",
        "error_vs_time.svg",
        "error_vs_time.png",
        "error_vs_samples.svg",
        "error_vs_samples.png",
    ] {
        assert!(dir.join(name).is_file(), "{name} missing");
    }
    for name in ["error_vs_time.png", "error_vs_samples.png"] {
        let img = image::open(dir.join(name)).expect("plot PNG reads");
        assert!(img.width() >= 800 && img.height() >= 500);
    }
    let rows = read_csv(&dir.join("accuracy.csv"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap())
            .expect("accuracy.json parses");
    let points = json["points"].as_array().expect("points");
    let md = read_markdown_points(&dir.join("accuracy.md"));
    // 7 spp + 2×3 frames + 2 bounces + 2 taa + 2 scale
    assert_eq!(rows.len(), 19, "points in the CSV");
    assert_eq!(
        points.len(),
        rows.len(),
        "CSV and JSON have the same points"
    );
    assert_eq!(
        md.len(),
        rows.len(),
        "CSV and Markdown have the same points"
    );
    for row in &rows {
        let id: usize = row["id"].parse().unwrap();
        let p = &points[id];
        assert_eq!(p["family"].as_str(), Some(row["family"].as_str()));
        assert_eq!(p["value"].as_str(), Some(row["value"].as_str()));
        for key in [
            "rel_mse",
            "psnr_db",
            "hdr_flip",
            "bias_percent",
            "gpu_ms",
            "wall_ms",
        ] {
            let (c, j) = (f(row, key), p[key].as_f64().expect(key));
            assert_eq!(c, j, "point {id} {key}: CSV {c} vs JSON {j}");
            assert!(c.is_finite(), "point {id} {key} is {c}");
        }
        assert!(
            f(row, "gpu_ms") > 0.0 && f(row, "wall_ms") > 0.0,
            "point {id} has no time"
        );
        assert_eq!(f(row, "dropped_samples"), 0.0);
        // The Markdown prints 4 significant digits of the same values.
        let cells = &md[&id];
        assert_eq!(cells[1], row["family"]);
        for (col, key) in [(14, "gpu_ms"), (17, "rel_mse"), (19, "hdr_flip")] {
            let shown: f64 = cells[col].parse().expect("a number");
            assert!(
                close(shown, f(row, key), 1e-3),
                "point {id} {key}: Markdown {shown} vs CSV {}",
                row[key]
            );
        }
    }

    // Reference-mode relMSE falls as 1/spp over 4..64 spp (least-squares
    // slope; the 1024-spp reference's own noise adds 6 % at 64 spp).
    let xy: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r["family"] == "reference spp")
        .map(|r| (f(r, "spp"), f(r, "rel_mse")))
        .filter(|&(n, _)| (4.0..=64.0).contains(&n))
        .map(|(n, e)| (n.ln(), e.ln()))
        .collect();
    assert_eq!(xy.len(), 5);
    let n = xy.len() as f64;
    let (mx, my) = (
        xy.iter().map(|p| p.0).sum::<f64>() / n,
        xy.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / xy.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    eprintln!("reference-mode relMSE slope over 4..64 spp: {slope:.3}");
    assert!(
        (-1.2..=-0.8).contains(&slope),
        "relMSE slope {slope:.3} is not Monte Carlo's -1"
    );

    // The Pareto front is non-dominated and holds the cheapest and the most accurate point.
    let tf: Vec<(f64, f64, bool)> = rows
        .iter()
        .map(|r| (f(r, "gpu_ms"), f(r, "hdr_flip"), r["pareto"] == "true"))
        .collect();
    let dominated = |i: usize| {
        tf.iter().enumerate().any(|(j, q)| {
            j != i && q.0 <= tf[i].0 && q.1 <= tf[i].1 && (q.0 < tf[i].0 || q.1 < tf[i].1)
        })
    };
    for (i, p) in tf.iter().enumerate() {
        assert_eq!(
            p.2,
            !dominated(i),
            "point {i}: pareto flag {} is wrong",
            p.2
        );
    }
    let cheapest = (0..tf.len())
        .min_by(|&a, &b| tf[a].0.total_cmp(&tf[b].0))
        .unwrap();
    let best = (0..tf.len())
        .min_by(|&a, &b| tf[a].1.total_cmp(&tf[b].1))
        .unwrap();
    assert!(
        tf[cheapest].2 && tf[best].2,
        "front lacks the cheapest or the best point"
    );

    // Time to target for reference mode and each real-time denoiser, both metrics.
    let targets = json["targets"].as_array().expect("targets");
    for family in ["reference spp", "realtime none", "realtime relax"] {
        for metric in ["hdr_flip", "rel_mse"] {
            assert!(
                targets
                    .iter()
                    .any(|t| t["family"] == family && t["metric"] == metric),
                "no {metric} target row for {family}"
            );
        }
    }
    let md_text = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
    assert!(md_text.contains("## Time to a target error"));

    // The metrics again, computed here from the kept images with the metrics
    // module: a reference-mode point and a denoised real-time point.
    let reference = read_exr(&reference_in(&dir)).expect("reference");
    let pick = |family: &str, value: &str| {
        rows.iter()
            .find(|r| r["family"] == family && r["value"] == value)
            .unwrap_or_else(|| panic!("{family} {value}"))
    };
    for row in [pick("reference spp", "16"), pick("realtime relax", "8")] {
        let id: usize = row["id"].parse().unwrap();
        let img = read_exr(&dir.join(format!("images/point_{id:03}.exr"))).expect("kept image");
        let rel = metrics::rel_mse(&img, &reference);
        let flip = metrics::hdr_flip(&img, &reference);
        assert!(
            close(rel, f(row, "rel_mse"), 1e-6),
            "point {id}: relMSE {rel} vs report {}",
            row["rel_mse"]
        );
        assert!(
            close(flip, f(row, "hdr_flip"), 1e-6),
            "point {id}: HDR-FLIP {flip} vs report {}",
            row["hdr_flip"]
        );
    }

    // A second run reuses the cached reference.
    let again = run_ok(
        &[
            "--size",
            "64x64",
            "--reference-spp",
            "1024",
            "--sweep",
            "spp=1,2",
        ],
        &dir,
    );
    assert!(
        again.contains("cached"),
        "second run did not reuse the reference:\n{again}"
    );
}

/// What denoising is for: on the shared Cornell box at 256² against Mitsuba's
/// 4096-spp render, the default denoised real-time frame (relax, TAA) reaches
/// HDR-FLIP 0.10 with fewer paths per pixel than reference-mode path tracing
/// needs samples (measured: 16 frames of one path per signal, 32 paths,
/// against 67 spp). The time each takes is printed beside it, not asserted: on
/// lavapipe a relax frame costs 4.4 reference samples and the two times are
/// within 3 % of each other, swapping order with the machine's load (speed is
/// for benchmarks: `vk-denoise accuracy` reports it, README "What accuracy
/// costs").
#[test]
fn denoised_realtime_reaches_flip_target_before_reference_mode() {
    let _serial = serial();
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let cb = shared.join("scenes/CornellBox");
    let dir = common::temp_dir("accuracy-cornell-256");
    let scene = cb.join("cornell_box.gltf");
    let reference = cb.join("mitsuba_ref_gltf_4096spp.exr");
    run_ok(
        &[
            scene.to_str().unwrap(),
            "--camera",
            "0",
            "--size",
            "256x256",
            "--reference",
            reference.to_str().unwrap(),
            "--sweep",
            "spp=16..128",
            "--sweep",
            "denoiser=reblur,relax",
            "--sweep",
            "frames=4..32",
        ],
        &dir,
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
    let time = |family: &str| {
        let t = json["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["family"] == family && t["metric"] == "hdr_flip" && t["target"] == 0.10)
            .unwrap_or_else(|| panic!("no HDR-FLIP 0.10 row for {family}"))
            .clone();
        eprintln!(
            "{family}: HDR-FLIP 0.10 at {} ms (best {})",
            t["ms"], t["best"]
        );
        t["ms"].as_f64()
    };
    let reference_ms =
        time("reference spp").expect("reference mode reaches HDR-FLIP 0.10 by 128 spp");
    let relax_ms = time("realtime relax").expect("relax reaches HDR-FLIP 0.10 in 32 frames");
    let _ = time("realtime reblur");
    // Paths per pixel at the target: reference spp interpolated log-log between
    // the sweep's points, real-time frames x the paths of a frame (one per
    // signal, diffuse and specular) at the first point that reaches it.
    let points = json["points"].as_array().unwrap();
    let curve = |family: &str| -> Vec<(f64, f64, f64)> {
        points
            .iter()
            .filter(|p| p["family"] == family)
            .map(|p| {
                let s = &p["settings"];
                let paths = if s["mode"] == "reference" {
                    s["spp"].as_f64().unwrap()
                } else {
                    2.0 * s["spp"].as_f64().unwrap() * s["frames"].as_f64().unwrap()
                };
                (
                    paths,
                    p["hdr_flip"].as_f64().unwrap(),
                    p["gpu_ms"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let reference = curve("reference spp");
    let i = reference
        .iter()
        .position(|p| p.1 <= 0.10)
        .expect("reference mode reaches HDR-FLIP 0.10");
    assert!(i > 0, "the sweep starts above the target");
    let (a, b) = (reference[i - 1], reference[i]);
    let f = (0.10f64.ln() - a.1.ln()) / (b.1.ln() - a.1.ln());
    let reference_paths = (a.0.ln() + f * (b.0.ln() - a.0.ln())).exp();
    let relax_paths = curve("realtime relax")
        .iter()
        .find(|p| p.1 <= 0.10)
        .expect("relax reaches HDR-FLIP 0.10")
        .0;
    eprintln!(
        "HDR-FLIP 0.10: relax after {relax_paths} paths per pixel ({relax_ms:.0} ms), reference mode after {reference_paths:.1} spp ({reference_ms:.0} ms)"
    );
    assert!(
        relax_paths < reference_paths,
        "relax needs {relax_paths} paths per pixel to reach HDR-FLIP 0.10, reference mode {reference_paths:.1}"
    );
}

#[test]
fn bad_input_is_refused_and_writes_nothing() {
    let _serial = serial();
    let dir = common::temp_dir("accuracy-bad");
    let garbage = dir.join("garbage.exr");
    std::fs::write(&garbage, b"not an EXR file").unwrap();
    let small = dir.join("small.exr");
    write_exr(
        &small,
        &RgbImage::new(32, 32, vec![[0.5; 3]; 32 * 32]).unwrap(),
    )
    .unwrap();
    let missing = dir.join("missing.exr");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--reference".into(), missing.display().to_string()],
            "no such file",
        ),
        (
            vec!["--reference".into(), garbage.display().to_string()],
            "garbage.exr",
        ),
        (
            vec![
                "--reference".into(),
                small.display().to_string(),
                "--size".into(),
                "64x64".into(),
            ],
            "is 32x32",
        ),
        (
            vec!["--sweep".into(), "spp=0,4".into()],
            "below the smallest",
        ),
        (vec!["--sweep".into(), "frames=0..8".into()], "start at 1"),
        (vec!["--sweep".into(), "spp".into()], "NAME=VALUES"),
        (vec!["--sweep".into(), "spp=a..8".into()], "bad number"),
        (vec!["--sweep".into(), "colour=1".into()], "unknown axis"),
        (vec!["--sweep".into(), "taa=maybe".into()], "not on or off"),
        (
            vec!["--sweep".into(), "denoiser=oidn".into()],
            "unknown denoiser",
        ),
        (vec!["--sweep".into(), "scale=2".into()], "(0, 1]"),
        (vec!["--fixed-spp".into(), "0".into()], "at least 1"),
    ];
    for (k, (args, expect)) in cases.iter().enumerate() {
        let out = dir.join(format!("report{k}"));
        let mut cmd = bin();
        cmd.arg("accuracy");
        if !args.iter().any(|a| a == "--size") {
            cmd.args(["--size", "16x16"]);
        }
        let r = cmd
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run vk-denoise");
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} was accepted");
        assert!(
            stderr.contains(expect),
            "{args:?}: expected '{expect}' in:\n{stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // --help documents every option and axis.
    let r = bin().args(["accuracy", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&r.stdout);
    for opt in [
        "--reference ",
        "--reference-spp",
        "--sweep",
        "--fixed-spp",
        "--fixed-frames",
        "--keep-images",
        "--out",
        "--size",
        "--camera",
        "--envmap",
        "--backend",
        "spp=",
        "bounces=",
        "rr=",
        "prefilter=",
        "denoiser=",
        "frames=",
        "paths=",
        "taa=",
        "psr=",
        "lobe=",
        "scale=",
    ] {
        assert!(help.contains(opt), "--help does not mention {opt}:\n{help}");
    }
}
