//! Helpers shared by the integration tests.
#![allow(dead_code)]
use ash::vk;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};
use vk_denoise::gpu::{ContextDesc, GpuContext};

/// A Vulkan context lent to one test; it goes back to the binary's pool when
/// the lease drops.
pub struct GpuLease(Option<Arc<GpuContext>>);

impl Drop for GpuLease {
    fn drop(&mut self) {
        if let Some(ctx) = self.0.take() {
            pool().lock().unwrap_or_else(|p| p.into_inner()).push(ctx);
        }
    }
}

fn pool() -> &'static Mutex<Vec<Arc<GpuContext>>> {
    static POOL: OnceLock<Mutex<Vec<Arc<GpuContext>>>> = OnceLock::new();
    POOL.get_or_init(|| Mutex::new(Vec::new()))
}

/// A Vulkan context for one test at a time, from a pool that grows to the
/// number of tests running at once (lavapipe start-up is not free, so they
/// are reused): each test has a context of its own while it runs, so its
/// validation counts are its own, and two tests run side by side on two
/// contexts. That matters on lavapipe, where a context compiles its shaders
/// on its one queue thread: two contexts keep two cores busy through the
/// cold compiles and the small dispatches that one cannot fill.
pub fn gpu() -> (GpuLease, Arc<GpuContext>) {
    let reused = pool().lock().unwrap_or_else(|p| p.into_inner()).pop();
    let ctx = reused.unwrap_or_else(new_context);
    (GpuLease(Some(ctx.clone())), ctx)
}

/// A new context (not from the pool), with the validation layer checked as
/// [`gpu`] checks it: for a test that spreads its own work over threads.
pub fn new_context() -> Arc<GpuContext> {
    let ctx = GpuContext::new(&ContextDesc {
        // The tests ask for validation (a library's default leaves it off).
        validation: std::env::var("VK_DENOISE_VALIDATION").map_or(true, |v| v != "0"),
        ..Default::default()
    })
    .expect(
        "a Vulkan device with ray tracing (lavapipe: mesa-vulkan-drivers from bookworm-backports)",
    );
    if !ctx.validation_enabled() {
        // In CI the layer is part of the set-up: its absence fails the run.
        assert!(
            !ci(),
            "CI=true but the Khronos validation layer is not installed (vulkan-validationlayers)"
        );
        eprintln!("note: Khronos validation layer not installed; validation checks are skipped");
    } else if !ctx.synchronization_validation_enabled() {
        assert!(
            !ci(),
            "CI=true but the validation layer cannot enable synchronization validation"
        );
        eprintln!("note: synchronization validation unavailable; hazards are not checked");
    }
    Arc::new(ctx)
}

/// Whether this is a CI run (`CI=true`, as GitHub Actions, GitLab and most
/// others set it): there a missing validation layer fails instead of skipping.
pub fn ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Fails the test when the validation layer (synchronization validation
/// included) reported any error or warning so far.
pub fn assert_no_validation_errors(ctx: &GpuContext) {
    assert_eq!(
        ctx.validation_errors(),
        0,
        "Vulkan validation errors were reported (see stderr)"
    );
    assert_eq!(
        ctx.validation_warnings(),
        0,
        "Vulkan validation warnings were reported (see stderr)"
    );
}

/// `../shared` beside the checkout, if present.
pub fn shared_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: ../shared is absent");
        None
    }
}

/// The issue's glossy scene from `shared` (`../shared`): MetalRoughSpheresNoTextures
/// (1.04 M triangles) under the full-resolution royal_esplanade.
pub fn metal_rough_spheres_under_royal_esplanade(
    shared: &std::path::Path,
) -> vk_denoise::scene::Scene {
    let mut scene = vk_denoise::scene::load_gltf(
        &shared.join("scenes/MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.glb"),
    )
    .expect("MetalRoughSpheresNoTextures loads");
    scene.env = Some(royal_esplanade(shared));
    scene
}

/// The full-resolution royal_esplanade map from `shared` (`../shared`).
pub fn royal_esplanade(shared: &std::path::Path) -> vk_denoise::scene::EnvMap {
    vk_denoise::scene::EnvMap::load(&shared.join("envmaps/royal_esplanade_1k.hdr"))
        .expect("royal_esplanade loads")
}

/// A real-time renderer of `scene` with `settings`, on the best tracing backend the device has.
pub fn realtime_renderer(
    ctx: &Arc<GpuContext>,
    scene: &vk_denoise::scene::Scene,
    settings: vk_denoise::render::RealtimeSettings,
) -> vk_denoise::render::RealtimeRenderer {
    vk_denoise::render::RealtimeRenderer::new(
        ctx.clone(),
        vk_denoise::render::GpuScene::new(ctx.clone(), scene).expect("scene upload"),
        None,
        settings,
    )
    .expect("real-time renderer")
}

pub fn assets_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// Little-endian bytes of a triangle: 3 positions, then 3 u16 indices (+ pad).
pub fn triangle_bin(p: [[f32; 3]; 3], idx: [u16; 3]) -> Vec<u8> {
    let mut b = Vec::new();
    for v in p {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in idx {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b.extend_from_slice(&[0, 0]);
    b
}

/// JSON of a one-triangle scene whose buffer is `buffer_uri` (36 + 8 bytes).
pub fn triangle_json(buffer_uri: Option<&str>, extra_root: &str, material: &str) -> String {
    let uri = buffer_uri
        .map(|u| format!(r#""uri": "{u}","#))
        .unwrap_or_default();
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  {extra_root}
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}}],
  "materials": [{material}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 6}}
  ],
  "buffers": [{{{uri} "byteLength": 44}}]
}}"#
    )
}

pub const PLAIN_MATERIAL: &str =
    r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0]}}"#;

pub const UNIT_TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// Packs JSON and a binary chunk into a GLB container.
pub fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while b.len() % 4 != 0 {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vk-denoise-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// One image of the renderer's last frame as linear RGB (alpha dropped), at
/// the renderer's current size.
pub fn read_rgb(
    r: &mut vk_denoise::render::RealtimeRenderer,
    signal: vk_denoise::render::Signal,
) -> vk_denoise::image_io::RgbImage {
    let (w, h) = (r.settings().width, r.settings().height);
    let px = r.read(signal).expect("read the signal back");
    vk_denoise::image_io::RgbImage::new(w, h, px.iter().map(|p| [p[0], p[1], p[2]]).collect())
        .expect("a whole image")
}

/// Renders `scene` in reference mode with the unspecialised pipelines
/// (`SceneFeatures::ALL`): every case of a test binary then shares one
/// compile instead of one per feature mix, which on lavapipe's cold cache
/// (CI) is most of a small case's time. `tests/suite/specialization.rs` shows the
/// specialised pipelines render the same image.
pub fn render_unspecialised(
    ctx: &Arc<GpuContext>,
    scene: &vk_denoise::scene::Scene,
    settings: &vk_denoise::render::RenderSettings,
) -> vk_denoise::render::RenderOutput {
    use vk_denoise::render::{GpuScene, Kernel, ReferenceRenderer, SceneFeatures};
    let mut gpu_scene = GpuScene::new(ctx.clone(), scene).expect("scene upload");
    gpu_scene.features = SceneFeatures::ALL;
    ReferenceRenderer::new(ctx.clone(), Arc::new(gpu_scene), None)
        .and_then(|mut r| r.render(settings, Kernel::PathTrace, &mut |_, _| {}))
        .expect("render")
}

/// KHR_materials_anisotropy's GGX lobe written out (no GLSL), for the tests'
/// closed-form checks: D(h) G1(v) G1(l) / (4 n.v n.l), Fresnel left out, for
/// directions in the lobe's frame (t = +x, b = +y, n = +z) with roughness
/// `at` along t and `ab` along b; separable Smith G1 with the projected
/// roughness sqrt(at² x_t² + ab² x_b²).
pub fn anisotropic_ggx(v: glam::DVec3, l: glam::DVec3, at: f64, ab: f64) -> f64 {
    let g1 = |x: glam::DVec3| {
        2.0 * x.z / (x.z + ((at * x.x).powi(2) + (ab * x.y).powi(2) + x.z * x.z).sqrt())
    };
    let h = (v + l).normalize();
    let q = glam::DVec3::new(h.x / at, h.y / ab, h.z);
    let d = 1.0 / (std::f64::consts::PI * at * ab * q.length_squared().powi(2));
    d * g1(v) * g1(l) / (4.0 * v.z * l.z)
}

/// The Cornell box with layered materials: the short block a thin-walled,
/// slightly rough transmitter (KHR_materials_transmission, no volume), a
/// refracting, absorbing glass ball on it (transmission + KHR_materials_volume),
/// and the tall block a red diffuse under a smooth clearcoat.
pub fn layered_cornell_box() -> vk_denoise::scene::Scene {
    use glam::{Mat4, Vec3};
    use vk_denoise::scene::{procedural, Clearcoat, Instance, Material, Volume};
    let mut scene = vk_denoise::scene::cornell::cornell_box();
    scene.name = "Cornell box (transmissive block, glass ball, coated block)".into();
    let material = |scene: &mut vk_denoise::scene::Scene, m: Material| {
        scene.materials.push(m);
        scene.materials.len() as u32 - 1
    };
    let thin = material(
        &mut scene,
        Material {
            transmission: 1.0,
            roughness: 0.25,
            ..Material::diffuse("thin-walled transmitter", Vec3::new(0.9, 0.85, 0.8))
        },
    );
    let glass = material(
        &mut scene,
        Material {
            transmission: 1.0,
            roughness: 0.0,
            volume: Some(Volume {
                thickness: 0.1,
                attenuation_color: Vec3::new(0.6, 0.8, 0.95),
                attenuation_distance: 0.1,
            }),
            ..Material::diffuse("glass", Vec3::ONE)
        },
    );
    let coated = material(
        &mut scene,
        Material {
            clearcoat: Clearcoat {
                factor: 1.0,
                roughness: 0.05,
                ..Default::default()
            },
            ..Material::diffuse("coated red", Vec3::new(0.6, 0.15, 0.12))
        },
    );
    for (mesh, m) in [("short_block", thin), ("tall_block", coated)] {
        let i = scene
            .meshes
            .iter()
            .position(|x| x.name == mesh)
            .expect(mesh);
        for p in &mut scene.meshes[i].primitives {
            p.material = m;
        }
    }
    scene
        .meshes
        .push(procedural::uv_sphere("glass ball", 0.06, 24, 48, glass));
    scene.instances.push(Instance {
        mesh: scene.meshes.len() - 1,
        transform: Mat4::from_translation(Vec3::new(0.186, 0.165 + 0.06, 0.1685)),
        name: "glass ball".into(),
        node: None,
    });
    scene
}

/// A PNG (8-bit sRGB) as linear RGB.
pub fn load_png(path: &std::path::Path) -> vk_denoise::image_io::RgbImage {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let pixels = img
        .pixels()
        .map(|p| std::array::from_fn(|i| vk_denoise::image_io::srgb_to_linear(p[i] as f32 / 255.0)))
        .collect();
    vk_denoise::image_io::RgbImage::new(img.width(), img.height(), pixels).expect("image")
}

/// A host's own command pool (on the context's queue family) and `count`
/// primary command buffers of it; the caller destroys the pool.
pub fn host_command_buffers(
    ctx: &GpuContext,
    count: u32,
) -> (vk::CommandPool, Vec<vk::CommandBuffer>) {
    let device = &ctx.device;
    let pool = unsafe {
        device.create_command_pool(
            &vk::CommandPoolCreateInfo::default()
                .queue_family_index(ctx.queue_family_index)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
            None,
        )
    }
    .expect("a command pool");
    let cmds = unsafe {
        device.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .command_buffer_count(count),
        )
    }
    .expect("command buffers");
    (pool, cmds)
}

/// The final picture of `frames` real-time frames, each copied into a target
/// image of its own by a host command buffer. `back_to_back`: every frame is
/// submitted at once, the host waiting only where the context's frames in
/// flight are all taken (the renderer waits for itself past them); otherwise
/// each frame is waited for before the next is recorded.
pub fn host_frames(
    ctx: &Arc<GpuContext>,
    settings: vk_denoise::render::RealtimeSettings,
    frames: usize,
    back_to_back: bool,
) -> Vec<Vec<u8>> {
    use vk_denoise::gpu::{graph::ImageState, Image};
    use vk_denoise::render::HostTarget;
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    let (w, h) = (settings.width, settings.height);
    let mut r = realtime_renderer(ctx, &scene, settings);
    let device = &ctx.device;
    let (pool, cmds) = host_command_buffers(ctx, frames as u32);
    let fences: Vec<vk::Fence> = (0..frames)
        .map(|_| unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }.unwrap())
        .collect();
    let extent = vk::Extent2D {
        width: w,
        height: h,
    };
    let targets: Vec<Image> = (0..frames)
        .map(|_| {
            Image::new(
                ctx,
                "host target",
                extent,
                vk::Format::R8G8B8A8_UNORM,
                // Storage too: an image's view needs a usage that views serve.
                vk::ImageUsageFlags::TRANSFER_DST
                    | vk::ImageUsageFlags::TRANSFER_SRC
                    | vk::ImageUsageFlags::STORAGE,
                1,
            )
            .unwrap()
        })
        .collect();
    let after = ImageState {
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        access: vk::AccessFlags::TRANSFER_READ,
        stage: vk::PipelineStageFlags::TRANSFER,
    };
    let fif = ctx.frames_in_flight() as usize;
    let wait = |i: usize, r: &mut vk_denoise::render::RealtimeRenderer| unsafe {
        device
            .wait_for_fences(&[fences[i]], true, u64::MAX)
            .unwrap();
        r.frame_completed().unwrap();
    };
    let mut waited = 0;
    for i in 0..frames {
        if back_to_back && i >= fif + waited {
            // The host's own frame loop: its oldest slot's fence.
            wait(waited, &mut r);
            waited += 1;
        }
        unsafe {
            device
                .begin_command_buffer(cmds[i], &vk::CommandBufferBeginInfo::default())
                .unwrap();
        }
        let target = HostTarget {
            image: &targets[i],
            before: ImageState {
                layout: vk::ImageLayout::UNDEFINED,
                access: vk::AccessFlags::empty(),
                stage: vk::PipelineStageFlags::TOP_OF_PIPE,
            },
            after,
        };
        r.record(cmds[i], &camera, Some(&target)).unwrap();
        unsafe {
            device.end_command_buffer(cmds[i]).unwrap();
            let c = [cmds[i]];
            let submit = [vk::SubmitInfo::default().command_buffers(&c)];
            device.queue_submit(ctx.queue, &submit, fences[i]).unwrap();
        }
        if !back_to_back {
            wait(i, &mut r);
            waited += 1;
        }
    }
    for i in waited..frames {
        wait(i, &mut r);
    }
    let pictures = targets
        .iter()
        .map(|t| {
            r.graph_mut().import_image(t, after);
            r.graph_mut().read_image(ctx, t, 4).unwrap()
        })
        .collect();
    drop(targets);
    drop(r);
    unsafe {
        for f in fences {
            device.destroy_fence(f, None);
        }
        device.destroy_command_pool(pool, None);
    }
    pictures
}
