#!/usr/bin/env python3
"""Where the built-in denoisers stand against an offline neural denoiser given the same samples.

Renders a scene in reference mode at a few sample counts (default 4 and 16 spp), denoises each image
with Intel Open Image Denoise (pyoidn, in the venv that ../shared/tools/setup_mitsuba.sh makes), once
from colour alone and once with albedo and normal guides, and scores every image with HDR-FLIP (NVIDIA's
flip-evaluator) and its mean against a converged reference: by default reference mode's own render at
--reference-spp, cached in --out, the same reference `vk-denoise accuracy` measures against. The
guides are the real-time G-buffer's base colour and normal averaged over 16 jittered frames (the
pixel's footprint, as the reference's box filter sees it).

Not a dependency of vk-denoise: a benchmark beside the accuracy report. Run it with the venv's Python:

  ~/.venv-mitsuba/bin/python scripts/bench-oidn.py --size 128 -- \\
      ../shared/scenes/DamagedHelmet/DamagedHelmet.glb \\
      --envmap ../shared/envmaps/royal_esplanade_1k.hdr --look-from 0,0,3 --look-at 0,0,0 --fov 45

Everything after `--` is passed to `vk-denoise render` (scene and camera). Prints one table row per
sample count: the raw image, OIDN on colour alone, OIDN with the guides.
"""
import argparse
import glob
import hashlib
import os
import subprocess
import sys

import flip_evaluator
import mitsuba as mi
import numpy as np
import pyoidn

mi.set_variant("scalar_rgb")


def load(path):
    bitmap = mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32)
    return np.array(bitmap, dtype=np.float32)


def load_rgba(path):
    return np.array(mi.Bitmap(path), dtype=np.float32)


def luminance(a):
    return a[..., 0] * 0.2126 + a[..., 1] * 0.7152 + a[..., 2] * 0.0722


def render(binary, scene_args, size, out, extra):
    cmd = [binary, "render", *scene_args, "--size", f"{size}x{size}", "-o", out, *extra]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def srgb_decode(c):
    return np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)


def decode_normals(p):
    """NRD's R10G10B10A2 normal packing (see shaders/include/nrd_encoding.glsl)."""
    t = 2.0 * p[..., 2] - 1.0
    n = np.stack([p[..., 0] - p[..., 1], p[..., 0] + p[..., 1] - 1.0, np.zeros_like(t)], -1)
    n[..., 2] = np.where(t >= 0.0, 1.0, -1.0) * (1.0 - np.abs(n[..., 0]) - np.abs(n[..., 1]))
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)


def guides(binary, scene_args, size, work):
    """Albedo and normal averaged over 16 jittered real-time frames (zero where the sky is seen)."""
    aov = os.path.join(work, "guides")
    render(binary, scene_args, size, os.path.join(work, "guides.exr"),
           ["--mode", "realtime", "--frames", "16", "--denoiser", "none", "--aov", aov])
    albedo = 0.0
    normal = 0.0
    for f in range(16):
        bm = load_rgba(os.path.join(aov, f"BASECOLOR_METALNESS_{f:04d}.exr"))
        nr = load_rgba(os.path.join(aov, f"IN_NORMAL_ROUGHNESS_{f:04d}.exr"))
        geometry = load_rgba(os.path.join(aov, f"DIRECT_LIGHTING_{f:04d}.exr"))[..., 3:4] > 0
        albedo = albedo + np.where(geometry, srgb_decode(bm[..., :3]), 0.0)
        normal = normal + np.where(geometry, decode_normals(nr), 0.0)
    albedo = np.clip(albedo / 16.0, 0.0, 1.0).astype(np.float32)
    normal = normal / np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-6)
    return albedo, normal.astype(np.float32)


def score(reference, image):
    _, flip, _ = flip_evaluator.evaluate(reference, image, "HDR")
    bias = luminance(image).mean() / luminance(reference).mean() - 1.0
    return f"{flip:.4f} ({bias * 100:+.2f} %)"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", default="target/release/vk-denoise")
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--spp", default="4,16", help="sample counts, comma-separated")
    parser.add_argument("--reference", help="converged EXR to score against (default: rendered)")
    parser.add_argument("--reference-spp", type=int, default=2048)
    parser.add_argument("--out", default="out/bench-oidn")
    parser.add_argument("scene", nargs=argparse.REMAINDER, help="-- then `render`'s scene options")
    args = parser.parse_args()
    scene_args = [a for a in args.scene if a != "--"]
    if not scene_args:
        parser.error("no scene: give `--` and then the scene and camera options of `render`")
    os.makedirs(args.out, exist_ok=True)
    key = hashlib.sha1(" ".join(scene_args + [str(args.size)]).encode()).hexdigest()[:12]
    work = os.path.join(args.out, key)
    os.makedirs(work, exist_ok=True)
    reference_path = args.reference
    if reference_path is None:
        reference_path = os.path.join(work, f"reference_{args.reference_spp}spp.exr")
        if not os.path.exists(reference_path):
            render(args.bin, scene_args, args.size, reference_path,
                   ["--mode", "reference", "--spp", str(args.reference_spp)])
    reference = load(reference_path)
    albedo, normal = guides(args.bin, scene_args, args.size, work)
    print(f"HDR-FLIP (frame mean off the reference) at {args.size}², reference {reference_path}")
    print("| spp | reference mode | OIDN, colour | OIDN, colour + albedo + normal |")
    print("| --- | --- | --- | --- |")
    for spp in [int(s) for s in args.spp.split(",")]:
        path = os.path.join(work, f"ref_mode_{spp}spp.exr")
        render(args.bin, scene_args, args.size, path, ["--mode", "reference", "--spp", str(spp)])
        noisy = load(path)
        alone = pyoidn.denoise(noisy, hdr=True)
        guided = pyoidn.denoise(noisy, albedo, normal, hdr=True)
        print(f"| {spp} | {score(reference, noisy)} | {score(reference, alone)} | {score(reference, guided)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
