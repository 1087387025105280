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
    // The panel docks at the left: the picture gets the rest of the window
    // (`--size` is the picture's; the window opens wider by the panel). The
    // window is captured with the panel at two sizes and without it.
    let script = format!(
        "frames 16\nscreenshot {a}\nwindow-shot {w1}\npanel off\nresize 160 120\nframes 3\n\
         screenshot {b}\nwindow-shot {wb}\nopen {broken}\nexpect-error\nframes 2\nscreenshot {c}\n\
         mode reference\nframes 6\nscreenshot {r}\nmode realtime\npanel on\nresize 470 180\n\
         frames 3\nscreenshot {d}\nwindow-shot {w2}\nquit\n",
        a = p("a").display(),
        w1 = p("window1.png").display(),
        wb = p("window_b.png").display(),
        w2 = p("window2.png").display(),
        b = p("b").display(),
        c = p("c").display(),
        d = p("d").display(),
        r = p("r").display(),
        broken = broken.display()
    );
    std::fs::write(p("script.txt"), script).expect("write script");
    let run = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args(["view", "--size", "128x96", "--vsync", "off", "--script"])
        .arg(p("script.txt"))
        .env("DISPLAY", &x.display)
        .env("VK_DENOISE_VALIDATION", "1")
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

    // The window shows it beside the panel, uncovered and centred in what
    // the panel leaves (one frame later).
    check_layout(&stderr, &p("window1.png"), &a, true);

    // After the resize it renders at the new size, the same scene.
    let b = common::load_png(&p("b.png"));
    assert_eq!((b.width, b.height), (160, 120));
    let (la, lb) = (mean_luminance(&a), mean_luminance(&b));
    assert!(la > 0.01, "screenshot is black");
    assert!(
        (lb / la - 1.0).abs() < 0.25,
        "resized frame differs: {lb} vs {la}"
    );
    // Without the panel the picture is the whole window.
    let (x0, _) = check_layout(&stderr, &p("window_b.png"), &b, false);
    assert_eq!(x0, 0);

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

    // The panel back, at a second window size: the picture follows what it leaves.
    let d = common::load_png(&p("d.png"));
    let (x0, _) = check_layout(&stderr, &p("window2.png"), &d, true);
    assert_eq!((x0 + d.width, d.height), (470, 180));
}

/// Finds `picture` (a screenshot of the frame) in the window capture at
/// `path` and checks the layout from the pixels alone: the panel (found as
/// the columns from the left edge dominated by its fill colour) does not
/// reach the picture, the picture fills the free area and is centred in it
/// (within 2 px), shows the frame (LDR-FLIP ≤ 0.05: the next frame, jittered)
/// and sits where the viewer's log says. Returns the picture's left edge and
/// the free area's width.
fn check_layout(stderr: &str, path: &Path, picture: &RgbImage, panel: bool) -> (u32, u32) {
    let w = common::load_png(path);
    let (ww, wh, pw, ph) = (w.width, w.height, picture.width, picture.height);
    let name = path.display();
    assert!(
        pw <= ww && ph <= wh,
        "{name}: {ww}×{wh} window, {pw}×{ph} picture"
    );
    let at = |x: u32, y: u32| w.pixels[(y * ww + x) as usize];
    // The offset where the window matches the picture best.
    let mut best = (f64::INFINITY, 0, 0);
    for y0 in 0..=wh - ph {
        for x0 in 0..=ww - pw {
            let mut sum = 0.0f64;
            for y in (0..ph).step_by(2) {
                for x in (0..pw).step_by(2) {
                    let (a, b) = (at(x0 + x, y0 + y), picture.pixels[(y * pw + x) as usize]);
                    sum += (0..3).map(|k| f64::from((a[k] - b[k]).abs())).sum::<f64>();
                }
            }
            if sum < best.0 {
                best = (sum, x0, y0);
            }
        }
    }
    let (_, x0, y0) = best;
    let crop = RgbImage::new(
        pw,
        ph,
        (0..ph)
            .flat_map(|y| (0..pw).map(move |x| (x, y)))
            .map(|(x, y)| at(x0 + x, y0 + y))
            .collect(),
    )
    .expect("crop");
    let flip = ldr_flip(&crop, picture);
    // The panel: columns from the left edge where at least a fifth of the
    // pixels are its fill colour (taken inside its margin, bottom left),
    // allowing a 2-px gap (its separator line).
    let fill = at(2, wh - 2);
    let is_fill = |p: [f32; 3]| (0..3).all(|k| (p[k] - fill[k]).abs() < 2e-3);
    let mut panel_end = 0;
    if panel {
        for x in 0..ww {
            if x > panel_end + 2 {
                break;
            }
            let n = (0..wh).filter(|&y| is_fill(at(x, y))).count() as u32;
            if n * 5 >= wh {
                panel_end = x + 1;
            }
        }
    }
    let free = ww - panel_end;
    let (left, right) = (x0 as i64 - panel_end as i64, (ww - x0 - pw) as i64);
    let (top, bottom) = (y0 as i64, (wh - y0 - ph) as i64);
    eprintln!(
        "{name}: window {ww}×{wh}, panel to x = {panel_end}, picture {pw}×{ph} at {x0},{y0} \
         (margins left {left}, right {right}, top {top}, bottom {bottom}), LDR-FLIP {flip:.4}"
    );
    assert!(
        flip <= 0.05,
        "{name}: the window does not show the frame: FLIP {flip}"
    );
    if panel {
        assert!(panel_end >= 100, "{name}: no panel found");
    }
    assert!(
        left >= 0,
        "{name}: the panel covers the picture by {} px",
        -left
    );
    assert!(
        (left - right).abs() <= 2 && (top - bottom).abs() <= 2,
        "{name}: the picture is not centred in the free area"
    );
    assert!(
        pw + 2 >= free && ph + 2 >= wh,
        "{name}: the picture does not fill the free area ({free}×{wh})"
    );
    let logged = format!("window {ww}×{wh}, picture {pw}×{ph} at {x0},{y0})");
    assert!(
        stderr
            .lines()
            .any(|l| l.contains(&format!("{name} (")) && l.ends_with(&logged)),
        "{name}: the viewer did not log {logged}:\n{stderr}"
    );
    (x0, free)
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
