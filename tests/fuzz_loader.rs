//! A fuzz harness for the glTF/GLB importer and the HDR/EXR environment-map
//! loader that runs on stable Rust: structure-aware mutation of authored and
//! shared scenes, each input run through import and CPU-side validation only
//! (no GPU), in a worker thread with a time limit, under an allocator that
//! refuses any single allocation over a cap.
//!
//! `cargo test --release --test fuzz_loader` runs a fixed-seed 20 000 inputs.
//! `FUZZ_INPUTS=1000000 cargo test --release --test fuzz_loader -- --nocapture`
//! is the long run (`FUZZ_SEED` picks another sequence, `FUZZ_REPLAY=N` runs
//! input N alone). Findings are written to `target/fuzz-findings/`; each one
//! fixed becomes a regression file under `assets/fuzz/regressions/`, which
//! `regression_files_give_typed_errors` loads on every run.
mod common;

use serde_json::{json, Value};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use vk_denoise::scene::{load_gltf_from_bytes, EnvMap, SceneError};

/// No single allocation may exceed this: the largest environment map
/// accepted is 16384 × 8192 RGBA f32 (2 GiB); everything else is far below.
const ALLOC_CAP: usize = (2 << 30) + (256 << 20);
/// An input taking longer than this is a hang.
const TIME_LIMIT: Duration = Duration::from_secs(2);

/// The input being run, for the over-cap message (allocation-free to print).
static CURRENT_INPUT: AtomicU64 = AtomicU64::new(u64::MAX);

struct CappedAllocator;

unsafe impl GlobalAlloc for CappedAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_CAP {
            over_cap(layout.size());
            return std::ptr::null_mut();
        }
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_CAP {
            over_cap(layout.size());
            return std::ptr::null_mut();
        }
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > ALLOC_CAP {
            over_cap(new_size);
            return std::ptr::null_mut();
        }
        System.realloc(ptr, layout, new_size)
    }
}

/// Says which input asked for how much, without allocating (the process
/// aborts right after, in `handle_alloc_error`).
fn over_cap(size: usize) {
    use std::io::Write;
    let mut buf = [0u8; 160];
    let mut cursor = std::io::Cursor::new(&mut buf[..]);
    let _ = writeln!(
        cursor,
        "fuzz_loader: input {} asked for {size} bytes in one allocation (cap {ALLOC_CAP}); replay it with FUZZ_REPLAY",
        CURRENT_INPUT.load(Ordering::SeqCst)
    );
    let n = cursor.position() as usize;
    let _ = std::io::stderr().write_all(&buf[..n]);
}

#[global_allocator]
static GLOBAL: CappedAllocator = CappedAllocator;

/// SplitMix64: small, fast and the same everywhere, so a seed names a run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

/// One seed: glTF JSON with an optional binary chunk (packed as GLB), or an
/// environment map's bytes.
#[derive(Clone)]
enum Seed {
    Gltf {
        name: String,
        json: Value,
        bin: Option<Vec<u8>>,
    },
    EnvMap {
        name: String,
        bytes: Vec<u8>,
    },
}

/// What one input is: bytes and the file name the loader is told (its
/// extension picks the env-map format).
struct Input {
    bytes: Vec<u8>,
    file_name: String,
    env_map: bool,
}

fn pack(json: &Value, bin: Option<&[u8]>) -> Vec<u8> {
    let text = serde_json::to_string(json).unwrap_or_default();
    match bin {
        Some(b) => common::glb(&text, b),
        None => text.into_bytes(),
    }
}

fn push_f32s(bin: &mut Vec<u8>, values: &[f32]) -> (usize, usize) {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let start = bin.len();
    for v in values {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    (start, bin.len() - start)
}

fn push_bytes(bin: &mut Vec<u8>, bytes: &[u8]) -> (usize, usize) {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let start = bin.len();
    bin.extend_from_slice(bytes);
    (start, bytes.len())
}

fn tiny_png() -> Vec<u8> {
    let img = image::RgbaImage::from_fn(4, 4, |x, y| {
        image::Rgba([
            (x * 60) as u8,
            (y * 60) as u8,
            128,
            if x == 0 { 0 } else { 255 },
        ])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .expect("encode a PNG");
    out.into_inner()
}

/// A GLB that uses most of what the importer reads: normals, UVs, tangents,
/// u16 indices, a sparse accessor, an embedded PNG with a sampler and a
/// texture transform, punctual lights of all three kinds, a perspective
/// camera, a node hierarchy and a translation animation.
fn authored_full_scene() -> Seed {
    let mut bin = Vec::new();
    let pos = push_f32s(
        &mut bin,
        &[-1., -1., 0., 1., -1., 0., 1., 1., 0., -1., 1., 0.],
    );
    let nrm = push_f32s(&mut bin, &[0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1.]);
    let uv = push_f32s(&mut bin, &[0., 1., 1., 1., 1., 0., 0., 0.]);
    let tan = push_f32s(
        &mut bin,
        &[
            1., 0., 0., 1., 1., 0., 0., 1., 1., 0., 0., 1., 1., 0., 0., 1.,
        ],
    );
    let idx_bytes: Vec<u8> = [0u16, 1, 2, 0, 2, 3]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let idx = push_bytes(&mut bin, &idx_bytes);
    let sparse_idx = push_bytes(&mut bin, &[2u8, 0, 0, 0]);
    let sparse_val = push_f32s(&mut bin, &[1.0, 1.0, 0.25]);
    let times = push_f32s(&mut bin, &[0.0, 1.0]);
    let moves = push_f32s(&mut bin, &[0., 0., 0., 0., 0.5, 0.]);
    let png = push_bytes(&mut bin, &tiny_png());
    let view = |(o, l): (usize, usize)| json!({"buffer": 0, "byteOffset": o, "byteLength": l});
    let json = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_texture_transform",
                           "KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 3]}],
        "nodes": [
            {"name": "root", "children": [1, 2], "translation": [0, 0, -1]},
            {"name": "quad", "mesh": 0, "rotation": [0, 0, 0, 1], "scale": [1, 1, 1]},
            {"name": "lamp", "extensions": {"KHR_lights_punctual": {"light": 1}},
             "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,1,2,1]},
            {"name": "eye", "camera": 0, "translation": [0, 0, 3],
             "children": [4]},
            {"name": "sun", "extensions": {"KHR_lights_punctual": {"light": 0}}},
        ],
        "cameras": [{"type": "perspective", "name": "main",
                     "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.01, "zfar": 100}}],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "color": [1, 0.9, 0.8], "intensity": 3},
            {"type": "spot", "intensity": 20, "range": 10,
             "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
            {"type": "point", "intensity": 5},
        ]}},
        "meshes": [{"name": "quad", "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "TANGENT": 3},
            "indices": 4, "material": 0, "mode": 4}]}],
        "materials": [{
            "name": "textured",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.8, 0.7, 0.6, 1.0],
                "baseColorTexture": {"index": 0, "texCoord": 0,
                    "extensions": {"KHR_texture_transform": {"offset": [0.1, 0.2], "rotation": 0.3, "scale": [2, 2]}}},
                "metallicFactor": 0.3, "roughnessFactor": 0.6,
                "metallicRoughnessTexture": {"index": 0}
            },
            "normalTexture": {"index": 0, "scale": 0.5},
            "emissiveFactor": [0.1, 0.1, 0.1],
            "emissiveTexture": {"index": 0},
            "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true,
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4},
                           "KHR_materials_specular": {"specularFactor": 0.7, "specularColorFactor": [1, 0.9, 0.9]}}
        }],
        "textures": [{"sampler": 0, "source": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33648, "wrapT": 33071}],
        "images": [{"bufferView": 9, "mimeType": "image/png", "name": "checker"}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}],
                        "samplers": [{"input": 5, "output": 6, "interpolation": "LINEAR"}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0.25],
             "sparse": {"count": 1, "indices": {"bufferView": 7, "componentType": 5125},
                        "values": {"bufferView": 8}}},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": 5, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": 6, "componentType": 5126, "count": 2, "type": "VEC3"},
        ],
        "bufferViews": [view(pos), view(nrm), view(uv), view(tan), view(idx),
                        view(times), view(moves), view(sparse_idx), view(sparse_val), view(png)],
        "buffers": [{"byteLength": bin.len()}],
    });
    Seed::Gltf {
        name: "authored_full.glb".into(),
        json,
        bin: Some(bin),
    }
}

/// A .gltf whose buffer is a base64 data URI, with no binary chunk.
fn authored_data_uri_scene() -> Seed {
    use base64::Engine;
    let bin = common::triangle_bin(common::UNIT_TRIANGLE, [0, 1, 2]);
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let text = common::triangle_json(Some(&uri), "", common::PLAIN_MATERIAL);
    Seed::Gltf {
        name: "authored_data_uri.gltf".into(),
        json: serde_json::from_str(&text).expect("authored JSON parses"),
        bin: None,
    }
}

fn authored_env_maps() -> Vec<Seed> {
    let (w, h) = (8usize, 4usize);
    let texel = |x: usize, y: usize| {
        [
            x as f32 * 0.5,
            y as f32 * 2.0,
            if x == 3 { 5e4 } else { 0.1 },
        ]
    };
    let mut hdr = Vec::new();
    let pixels: Vec<image::Rgb<f32>> = (0..w * h)
        .map(|i| image::Rgb(texel(i % w, i / w)))
        .collect();
    image::codecs::hdr::HdrEncoder::new(&mut hdr)
        .encode(&pixels, w, h)
        .expect("encode HDR");
    let img = vk_denoise::image_io::RgbImage::new(
        w as u32,
        h as u32,
        (0..w * h).map(|i| texel(i % w, i / w)).collect(),
    )
    .expect("an image");
    // One folder per call: tests build their seeds concurrently.
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let dir = common::temp_dir(&format!(
        "fuzz-seed-exr-{}",
        CALLS.fetch_add(1, Ordering::SeqCst)
    ));
    let exr_path = dir.join("env.exr");
    vk_denoise::image_io::write_exr(&exr_path, &img).expect("write EXR");
    let exr = std::fs::read(&exr_path).expect("read EXR back");
    vec![
        Seed::EnvMap {
            name: "env.hdr".into(),
            bytes: hdr,
        },
        Seed::EnvMap {
            name: "env.exr".into(),
            bytes: exr,
        },
    ]
}

/// Splits a GLB into its JSON and binary chunk.
fn unpack_glb(bytes: &[u8]) -> Option<(Value, Option<Vec<u8>>)> {
    let u32_at = |o: usize| -> Option<usize> {
        Some(u32::from_le_bytes(bytes.get(o..o + 4)?.try_into().ok()?) as usize)
    };
    let json_len = u32_at(12)?;
    let json: Value = serde_json::from_slice(bytes.get(20..20 + json_len)?).ok()?;
    let bin_at = 20 + json_len;
    let bin =
        u32_at(bin_at).and_then(|l| bytes.get(bin_at + 8..bin_at + 8 + l).map(<[u8]>::to_vec));
    Some((json, bin))
}

/// The seeds: authored here, plus the small shared Khronos samples and the
/// shared Cornell box (its external .bin inlined as a GLB chunk) when
/// `../shared` is present.
fn seeds() -> Vec<Seed> {
    let mut seeds = vec![authored_full_scene(), authored_data_uri_scene()];
    seeds.extend(authored_env_maps());
    if let Some(shared) = common::shared_dir() {
        for name in [
            "Box/Box.glb",
            "EmissiveStrengthTest/EmissiveStrengthTest.glb",
        ] {
            if let Some((json, bin)) = std::fs::read(shared.join("scenes").join(name))
                .ok()
                .and_then(|b| unpack_glb(&b))
            {
                seeds.push(Seed::Gltf {
                    name: name.rsplit('/').next().unwrap_or(name).into(),
                    json,
                    bin,
                });
            }
        }
        let cornell = shared.join("scenes/CornellBox");
        if let (Ok(text), Ok(bin)) = (
            std::fs::read_to_string(cornell.join("cornell_box.gltf")),
            std::fs::read(cornell.join("cornell_box.bin")),
        ) {
            if let Ok(mut json) = serde_json::from_str::<Value>(&text) {
                if let Some(b) = json.pointer_mut("/buffers/0") {
                    if let Some(o) = b.as_object_mut() {
                        o.remove("uri");
                    }
                }
                seeds.push(Seed::Gltf {
                    name: "cornell_box.glb".into(),
                    json,
                    bin: Some(bin),
                });
            }
        }
    }
    seeds
}

/// Numbers that break arithmetic; `NAN_SENTINEL` is written out as `NaN`
/// (not JSON, which is the point: the parser must refuse it cleanly).
const NAN_SENTINEL: f64 = 1234567.890625;
const HOSTILE_NUMBERS: &[f64] = &[
    0.0,
    -1.0,
    1.0,
    2147483648.0,
    4294967296.0,
    4294967295.0,
    -2147483648.0,
    1e308,
    3.5e38,
    -3.5e38,
    1e-45,
    0.5,
    65536.0,
    NAN_SENTINEL,
];
const HOSTILE_STRINGS: &[&str] = &[
    "",
    "POSITION",
    "TEXCOORD_4294967296",
    "_",
    "JOINTS_0",
    "image/png",
    "image/bogus",
    "data:",
    "data:application/octet-stream;base64,",
    "data:application/octet-stream;base64,!!!!",
    "../../../../etc/passwd",
    "http://example.com/x.bin",
    "%ZZ%",
    "MASK",
    "STEP",
    "CUBICSPLINE",
    "weights",
];

/// Walks to a random value in the tree (each level stops with some chance).
fn random_path(v: &Value, rng: &mut Rng) -> Vec<PathStep> {
    let mut path = Vec::new();
    let mut cur = v;
    loop {
        let next = match cur {
            Value::Object(m) if !m.is_empty() && (path.is_empty() || rng.chance(80)) => {
                let k = m
                    .keys()
                    .nth(rng.below(m.len()))
                    .cloned()
                    .unwrap_or_default();
                let child = &m[&k];
                path.push(PathStep::Key(k));
                child
            }
            Value::Array(a) if !a.is_empty() && rng.chance(80) => {
                let i = rng.below(a.len());
                path.push(PathStep::Index(i));
                &a[i]
            }
            _ => break,
        };
        cur = next;
    }
    path
}

#[derive(Clone)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn get_mut<'a>(v: &'a mut Value, path: &[PathStep]) -> Option<&'a mut Value> {
    let mut cur = v;
    for step in path {
        cur = match step {
            PathStep::Key(k) => cur.get_mut(k.as_str())?,
            PathStep::Index(i) => cur.get_mut(*i)?,
        };
    }
    Some(cur)
}

fn get<'a>(v: &'a Value, path: &[PathStep]) -> Option<&'a Value> {
    let mut cur = v;
    for step in path {
        cur = match step {
            PathStep::Key(k) => cur.get(k.as_str())?,
            PathStep::Index(i) => cur.get(*i)?,
        };
    }
    Some(cur)
}

/// One structural change to the JSON tree.
fn mutate_json(root: &mut Value, rng: &mut Rng) {
    let path = random_path(root, rng);
    let donor_path = random_path(root, rng);
    let donor = get(root, &donor_path).cloned().unwrap_or(Value::Null);
    let Some(target) = get_mut(root, &path) else {
        return;
    };
    match rng.below(10) {
        0..=2 => {
            // Numbers are where most checks live: indices, counts, offsets.
            let n = HOSTILE_NUMBERS[rng.below(HOSTILE_NUMBERS.len())];
            *target = match target {
                Value::Array(a) if !a.is_empty() => {
                    let mut a = a.clone();
                    let i = rng.below(a.len());
                    a[i] = json!(n);
                    Value::Array(a)
                }
                _ => json!(n),
            };
        }
        3 => {
            let s = if rng.chance(10) {
                "A".repeat(1 << 20)
            } else {
                HOSTILE_STRINGS[rng.below(HOSTILE_STRINGS.len())].to_string()
            };
            *target = Value::String(s);
        }
        4 => {
            // Delete a key or an element.
            match target {
                Value::Object(m) if !m.is_empty() => {
                    let k = m
                        .keys()
                        .nth(rng.below(m.len()))
                        .cloned()
                        .unwrap_or_default();
                    m.remove(&k);
                }
                Value::Array(a) if !a.is_empty() => {
                    let i = rng.below(a.len());
                    a.remove(i);
                }
                _ => *target = Value::Null,
            }
        }
        5 => {
            // Duplicate an element (a second scene, a repeated child).
            if let Value::Array(a) = target {
                if let Some(x) = a.get(rng.below(a.len())).cloned() {
                    a.push(x);
                }
            }
        }
        6 => {
            // Deep nesting.
            let depth = [8, 64, 200, 5000][rng.below(4)];
            // Built by hand: json! would re-serialise the subtree at every level.
            let mut v = std::mem::take(target);
            for _ in 0..depth {
                v = if rng.chance(50) {
                    Value::Array(vec![v])
                } else {
                    let mut m = serde_json::Map::new();
                    m.insert("x".into(), v);
                    Value::Object(m)
                };
            }
            *target = v;
        }
        7 => {
            // Another type where one is expected.
            *target = match rng.below(5) {
                0 => Value::Null,
                1 => json!({}),
                2 => json!([]),
                3 => json!(true),
                _ => json!("0"),
            };
        }
        8 => *target = donor,
        _ => {
            // Out-of-range index: one past the end, or huge.
            if let Value::Number(n) = target {
                let base = n.as_u64().unwrap_or(0);
                *target = json!(base + 1 + rng.below(3) as u64);
            }
        }
    }
}

/// Byte-level damage: flips, interesting bytes, deletions, insertions,
/// duplicated ranges, truncation.
fn mutate_bytes(bytes: &mut Vec<u8>, rng: &mut Rng) {
    if bytes.is_empty() {
        bytes.push(rng.next() as u8);
        return;
    }
    let at = rng.below(bytes.len());
    match rng.below(7) {
        0 => bytes[at] ^= 1 << rng.below(8),
        1 => bytes[at] = [0u8, 0xff, 0x7f, 0x80, b'"', b'{', b'-'][rng.below(7)],
        2 => {
            let n = (1 + rng.below(16)).min(bytes.len() - at);
            bytes.drain(at..at + n);
        }
        3 => {
            let n = 1 + rng.below(16);
            let ins: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            bytes.splice(at..at, ins);
        }
        4 => {
            let n = (1 + rng.below(64)).min(bytes.len() - at);
            let chunk = bytes[at..at + n].to_vec();
            let to = rng.below(bytes.len());
            bytes.splice(to..to, chunk);
        }
        5 => bytes.truncate(at),
        _ => {
            // A little-endian u32 field set to an extreme (GLB lengths, header sizes).
            let v = [0u32, 1, 0xffff_ffff, 0x8000_0000, 0x7fff_ffff][rng.below(5)];
            let at = at & !3;
            if at + 4 <= bytes.len() {
                bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
    }
}

/// Chunk-level splices between seeds: another seed's binary chunk, a
/// truncated or grown chunk, a missing chunk.
fn mutate_chunk(bin: &mut Option<Vec<u8>>, other: Option<&[u8]>, rng: &mut Rng) {
    match rng.below(4) {
        0 => *bin = other.map(<[u8]>::to_vec),
        1 => {
            if let Some(b) = bin {
                let n = rng.below(b.len() + 1);
                b.truncate(n);
            }
        }
        2 => {
            if let Some(b) = bin {
                let extra = rng.below(4096);
                b.extend((0..extra).map(|i| i as u8));
            }
        }
        _ => *bin = None,
    }
}

fn make_input(seeds: &[Seed], seed: u64, index: u64) -> Input {
    let mut rng = Rng(seed ^ index.wrapping_mul(0xa076_1d64_78bd_642f));
    let s = &seeds[rng.below(seeds.len())];
    let rounds = 1 + rng.below(3);
    match s {
        Seed::EnvMap { name, bytes } => {
            let mut bytes = bytes.clone();
            for _ in 0..rounds {
                if name.ends_with(".hdr") && rng.chance(30) {
                    // The text header: its size line is what allocation follows.
                    let text = String::from_utf8_lossy(&bytes).into_owned();
                    let sizes = [
                        "-Y 4 +X 8",
                        "-Y 0 +X 8",
                        "-Y 100000 +X 100000",
                        "-Y 4 +X -8",
                        "+Y 4 -X 8",
                        "-Y 4294967295 +X 2",
                    ];
                    bytes = text
                        .replacen("-Y 4 +X 8", sizes[rng.below(sizes.len())], 1)
                        .into_bytes();
                } else {
                    mutate_bytes(&mut bytes, &mut rng);
                }
            }
            Input {
                bytes,
                file_name: name.clone(),
                env_map: true,
            }
        }
        Seed::Gltf { name, json, bin } => {
            let mut json = json.clone();
            let mut bin = bin.clone();
            let mut byte_rounds = 0;
            for _ in 0..rounds {
                match rng.below(10) {
                    0..=5 => mutate_json(&mut json, &mut rng),
                    6 => {
                        let other = match &seeds[rng.below(seeds.len())] {
                            Seed::Gltf { bin, .. } => bin.clone(),
                            Seed::EnvMap { bytes, .. } => Some(bytes.clone()),
                        };
                        mutate_chunk(&mut bin, other.as_deref(), &mut rng)
                    }
                    _ => byte_rounds += 1,
                }
            }
            let mut bytes = pack(&json, bin.as_deref());
            let nan = format!("{NAN_SENTINEL}");
            if let Some(p) = find(&bytes, nan.as_bytes()) {
                bytes.splice(p..p + nan.len(), b"NaN".iter().copied());
            }
            for _ in 0..byte_rounds {
                mutate_bytes(&mut bytes, &mut rng);
            }
            Input {
                bytes,
                file_name: name.clone(),
                env_map: false,
            }
        }
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

#[derive(Debug)]
enum Outcome {
    Loaded,
    Refused,
    /// A panic (contained by the loader or caught here): always a bug.
    Panic(String),
}

/// Import, then what a renderer does with a scene before the GPU sees it.
fn run_input(input: &Input, dir: &Path) -> Outcome {
    let path = dir.join(&input.file_name);
    let result = std::panic::catch_unwind(|| {
        if input.env_map {
            return match EnvMap::from_bytes(&input.bytes, &path) {
                Ok(env) => {
                    let _ = env.importance();
                    Outcome::Loaded
                }
                Err(_) => Outcome::Refused,
            };
        }
        match load_gltf_from_bytes(&input.bytes, &path) {
            Ok(scene) => {
                let _ = scene.summary();
                let _ = scene.content_hash();
                let _ = scene.camera(None);
                let _ = scene.bounds();
                for t in [0.0, 0.5, 1e9, -1.0] {
                    let _ = scene.instance_transforms_at(t);
                }
                Outcome::Loaded
            }
            Err(SceneError::ReaderPanic { reason, .. }) => Outcome::Panic(reason),
            Err(_) => Outcome::Refused,
        }
    });
    result.unwrap_or_else(|p| {
        Outcome::Panic(
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default(),
        )
    })
}

struct Worker {
    jobs: mpsc::Sender<(u64, Input)>,
    results: mpsc::Receiver<(u64, Outcome)>,
}

fn spawn_worker(dir: PathBuf) -> Worker {
    let (jobs, job_rx) = mpsc::channel::<(u64, Input)>();
    let (result_tx, results) = mpsc::channel();
    std::thread::spawn(move || {
        for (i, input) in job_rx {
            CURRENT_INPUT.store(i, Ordering::SeqCst);
            let outcome = run_input(&input, &dir);
            if result_tx.send((i, outcome)).is_err() {
                break;
            }
        }
    });
    Worker { jobs, results }
}

fn env_u64(name: &str) -> Option<u64> {
    let v = std::env::var(name).ok()?;
    let v = v.trim();
    match v.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16).ok(),
        None => v.parse().ok(),
    }
}

#[test]
fn fuzzed_inputs_never_panic_hang_or_overallocate() {
    let inputs = env_u64("FUZZ_INPUTS").unwrap_or(20_000);
    let seed = env_u64("FUZZ_SEED").unwrap_or(0x5eed_f022);
    let seeds = seeds();
    // Relative URIs resolve in an empty folder: nothing outside it is read.
    let dir = common::temp_dir("fuzz-loader");
    let findings_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-findings");
    let range: Vec<u64> = match env_u64("FUZZ_REPLAY") {
        Some(i) => vec![i],
        None => (0..inputs).collect(),
    };
    // The loader's own panic messages would drown the summary; outcomes say
    // it. A replay keeps them, with the backtrace under RUST_BACKTRACE=1.
    let replay = range.len() == 1;
    if !replay {
        std::panic::set_hook(Box::new(|_| {}));
    }
    let mut worker = spawn_worker(dir.clone());
    let (mut loaded, mut refused, mut slowest) = (0u64, 0u64, (Duration::ZERO, 0u64));
    let mut findings: Vec<String> = Vec::new();
    let start = Instant::now();
    let mut generating = Duration::ZERO;
    for &i in &range {
        let g0 = Instant::now();
        let input = make_input(&seeds, seed, i);
        generating += g0.elapsed();
        let (bytes, file_name) = (input.bytes.clone(), input.file_name.clone());
        let t0 = Instant::now();
        let sent = worker.jobs.send((i, input)).is_ok();
        let outcome = if sent {
            worker.results.recv_timeout(TIME_LIMIT).map(|(_, o)| o)
        } else {
            Err(mpsc::RecvTimeoutError::Disconnected)
        };
        let took = t0.elapsed();
        if took > slowest.0 {
            slowest = (took, i);
        }
        let finding = match outcome {
            Ok(Outcome::Loaded) => {
                loaded += 1;
                None
            }
            Ok(Outcome::Refused) => {
                refused += 1;
                None
            }
            Ok(Outcome::Panic(msg)) => Some(("panic", msg)),
            Err(_) => {
                // The stuck worker is abandoned; a fresh one takes the rest.
                worker = spawn_worker(dir.clone());
                Some(("hang", format!("no answer after {TIME_LIMIT:?}")))
            }
        };
        if let Some((kind, msg)) = finding {
            let _ = std::fs::create_dir_all(&findings_dir);
            let out = findings_dir.join(format!("{kind}-{seed:x}-{i}-{file_name}"));
            let _ = std::fs::write(&out, &bytes);
            findings.push(format!("input {i} ({kind}): {msg} -> {}", out.display()));
        }
    }
    if !replay {
        let _ = std::panic::take_hook();
    }
    eprintln!(
        "fuzz_loader: {} inputs from {} seeds (seed {seed:#x}) in {:.1} s ({:.1} s making inputs): {loaded} loaded, {refused} refused with a typed error, {} findings; slowest input {} took {:.0} ms",
        range.len(),
        seeds.len(),
        start.elapsed().as_secs_f64(),
        generating.as_secs_f64(),
        findings.len(),
        slowest.1,
        slowest.0.as_secs_f64() * 1e3
    );
    assert!(
        findings.is_empty(),
        "the loaders panicked or hung on {} input(s):\n{}",
        findings.len(),
        findings.join("\n")
    );
    // A fuzzer that never gets past the parser tests little.
    if range.len() >= 1000 {
        assert!(
            loaded * 20 >= range.len() as u64,
            "only {loaded} of {} mutated inputs loaded: the mutations are too destructive to reach the importer's checks",
            range.len()
        );
    }
}

#[test]
fn regression_files_give_typed_errors() {
    let dir = common::assets_dir().join("fuzz/regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("assets/fuzz/regressions exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e != "md"))
        .collect();
    files.sort();
    assert!(
        !files.is_empty(),
        "no regression files in {}",
        dir.display()
    );
    for f in &files {
        let bytes = std::fs::read(f).expect("read a regression file");
        let is_env = f.extension().is_some_and(|e| e == "hdr" || e == "exr");
        let outcome = run_input(
            &Input {
                bytes,
                file_name: f
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                env_map: is_env,
            },
            &dir,
        );
        // `loads_*` files are valid enough to import (with a warning); the
        // rest must be refused with a typed error. None may panic.
        let should_load = f
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("loads_"));
        let expected = if should_load {
            "a scene"
        } else {
            "a typed error"
        };
        assert!(
            matches!(
                (&outcome, should_load),
                (Outcome::Loaded, true) | (Outcome::Refused, false)
            ),
            "{}: expected {expected}, got {outcome:?}",
            f.display()
        );
        // The error names the problem.
        if !is_env && !should_load {
            let err = vk_denoise::scene::load_gltf(f).expect_err("refused");
            eprintln!(
                "{}: {err}",
                f.file_name().unwrap_or_default().to_string_lossy()
            );
        }
    }
}

#[test]
fn every_seed_loads_unmutated() {
    let dir = common::temp_dir("fuzz-seeds");
    for s in seeds() {
        let (input, name) = match &s {
            Seed::Gltf { name, json, bin } => (
                Input {
                    bytes: pack(json, bin.as_deref()),
                    file_name: name.clone(),
                    env_map: false,
                },
                name,
            ),
            Seed::EnvMap { name, bytes } => (
                Input {
                    bytes: bytes.clone(),
                    file_name: name.clone(),
                    env_map: true,
                },
                name,
            ),
        };
        if input.env_map {
            if let Err(e) = EnvMap::from_bytes(&input.bytes, &dir.join(name)) {
                panic!("seed {name} does not load: {e}");
            }
        } else if let Err(e) = load_gltf_from_bytes(&input.bytes, &dir.join(name)) {
            panic!("seed {name} does not load: {e}");
        }
    }
}
