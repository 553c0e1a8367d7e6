#!/usr/bin/env bash
# Fingerprint validation (issue 5): 1000 samples per model from ma165, KS against the source,
# and split-half validation. Usage: scripts/validate_fingerprints.sh [OUTDIR]
set -euo pipefail
SHTOOL=${SHTOOL:-target/release/shtool}
SRC=${SRC:-../shared/data/sh/nist/ma165}
OUT=${1:-/tmp/shtool-fp-validation}
N=${N:-1000}
rm -rf "$OUT"; mkdir -p "$OUT/half-a" "$OUT/half-b"
# Split: odd-numbered files build, even-numbered files validate.
i=0
for f in "$SRC"/*-anm-*.dat; do
  i=$((i+1))
  if [ $((i % 2)) -eq 1 ]; then ln -s "$(realpath "$f")" "$OUT/half-a/"; else ln -s "$(realpath "$f")" "$OUT/half-b/"; fi
done
run() { # name, fingerprint args...
  local name=$1; shift
  "$SHTOOL" fingerprint "$SRC" "$@" -o "$OUT/$name.json"
  "$SHTOOL" sample --fingerprint "$OUT/$name.json" -n "$N" --seed 1 -o "$OUT/$name"
  "$SHTOOL" compare-populations "$OUT/$name" --against "$SRC" --json > "$OUT/$name-ks.json"
  "$SHTOOL" compare-populations "$OUT/$name" --against "$SRC" --plot "$OUT/$name.svg" | tail -n +2
  # split half: build on half A, compare samples with half B (and half A itself with half B)
  "$SHTOOL" fingerprint "$OUT/half-a" "$@" -o "$OUT/$name-half.json"
  "$SHTOOL" sample --fingerprint "$OUT/$name-half.json" -n "$N" --seed 2 -o "$OUT/$name-half"
  "$SHTOOL" compare-populations "$OUT/$name-half" --against "$OUT/half-b" --json > "$OUT/$name-half-ks.json"
}
run independent-uniform --model independent --marginal uniform
run independent-normal --model independent --marginal normal
run independent-empirical --model independent --marginal empirical
run pca --model pca
run copula --model copula
"$SHTOOL" compare-populations "$OUT/half-a" --against "$OUT/half-b" --json > "$OUT/halves-ks.json"
echo "results in $OUT"
