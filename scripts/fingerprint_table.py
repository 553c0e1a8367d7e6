#!/usr/bin/env python3
"""Markdown tables from scripts/validate_fingerprints.sh output: KS D / p per model and descriptor."""
import json, sys, os
out = sys.argv[1] if len(sys.argv) > 1 else "/tmp/shtool-fp-validation"
models = ["independent-uniform", "independent-normal", "independent-empirical", "pca", "copula"]
def table(suffix, title):
    rows = {m: json.load(open(os.path.join(out, f"{m}{suffix}-ks.json")))["rows"] for m in models}
    names = [r["descriptor"] for r in rows[models[0]]]
    print(f"\n{title}\n")
    print("| descriptor | " + " | ".join(models) + " |")
    print("|---|" + "---|" * len(models))
    for i, n in enumerate(names):
        cells = []
        for m in models:
            r = rows[m][i]
            mark = "" if r["p_value"] >= 0.01 else " ✗"
            cells.append(f"{r['ks_statistic']:.3f} / {r['p_value']:.2g}{mark}")
        print(f"| {n} | " + " | ".join(cells) + " |")
    inv = []
    for m in models:
        s = json.load(open(os.path.join(out, m + suffix, "summary.json")))
        inv.append(f"{s['invalid_draws']}/{s['draws']} ({100*s['invalid_rate']:.2f} %)")
    print("| invalid draws | " + " | ".join(inv) + " |")
table("", "Against the whole source population (200 particles), 1000 samples per model; cells: KS D / p (✗: p < 0.01)")
table("-half", "Split half: built on the 100 odd-numbered particles, compared with the 100 even-numbered ones; cells: KS D / p")
h = json.load(open(os.path.join(out, "halves-ks.json")))["rows"]
print("\nReference: the two real halves against each other (100 vs 100)\n")
print("| descriptor | D | p |\n|---|---|---|")
for r in h:
    print(f"| {r['descriptor']} | {r['ks_statistic']:.3f} | {r['p_value']:.2g} |")
