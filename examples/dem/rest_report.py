#!/usr/bin/env python3
"""How close a settling bed is to rest: kinetic energy against time, the grains' speeds and
spins at the end, and the energy ledger (docs/simulation.md, "Rest of the bed").

    python3 examples/dem/rest_report.py RUN_DIR [RUN_DIR ...]

Each RUN_DIR holds series.csv and final.csv of `shtool simulate`. Standard library only.
"""
import csv
import math
import sys

TIMES = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4]


def rows(path):
    with open(path) as f:
        r = csv.DictReader(f)
        return [{k: float(v) for k, v in row.items()} for row in r]


def report(d):
    s = rows(f"{d}/series.csv")
    fin = rows(f"{d}/final.csv")
    ke = [r["kinetic_translational"] + r["kinetic_rotational"] for r in s]
    peak = max(ke)
    t_peak = s[ke.index(peak)]["time"]
    print(f"== {d}: {len(s)} rows to t = {s[-1]['time']:.4f} s, peak KE {peak:.3e} J at {t_peak:.4f} s")
    line = []
    for t in TIMES:
        i = min(range(len(s)), key=lambda k: abs(s[k]["time"] - t))
        if abs(s[i]["time"] - t) < 1e-3:
            line.append(f"{t:.2f}: {ke[i]:.2e}")
    print("   KE (J) at t (s): " + ", ".join(line))
    # the last 0.05 s: mean KE and its e-folding trend
    tail = [(r["time"], k) for r, k in zip(s, ke) if r["time"] >= s[-1]["time"] - 0.05 and k > 0]
    if len(tail) > 2:
        n = len(tail)
        mt = sum(t for t, _ in tail) / n
        ml = sum(math.log(k) for _, k in tail) / n
        num = sum((t - mt) * (math.log(k) - ml) for t, k in tail)
        den = sum((t - mt) ** 2 for t, _ in tail)
        rate = num / den
        print(f"   last 0.05 s: d ln KE / dt = {rate:+.1f} 1/s, rotational share at the end {s[-1]['kinetic_rotational'] / ke[-1]:.2f}")
    v = sorted(math.sqrt(g["vx"] ** 2 + g["vy"] ** 2 + g["vz"] ** 2) for g in fin)
    w = sorted(math.sqrt(g["wx"] ** 2 + g["wy"] ** 2 + g["wz"] ** 2) for g in fin)
    med = lambda a: a[len(a) // 2]
    print(
        f"   end: max |v| {v[-1]:.2e} m/s (median {med(v):.1e}), grains > 1 cm/s: {sum(x > 0.01 for x in v)}, "
        f"> 1 mm/s: {sum(x > 0.001 for x in v)}; max |w| {w[-1]:.2e} rad/s (median {med(w):.1e})"
    )
    t0 = s[0]["total"]
    dev = [(r["total"] - t0) / t0 for r in s]
    worst = max(range(len(dev)), key=lambda k: abs(dev[k]))
    print(
        f"   ledger: total0 {t0:.4e} J, worst |dtotal|/total0 {abs(dev[worst]):.2e} (step {int(s[worst]['step'])}), "
        f"end {dev[-1]:+.2e}; dissipated {s[-1]['dissipated']:.4e} J, outside {int(max(r['outside'] for r in s))}"
    )


for d in sys.argv[1:]:
    report(d)
