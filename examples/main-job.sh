#!/usr/bin/env bash
# shtool's main job on the data shipped in data/ (all of it written by shtool itself).
# Usage: bash examples/main-job.sh [OUTDIR]   (default: out/)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out}
mkdir -p "$out"
cargo build --release --quiet
st=target/release/shtool

echo "== 1. the particle: an ellipsoid with semi-axes 1, 2, 5 mm expanded to degree 20"
$st info data/ellipsoid-1-2-5.json

echo "== 2. r and its gradient at 50 directions"
$st eval data/ellipsoid-1-2-5.json --directions data/directions.csv -o "$out/ellipsoid-eval.csv" --force
head -4 "$out/ellipsoid-eval.csv"

echo "== 3. the engine's speed on this machine"
$st bench sht --degrees 20,100 --threads 1

echo "main job done; outputs in $out/"
