//! TAA: a static camera converges without shimmer, a pan across an edge leaves
//! no ghost trail beyond 4 frames, and the output is always finite.
use crate::common;

use glam::Vec3;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};
use vk_denoise::scene::{procedural, Camera, Scene};

const SIZE: u32 = 64;

fn renderer(ctx: &Arc<GpuContext>, scene: &Scene, taa: bool) -> RealtimeRenderer {
    let mut s = RealtimeSettings::new(SIZE, SIZE)
        .with_denoiser(Some(DenoiserSettings::Relax(Default::default())));
    s.post.taa = taa;
    RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).unwrap(),
        None,
        s,
    )
    .unwrap()
}

/// Luminance of the HDR TAA output, or of the display-referred frame (`Final`).
fn luminance_of(r: &mut RealtimeRenderer, signal: Signal) -> Vec<f64> {
    let px = r.read(signal).unwrap();
    assert!(
        px.iter().all(|p| p[..3].iter().all(|c| c.is_finite())),
        "non-finite TAA output"
    );
    px.iter()
        .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
        .collect()
}

fn luminance(r: &mut RealtimeRenderer) -> Vec<f64> {
    luminance_of(r, Signal::Taa)
}

#[test]
fn static_camera_converges_without_shimmer() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    for taa in [false, true] {
        let mut r = renderer(&ctx, &scene, taa);
        for _ in 0..32 {
            r.render_frame(&camera).unwrap();
        }
        let change = |a: &[f64], b: &[f64]| {
            a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.iter().sum::<f64>()
        };
        let mut prev = (luminance(&mut r), luminance_of(&mut r, Signal::Final));
        let (mut hdr, mut display) = (0.0, 0.0);
        for _ in 0..8 {
            r.render_frame(&camera).unwrap();
            let l = (luminance(&mut r), luminance_of(&mut r, Signal::Final));
            hdr += change(&l.0, &prev.0) / 8.0;
            display += change(&l.1, &prev.1) / 8.0;
            prev = l;
        }
        println!(
            "TAA {}: mean frame-to-frame change after 32 frames (jittered, relax): displayed {:.3} %, HDR {:.3} %",
            if taa { "on" } else { "off" },
            display * 100.0,
            hdr * 100.0
        );
        // Shimmer is what the display shows: the sub-pixel edges of the
        // light (radiance 12, a quarter of the image's energy) dominate HDR sums.
        let mean = display;
        if taa {
            assert!(
                mean <= 0.005,
                "TAA shimmers: {:.3} % per frame",
                mean * 100.0
            );
        }
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn panning_across_an_edge_leaves_no_ghost_trail_beyond_4_frames() {
    let (_lock, ctx) = common::gpu();
    let scene = procedural::textured_plane(4);
    let base = scene.camera(None).unwrap();
    // One pixel of the plane per frame, sideways (image x).
    let pixel = 2.0 * (base.yfov * 0.5).tan() * base.position.y / SIZE as f32;
    let at = |k: f32| Camera {
        position: base.position + Vec3::new(-pixel * k, 0.0, 0.0),
        ..base.clone()
    };
    let mut moving = renderer(&ctx, &scene, true);
    for _ in 0..16 {
        moving.render_frame(&at(0.0)).unwrap();
    }
    let pan = 12.0;
    for k in 1..=pan as u32 {
        moving.render_frame(&at(k as f32)).unwrap();
    }
    let panned = luminance(&mut moving);
    // The same view, converged without moving: no history to ghost.
    let mut still = renderer(&ctx, &scene, true);
    for _ in 0..24 {
        still.render_frame(&at(pan)).unwrap();
    }
    let truth = luminance(&mut still);
    let worst = ghost_profile(&panned, &truth);
    // The measurement sees a ghost when there is one: the converged frame from
    // 8 px back along the pan, standing in for a history that never let go.
    let mut stale = renderer(&ctx, &scene, true);
    for _ in 0..24 {
        stale.render_frame(&at(pan - 8.0)).unwrap();
    }
    let stale_worst = ghost_profile(&luminance(&mut stale), &truth);
    println!("the same measured on an 8-px-old image: {stale_worst:.3?}");
    assert!(
        stale_worst[5..8].iter().all(|e| *e > 0.3),
        "the ghost measurement misses an 8-px-old image: {stale_worst:.3?}"
    );
    println!(
        "pan of {pan} px at 1 px/frame: worst |error| / contrast by distance from the edge (px 0..9+): {:.3?}",
        worst
    );
    for (d, e) in worst.iter().enumerate().skip(5) {
        assert!(
            *e < 0.1,
            "ghost {d} px behind the edge: {:.1} % of the contrast",
            e * 100.0
        );
    }
    common::assert_no_validation_errors(&ctx);
}

/// Worst |error| / contrast of `panned` against `truth`, by chessboard distance
/// (0..9+ px) from the nearest checker edge of `truth`, away from the image
/// border (where the pan reveals new ground: a disocclusion, not a ghost).
fn ghost_profile(panned: &[f64], truth: &[f64]) -> [f64; 10] {
    let (lo, hi) = truth
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    let contrast = hi - lo;
    // Checker edges in the truth image, both directions.
    let n = SIZE as i64;
    let l = |x: i64, y: i64| truth[(y * n + x) as usize];
    let mut edges = Vec::new();
    for y in 0..n - 1 {
        for x in 0..n - 1 {
            if (l(x + 1, y) - l(x, y)).abs() > 0.5 * contrast
                || (l(x, y + 1) - l(x, y)).abs() > 0.5 * contrast
            {
                edges.push((x, y));
            }
        }
    }
    let mut worst = [0f64; 10];
    for y in 8..n - 8 {
        for x in 16..n - 16 {
            let d = edges
                .iter()
                .map(|(ex, ey)| (x - ex).abs().max((y - ey).abs()) as usize)
                .min()
                .unwrap_or(99)
                .min(worst.len() - 1);
            let i = (y * n + x) as usize;
            worst[d] = worst[d].max((panned[i] - truth[i]).abs() / contrast);
        }
    }
    worst
}

/// With TAA off neither its pass nor its history copy runs: the frame is the
/// composition (what `Signal::Taa` then reads back, view Z in alpha), the
/// display-referred frame is its tonemapped image; switched back on, both
/// passes run again.
#[test]
fn taa_off_runs_no_taa_pass_and_shows_the_composition() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    let mut r = renderer(&ctx, &scene, false);
    let mut clip = r.settings().clone();
    clip.post.tonemapper = vk_denoise::render::Tonemapper::Clip;
    r.apply(&clip).unwrap();
    r.render_frame(&camera).unwrap();
    let passes = r.frame_passes().to_vec();
    println!("TAA off: {}", passes.join(", "));
    assert!(
        !passes.contains(&"taa") && !passes.contains(&"taa history copy"),
        "TAA off still runs TAA: {passes:?}"
    );
    assert!(passes.contains(&"tonemap") && passes.contains(&"compose"));

    let frame = r.read(Signal::Taa).unwrap();
    let composed = r.read(Signal::Composed).unwrap();
    let view_z = r.read(Signal::ViewZ).unwrap();
    for ((f, c), z) in frame.iter().zip(&composed).zip(&view_z) {
        assert_eq!(f[..3], c[..3], "the frame is not the composition");
        assert_eq!(f[3], z[0], "view Z is not in the frame's alpha");
    }
    // The display-referred frame: sRGB of the clipped composition (1/255 for
    // the 8-bit rounding).
    let display = r.read(Signal::Final).unwrap();
    let srgb = |v: f32| {
        let v = v.clamp(0.0, 1.0);
        if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        }
    };
    let worst = display
        .iter()
        .zip(&composed)
        .flat_map(|(d, c)| (0..3).map(move |k| (d[k] - srgb(c[k])).abs()))
        .fold(0f32, f32::max);
    assert!(worst <= 1.0 / 255.0 + 1e-4, "display off by {worst}");

    // Switched back on (as the viewer does), both passes run again.
    let mut on = r.settings().clone();
    on.post.taa = true;
    r.apply(&on).unwrap();
    r.render_frame(&camera).unwrap();
    let passes = r.frame_passes().to_vec();
    assert!(passes.contains(&"taa") && passes.contains(&"taa history copy"));
    assert!(r
        .read(Signal::Taa)
        .unwrap()
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
    common::assert_no_validation_errors(&ctx);
}
