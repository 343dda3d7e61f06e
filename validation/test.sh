#!/usr/bin/env bash
# Install what the tests need and run them all. Used by the README and by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust (https://rustup.rs) first" >&2
  exit 1
fi
rustup component add rustfmt clippy >/dev/null 2>&1 || true

echo "== peers (LAMMPS BPM venv, Debian LAMMPS and LIGGGHTS): the cross-code tests need them"
./validation/setup.sh

echo "== format and lints"
cargo fmt --all -- --check
cargo clippy --release --all-targets -- -D warnings

echo "== tests (release build: the physics tests integrate many steps)"
cargo test --release
