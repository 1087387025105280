//! The NRD backend end to end, against the stand-in libNRD of
//! `nrd-sys/stand-in` (NRD 4.17's C ABI with a small denoiser of our own),
//! linked through `NRD_LIB_DIR` as a user links a real NRD:
//! `scripts/test-nrd-stand-in.sh` builds it and runs this file against it.
//!
//! The stand-in's report pass writes into OUT_VALIDATION what it was given:
//! its constant buffer (the CommonSettings the backend set) and, for each
//! texture it binds, the size and three texels. These tests read it back and
//! check every value against what the CPU knows: the camera's matrices by
//! what they must do to points (not by recomputing them as the backend
//! does), the jitter from its own Sobol' net, the frame index and the
//! restart across a camera cut, each binding against the renderer's own
//! images, the pools' formats and sizes. Without NRD linked (an ordinary
//! build) they check that NRD is refused clearly instead.
mod common;

use glam::{Mat4, Vec3, Vec4};
use nrd_sys::stand_in::{words as w, BINDING_BASE, BINDING_STRIDE};
use std::sync::{Arc, Mutex, MutexGuard};
use vk_denoise::denoise::{DenoiserSettings, NrdSettings};
use vk_denoise::gpu::{GpuContext, GpuError};
use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};
use vk_denoise::scene::Camera;

const SIZE: u32 = 64;

/// The stand-in reads `NRD_STAND_IN_FAULT` at each call: one test at a time.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether this build links NRD (the stand-in, under
/// scripts/test-nrd-stand-in.sh); says it is skipping where not.
fn stand_in_linked() -> bool {
    if !nrd_sys::AVAILABLE {
        eprintln!(
            "skipping: NRD is not linked in this build (scripts/test-nrd-stand-in.sh links the stand-in)"
        );
    }
    nrd_sys::AVAILABLE
}

/// The report's texture bindings, in the order the stand-in binds them.
const BINDINGS: [&str; 13] = [
    "IN_MV",
    "IN_NORMAL_ROUGHNESS",
    "IN_VIEWZ",
    "IN_DIFF_RADIANCE_HITDIST",
    "IN_SPEC_RADIANCE_HITDIST",
    "permanent 0 (diffuse history A)",
    "permanent 1 (diffuse history B)",
    "permanent 2 (specular history A)",
    "permanent 3 (specular history B)",
    "permanent 4 (history length, R8)",
    "transient 0 (half-resolution luminance, R16F)",
    "OUT_DIFF_RADIANCE_HITDIST",
    "OUT_SPEC_RADIANCE_HITDIST",
];

/// What the report pass wrote, decoded.
struct Report {
    words: Vec<u32>,
}

impl Report {
    fn read(r: &mut RealtimeRenderer) -> Self {
        let texels = r
            .read_denoiser_validation()
            .expect("read OUT_VALIDATION")
            .expect("the NRD backend draws OUT_VALIDATION with validation on");
        assert_eq!(
            texels.len(),
            (SIZE * SIZE) as usize,
            "OUT_VALIDATION is the render size"
        );
        Self {
            words: texels.iter().map(|t| u32::from_le_bytes(*t)).collect(),
        }
    }
    fn u(&self, i: usize) -> u32 {
        self.words[i]
    }
    fn f(&self, i: usize) -> f32 {
        f32::from_bits(self.words[i])
    }
    fn floats<const N: usize>(&self, at: usize) -> [f32; N] {
        std::array::from_fn(|k| self.f(at + k))
    }
    fn matrix(&self, at: usize) -> Mat4 {
        Mat4::from_cols_array(&self.floats::<16>(at))
    }
    /// Binding `k`'s size.
    fn size(&self, k: usize) -> [u32; 2] {
        let at = BINDING_BASE + BINDING_STRIDE * k;
        [self.u(at), self.u(at + 1)]
    }
    /// Binding `k`'s texel at probe `j` (0: (0,0), 1: (w/2, h/3), 2: (w-1, h-1)).
    fn texel(&self, k: usize, j: usize) -> [f32; 4] {
        self.floats::<4>(BINDING_BASE + BINDING_STRIDE * k + 2 + 4 * j)
    }
}

fn probe_pixel(size: [u32; 2], j: usize) -> [u32; 2] {
    match j {
        0 => [0, 0],
        1 => [size[0] / 2, size[1] / 3],
        _ => [size[0] - 1, size[1] - 1],
    }
}

/// The renderer's jitter for `frame`, computed independently of it: the 2D
/// Sobol' points (the base-2 radical inverse and Sobol's second dimension,
/// whose generator is Pascal's triangle mod 2: bit j of y is the XOR over the
/// index's bits k >= j with C(k, j) odd, i.e. j a bit-subset of k) in Gray-code
/// order, each aligned block of 16 frames (a net) less its own mean; a period
/// that 16 does not divide is one block.
fn sobol_net_jitter(frame: u32, period: u32) -> [f32; 2] {
    let point = |k: u32| {
        let g = k ^ (k >> 1);
        let (mut x, mut y) = (0.0f64, 0.0f64);
        for j in 0..32u32 {
            let scale = 0.5f64.powi(j as i32 + 1);
            if (g >> j) & 1 == 1 {
                x += scale;
            }
            let bit = (j..32)
                .filter(|&k| (g >> k) & 1 == 1 && (k & j) == j)
                .count()
                % 2;
            y += scale * bit as f64;
        }
        [x, y]
    };
    let k = frame % period;
    let block = if period % 16 == 0 { 16 } else { period };
    let first = k - k % block;
    let mean = (first..first + block).fold([0.0f64; 2], |m, j| {
        let q = point(j);
        [m[0] + q[0] / block as f64, m[1] + q[1] / block as f64]
    });
    let q = point(k);
    [(q[0] - mean[0]) as f32, (q[1] - mean[1]) as f32]
}

/// The Cornell camera moved sideways by `dx`, still looking at the box.
fn camera_at(base: &Camera, dx: f32) -> Camera {
    let mut c = base.clone();
    let target = base.position + base.forward;
    c.position = base.position + Vec3::new(dx, 0.0, 0.0);
    c.forward = (target - c.position).normalize();
    c
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

/// The world-to-view matrix must take points to (right, up, forward)
/// coordinates relative to the camera, and the projection must take a point
/// on the primary ray of pixel (x, y) to NRD's uv of that pixel's centre
/// (uv = ndc · (0.5, −0.5) + 0.5), with w = view Z. Checked on points, to
/// 1e-6 relative.
fn check_camera(
    world_to_view: Mat4,
    view_to_clip: Mat4,
    camera: &Camera,
    origin: Vec3,
    what: &str,
) {
    let f = camera.forward.normalize();
    let right = f.cross(camera.up).normalize();
    let up = right.cross(f);
    let eye = camera.position - origin;
    let tan = (camera.yfov * 0.5).tan();
    for (x, y, depth) in [
        (0.5f32, 0.5f32, 1.0f32),
        (3.5, 60.5, 2.5),
        (63.5, 0.5, 0.7),
        (40.5, 20.5, 4.0),
    ] {
        let (u, v) = (x / SIZE as f32, y / SIZE as f32);
        let dir = f + (2.0 * u - 1.0) * tan * right - (2.0 * v - 1.0) * tan * up;
        let p = eye + dir * depth;
        let view = world_to_view * Vec4::from((p, 1.0));
        let expected = Vec3::new((p - eye).dot(right), (p - eye).dot(up), (p - eye).dot(f));
        for k in 0..3 {
            assert!(
                close(view[k], expected[k], 1e-6),
                "{what}: world-to-view takes {p} to {view}, not {expected}"
            );
        }
        assert!(
            close(view.w, 1.0, 1e-6),
            "{what}: world-to-view is not affine"
        );
        let clip = view_to_clip * view;
        let ndc = clip.truncate() / clip.w;
        let uv = [ndc.x * 0.5 + 0.5, ndc.y * -0.5 + 0.5];
        assert!(
            close(uv[0], u, 1e-6) && close(uv[1], v, 1e-6),
            "{what}: pixel ({x}, {y})'s ray projects to uv {uv:?}, not ({u}, {v})"
        );
        assert!(
            close(clip.w, expected.z, 1e-6),
            "{what}: clip w is not view Z"
        );
        assert!(
            (0.0..=1.0).contains(&ndc.z),
            "{what}: depth {} outside [0, 1]",
            ndc.z
        );
    }
}

fn renderer(
    ctx: &Arc<GpuContext>,
    denoiser: DenoiserSettings,
) -> vk_denoise::gpu::GpuResult<RealtimeRenderer> {
    let scene = vk_denoise::scene::cornell::cornell_box();
    let s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(Some(denoiser));
    RealtimeRenderer::new(ctx.clone(), GpuScene::new(ctx.clone(), &scene)?, None, s)
}

fn with_validation(reblur: bool) -> DenoiserSettings {
    let s = NrdSettings { validation: true };
    if reblur {
        DenoiserSettings::NrdReblur(s)
    } else {
        DenoiserSettings::NrdRelax(s)
    }
}

/// f16 values carry 10 mantissa bits: the low 13 bits of the f32 are zero
/// (in the normal range, which the probes' values are in or are 0).
fn is_f16(v: f32) -> bool {
    half::f16::from_f32(v).to_f32() == v
}

/// Ten frames of a moving camera with a cut (reset) before frame 6: every
/// CommonSettings field and every binding, each frame.
fn run_and_check(reblur: bool) {
    let (_lock, ctx) = common::gpu();
    let name = if reblur { "nrd-reblur" } else { "nrd-relax" };
    let mut r =
        renderer(&ctx, with_validation(reblur)).expect("the NRD backend through the stand-in");
    let origin = r.scene().render_origin;
    let base = vk_denoise::scene::cornell::cornell_box()
        .camera(None)
        .expect("camera");
    let period = r.settings().jitter_period.max(1);
    let mut prev: Option<(Camera, [f32; 2])> = None;
    let mut last_current_history: Option<Vec<[f32; 4]>> = None;
    let mut since_restart = 0u32;
    const CUT: u32 = 6;
    for frame in 0..10u32 {
        let camera = camera_at(
            &base,
            0.004 * frame as f32 + if frame >= CUT { 0.2 } else { 0.0 },
        );
        if frame == CUT {
            r.reset_history();
            prev = None;
        }
        r.render_frame(&camera).expect("frame");
        let rep = Report::read(&mut r);
        let what = format!("{name}, frame {frame}");
        let restart = frame == 0 || frame == CUT;
        since_restart = if restart { 1 } else { since_restart + 1 };

        // CommonSettings.
        let (prev_camera, prev_jitter_expected) =
            prev.clone().unwrap_or((camera.clone(), [f32::NAN; 2]));
        check_camera(
            rep.matrix(w::WORLD_TO_VIEW),
            rep.matrix(w::VIEW_TO_CLIP),
            &camera,
            origin,
            &what,
        );
        check_camera(
            rep.matrix(w::WORLD_TO_VIEW_PREV),
            rep.matrix(w::VIEW_TO_CLIP_PREV),
            &prev_camera,
            origin,
            &format!("{what} (previous frame)"),
        );
        assert_eq!(rep.matrix(w::WORLD_PREV_TO_WORLD), Mat4::IDENTITY, "{what}");
        assert_eq!(
            rep.floats::<3>(w::MOTION_VECTOR_SCALE),
            [1.0, 1.0, 1.0],
            "{what}: motion-vector scale"
        );
        let jitter = sobol_net_jitter(frame, period);
        let got = rep.floats::<2>(w::CAMERA_JITTER);
        assert!(
            close(got[0], jitter[0], 1e-6) && close(got[1], jitter[1], 1e-6),
            "{what}: jitter {got:?}, not {jitter:?}"
        );
        let expected_prev = if prev_jitter_expected[0].is_nan() {
            jitter
        } else {
            prev_jitter_expected
        };
        assert_eq!(
            rep.floats::<2>(w::CAMERA_JITTER_PREV),
            expected_prev,
            "{what}: previous jitter"
        );
        for k in 0..4 {
            assert_eq!(
                [
                    rep.u(w::RESOURCE_SIZE + 2 * k),
                    rep.u(w::RESOURCE_SIZE + 2 * k + 1)
                ],
                [SIZE, SIZE],
                "{what}: sizes"
            );
        }
        assert_eq!(rep.f(w::VIEW_Z_SCALE), 1.0);
        assert_eq!(rep.f(w::DENOISING_RANGE), 500_000.0);
        assert_eq!(rep.f(w::DISOCCLUSION_THRESHOLD), 0.01);
        assert_eq!(rep.u(w::FRAME_INDEX), frame, "{what}: frame index");
        assert_eq!(
            rep.u(w::ACCUMULATION_MODE),
            if restart { 2 } else { 0 },
            "{what}: accumulation mode (2: CLEAR_AND_RESTART)"
        );
        assert_eq!(rep.u(w::RESTART), restart as u32, "{what}: restart");
        assert_eq!(rep.u(w::MOTION_VECTOR_IN_WORLD_SPACE), 0);
        assert_eq!(rep.u(w::ENABLE_VALIDATION), 1);
        assert_eq!(
            rep.u(w::DENOISER),
            if reblur { 6 } else { 14 },
            "{what}: denoiser"
        );
        assert_eq!(
            rep.u(w::DISPATCH_CALLS),
            frame + 1,
            "{what}: one GetComputeDispatches a frame"
        );
        let parity = rep.u(w::HISTORY_PARITY) as usize;
        assert_eq!(parity, ((frame + 1) & 1) as usize);

        // Bindings: sizes, then the texels against the renderer's images.
        for (k, b) in BINDINGS.iter().enumerate() {
            let expected = if k == 10 {
                [SIZE / 2, SIZE / 2]
            } else {
                [SIZE, SIZE]
            };
            assert_eq!(rep.size(k), expected, "{what}: size of {b}");
        }
        let user = [
            (0, Signal::MotionVectors, 4),
            (1, Signal::NormalRoughness, 4),
            (2, Signal::ViewZ, 1),
            (3, Signal::DiffRadianceHitDist, 4),
            (4, Signal::SpecRadianceHitDist, 4),
            (11, Signal::OutDiffRadianceHitDist, 4),
            (12, Signal::OutSpecRadianceHitDist, 4),
        ];
        let mut images = std::collections::HashMap::new();
        for (k, signal, channels) in user {
            let px = r.read(signal).expect("read");
            for j in 0..3 {
                let [x, y] = probe_pixel([SIZE, SIZE], j);
                let cpu = px[(y * SIZE + x) as usize];
                let gpu = rep.texel(k, j);
                for c in 0..channels {
                    assert!(
                        close(gpu[c], cpu[c], 1e-6),
                        "{what}: {} at ({x}, {y}) holds {gpu:?}, the renderer's {} {cpu:?}",
                        BINDINGS[k],
                        signal.name()
                    );
                }
            }
            images.insert(k, px);
        }
        // The pools: histories in RGBA16F, the current one equal to the input
        // on a restart, the previous one what was current a frame ago.
        let (cur_diff, prev_diff) = (5 + parity, 5 + (1 - parity));
        for (k, binding) in BINDINGS.iter().enumerate().take(9).skip(5) {
            for j in 0..3 {
                assert!(
                    rep.texel(k, j).iter().all(|v| v.is_finite() && is_f16(*v)),
                    "{what}: {binding} is not RGBA16F: {:?}",
                    rep.texel(k, j)
                );
            }
        }
        let current: Vec<[f32; 4]> = (0..3).map(|j| rep.texel(cur_diff, j)).collect();
        if restart {
            for (j, c) in current.iter().enumerate() {
                let [x, y] = probe_pixel([SIZE, SIZE], j);
                assert_eq!(
                    *c,
                    images[&3][(y * SIZE + x) as usize],
                    "{what}: restarted history is not the input"
                );
            }
        } else if let Some(last) = &last_current_history {
            let previous: Vec<[f32; 4]> = (0..3).map(|j| rep.texel(prev_diff, j)).collect();
            assert_eq!(
                &previous, last,
                "{what}: the previous history is not last frame's current one (ping-pong)"
            );
        }
        last_current_history = Some(current);
        // History length in R8: k/255 exactly, and the frames since the restart
        // where the reprojection stayed inside (the probe at (w/2, h/3)).
        for j in 0..3 {
            let len = rep.texel(9, j)[0] * 255.0;
            assert!(
                (len - len.round()).abs() < 1e-4
                    && (1.0..=since_restart as f32).contains(&len.round()),
                "{what}: history length {len} is not R8 frames in 1..={since_restart}"
            );
            let [x, y] = probe_pixel([SIZE, SIZE], j);
            let out_len = images[&11][(y * SIZE + x) as usize][3];
            assert_eq!(
                out_len,
                len.round(),
                "{what}: OUT_DIFF's alpha is not the history length"
            );
        }
        assert_eq!(
            (rep.texel(9, 1)[0] * 255.0).round() as u32,
            since_restart,
            "{what}: history length at the centre probe"
        );
        // The transient pool at half resolution: the luminance of the 2×2
        // block's top-left input pixel, in R16F.
        for j in 0..3 {
            let [x, y] = probe_pixel([SIZE / 2, SIZE / 2], j);
            let i = (2 * y * SIZE + 2 * x) as usize;
            let (d, s) = (images[&3][i], images[&4][i]);
            let lum = 0.2126 * (d[0] + s[0]) + 0.7152 * (d[1] + s[1]) + 0.0722 * (d[2] + s[2]);
            let got = rep.texel(10, j)[0];
            assert!(
                is_f16(got) && close(got, lum, 1e-3),
                "{what}: transient ({x}, {y}) holds {got}, not the half-resolution luminance {lum}"
            );
        }
        prev = Some((camera, jitter));
    }
    eprintln!("{name}: 10 frames through the stand-in, CommonSettings and 13 bindings checked every frame, cut at frame {CUT}");
    drop(r);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn nrd_relax_through_the_stand_in_gets_the_right_settings_and_resources() {
    let _serial = serial();
    if !stand_in_linked() {
        return;
    }
    run_and_check(false);
}

#[test]
fn nrd_reblur_through_the_stand_in_gets_the_right_settings_and_resources() {
    let _serial = serial();
    if !stand_in_linked() {
        return;
    }
    // REBLUR's temporal pass binds IN_MV as a storage image, as NRD's does.
    run_and_check(true);
}

/// Acceptance 1: the command line, `--denoiser nrd`, 8 frames of the Cornell
/// box under the validation layer (an error when it is missing).
#[test]
fn render_with_nrd_runs_under_validation() {
    let _serial = serial();
    let dir = common::temp_dir("nrd-stand-in");
    let out = dir.join("nrd.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args([
            "render",
            "--validate",
            "--denoiser",
            "nrd",
            "--frames",
            "8",
            "--size",
            "64x64",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run vk-denoise");
    let stderr = String::from_utf8_lossy(&run.stderr);
    if !nrd_sys::AVAILABLE {
        assert!(
            !run.status.success() && stderr.contains("NRD not available in this build"),
            "{stderr}"
        );
        assert!(!out.exists(), "a failed render wrote {}", out.display());
        return;
    }
    assert!(
        run.status.success(),
        "render --denoiser nrd failed:\n{stderr}"
    );
    assert!(
        !stderr.contains("[vulkan validation"),
        "validation messages:\n{stderr}"
    );
    let img = common::load_png(&out);
    assert_eq!((img.width, img.height), (64, 64));
    let m = img.mean();
    assert!(
        m.iter().all(|v| v.is_finite() && *v > 0.005),
        "the frame is black: {m:?}"
    );
}

/// Acceptance 4: each failure is a clear typed error naming what failed, and
/// the device memory is back where it was.
#[test]
fn nrd_failures_are_typed_errors_and_leak_nothing() {
    let _serial = serial();
    if !stand_in_linked() {
        return;
    }
    let (_lock, ctx) = common::gpu();
    let camera = vk_denoise::scene::cornell::cornell_box()
        .camera(None)
        .expect("camera");
    type IsExpected = dyn Fn(&GpuError) -> bool;
    let cases: [(&str, &IsExpected, &str); 5] = [
        (
            "version",
            &|e| matches!(e, GpuError::NrdVersion { .. }),
            "NRD 4.16.0 is linked, but vk-denoise was written for NRD 4.17",
        ),
        (
            "create",
            &|e| {
                matches!(
                    e,
                    GpuError::Nrd {
                        call: "CreateInstance",
                        ..
                    }
                )
            },
            "NRD CreateInstance failed with FAILURE",
        ),
        (
            "pool-format",
            &|e| {
                matches!(
                    e,
                    GpuError::PoolFormat {
                        pool: "permanent",
                        index: 4,
                        ..
                    }
                )
            },
            "permanent pool entry 4 has format E5B9G9R9_UFLOAT_PACK32",
        ),
        (
            "set-common",
            &|e| {
                matches!(
                    e,
                    GpuError::Nrd {
                        call: "SetCommonSettings",
                        ..
                    }
                )
            },
            "NRD SetCommonSettings failed with FAILURE",
        ),
        (
            "dispatches",
            &|e| {
                matches!(
                    e,
                    GpuError::Nrd {
                        call: "GetComputeDispatches",
                        ..
                    }
                )
            },
            "NRD GetComputeDispatches failed with FAILURE",
        ),
    ];
    for (fault, is_expected, message) in cases {
        let before = ctx.allocated_bytes();
        std::env::set_var("NRD_STAND_IN_FAULT", fault);
        let result = renderer(&ctx, with_validation(false))
            .and_then(|mut r| r.render_frame(&camera).map(|_| ()));
        std::env::remove_var("NRD_STAND_IN_FAULT");
        let e = result
            .err()
            .unwrap_or_else(|| panic!("fault '{fault}' did not fail"));
        eprintln!("fault '{fault}': {e}");
        assert!(is_expected(&e), "fault '{fault}': unexpected error {e:?}");
        assert!(
            e.to_string().contains(message),
            "fault '{fault}': '{e}' does not say '{message}'"
        );
        ctx.wait_idle();
        assert_eq!(
            ctx.allocated_bytes(),
            before,
            "fault '{fault}': device memory leaked"
        );
    }
    // And the backend works again once the library does.
    let mut r = renderer(&ctx, with_validation(false)).expect("renderer");
    r.render_frame(&camera).expect("frame");
    drop(r);
    common::assert_no_validation_errors(&ctx);
}

/// Frames in flight with the NRD backend: three frames recorded and
/// submitted back to back on a context made for three frames in flight give
/// the pictures of frames waited for one at a time (the executor's
/// descriptor pools and constants have a copy per frame in flight).
#[test]
fn nrd_frames_in_flight_render_what_frames_one_at_a_time_render() {
    if !stand_in_linked() {
        return;
    }
    let _serial = serial();
    let ctx = Arc::new(
        GpuContext::new(&vk_denoise::gpu::ContextDesc {
            frames_in_flight: 3,
            validation: true,
            ..Default::default()
        })
        .expect("a context"),
    );
    for denoiser in [with_validation(false), with_validation(true)] {
        let settings = RealtimeSettings::new(SIZE, SIZE).with_denoiser(Some(denoiser));
        let alone = common::host_frames(&ctx, settings.clone(), 3, false);
        let in_flight = common::host_frames(&ctx, settings, 3, true);
        assert!(alone == in_flight, "{denoiser:?}: frames in flight differ");
        assert!(alone[0] != alone[2]);
    }
    common::assert_no_validation_errors(&ctx);
}
