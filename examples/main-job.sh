#!/usr/bin/env bash
# shtool's main job, end to end, on the data shipped in data/:
#   a real scanned stone (a mesh) → fit with its report → measure → hierarchy → abrasion curve →
#   SH mesh to a volume tolerance, all on the fitted particle; then sample a population from a
#   fingerprint → compare populations → evaluate → engine speed.
# Usage: bash examples/main-job.sh [OUTDIR]   (default: out/; existing outputs there are replaced)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out}
mkdir -p "$out"
cargo build --release --quiet
st=target/release/shtool

echo "== 1. fit: the scanned stone data/stone_0.ply (ibois-epfl/augmented-stacking, MIT, see"
echo "      data/LICENSE-stones-ibois; coordinates in m, scaled to mm) at degree 20, with the fit"
echo "      report for degrees 5..20 and its plot"
$st fit data/stone_0.ply --scale 1000 --units mm --degree 20 --report-degrees 5,10,15,20 \
  -o "$out/stone.json" --report "$out/stone-fit-report.json" --plot "$out/stone-fit-error.svg" --force
echo "== 2. measure the fitted particle (add --gauss-bonnet for the converged ∫K dA)"
$st measure "$out/stone.json" --json
echo "== 3. bounding hierarchy S_K for levels 0, 8, 20 (certified on the whole sphere)"
$st hierarchy "$out/stone.json" --levels 0,8,20 --json
echo "== 4. abrasion curve, wear coefficient k = 0.05 per mm (Eq. 13)"
$st abrade-curve "$out/stone.json" --k 0.05 -o "$out/stone-abrasion.csv" --plot "$out/stone-abrasion.svg" --force
head -5 "$out/stone-abrasion.csv"
echo "== 5. a closed triangle mesh of the fitted particle, volume within 1e-4 of the SH volume"
$st mesh "$out/stone.json" -o "$out/stone-sh.ply" --force
echo "== 6. sample 100 particles from the ma165 fingerprint and compare them with the 5 shipped samples"
$st sample --fingerprint data/ma165-fingerprint.json -n 100 --seed 7 -o "$out/samples" --force
$st compare-populations "$out/samples" --against data/samples --plot "$out/compare.svg" --force
echo "== 7. r and its gradient of the analytic ellipsoid (semi-axes 1, 2, 5 mm) at 50 directions"
$st info data/ellipsoid-1-2-5.json > "$out/ellipsoid-info.txt"; head -6 "$out/ellipsoid-info.txt"
$st eval data/ellipsoid-1-2-5.json --directions data/directions.csv -o "$out/ellipsoid-eval.csv" --force
head -3 "$out/ellipsoid-eval.csv"
echo "== 8. the engine's speed on this machine"
$st bench sht --degrees 20,100 --threads 1

echo "== 9. a short DEM simulation: a sampled grain thrown spinning onto a plane (energy ledger in series.csv)"
$st simulate examples/dem/main-job.toml --out "$out/simulate" --force
head -2 "$out/simulate/series.csv"; tail -1 "$out/simulate/series.csv"

echo "main job done; outputs in $out/"
