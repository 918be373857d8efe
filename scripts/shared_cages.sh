#!/usr/bin/env bash
# Projects every scene of ../shared/cages (or the folder given) in H, Lν and Lψ with the release
# `bdh`, checks each exported mesh with scripts/objcheck.py and prints a Markdown table: the
# mesh's smallest angle and edge ratio, its worst triangle σ, Σ, k against the bounds, the
# refinement's added vertices and time, the boundary proof and the total time.
# usage: scripts/shared_cages.sh [CAGES_DIR] [OUT_DIR]
set -uo pipefail
cd "$(dirname "$0")/.."
cages=${1:-../shared/cages}
out=${2:-target/shared_cages}
mkdir -p "$out"
bdh=target/release/bdh
[ -x "$bdh" ] || cargo build --release --bin bdh
echo "| scene | space | exit | min angle | edge ratio | mesh σ / Σ / k (bounds) | objcheck | added | refine ms | proof | margins σ / Σ / k | proof ms | total ms |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for scene in "$cages"/*/scene.json; do
  name=$(basename "$(dirname "$scene")")
  for space in h lnu lpsi; do
    base="$out/$name-$space"
    "$bdh" project "$scene" --space "$space" --source-out "$base.src.obj" --out "$base.obj" \
      --report "$base.json" > "$base.log" 2>&1
    code=$?
    python3 - "$base" "$code" "$name" "$space" <<'PY'
import json, subprocess, sys
base, code, name, space = sys.argv[1:]
try:
    r = json.load(open(base + ".json"))
except Exception as e:
    print(f"| {name} | {space} | {code} | report missing: {e} |")
    sys.exit()
b, m, c = r["bounds"], r.get("mesh") or {}, r["certificate"]
p = c.get("proof") or {}
check = subprocess.run(["python3", "scripts/objcheck.py", base + ".src.obj", base + ".obj",
                        str(b["sigma_min"]), str(b["sigma_max"]), str(b["k"]), str(m.get("tolerance", 0.02))],
                       capture_output=True, text=True)
o = json.loads(check.stdout) if check.stdout else {}
mg = p.get("smallest_margins", {})
fmt = lambda x: f"{x:+.1e}" if isinstance(x, float) else "-"
print(f"| {name} | {space} | {code} | {o.get('smallest_angle_deg', 0):.1f}° | {o.get('edge_ratio', 0):.2f} "
      f"| {m.get('sigma_min', 0):.3f} ({b['sigma_min']}) / {m.get('sigma_max', 0):.3f} ({b['sigma_max']}) / {m.get('k_max', 0):.3f} ({b['k']}) "
      f"| {'holds' if check.returncode == 0 else 'MISSES'} ({o.get('flipped', '?')} flipped, {o.get('folded_vertices', '?')} folded) "
      f"| {m.get('added_vertices', '-')} | {m.get('refinement_ms', 0):.0f} | {p.get('status', '-')} "
      f"| {fmt(mg.get('sigma_min'))} / {fmt(mg.get('sigma_max'))} / {fmt(mg.get('k'))} | {p.get('ms', 0):.0f} | {r['timings_ms']['total']:.0f} |")
PY
  done
done
