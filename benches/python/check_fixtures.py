#!/usr/bin/env python3
"""Cross-check the committed Legendre fixtures against scipy (double precision).

scipy.special.sph_harm_y(n, m, theta, 0) is the complex orthonormal harmonic with
the Condon-Shortley phase; Re(.) * (-1)^m * (sqrt2 if m>0) is shtool's Pbar_n^m(cos theta).
(scipy.special.lpmv is NOT used: it loses digits near the poles, since it forms
sqrt(1-x^2) from x = cos theta, and overflows for large m.)

Prints the worst relative differences for values, and for derivatives against a
4th-order central difference of scipy.  Usage: python benches/python/check_fixtures.py
"""
import math
import os

import scipy.special as sp

FIX = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures")


def load(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or line.startswith("n,"):
                continue
            n, m, t, ma, e = line.strip().split(",")
            e = int(e)
            out.append((int(n), int(m), float(t), float(ma) * 10.0 ** e if e > -300 else 0.0))
    return out


def pb(n, m, t):
    return sp.sph_harm_y(n, m, t, 0.0).real * (-1) ** m * (math.sqrt(2) if m else 1)


def main():
    worst = []
    for n, m, t, v in load(os.path.join(FIX, "legendre_ref.csv")):
        if n > 2800 or abs(v) < 1e-280:
            continue
        y = pb(n, m, t)
        worst.append((abs(y - v) / abs(v), n, m, t))
    worst.sort(reverse=True)
    print(f"values: {len(worst)} rows (n <= 2800, |v| > 1e-280) vs scipy sph_harm_y: "
          f"max rel {worst[0][0]:.2e} at n={worst[0][1]} m={worst[0][2]} theta={worst[0][3]}; "
          f"median {worst[len(worst) // 2][0]:.1e}")
    dw = []
    for n, m, t, v in load(os.path.join(FIX, "legendre_deriv_ref.csv")):
        if abs(v) < 1e-280:
            continue
        h = 1e-4 * min(t, math.pi - t, 0.1)
        fd = (8 * (pb(n, m, t + h) - pb(n, m, t - h)) - (pb(n, m, t + 2 * h) - pb(n, m, t - 2 * h))) / (12 * h)
        sc = max(abs(v), (n + 1) * abs(pb(n, m, t)))
        dw.append((abs(fd - v) / sc, n, m, t))
    dw.sort(reverse=True)
    print(f"derivatives: {len(dw)} rows vs finite differences of scipy: max rel (to max(|dP|,(n+1)|P|)) "
          f"{dw[0][0]:.1e} at n={dw[0][1]} m={dw[0][2]} theta={dw[0][3]} (finite-difference limited)")


if __name__ == "__main__":
    main()
