#!/bin/bash
# The static checks CI runs after the tests: formatting, clippy on every
# target (examples and tests included) and on the library without its
# default features, with warnings denied, and the API
# documentation with rustdoc's warnings denied (broken intra-doc links).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
# The stand-in libNRD is its own workspace (scripts/test-nrd-stand-in.sh).
cargo fmt --manifest-path nrd-sys/stand-in/Cargo.toml -- --check
env -u NRD_LIB_DIR -u NRD_DIR cargo clippy --release --manifest-path nrd-sys/stand-in/Cargo.toml \
  --target-dir target/nrd-stand-in -- -D warnings
cargo clippy --release --workspace --all-targets -- -D warnings
# The library as an engine takes it (no binary, report, viewer or self-tests).
cargo clippy --release --lib --no-default-features -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps
echo "lint: fmt, clippy and rustdoc clean"
