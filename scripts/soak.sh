#!/usr/bin/env bash
# A soak of the release `bdh project` over N cases of the random-scene corpus (seed SEED):
# every case must end without a panic or a time-out (TIMEOUT seconds), every exit 0 must have
# `certificate.bounds_hold` true in its report, and every exported mesh must pass the
# independent per-triangle check of scripts/objcheck.py (no flipped triangle, interior angle
# sums 2π). Prints one line per failure and a summary; exits 1 when anything failed.
# usage: scripts/soak.sh N [SEED] [TIMEOUT]
set -uo pipefail
cd "$(dirname "$0")/.."
n=${1:?usage: scripts/soak.sh N [SEED] [TIMEOUT]}
seed=${2:-1}
limit=${3:-300}
bdh=${BDH:-target/release/bdh}
[ -x "$bdh" ] || cargo build --release --bin bdh
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bdh" corpus generate --seed "$seed" --n "$n" --out "$dir/scenes" > /dev/null || exit 1
declare -A codes
failures=0
start=$(date +%s)
for scene in "$dir"/scenes/[0-9]*.json; do
  name=$(basename "$scene" .json)
  out="$dir/out"
  mkdir -p "$out"
  timeout "$limit" "$bdh" project "$scene" --source-out "$out/src.obj" --out "$out/dst.obj" \
    --report "$out/report.json" > "$out/stdout" 2> "$out/stderr"
  code=$?
  codes[$code]=$(( ${codes[$code]:-0} + 1 ))
  fail=""
  if [ "$code" = 124 ]; then
    fail="timed out after ${limit} s"
  elif [ "$code" -ge 100 ] || grep -q "panicked" "$out/stderr"; then
    fail="crashed (exit $code): $(head -c 300 "$out/stderr")"
  elif [ "$code" = 2 ]; then
    fail="a generated scene was refused: $(head -c 300 "$out/stderr")"
  elif [ "$code" = 0 ] && ! python3 -c 'import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))["certificate"]["bounds_hold"] else 1)' "$out/report.json"; then
    fail="exit 0 without certificate.bounds_hold"
  elif [ -f "$out/dst.obj" ]; then
    check=$(python3 scripts/objcheck.py "$out/src.obj" "$out/dst.obj")
    if ! python3 -c 'import json,sys; r=json.loads(sys.argv[1]); sys.exit(0 if r["flipped"] == 0 and r["folded_vertices"] == 0 else 1)' "$check"; then
      fail="the exported mesh flips or folds: $check"
    fi
  fi
  if [ -n "$fail" ]; then
    failures=$((failures + 1))
    echo "FAIL $name: $fail"
  fi
  rm -rf "$out"
done
echo "soak: $n cases (seed $seed) in $(( $(date +%s) - start )) s; exit codes:$(for c in "${!codes[@]}"; do printf ' %s×%s' "$c" "${codes[$c]}"; done); $failures failures"
[ "$failures" = 0 ]
