//! The command line: outputs, errors and atomic writes.
mod common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
}

/// `render --validate` of an 8x8 image at 1 spp (the scene and output follow).
fn tiny_render() -> Command {
    let mut c = bin();
    c.args(["--validate", "render", "--size", "8x8", "--spp", "1"]);
    c
}

fn assert_no_validation_output(stderr: &str) {
    assert!(
        !stderr.contains("[vulkan validation error]"),
        "validation errors:\n{stderr}"
    );
}

#[test]
fn render_default_scene_to_exr_and_png() {
    let dir = common::temp_dir("cli-render");
    for name in ["out.exr", "out.png"] {
        let out = dir.join(name);
        let r = bin()
            .args([
                "--validate",
                "render",
                "--size",
                "32x24",
                "--spp",
                "4",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("run vk-denoise");
        let stderr = String::from_utf8_lossy(&r.stderr);
        if stderr.contains("validation layer is not installed") && !common::ci() {
            eprintln!("skipped: Khronos validation layer not installed");
            return;
        }
        assert!(r.status.success(), "render failed:\n{stderr}");
        assert_no_validation_output(&stderr);
        assert!(out.is_file(), "{name} was not written");
        if name.ends_with(".exr") {
            let img = vk_denoise::image_io::read_exr(&out).expect("EXR reads back");
            assert_eq!((img.width, img.height), (32, 24));
            assert!(vk_denoise::metrics::all_finite(&img));
            assert!(img.mean().iter().sum::<f64>() > 0.01, "image is black");
        } else {
            let img = image::open(&out).expect("PNG reads back");
            assert_eq!((img.width(), img.height()), (32, 24));
        }
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn failed_render_leaves_existing_output_untouched() {
    let dir = common::temp_dir("cli-fail");
    let out = dir.join("keep.png");
    std::fs::write(&out, b"previous contents").unwrap();
    let r = bin()
        .args(["render", "/nonexistent/missing.gltf", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(stderr.contains("missing.gltf"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(std::fs::read(&out).unwrap(), b"previous contents");
}

#[test]
fn bad_arguments_are_reported() {
    let dir = common::temp_dir("cli-args");
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--out", "x.jpg"], "must end in .exr"),
        (&["render", "--size", "0x5"], "width and height"),
        (&["render", "--size", "abc"], "WIDTHxHEIGHT"),
        (&["render", "--spp", "0", "--out", "y.png"], "--spp"),
        (&["render", "--camera", "3", "--out", "z.png"], "camera 3"),
        (
            &["render", "--look-from", "1,2", "--look-at", "0,0,0"],
            "three finite numbers",
        ),
        (
            &["render", "--envmap", "/nonexistent.hdr", "--out", "w.png"],
            "nonexistent.hdr",
        ),
        (&["info", "/nonexistent/scene.glb"], "scene.glb"),
        (
            &[
                "render",
                "--mode",
                "realtime",
                "--denoiser",
                "relax",
                "--packing",
                "reblur",
                "--out",
                "p.png",
            ],
            "--denoiser relax needs --packing relax",
        ),
        (
            &["render", "--device", "7", "--out", "d.png"],
            "device index 7 requested",
        ),
        (
            &[
                "render",
                "--mode",
                "realtime",
                "--denoiser",
                "nrd",
                "--out",
                "n.png",
            ],
            "NRD not available in this build",
        ),
    ];
    for (args, expect) in cases {
        let r = bin().current_dir(&dir).args(*args).output().unwrap();
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(
            stderr.contains(expect),
            "{args:?}: expected '{expect}' in:\n{stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "a failed command wrote a file"
    );
}

#[test]
fn info_summarises_a_scene() {
    let dir = common::temp_dir("cli-info");
    let p = dir.join("tri.glb");
    std::fs::write(
        &p,
        common::glb(
            &common::triangle_json(None, "", common::PLAIN_MATERIAL),
            &common::triangle_bin(common::UNIT_TRIANGLE, [0, 1, 2]),
        ),
    )
    .unwrap();
    let r = bin().arg("info").arg(&p).output().unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for line in [
        "meshes: 1",
        "instances: 1",
        "triangles: 1",
        "materials: 2",
        "cameras: 0",
    ] {
        assert!(stdout.contains(line), "missing '{line}' in:\n{stdout}");
    }
    assert!(
        !stdout.contains("real-time frame passes"),
        "passes listed without --passes"
    );
    // --passes: the frame graph's passes for the real-time options given.
    let passes = |extra: &[&str]| -> Vec<String> {
        let r = bin()
            .arg("info")
            .arg(&p)
            .arg("--passes")
            .args(extra)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let line = stdout
            .lines()
            .find_map(|l| l.strip_prefix("real-time frame passes: "))
            .unwrap_or_else(|| panic!("no pass list in:\n{stdout}"));
        line.split(", ").map(str::to_string).collect()
    };
    let default = passes(&[]);
    for must in [
        "trace signals",
        "compose",
        "taa",
        "taa history copy",
        "tonemap",
    ] {
        assert!(
            default.iter().any(|p| p == must),
            "{must} missing: {default:?}"
        );
    }
    let lean = passes(&["--taa", "off", "--denoiser", "none"]);
    assert!(
        !lean.iter().any(|p| p.starts_with("taa")),
        "TAA off still runs TAA: {lean:?}"
    );
    assert!(lean.len() < default.len(), "{lean:?} vs {default:?}");
}

#[test]
fn realtime_denoised_render_dumps_the_denoiser_outputs() {
    let dir = common::temp_dir("cli-denoise");
    let aov = dir.join("aov");
    for denoiser in ["reblur", "relax"] {
        let out = dir.join(format!("{denoiser}.png"));
        let r = bin()
            .args([
                "render",
                "--builtin",
                "cornell",
                "--mode",
                "realtime",
                "--size",
                "32x32",
            ])
            .args(["--frames", "3", "--denoiser", denoiser, "--aov"])
            .arg(&aov)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert!(out.exists());
        for name in [
            "OUT_DIFF_RADIANCE_HITDIST_0002.exr",
            "OUT_SPEC_RADIANCE_HITDIST_0002.exr",
        ] {
            let p = aov.join(name);
            let img = vk_denoise::image_io::read_exr(&p).expect("denoiser output EXR");
            assert!(vk_denoise::metrics::all_finite(&img), "{}", p.display());
        }
    }
}

#[test]
fn validate_fails_the_run_on_a_validation_error() {
    let dir = common::temp_dir("cli-validate");
    let out = dir.join("out.exr");
    let r = tiny_render()
        .arg("--out")
        .arg(&out)
        .env("VK_DENOISE_TEST_INVALID_CALL", "1")
        .output()
        .expect("run vk-denoise");
    let stderr = String::from_utf8_lossy(&r.stderr);
    if stderr.contains("validation layer is not installed") && !common::ci() {
        eprintln!("skipped: Khronos validation layer not installed");
        return;
    }
    assert!(
        !r.status.success(),
        "a run with a validation error exited 0:\n{stderr}"
    );
    assert!(
        stderr.contains("validation layer reported 1 error"),
        "the error is not named:\n{stderr}"
    );
    // The same run without the deliberate error passes.
    let r = tiny_render()
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run vk-denoise");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn no_normal_maps_renders_the_mesh_normals() {
    // Khronos' NormalTangentTest is all normal-mapped tiles: lit by an
    // environment, its image must change without its normal textures, and
    // the same options must give the same bytes (same seed).
    let Some(shared) = common::shared_dir() else {
        println!("skipped: ../shared is absent");
        return;
    };
    let scene = shared.join("scenes/NormalTangentTest/NormalTangentTest.glb");
    let env = shared.join("envmaps/royal_esplanade_1k.hdr");
    let dir = common::temp_dir("cli-no-normal-maps");
    let render = |extra: &[&str], name: &str| {
        let out = dir.join(name);
        let r = bin()
            .arg("render")
            .arg(&scene)
            .args([
                "--mode",
                "reference",
                "--size",
                "48x48",
                "--spp",
                "4",
                "--out",
            ])
            .arg(&out)
            .arg("--envmap")
            .arg(&env)
            .args(extra)
            .output()
            .expect("run vk-denoise");
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "render failed:\n{stderr}");
        assert_no_validation_output(&stderr);
        std::fs::read(&out).expect("output written")
    };
    let mapped = render(&[], "mapped.exr");
    let plain = render(&["--no-normal-maps"], "plain.exr");
    let again = render(&["--no-normal-maps"], "plain_again.exr");
    assert!(mapped != plain, "--no-normal-maps changed nothing");
    assert!(plain == again, "the same options must give the same image");
}

/// `bench --profile` prints its ablation table: every stage row, with the
/// rays per sample each cut implies (one camera ray a sample until the first
/// bounce adds NEE and a bounce ray; more with more bounces).
#[test]
fn bench_profile_prints_every_stage() {
    let out = bin()
        .args([
            "bench",
            "--validate",
            "--size",
            "16x16",
            "--spp",
            "2",
            "--cast-rays",
            "2",
            "--profile",
        ])
        .output()
        .expect("run bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert_no_validation_output(&stderr);
    let rays = |stage: &str| -> f64 {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {stage}")))
            .unwrap_or_else(|| panic!("no '{stage}' row:\n{stdout}"));
        row.split('|').nth(2).unwrap().trim().parse().unwrap()
    };
    assert_eq!(rays("camera rays only"), 1.0);
    assert_eq!(rays("+ primary hit shading"), 1.0);
    let (one, full) = (rays("+ NEE at the primary hit"), rays("+ the rest"));
    assert!(
        one > 1.0 && full >= one,
        "rays per sample {one}, {full}:\n{stdout}"
    );
    for stage in [
        "+ bounces up to 2",
        "+ bounces up to 4",
        "full, environment light sampling off",
        // Reference mode's default is full resolution, so the profile's
        // variant turns the ray cone's prefilter on.
        "full, texture prefiltering on",
    ] {
        rays(stage);
    }
    // The shaders' counters: every sample's path ends exactly once, and the
    // closest-hit and shadow rays they count are the rays the run traced.
    let counters = stdout
        .lines()
        .find(|l| l.starts_with("path counters ("))
        .unwrap_or_else(|| panic!("no path counters:\n{stdout}"));
    let numbers: Vec<u64> = counters
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|t| t.parse().ok())
        .collect();
    assert_eq!(numbers, [16 * 16 * 2, 16 * 16 * 2], "{counters}");
    let per_sample = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("per sample:"))
        .expect("per-sample counters");
    let values: Vec<f64> = per_sample
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|t| t.parse().ok())
        .collect();
    let (closest, shadow) = (values[0], values[1]);
    assert!(
        (closest + shadow - full).abs() <= 0.02,
        "{closest} + {shadow} rays counted, {full} traced:\n{stdout}"
    );
    let ended: f64 = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("paths ended:"))
        .expect("path ends")
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|t| t.parse::<f64>().ok())
        .sum();
    assert!((ended - 100.0).abs() < 0.5, "path ends sum to {ended} %");
}

/// Issue 17: a model without lights (DamagedHelmet: only its visor glows)
/// renders under the default sky, with one line saying so and how to choose
/// another; `--no-default-light` keeps glTF's black world.
#[test]
fn a_model_without_lights_gets_the_default_sky() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let helmet = shared.join("scenes/DamagedHelmet/DamagedHelmet.glb");
    let dir = common::temp_dir("cli-default-sky");
    // The mean sRGB luminance of the helmet's pixels (view Z from the AOV dump).
    let render = |extra: &[&str], name: &str| {
        let out = dir.join(format!("{name}.png"));
        let aov = dir.join(name);
        let r = bin()
            .arg("render")
            .arg(&helmet)
            .args(["--size", "64x64", "--frames", "4"])
            .args(extra)
            .arg("--aov")
            .arg(&aov)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run vk-denoise");
        let stderr = String::from_utf8_lossy(&r.stderr).to_string();
        assert!(r.status.success(), "render failed:\n{stderr}");
        let png = image::open(&out).expect("PNG reads back").to_rgb8();
        let view_z =
            vk_denoise::image_io::read_exr(&aov.join("IN_VIEWZ_0003.exr")).expect("view Z AOV");
        let (mut sum, mut n) = (0.0, 0.0);
        for (i, p) in png.pixels().enumerate() {
            let (x, y) = (i as u32 % 64, i as u32 / 64);
            if view_z.get(x, y)[0] < 1e5 {
                let c = p.0.map(|v| v as f64 / 255.0);
                sum += 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
                n += 1.0;
            }
        }
        assert!(n > 200.0, "the helmet covers only {n} pixels");
        (sum / n, stderr)
    };
    let (lit, stderr) = render(&[], "sky");
    println!("helmet under the default sky: mean sRGB luminance {lit:.3}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("lighting:"))
        .unwrap_or_else(|| panic!("no lighting line:\n{stderr}"));
    assert!(
        line.contains("default sky")
            && line.contains("--envmap")
            && line.contains("--no-default-light"),
        "{line}"
    );
    assert!(
        stderr.lines().any(|l| l.starts_with("camera: ")),
        "{stderr}"
    );
    assert!((0.15..=0.6).contains(&lit), "mean sRGB luminance {lit:.3}");
    let (black, stderr) = render(&["--no-default-light"], "black");
    println!("with --no-default-light: {black:.3}");
    assert!(!stderr.contains("default sky"), "{stderr}");
    assert!(black < 0.05, "--no-default-light: mean {black:.3}");
}

/// Issue 17: `--exposure auto` meters the frame (log-average luminance to
/// middle grey), so a user who picks an HDRI, or none, gets a picture of
/// ordinary brightness: the mean display luminance of the PNG within 0.3-0.6
/// (at exposure 0: Cornell box 0.14, DamagedHelmet under royal_esplanade 0.20,
/// under the default sky 0.48).
#[test]
fn auto_exposure_gives_an_ordinary_brightness() {
    let dir = common::temp_dir("cli-auto-exposure");
    let mean_luminance = |path: &std::path::Path| {
        let png = image::open(path).expect("PNG reads back").to_rgb8();
        let n = png.pixels().len() as f64;
        png.pixels()
            .map(|p| {
                let c = p.0.map(|v| v as f64 / 255.0);
                0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
            })
            .sum::<f64>()
            / n
    };
    let mut cases: Vec<(&str, Vec<std::ffi::OsString>)> = vec![
        ("Cornell box", vec!["--builtin".into(), "cornell".into()]),
        (
            "Cornell box, reference mode",
            vec![
                "--builtin".into(),
                "cornell".into(),
                "--mode".into(),
                "reference".into(),
                "--spp".into(),
                "16".into(),
            ],
        ),
    ];
    if let Some(shared) = common::shared_dir() {
        let helmet = shared.join("scenes/DamagedHelmet/DamagedHelmet.glb");
        let env = shared.join("envmaps/royal_esplanade_1k.hdr");
        cases.push((
            "DamagedHelmet, royal_esplanade",
            vec![helmet.clone().into(), "--envmap".into(), env.into()],
        ));
        cases.push(("DamagedHelmet, default sky", vec![helmet.into()]));
    }
    let mut failures = Vec::new();
    for (i, (name, args)) in cases.iter().enumerate() {
        let out = dir.join(format!("{i}.png"));
        let r = bin()
            .arg("render")
            .args(args)
            .args([
                "--size",
                "64x64",
                "--frames",
                "4",
                "--exposure",
                "auto",
                "--out",
            ])
            .arg(&out)
            .output()
            .expect("run vk-denoise");
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{name}: render failed:\n{stderr}");
        assert!(stderr.contains("exposure: auto"), "{name}: {stderr}");
        let m = mean_luminance(&out);
        println!("{name}: mean display luminance {m:.3} with --exposure auto");
        if !(0.3..=0.6).contains(&m) {
            failures.push(format!("{name}: {m:.3}"));
        }
    }
    assert!(failures.is_empty(), "outside 0.3-0.6: {failures:?}");
    let r = bin()
        .args(["render", "--exposure", "bright", "--out"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("'auto'"));
}

/// The same command and seed write the same bytes, in two processes, for
/// reference mode and each real-time denoiser, EXR and PNG: golden-image
/// pipelines and content-addressed caches compare files, not pixels. The
/// image spans 15 of the EXR writer's 64² tiles, which a parallel compressor
/// used to write in the order it finished them.
#[test]
fn the_same_command_writes_the_same_bytes() {
    let dir = common::temp_dir("cli-bytes");
    let modes: [&[&str]; 4] = [
        &["--mode", "reference", "--spp", "4"],
        &["--mode", "realtime", "--frames", "3", "--denoiser", "none"],
        &[
            "--mode",
            "realtime",
            "--frames",
            "3",
            "--denoiser",
            "reblur",
        ],
        &["--mode", "realtime", "--frames", "3", "--denoiser", "relax"],
    ];
    let mut differ = Vec::new();
    for (m, mode) in modes.iter().enumerate() {
        for ext in ["exr", "png"] {
            let bytes: Vec<Vec<u8>> = (0..2)
                .map(|run| {
                    let out = dir.join(format!("mode{m}_run{run}.{ext}"));
                    let r = bin()
                        .args([
                            "--validate",
                            "render",
                            "--builtin",
                            "cornell",
                            "--size",
                            "320x192",
                        ])
                        .args(*mode)
                        .arg("--out")
                        .arg(&out)
                        .output()
                        .expect("run vk-denoise");
                    let stderr = String::from_utf8_lossy(&r.stderr);
                    assert!(r.status.success(), "{stderr}");
                    assert_no_validation_output(&stderr);
                    std::fs::read(&out).expect("output file")
                })
                .collect();
            if bytes[0] != bytes[1] {
                differ.push(format!("{} .{ext}", mode.join(" ")));
            }
        }
    }
    assert!(
        differ.is_empty(),
        "outputs whose bytes differ between two runs: {differ:?}"
    );
}

/// A one-triangle glTF in `dir/scene/` whose buffer and emissive image URIs
/// are `buffer` and `image`; the data and a red PNG are written to
/// `dir/outside/` and `dir/scene/` both, and `dir/scene/link.bin` and
/// `link.png` are symbolic links to the ones outside.
fn confinement_fixture(dir: &std::path::Path, buffer: &str, image: &str) -> std::path::PathBuf {
    let scene = dir.join("scene");
    let outside = dir.join("outside");
    for d in [&scene, &outside] {
        std::fs::create_dir_all(d).unwrap();
        let mut data = Vec::new();
        for v in [
            0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
        ] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        for i in [0u16, 1, 2] {
            data.extend_from_slice(&i.to_le_bytes());
        }
        std::fs::write(d.join("data.bin"), &data).unwrap();
        vk_denoise::image_io::write_png_srgb8(&d.join("red.png"), 2, 2, &[255, 0, 0].repeat(4))
            .unwrap();
    }
    for (link, target) in [("link.bin", "data.bin"), ("link.png", "red.png")] {
        let _ = std::fs::remove_file(scene.join(link));
        std::os::unix::fs::symlink(outside.join(target), scene.join(link)).unwrap();
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2,"material":0}}]}}],
        "materials":[{{"emissiveFactor":[1,1,1],"emissiveTexture":{{"index":0}}}}],
        "textures":[{{"source":0}}],"images":[{{"uri":"{image}"}}],
        "buffers":[{{"uri":"{buffer}","byteLength":66}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},
                       {{"buffer":0,"byteOffset":36,"byteLength":24}},
                       {{"buffer":0,"byteOffset":60,"byteLength":6}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}},
                     {{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#
    );
    let file = scene.join("quad.gltf");
    std::fs::write(&file, json).unwrap();
    file
}

/// Buffer and image URIs that resolve outside the scene's folder (by `..`,
/// an absolute path or a symbolic link) are refused with the URI in the
/// message, by every command that loads a scene and by the library; with
/// `--asset-root` (`ImportOptions::asset_root`) at a common parent they load.
#[test]
fn scene_files_cannot_read_outside_their_folder() {
    let dir = common::temp_dir("cli-confine");
    let outside = dir.join("outside");
    let absolute_bin = outside.join("data.bin").display().to_string();
    let absolute_png = outside.join("red.png").display().to_string();
    let cases = [
        ("../outside/data.bin", "red.png"),
        (absolute_bin.as_str(), "red.png"),
        ("link.bin", "red.png"),
        ("data.bin", "../outside/red.png"),
        ("data.bin", absolute_png.as_str()),
        ("data.bin", "link.png"),
    ];
    let report = dir.join("report");
    for (buffer, image) in cases {
        let file = confinement_fixture(&dir, buffer, image);
        let uri = if buffer == "data.bin" { image } else { buffer };
        let commands: [Vec<std::ffi::OsString>; 4] = [
            vec!["info".into(), file.clone().into()],
            vec![
                "render".into(),
                file.clone().into(),
                "--size".into(),
                "8x8".into(),
                "--spp".into(),
                "1".into(),
                "--out".into(),
                dir.join("r.png").into(),
            ],
            vec![
                "accuracy".into(),
                file.clone().into(),
                "--size".into(),
                "8x8".into(),
                "--reference-spp".into(),
                "4".into(),
                "--sweep".into(),
                "spp=1".into(),
                "--out".into(),
                report.clone().into(),
            ],
            vec!["view".into(), file.clone().into()],
        ];
        for args in &commands {
            let r = bin().args(args).output().expect("run vk-denoise");
            let stderr = String::from_utf8_lossy(&r.stderr);
            assert!(
                !r.status.success() && stderr.contains(uri) && stderr.contains("outside"),
                "{} with '{uri}': not refused by name:\n{stderr}",
                args[0].to_string_lossy()
            );
        }
        let err = vk_denoise::scene::load_gltf(&file).expect_err("the library refuses it");
        assert!(err.to_string().contains(uri), "{err}");
        // Widened to the common parent, the same file loads.
        let options = vk_denoise::scene::ImportOptions {
            asset_root: Some(dir.clone()),
        };
        vk_denoise::scene::load_gltf_with(&file, &options)
            .unwrap_or_else(|e| panic!("'{uri}' with the asset root at its parent: {e}"));
        let r = bin()
            .args(["info", "--asset-root"])
            .arg(&dir)
            .arg(&file)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    // A render with the asset root widened draws the red emitter from outside.
    let file = confinement_fixture(&dir, "../outside/data.bin", "../outside/red.png");
    let r = tiny_render()
        .arg("--asset-root")
        .arg(&dir)
        .arg(&file)
        .arg("--out")
        .arg(dir.join("ok.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert_no_validation_output(&stderr);
}
