#!/usr/bin/env bash
# shtool's main job, end to end, on the data shipped in data/ (all of it written by shtool itself):
#   scan (a mesh) → fit → measure → hierarchy → abrasion curve → sample a population from a
#   fingerprint → compare populations → evaluate → engine speed.
# Usage: bash examples/main-job.sh [OUTDIR]   (default: out/; existing outputs there are replaced)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out}
mkdir -p "$out"
cargo build --release --quiet
st=target/release/shtool

echo "== 1. fit: the triangle mesh data/grain.stl (written by 'shtool mesh' from a particle sampled"
echo "      from the ma165 fingerprint) at degree 20, with the fit report for degrees 5..20 and its plot"
$st fit data/grain.stl --degree 20 --report-degrees 5,10,15,20 -o "$out/grain.json" --report "$out/grain-fit-report.json" --plot "$out/grain-fit-error.svg" --force
echo "== 2. measure the fitted particle"
$st measure "$out/grain.json" --json
echo "== 3. bounding hierarchy S_K for levels 0, 8, 20 (certified on the whole sphere)"
$st hierarchy "$out/grain.json" --levels 0,8,20 --json
echo "== 4. abrasion curve, wear coefficient k = 0.05 per unit distance (Eq. 13)"
$st abrade-curve "$out/grain.json" --k 0.05 -o "$out/grain-abrasion.csv" --plot "$out/grain-abrasion.svg" --force
head -5 "$out/grain-abrasion.csv"
echo "== 5. sample 100 particles from the ma165 fingerprint and compare them with the 5 shipped samples"
$st sample --fingerprint data/ma165-fingerprint.json -n 100 --seed 7 -o "$out/samples" --force
$st compare-populations "$out/samples" --against data/samples --plot "$out/compare.svg" --force || true
echo "== 6. r and its gradient of the analytic ellipsoid (semi-axes 1, 2, 5 mm) at 50 directions"
$st info data/ellipsoid-1-2-5.json | head -6
$st eval data/ellipsoid-1-2-5.json --directions data/directions.csv -o "$out/ellipsoid-eval.csv" --force
head -3 "$out/ellipsoid-eval.csv"
echo "== 7. the engine's speed on this machine"
$st bench sht --degrees 20,100 --threads 1

echo "main job done; outputs in $out/"
