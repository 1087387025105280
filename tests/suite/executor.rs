//! The NRD-shaped executor runs a hand-written description — several passes,
//! permanent and transient pools (one downsampled), a write-after-write and a
//! read-modify-write on one image, both samplers, per-dispatch constants —
//! and matches a CPU computation.
use crate::common;

use ash::vk;
use std::collections::HashMap;
use vk_denoise::denoise::executor::{
    Access, Description, Dispatch, Executor, PipelineSpec, ResourceRef, TextureSpec,
};
use vk_denoise::gpu::graph::FrameGraph;
use vk_denoise::gpu::Image;
use vk_denoise::shaders;

const W: u32 = 40;
const H: u32 = 24;
const IN: u32 = 17; // user resource ids (NRD's IN_SIGNAL / OUT_SIGNAL)
const OUT: u32 = 28;

fn constants(a: f32, b: f32, size: [u32; 4]) -> Vec<u8> {
    let mut v = Vec::new();
    for f in [a, b, 0.0, 0.0] {
        v.extend_from_slice(&f.to_le_bytes());
    }
    for u in size {
        v.extend_from_slice(&u.to_le_bytes());
    }
    v
}

#[test]
fn hand_written_description_matches_cpu() {
    let (_lock, ctx) = common::gpu();
    let r32 = vk::Format::R32_SFLOAT;
    let desc = Description {
        pipelines: vec![
            PipelineSpec::new(shaders::EXECUTOR_TEST_SCALE_COMP, 1, 1),
            PipelineSpec::new(shaders::EXECUTOR_TEST_ACCUMULATE_COMP, 1, 1),
            PipelineSpec::new(shaders::EXECUTOR_TEST_DOWNSAMPLE_COMP, 1, 1),
        ],
        permanent_pool: vec![TextureSpec {
            format: r32,
            downsample: 1,
        }],
        transient_pool: vec![
            TextureSpec {
                format: r32,
                downsample: 1,
            },
            TextureSpec {
                format: r32,
                downsample: 2,
            },
        ],
        constant_buffer_max_size: 32,
    };
    let mut ex = Executor::new(ctx.clone(), &desc, W, H, 8).expect("executor");
    let mut graph = FrameGraph::default();
    assert_eq!(
        ex.transient(1).unwrap().extent,
        vk::Extent2D {
            width: W / 2,
            height: H / 2
        }
    );
    let usage = vk::ImageUsageFlags::SAMPLED
        | vk::ImageUsageFlags::STORAGE
        | vk::ImageUsageFlags::TRANSFER_DST
        | vk::ImageUsageFlags::TRANSFER_SRC;
    let input = Image::new(
        &ctx,
        "in",
        vk::Extent2D {
            width: W,
            height: H,
        },
        r32,
        usage,
        1,
    )
    .unwrap();
    let output = Image::new(
        &ctx,
        "out",
        vk::Extent2D {
            width: W / 2,
            height: H / 2,
        },
        r32,
        usage,
        1,
    )
    .unwrap();
    let x: Vec<f32> = (0..W * H)
        .map(|i| ((i * 37) % 101) as f32 / 101.0)
        .collect();
    ex.upload(&mut graph, &input, bytemuck::cast_slice(&x))
        .unwrap();

    let full = [W, H, 0, 0];
    let g = [W.div_ceil(8), H.div_ceil(8)];
    let c = [
        constants(2.0, 1.0, full),
        constants(3.0, 0.0, full),
        constants(10.0, 0.0, full),
        constants(1.0, 0.0, full),
        constants(0.0, 0.0, [W / 2, H / 2, W, H]),
        constants(0.5, 0.25, [W / 2, H / 2, 0, 0]),
    ];
    use Access::{StorageTexture as S, Texture as T};
    use ResourceRef::{Permanent as P, Transient as Tr, User as U};
    let dispatches = vec![
        Dispatch {
            name: "t0 = 2x + 1",
            pipeline: 0,
            resources: vec![(T, U(IN)), (S, Tr(0))],
            constants: &c[0],
            grid: g,
        },
        Dispatch {
            name: "p0 = 3 t0",
            pipeline: 0,
            resources: vec![(T, Tr(0)), (S, P(0))],
            constants: &c[1],
            grid: g,
        },
        // Write after write on p0: this one must win.
        Dispatch {
            name: "p0 = 10x",
            pipeline: 0,
            resources: vec![(T, U(IN)), (S, P(0))],
            constants: &c[2],
            grid: g,
        },
        Dispatch {
            name: "p0 += t0",
            pipeline: 1,
            resources: vec![(T, Tr(0)), (S, P(0))],
            constants: &c[3],
            grid: g,
        },
        Dispatch {
            name: "t1 = half-res mean of p0",
            pipeline: 2,
            resources: vec![(T, P(0)), (S, Tr(1))],
            constants: &c[4],
            grid: [(W / 2).div_ceil(8), (H / 2).div_ceil(8)],
        },
        Dispatch {
            name: "out = t1 / 2 + 1/4",
            pipeline: 0,
            resources: vec![(T, Tr(1)), (S, U(OUT))],
            constants: &c[5],
            grid: [(W / 2).div_ceil(8), (H / 2).div_ceil(8)],
        },
    ];
    let user: HashMap<u32, &Image> = [(IN, &input), (OUT, &output)].into_iter().collect();
    // Two frames: the second starts from the first frame's resource states.
    for frame in 0..2 {
        ex.run(&mut graph, &dispatches, &user).expect("run");
        let out: Vec<f32> =
            bytemuck::cast_slice(&ex.read(&mut graph, &output, 4).unwrap()).to_vec();
        let p0 = |i: u32, j: u32| {
            let v = x[(j * W + i) as usize];
            10.0 * v + (2.0 * v + 1.0)
        };
        let mut worst = 0f32;
        for j in 0..H / 2 {
            for i in 0..W / 2 {
                let mean = (p0(2 * i, 2 * j)
                    + p0(2 * i + 1, 2 * j)
                    + p0(2 * i, 2 * j + 1)
                    + p0(2 * i + 1, 2 * j + 1))
                    / 4.0;
                let expect = 0.5 * mean + 0.25;
                worst = worst.max((out[(j * (W / 2) + i) as usize] - expect).abs() / expect);
            }
        }
        println!("frame {frame}: worst relative error {worst:.2e}");
        // The sample sits on the 2x2 block's corner: bilinear weights of 1/2
        // are exact in any filtering precision, so only float rounding remains.
        assert!(
            worst < 1e-4,
            "executor result differs from the CPU: {worst}"
        );
    }
    // Errors are reported, not panicked on.
    let bad = vec![Dispatch {
        name: "bad",
        pipeline: 0,
        resources: vec![(T, U(99)), (S, P(0))],
        constants: &c[0],
        grid: g,
    }];
    assert!(ex.run(&mut graph, &bad, &user).is_err());
    drop(ex);
    drop(input);
    drop(output);
    common::assert_no_validation_errors(&ctx);
}
