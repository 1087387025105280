//! Robustness of the built-in denoisers, run the way an embedding engine runs
//! them (its own images, its own command buffer): a NaN or Inf texel in any
//! input never reaches the outputs; resizing, history resets and switching TAA
//! keep working.
use crate::common;

use ash::vk;
use half::f16;
use std::collections::HashMap;
use vk_denoise::denoise::{resource, DenoiseFrame, Denoiser, DenoiserSettings};
use vk_denoise::gpu::graph::FrameGraph;
use vk_denoise::gpu::Image;
use vk_denoise::metrics::rel_mse;
use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal, SignalPacking};
use vk_denoise::scene::CameraBasis;

const SIZE: u32 = 64;

const INPUTS: [(u32, Signal); 5] = [
    (
        resource::IN_DIFF_RADIANCE_HITDIST,
        Signal::DiffRadianceHitDist,
    ),
    (
        resource::IN_SPEC_RADIANCE_HITDIST,
        Signal::SpecRadianceHitDist,
    ),
    (resource::IN_MV, Signal::MotionVectors),
    (resource::IN_VIEWZ, Signal::ViewZ),
    (resource::IN_NORMAL_ROUGHNESS, Signal::NormalRoughness),
];

/// Overwrites texel `i` with `bad` (NaN or Inf) in every channel. The
/// normal+roughness format is UNORM and cannot hold either: it gets all bits set.
fn poison(signal: Signal, raw: &mut [u8], i: usize, bad: f32) {
    match signal.bytes_per_pixel() {
        8 => {
            let h = f16::from_f32(bad).to_bits().to_le_bytes();
            for c in 0..4 {
                raw[i * 8 + c * 2..i * 8 + c * 2 + 2].copy_from_slice(&h);
            }
        }
        4 if signal == Signal::ViewZ => raw[i * 4..i * 4 + 4].copy_from_slice(&bad.to_le_bytes()),
        4 => raw[i * 4..i * 4 + 4].copy_from_slice(&[0xff; 4]),
        n => panic!("unexpected texel size {n}"),
    }
}

fn all_finite_f16(raw: &[u8]) -> bool {
    raw.chunks_exact(2)
        .all(|b| f16::from_le_bytes([b[0], b[1]]).to_f32().is_finite())
}

#[test]
fn non_finite_inputs_do_not_reach_the_outputs() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    let basis = CameraBasis::new(&camera, SIZE, SIZE);
    let extent = vk::Extent2D {
        width: SIZE,
        height: SIZE,
    };
    let usage = vk::ImageUsageFlags::STORAGE
        | vk::ImageUsageFlags::SAMPLED
        | vk::ImageUsageFlags::TRANSFER_SRC
        | vk::ImageUsageFlags::TRANSFER_DST;
    for settings in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        // Real signals of one frame, in the packing this denoiser eats.
        let s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(None);
        let mut s = s;
        s.packing = if settings.wants_reblur_packing() {
            SignalPacking::REBLUR_DEFAULT
        } else {
            SignalPacking::Relax
        };
        let mut r = common::realtime_renderer(&ctx, &scene, s);
        r.render_frame(&camera).unwrap();
        let clean: Vec<Vec<u8>> = INPUTS
            .iter()
            .map(|(_, s)| r.read_raw(*s).unwrap())
            .collect();
        drop(r);
        let mut cases = 0;
        for (k, (_, signal)) in INPUTS.iter().enumerate() {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let mut graph = FrameGraph::default();
                let images: Vec<Image> = INPUTS
                    .iter()
                    .map(|(_, s)| Image::new(&ctx, s.name(), extent, s.format(), usage, 1).unwrap())
                    .chain((0..2).map(|_| {
                        Image::new(
                            &ctx,
                            "out",
                            extent,
                            vk::Format::R16G16B16A16_SFLOAT,
                            usage,
                            1,
                        )
                        .unwrap()
                    }))
                    .collect();
                for (j, img) in images[..INPUTS.len()].iter().enumerate() {
                    let mut raw = clean[j].clone();
                    if j == k {
                        // The centre, a corner and an edge texel.
                        for i in [
                            (SIZE / 2 * SIZE + SIZE / 2) as usize,
                            0,
                            (SIZE * 7) as usize,
                        ] {
                            poison(*signal, &mut raw, i, bad);
                        }
                    }
                    graph.write_image(&ctx, img, &raw).unwrap();
                }
                let mut map: HashMap<u32, &Image> =
                    INPUTS.iter().map(|(id, _)| *id).zip(&images).collect();
                map.insert(resource::OUT_DIFF_RADIANCE_HITDIST, &images[5]);
                map.insert(resource::OUT_SPEC_RADIANCE_HITDIST, &images[6]);
                let mut d =
                    Denoiser::new(ctx.clone(), SIZE, SIZE, settings, Default::default()).unwrap();
                for f in 0..6 {
                    let frame = DenoiseFrame {
                        camera: &basis,
                        prev_camera: &basis,
                        frame_index: f,
                        jitter: [0.0; 2],
                        prev_jitter: [0.0; 2],
                        hit_dist_params: [3.0, 0.1, 20.0],
                        taa_follows: false,
                    };
                    ctx.submit_and_wait(|cmd| d.record(cmd, &mut graph, &frame, &map))
                        .unwrap();
                }
                for (out, name) in [(&images[5], "diffuse"), (&images[6], "specular")] {
                    let raw = graph.read_image(&ctx, out, 8).unwrap();
                    assert!(
                        all_finite_f16(&raw),
                        "{}: {bad} in {} reached the {name} output",
                        settings.name(),
                        signal.name()
                    );
                }
                drop(d);
                for img in images {
                    drop(img);
                }
                cases += 1;
            }
        }
        println!(
            "{}: {cases} poisoned inputs, outputs finite",
            settings.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn resize_and_history_reset_keep_denoising() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    for d in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(Some(d));
        s.jitter = false;
        let mut r = common::realtime_renderer(&ctx, &scene, s.clone());
        for _ in 0..4 {
            r.render_frame(&camera).unwrap();
        }
        let (w, h) = (40u32, 48u32);
        r.resize(w, h).unwrap();
        for _ in 0..12 {
            r.render_frame(&camera).unwrap();
        }
        let image = |r: &mut RealtimeRenderer| {
            // read_rgb checks that the readback holds width × height pixels.
            let img = common::read_rgb(r, Signal::Composed);
            assert_eq!((img.width, img.height), (w, h));
            img
        };
        let resized = image(&mut r);
        r.reset_history();
        r.render_frame(&camera).unwrap();
        let after_reset = image(&mut r);
        // A renderer made at the new size from the start sees the same picture.
        s.width = w;
        s.height = h;
        let mut fresh = common::realtime_renderer(&ctx, &scene, s);
        for _ in 0..12 {
            fresh.render_frame(&camera).unwrap();
        }
        let fresh_image = image(&mut fresh);
        let e = rel_mse(&resized, &fresh_image);
        let e_reset = rel_mse(&after_reset, &fresh_image);
        println!(
            "{}: after resize relMSE {e:.5} against a fresh renderer; one frame after a reset {e_reset:.5}",
            d.name()
        );
        assert!(
            vk_denoise::metrics::all_finite(&resized)
                && vk_denoise::metrics::all_finite(&after_reset)
        );
        assert!(
            e < 0.02,
            "{}: resized output differs from a fresh renderer's (relMSE {e})",
            d.name()
        );
        // One frame after a reset has a one-frame history: noisier than the
        // converged picture, but the same picture.
        assert!(
            e_reset > e,
            "{}: a reset did not restart the history",
            d.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}

/// The viewer's TAA checkbox, switched mid-run: with TAA following, reblur's
/// post-blur output is the displayed frame's alone and the kept output stands
/// in for its stabilized history (length 1); without, the stabilization pass
/// blends a history of its own. Each switch must leave every history
/// describing the current view. After 8 frames with TAA off, 12 panning with
/// it on and 3 off again where the pan stopped, the frame matches a renderer
/// that ran TAA off all along (Cornell box 64²: reblur relMSE 0.0006; with the
/// kept output not written, so that the stabilized history from before the
/// pan survives, 0.0033; relax has one chain: 0). Switched on again, TAA
/// restarts from the current frame: after 8 frames as a renderer switched on
/// there (reblur 0.00000; 0.0012 with that stale history).
#[test]
fn switching_taa_mid_run_keeps_every_history_current() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let base = scene.camera(None).unwrap();
    let right = base.forward.cross(base.up).normalize();
    // About one pixel per frame at the boxes' depth.
    let depth = 1.0;
    let pixel = 2.0 * (base.yfov * 0.5).tan() * depth / SIZE as f32;
    let at = |k: u32| vk_denoise::scene::Camera {
        position: base.position + right * (pixel * k as f32),
        ..base.clone()
    };
    const PAN: u32 = 12;
    for d in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let settings = |taa: bool| {
            let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(Some(d));
            s.post.taa = taa;
            s
        };
        let new_renderer = || common::realtime_renderer(&ctx, &scene, settings(false));
        // Off (a long stabilized history before the pan), on while panning,
        // off again where the pan stopped.
        let run = |r: &mut RealtimeRenderer, taa_while_panning: bool| {
            for _ in 0..8 {
                r.render_frame(&at(0)).unwrap();
            }
            r.apply(&settings(taa_while_panning)).unwrap();
            for k in 1..=PAN {
                r.render_frame(&at(k)).unwrap();
            }
            r.apply(&settings(false)).unwrap();
            for _ in 0..3 {
                r.render_frame(&at(PAN)).unwrap();
            }
        };
        let mut switched = new_renderer();
        run(&mut switched, true);
        let mut never_on = new_renderer();
        run(&mut never_on, false);
        let truth = common::read_rgb(&mut never_on, Signal::Composed);
        let off_after_on = common::read_rgb(&mut switched, Signal::Composed);
        let e_off = rel_mse(&off_after_on, &truth);

        // On again: TAA restarts where it stands; against a renderer with TAA
        // on from that frame (its denoiser history as long).
        switched.apply(&settings(true)).unwrap();
        let mut on_again = new_renderer();
        run(&mut on_again, false);
        on_again.apply(&settings(true)).unwrap();
        for _ in 0..8 {
            switched.render_frame(&at(PAN)).unwrap();
            on_again.render_frame(&at(PAN)).unwrap();
        }
        let on_after_off = common::read_rgb(&mut switched, Signal::Taa);
        let e_on = rel_mse(&on_after_off, &common::read_rgb(&mut on_again, Signal::Taa));
        println!(
            "{}: TAA off after a pan with it on, relMSE {e_off:.6} against TAA off all along; \
             on again, after 8 frames {e_on:.6} against TAA switched on there",
            d.name()
        );
        assert!(
            vk_denoise::metrics::all_finite(&off_after_on)
                && vk_denoise::metrics::all_finite(&on_after_off)
        );
        assert!(
            e_off < 0.0015,
            "{}: after switching TAA off the frame is not the one TAA-off renders (relMSE {e_off})",
            d.name()
        );
        assert!(
            e_on < 2e-4,
            "{}: after switching TAA on again its output is not a fresh TAA's (relMSE {e_on})",
            d.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn nrd_without_the_library_is_a_clear_error() {
    if nrd_sys::AVAILABLE {
        println!("NRD is linked in this build; nothing to check");
        return;
    }
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let s = RealtimeSettings::new(16, 16)
        .with_denoiser(Some(DenoiserSettings::NrdReblur(Default::default())));
    assert!(
        s.packing != SignalPacking::Relax,
        "NRD's REBLUR eats REBLUR packing"
    );
    match RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), &scene).unwrap(),
        None,
        s,
    ) {
        Ok(_) => panic!("an NRD denoiser was made without NRD"),
        Err(e) => assert!(
            e.to_string().contains("NRD not available in this build"),
            "{e}"
        ),
    }
}
