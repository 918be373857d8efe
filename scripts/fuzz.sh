#!/usr/bin/env bash
# Fuzzes the shape readers (JSON, OBJ, SVG) and the scene reader with cargo-fuzz (nightly
# toolchain; `cargo install cargo-fuzz` once) for SECONDS each, from a corpus seeded with the
# files in assets/. Crashes land in fuzz/artifacts/TARGET/.
# usage: scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds=${1:-60}
for target in shape_json shape_obj shape_svg scene; do
  corpus="corpus/$target"
  mkdir -p "$corpus"
  case $target in
    shape_json) cp ../assets/shapes/*.json "$corpus/" ;;
    shape_obj) cp ../assets/shapes/*.obj "$corpus/" ;;
    shape_svg) cp ../assets/shapes/*.svg "$corpus/" ;;
    scene) cp ../assets/scenes/*.json "$corpus/" ;;
  esac
  cargo +nightly fuzz run "$target" "$corpus" -- -max_total_time="$seconds" -max_len=65536
done
