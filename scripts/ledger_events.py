#!/usr/bin/env python3
"""Energy ledger of a `shtool simulate` series.csv: worst and end |Δtotal|/total₀, and the
one-row jumps above a threshold (default 1e-4 of total₀), how many fall on a change of the
contact count, and what the other rows sum to (docs/simulation.md, "The ledger on 60 grains").

    python3 scripts/ledger_events.py OUT/series.csv [THRESHOLD]
"""
import csv
import sys

rows = list(csv.DictReader(open(sys.argv[1])))
thr = float(sys.argv[2]) if len(sys.argv) > 2 else 1e-4
t0 = float(rows[0]["total"])
tot = [float(r["total"]) for r in rows]
c = [int(float(r["contacts"])) for r in rows]
rel = [(t - t0) / t0 for t in tot]
w = max(range(len(rel)), key=lambda i: abs(rel[i]))
print("rows %d, worst %.3e at step %s, end %.3e" % (len(rows), rel[w], rows[w]["step"], rel[-1]))
d = [(tot[i + 1] - tot[i]) / t0 for i in range(len(rows) - 1)]
print("row gains %.2e losses %.2e" % (sum(x for x in d if x > 0), sum(x for x in d if x < 0)))
ev = [i for i in range(len(d)) if abs(d[i]) > thr]
withc = [i for i in ev if c[i + 1] != c[i]]
print(
    "rows with |jump| > %.0e: %d, sum %.2e, sum|.| %.2e; on a change of the contact count: %d (sum %.2e)"
    % (thr, len(ev), sum(d[i] for i in ev), sum(abs(d[i]) for i in ev), len(withc), sum(d[i] for i in withc))
)
print("the other rows: sum %.2e" % sum(d[i] for i in range(len(d)) if abs(d[i]) <= thr))
big = sorted(range(len(d)), key=lambda i: -abs(d[i]))[:6]
print("largest: " + ", ".join("%+.2e (row %d, contacts %d->%d)" % (d[i], i + 1, c[i], c[i + 1]) for i in big))
