//! The viewer in a real window: Xvfb, lavapipe, the swapchain and egui. A
//! script drives it through its own controls (screenshot, resize, opening a
//! file) and the pictures are checked against the headless renderer.
#![cfg(feature = "viewer")]
mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::ldr_flip;

struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts Xvfb on a free display, or None (with a message) where it is not installed.
fn xvfb() -> Option<Xvfb> {
    if Command::new("Xvfb").arg("-help").output().is_err() {
        eprintln!("skipping: Xvfb is not installed (scripts/setup-debian.sh installs it)");
        return None;
    }
    for n in (90 + std::process::id() % 40)..200 {
        if Path::new(&format!("/tmp/.X{n}-lock")).exists() {
            continue;
        }
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([
                display.as_str(),
                "-screen",
                "0",
                "640x480x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let mut x = Xvfb { child, display };
        // Ready once its socket exists.
        for _ in 0..100 {
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
                return Some(x);
            }
            if let Ok(Some(_)) = x.child.try_wait() {
                break; // lost a race for this display: try the next one
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let _ = x.child.kill();
    }
    panic!("could not start Xvfb on any display");
}

fn mean_luminance(img: &RgbImage) -> f64 {
    let m = img.mean();
    0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
}

#[test]
fn viewer_shows_the_scene_survives_resize_and_bad_files() {
    let Some(x) = xvfb() else {
        return;
    };
    let dir = common::temp_dir("viewer");
    let broken = dir.join("broken.glb");
    std::fs::write(&broken, b"glTF\x02\x00\x00\x00this is not a model").expect("write");
    let p = |name: &str| -> PathBuf { dir.join(name) };
    let script = format!(
        "frames 16\nscreenshot {a}\npanel off\nwindow-shot {w}\nresize 160 120\nframes 3\n\
         screenshot {b}\nopen {broken}\nexpect-error\nframes 2\nscreenshot {c}\n\
         mode reference\nframes 6\nscreenshot {r}\nquit\n",
        a = p("a").display(),
        w = p("window.png").display(),
        b = p("b").display(),
        c = p("c").display(),
        r = p("r").display(),
        broken = broken.display()
    );
    std::fs::write(p("script.txt"), script).expect("write script");
    let run = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args(["view", "--size", "128x96", "--vsync", "off", "--script"])
        .arg(p("script.txt"))
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run the viewer");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "viewer failed:\n{stderr}");
    assert!(
        !stderr.contains("[vulkan validation"),
        "validation messages:\n{stderr}"
    );
    let layer = Path::new("/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json");
    if layer.exists() {
        assert!(
            stderr.contains("validation on"),
            "validation was not active:\n{stderr}"
        );
    }

    // The screenshot is the rendered scene: the headless renderer, same
    // settings, camera and frame count, gives the same picture.
    let headless = p("headless.png");
    let r = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args(["render", "--size", "128x96", "--frames", "16", "--out"])
        .arg(&headless)
        .output()
        .expect("run render");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let a = common::load_png(&p("a.png"));
    let h = common::load_png(&headless);
    assert_eq!((a.width, a.height), (128, 96));
    let flip = ldr_flip(&a, &h);
    eprintln!("viewer screenshot vs headless render: LDR-FLIP {flip:.4}");
    assert!(
        flip <= 0.01,
        "the screenshot is not the headless frame: FLIP {flip}"
    );
    let hdr = vk_denoise::image_io::read_exr(&p("a.exr")).expect("EXR screenshot");
    assert_eq!((hdr.width, hdr.height), (128, 96));
    assert!(vk_denoise::metrics::all_finite(&hdr));

    // The window itself shows it (the panel hidden; one frame later).
    let w = common::load_png(&p("window.png"));
    assert_eq!((w.width, w.height), (128, 96));
    let flip_window = ldr_flip(&w, &a);
    eprintln!("window capture vs screenshot: LDR-FLIP {flip_window:.4}");
    assert!(
        flip_window <= 0.05,
        "the window does not show the frame: FLIP {flip_window}"
    );

    // After the resize it renders at the new size, the same scene.
    let b = common::load_png(&p("b.png"));
    assert_eq!((b.width, b.height), (160, 120));
    let (la, lb) = (mean_luminance(&a), mean_luminance(&b));
    assert!(la > 0.01, "screenshot is black");
    assert!(
        (lb / la - 1.0).abs() < 0.25,
        "resized frame differs: {lb} vs {la}"
    );

    // The broken file was reported and the viewer kept rendering.
    assert!(
        stderr.contains("viewer: error:") && stderr.contains("broken.glb"),
        "{stderr}"
    );
    let c = common::load_png(&p("c.png"));
    assert_eq!((c.width, c.height), (160, 120));
    let flip_c = ldr_flip(&c, &b);
    assert!(
        flip_c <= 0.1,
        "the scene changed after a failed open: FLIP {flip_c}"
    );

    // Reference mode accumulates on the GPU from the same scene upload: its
    // EXR is what `render --mode reference` makes with as many samples.
    let samples: u32 = stderr
        .lines()
        .find_map(|l| {
            l.contains("r.png").then(|| {
                l.split("(reference, ")
                    .nth(1)?
                    .split(' ')
                    .next()?
                    .parse()
                    .ok()
            })?
        })
        .unwrap_or_else(|| panic!("no reference screenshot reported:\n{stderr}"));
    assert!(samples >= 6, "{samples} samples after 6 frames");
    let offline = p("offline.exr");
    let r = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args([
            "render",
            "--mode",
            "reference",
            "--size",
            "160x120",
            "--spp",
        ])
        .arg(samples.to_string())
        .arg("--out")
        .arg(&offline)
        .output()
        .expect("run render");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let shown = vk_denoise::image_io::read_exr(&p("r.exr")).expect("reference EXR");
    let offline = vk_denoise::image_io::read_exr(&offline).expect("offline EXR");
    assert_eq!((shown.width, shown.height), (160, 120));
    let worst = shown
        .pixels
        .iter()
        .zip(&offline.pixels)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs() / (b[k].abs() + 1e-3)))
        .fold(0f32, f32::max);
    eprintln!("viewer reference ({samples} spp) vs render --mode reference: worst relative difference {worst:e}");
    assert!(worst <= 1e-4, "the viewer's reference differs: {worst}");
}

#[test]
fn viewer_reports_a_bad_script_line() {
    let dir = common::temp_dir("viewer-script");
    let script = dir.join("bad.txt");
    std::fs::write(&script, "frames 2\nteleport 1 2 3\n").expect("write");
    let run = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args(["view", "--script"])
        .arg(&script)
        .output()
        .expect("run the viewer");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("bad.txt:2") && stderr.contains("teleport"),
        "{stderr}"
    );
}
