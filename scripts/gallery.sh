#!/usr/bin/env bash
# Makes the pictures of docs/gallery.md again: the paper's figure setups on scenes of our own,
# drawn by `bdh render` and `bdh compare` into docs/gallery/. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p bdh
bdh=target/release/bdh
out=docs/gallery
mkdir -p "$out"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
panel=360x280

# A bend that H does not keep and the log spaces keep (the paper's Figure 1 setup).
$bdh compare assets/scenes/bar_bend.json --size $panel --out "$scratch/bend" >/dev/null
cp "$scratch/bend/compare.png" "$out/bend_compare.png"
cp "$scratch/bend/compare.md" "$out/bend_compare.md"

# g_z = 2(z − 0.05) vanishes inside the disk: the reference flips a triangle there, and
# argument extraction (Algorithm 4) removes the zero in Lν and Lψ (supplementary Figure 1).
$bdh compare assets/scenes/disk_zero.json --quantity sigma --colormap viridis --size $panel \
  --out "$scratch/zero" >/dev/null
cp "$scratch/zero/compare.png" "$out/disk_zero_compare.png"
cp "$scratch/zero/compare.md" "$out/disk_zero_compare.md"

# Point-to-point constraints through Lψ: the targets (dots) and where the map took their
# sources (rings), over the point-to-point Cauchy-Green reference.
for space in none lpsi; do
  $bdh render assets/scenes/fish_p2p.json --space $space --handles --edges --size 480x360 \
    --out "$out/fish_p2p_$space.png" >/dev/null
done

# Tight against loose bounds on the same bend, in Lν.
$bdh render assets/scenes/bar_bend.json --space lnu --sigma-min 0.05 --sigma-max 20 --k 0.95 \
  --size 480x320 --out "$out/bend_loose.png" >/dev/null
$bdh render assets/scenes/bar_bend.json --space lnu --sigma-min 0.5 --sigma-max 2 --k 0.3 \
  --size 480x320 --out "$out/bend_tight.png" >/dev/null

# A textured shape: the checkerboard carried by Lψ's map of the star pulled by its cage.
$bdh render assets/scenes/star_cage_pull.json --space lpsi --quantity none --texture --cage \
  --size 480x360 --out "$out/star_texture.png" >/dev/null
# The comparisons of the paper's Section 7 on the same two setups: the four baselines beside
# the spaces (meshes of 3000 triangles so that the frame methods' 25 SOCPs stay short).
$bdh compare assets/scenes/disk_zero.json --baselines --triangles 3000 --quantity sigma \
  --colormap jet --size 300x260 --out "$scratch/zero_b" >/dev/null
cp "$scratch/zero_b/compare.png" "$out/disk_zero_baselines.png"
cp "$scratch/zero_b/compare.md" "$out/disk_zero_baselines.md"
$bdh compare assets/scenes/bar_bend.json --baselines --triangles 3000 --size 300x260 \
  --out "$scratch/bend_b" >/dev/null
cp "$scratch/bend_b/compare.png" "$out/bend_baselines.png"
cp "$scratch/bend_b/compare.md" "$out/bend_baselines.md"
echo "wrote $(ls "$out" | wc -l) files into $out"
