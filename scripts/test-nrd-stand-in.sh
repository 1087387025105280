#!/bin/bash
# The NRD backend end to end, without NRD: builds the stand-in libNRD of
# nrd-sys/stand-in (NRD 4.17's C ABI, our own small denoiser), links
# vk-denoise against it through NRD_LIB_DIR exactly as a user links a real
# NRD build, and runs tests/nrd_stand_in.rs against it (settings, bindings,
# pools, error paths, `render --denoiser nrd` under validation).
# The next ordinary `cargo build`/`cargo test` builds vk-denoise without NRD
# again (nrd-sys's build script reruns when NRD_LIB_DIR changes), which is why
# the README's test command runs this first.
set -euo pipefail
cd "$(dirname "$0")/.."
# The stand-in is its own workspace; built without NRD_LIB_DIR (its nrd-sys
# dependency supplies only the ABI's types).
env -u NRD_LIB_DIR -u NRD_DIR cargo build --release \
  --manifest-path nrd-sys/stand-in/Cargo.toml --target-dir target/nrd-stand-in
NRD_LIB_DIR="$PWD/target/nrd-stand-in/release" cargo test --release --test nrd_stand_in
echo "nrd stand-in: the NRD backend ran against NRD 4.17's ABI"
