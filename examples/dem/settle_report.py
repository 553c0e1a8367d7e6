#!/usr/bin/env python3
"""Numbers and the KE figure of a settle run (docs/simulation.md, "1000 grains settling").

  python3 examples/dem/settle_report.py ke OUT_DIR... FIG.svg
      kinetic energy (translational + rotational, and rotational alone) against time, log
      scale, from consecutive series.csv files; prints the worst |total - total0|/total0,
      NaN and `outside` checks.
  python3 examples/dem/settle_report.py packing RESTART.json FINAL.csv BOX_X BOX_Y DZ
      packing fraction of the bed: every grain is replaced by the sphere of its volume
      (`volume` column of a final.csv of the same bodies) centred at its centroid (restart
      file); the solid volume between heights is exact for those spheres, over the whole
      BOX_X x BOX_Y cross-section. Prints the fraction per slab of height DZ and below each
      height (from z = 0), the grains' speeds and the highest point.
"""
import csv, json, math, sys


def ke(dirs, fig):
    rows = []
    for d in dirs:
        for x in csv.DictReader(open(d + "/series.csv")):
            if not rows or int(x["step"]) > rows[-1]["step"]:
                r = {k: float(v) for k, v in x.items()}
                r["step"] = int(x["step"])
                rows.append(r)
    t0 = rows[0]["total"]
    worst = max(rows, key=lambda r: abs(r["total"] - t0))
    nan = any(not math.isfinite(v) for r in rows for v in r.values())
    kin = [r["kinetic_translational"] + r["kinetic_rotational"] for r in rows]
    peak = max(range(len(rows)), key=lambda i: kin[i])
    print(f"rows {len(rows)}, steps 0..{rows[-1]['step']}, t_end {rows[-1]['time']:.4f} s; NaN: {nan}; "
          f"max outside {max(r['outside'] for r in rows):.0f}; worst |total-total0|/total0 = "
          f"{abs(worst['total'] - t0) / t0:.3e} at step {worst['step']}; last {(rows[-1]['total'] - t0) / t0:+.3e}; "
          f"dissipated {rows[-1]['dissipated']:.4e} J of total0 {t0:.4e} J; peak KE {kin[peak]:.3e} J at t = "
          f"{rows[peak]['time']:.4f} s; last KE {kin[-1]:.3e} J (rotational {rows[-1]['kinetic_rotational']:.3e} J)")
    pts = [(r["time"], math.log10(k)) for r, k in zip(rows, kin) if k > 0]
    rot = [(r["time"], math.log10(r["kinetic_rotational"])) for r in rows if r["kinetic_rotational"] > 0]
    W, H, ml, mr, mt, mb = 720, 360, 70, 20, 40, 50
    t1 = max(p[0] for p in pts)
    ylo = math.floor(min(p[1] for p in pts + rot))
    yhi = math.ceil(max(p[1] for p in pts))
    X = lambda t: ml + (W - ml - mr) * t / t1
    Y = lambda y: mt + (H - mt - mb) * (yhi - y) / (yhi - ylo)
    o = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">1000 MA165 grains settling in a box: kinetic energy</text>',
         f'<rect x="{ml}" y="{mt}" width="{W - ml - mr}" height="{H - mt - mb}" fill="none" stroke="black"/>']
    for y in range(ylo, yhi + 1):
        o.append(f'<line x1="{ml}" x2="{W - mr}" y1="{Y(y):.1f}" y2="{Y(y):.1f}" stroke="#ddd"/>'
                 f'<text x="{ml - 6}" y="{Y(y) + 4:.1f}" text-anchor="end">1e{y}</text>')
    for i in range(int(t1 / 0.02) + 1):
        t = 0.02 * i
        o.append(f'<line x1="{X(t):.1f}" x2="{X(t):.1f}" y1="{mt}" y2="{H - mb}" stroke="#eee"/>'
                 f'<text x="{X(t):.1f}" y="{H - mb + 16}" text-anchor="middle">{t:.2f}</text>')
    o.append(f'<text x="{(W + ml) / 2}" y="{H - 10}" text-anchor="middle">time (s)</text>')
    o.append(f'<text x="16" y="{H / 2}" transform="rotate(-90 16 {H / 2})" text-anchor="middle">kinetic energy (J)</text>')
    for ser, col, lab, dy in ((pts, "#1f77b4", "translational + rotational", 0), (rot, "#d62728", "rotational", 16)):
        o.append('<polyline fill="none" stroke="%s" stroke-width="1.5" points="%s"/>'
                 % (col, " ".join(f"{X(t):.1f},{Y(y):.1f}" for t, y in ser)))
        o.append(f'<line x1="{W - mr - 200}" x2="{W - mr - 180}" y1="{mt + 16 + dy}" y2="{mt + 16 + dy}" stroke="{col}" stroke-width="2"/>'
                 f'<text x="{W - mr - 175}" y="{mt + 20 + dy}">{lab}</text>')
    o.append("</svg>")
    open(fig, "w").write("\n".join(o) + "\n")


def packing(restart, final, bx, by, dz):
    snap = json.load(open(restart))["snapshot"]
    vol = [float(x["volume"]) for x in csv.DictReader(open(final))]
    bodies = snap["bodies"]
    assert len(bodies) == len(vol), "final.csv and restart file must hold the same bodies"
    cz = [b["state"]["position"][2] for b in bodies]
    R = [(3 * v / (4 * math.pi)) ** (1 / 3) for v in vol]
    area = bx * by

    def cap(h, r):  # sphere volume below a plane at height h above the sphere's bottom
        h = min(max(h, 0.0), 2 * r)
        return math.pi * h * h * (3 * r - h) / 3

    def below(z):  # solid volume between 0 and z
        return sum(cap(z - (c - r), r) - cap(-(c - r), r) for c, r in zip(cz, R))

    sp = sorted(math.sqrt(sum(v * v for v in b["state"]["velocity"])) for b in bodies)
    top = max(c + r for c, r in zip(cz, R))
    print(f"step {snap['step']}: {len(bodies)} grains, solid {sum(vol):.4e} m3, highest centroid {max(cz):.4e} m, "
          f"top of the spheres {top:.4e} m; speed median {sp[len(sp) // 2]:.3e}, 90 % {sp[int(0.9 * len(sp))]:.3e}, "
          f"max {sp[-1]:.3e} m/s")
    print("z_top_m,slab_fraction,fraction_below")
    z = 0.0
    while z < top:
        print(f"{z + dz:.4f},{(below(z + dz) - below(z)) / (area * dz):.3f},{below(z + dz) / (area * (z + dz)):.3f}")
        z += dz


if __name__ == "__main__":
    a = sys.argv[1:]
    if a and a[0] == "ke" and len(a) >= 3:
        ke(a[1:-1], a[-1])
    elif a and a[0] == "packing" and len(a) == 6:
        packing(a[1], a[2], float(a[3]), float(a[4]), float(a[5]))
    else:
        sys.exit(__doc__)
