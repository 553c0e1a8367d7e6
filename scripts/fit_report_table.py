#!/usr/bin/env python3
"""Markdown tables for docs/fitting.md from a `shtool fit --report` JSON array (stdin or argv[1])."""
import json, sys, statistics as st

reps = json.load(open(sys.argv[1]) if len(sys.argv) > 1 else sys.stdin)
if isinstance(reps, dict):
    reps = [reps]
short = lambda s: s.split("/scans/")[-1]
degs = [r["degree"] for r in reps[0]["rows"]]

print("| scan | faces | bodies | watertight | >1 crossing | R_eq | N=20: fit ms | rms/R | max/R | sym. dist/R | Hausdorff/R | ΔV/V |")
print("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in reps:
    m = r["mesh"]; R = r["equivalent_radius"]
    row = next(x for x in r["rows"] if x["degree"] == 20)
    print(f"| {short(r['source'])} | {m['faces']} | {m['components_in']} | {'yes' if m['topology']['watertight'] else 'no'} | "
          f"{100*row['star']['multi_crossing_fraction']:.2f} % | {R:.4g} | {1e3*row['fit_seconds']:.1f} | {row['rms_radial']/R:.2e} | "
          f"{row['max_radial']/R:.2e} | {row['symmetric_mean_distance']/R:.2e} | {row['hausdorff']/R:.2e} | "
          f"{row['volume_rel_error']:+.1e} |" if row['volume_rel_error'] is not None else "| - |")

print()
print("Symmetric mean surface distance / R_eq (and ΔV/V) by degree:")
print()
print("| scan | " + " | ".join(f"N={n}" for n in degs) + " |")
print("|---|" + "---:|" * len(degs))
for r in reps:
    R = r["equivalent_radius"]
    cells = [f"{x['symmetric_mean_distance']/R:.2e} ({x['volume_rel_error']:+.0e})" for x in r["rows"]]
    print(f"| {short(r['source'])} | " + " | ".join(cells) + " |")

print()
print("Run time against error (median over the scans above):")
print()
print("| N | grid band limit | rays | fit ms (median) | rms radial / R | sym. dist / R | Hausdorff / R | abs ΔV/V |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
for i, n in enumerate(degs):
    rows = [r["rows"][i] for r in reps]
    Rs = [r["equivalent_radius"] for r in reps]
    med = lambda f: st.median(f(x, R) for x, R in zip(rows, Rs))
    print(f"| {n} | {rows[0]['grid_band_limit']} | {rows[0]['star']['rays']} | {med(lambda x,R: 1e3*x['fit_seconds']):.1f} | "
          f"{med(lambda x,R: x['rms_radial']/R):.2e} | {med(lambda x,R: x['symmetric_mean_distance']/R):.2e} | "
          f"{med(lambda x,R: x['hausdorff']/R):.2e} | {med(lambda x,R: abs(x['volume_rel_error'])):.1e} |")
