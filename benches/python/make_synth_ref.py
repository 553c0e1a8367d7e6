#!/usr/bin/env python3
"""Generate tests/fixtures/synth_ref.json: seeded real orthonormal coefficients of
degree 20 and r, dr/dtheta, dr/dphi at 200 directions.

Convention (shtool's internal one, see make_legendre_ref.py):

  r(theta, phi) = sum_{n=0}^{N} sum_{m=0}^{n} Pbar_n^m(cos theta) (A_nm cos m phi + B_nm sin m phi)

  Pbar_n^m = sqrt((2n+1)/(4pi) (n-m)!/(n+m)!) (sqrt2 if m>0) P_n^m,  no Condon-Shortley phase.

Reference values are a direct sum in mpmath (40 digits) with Pbar from the
terminating-2F1 series of make_legendre_ref.py (no recurrence); dr/dtheta uses
the m-ladder identity.  r is independently recomputed with pyshtools
(SHCoeffs normalization='ortho', csphase=1, i.e. pyshtools' real
orthonormal harmonics without the Condon-Shortley phase, which are exactly
ours: clm[0, n, m] = A_nm, clm[1, n, m] = B_nm, NO factor sqrt(4 pi)); the
script fails if the two disagree by more than 1e-13 relative to max |r|.

Usage: python benches/python/make_synth_ref.py [--out tests/fixtures/synth_ref.json]
"""
import argparse
import json
import math
import os
import sys

import mpmath as mp
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from make_legendre_ref import pbar_series  # noqa: E402

DEG = 20
NDIR = 200
SEED = 20261214


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures", "synth_ref.json"))
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    A = np.zeros((DEG + 1, DEG + 1))
    B = np.zeros((DEG + 1, DEG + 1))
    for n in range(DEG + 1):
        s = 1.0 / (1.0 + n) ** 1.5
        for m in range(n + 1):
            A[n, m] = round(float(rng.normal() * s), 12)
            if m > 0:
                B[n, m] = round(float(rng.normal() * s), 12)
    A[0, 0] = 3.5449077018110318  # ~ sqrt(4 pi): mean radius ~1
    # directions: both poles, near-poles, equator, then uniform random on the sphere
    dirs = [(0.0, 0.0), (math.pi, 0.0), (1e-8, 1.0), (math.pi - 1e-8, 4.0), (math.pi / 2, 0.0),
            (math.pi / 2, math.pi), (1e-3, 2.0), (math.pi - 1e-3, 5.5)]
    while len(dirs) < NDIR:
        u = rng.uniform(-1, 1)
        dirs.append((float(math.acos(u)), float(rng.uniform(0, 2 * math.pi))))

    mp.mp.dps = 40
    out_dirs = []
    for (th, ph) in dirs:
        thm = mp.mpf(th)
        phm = mp.mpf(ph)
        P = [[pbar_series(n, m, thm) for m in range(n + 2) if m <= n] for n in range(DEG + 1)]
        r = mp.mpf(0)
        dth = mp.mpf(0)
        dph = mp.mpf(0)
        for n in range(DEG + 1):
            c = [mp.sqrt((2 * n + 1) / (4 * mp.pi) * mp.factorial(n - m) / mp.factorial(n + m)) * (mp.sqrt(2) if m else 1)
                 for m in range(n + 1)]
            Pu = [P[n][m] / c[m] for m in range(n + 1)] + [mp.mpf(0)]  # unnormalised, no CS
            for m in range(n + 1):
                cm, sm = mp.cos(m * phm), mp.sin(m * phm)
                a, b = mp.mpf(A[n, m]), mp.mpf(B[n, m])
                r += P[n][m] * (a * cm + b * sm)
                dph += P[n][m] * m * (-a * sm + b * cm)
                if n == 0:
                    d = mp.mpf(0)
                elif m == 0:
                    d = -Pu[1]
                else:
                    d = ((n + m) * (n - m + 1) * Pu[m - 1] - Pu[m + 1]) / 2
                dth += c[m] * d * (a * cm + b * sm)
        out_dirs.append({"theta": th, "phi": ph, "r": float(r), "dr_dtheta": float(dth), "dr_dphi": float(dph)})

    # --- independent check with pyshtools ---
    import pyshtools as pysh
    clm = np.zeros((2, DEG + 1, DEG + 1))
    clm[0] = A
    clm[1] = B
    co = pysh.SHCoeffs.from_array(clm, normalization="ortho", csphase=1)
    lat = np.array([90.0 - math.degrees(d["theta"]) for d in out_dirs])
    lon = np.array([math.degrees(d["phi"]) for d in out_dirs])
    r_py = co.expand(lat=lat, lon=lon)
    r_ref = np.array([d["r"] for d in out_dirs])
    # pyshtools evaluates sin(theta) as sqrt(1 - cos^2 theta): within ~1e-7 rad of a pole the
    # m >= 1 terms are lost (cos(1e-8) rounds to 1).  Those two directions are excluded from
    # the pyshtools check (the scipy check below covers them).
    far = np.array([min(d["theta"], math.pi - d["theta"]) > 1e-6 for d in out_dirs])
    err = float(np.max(np.abs(r_py - r_ref)[far]) / np.max(np.abs(r_ref)))
    err_pole = float(np.max(np.abs(r_py - r_ref)[~far]) / np.max(np.abs(r_ref)))
    print(f"pyshtools ortho/csphase=1 vs mpmath: max abs diff / max|r| = {err:.2e} "
          f"(at theta within 1e-6 of a pole: {err_pole:.2e})", file=sys.stderr)
    assert err < 1e-13, err
    # second independent check: scipy.special.sph_harm_y (complex, with CS phase)
    import scipy
    import scipy.special as sps
    th = np.array([d["theta"] for d in out_dirs])
    ph = np.array([d["phi"] for d in out_dirs])
    r_sp = np.zeros_like(th)
    for n in range(DEG + 1):
        for m in range(n + 1):
            y = sps.sph_harm_y(n, m, th, 0.0 * th).real * (-1) ** m * (math.sqrt(2) if m else 1)
            r_sp += y * (A[n, m] * np.cos(m * ph) + B[n, m] * np.sin(m * ph))
    err_sp = float(np.max(np.abs(r_sp - r_ref)) / np.max(np.abs(r_ref)))
    print(f"scipy sph_harm_y vs mpmath: {err_sp:.2e}", file=sys.stderr)
    assert err_sp < 1e-13, err_sp
    # and with the Condon-Shortley phase the odd-m terms flip sign: make sure that is visible
    co_cs = pysh.SHCoeffs.from_array(clm, normalization="ortho", csphase=-1)
    err_cs = float(np.max(np.abs(co_cs.expand(lat=lat, lon=lon) - r_ref)) / np.max(np.abs(r_ref)))
    print(f"(pyshtools csphase=-1 would differ by {err_cs:.2e})", file=sys.stderr)

    coeffs = []
    for n in range(DEG + 1):
        for m in range(n + 1):
            coeffs.append({"n": n, "m": m, "a": float(A[n, m]), "b": float(B[n, m])})
    doc = {
        "format": "shtool-synth-ref",
        "version": 1,
        "description": "r(theta,phi) = sum_n sum_{m>=0} Pbar_n^m(cos theta) (a_nm cos m phi + b_nm sin m phi)",
        "normalisation": "orthonormal: Pbar_n^m = sqrt((2n+1)/(4pi) (n-m)!/(n+m)!) (sqrt2 if m>0) P_n^m; "
                         "integral of (Pbar_n^m cos m phi)^2 over the sphere = 1",
        "condon_shortley_phase": False,
        "angles": "theta polar angle from +z in [0,pi], phi azimuth from +x, radians",
        "degree": DEG,
        "seed": SEED,
        "generator": "benches/python/make_synth_ref.py",
        "reference_method": "direct sum in mpmath (40 digits), Pbar by terminating 2F1 series; "
                            "dr_dtheta by the m-ladder identity",
        "pyshtools_check": {
            "version": pysh.__version__,
            "call": "SHCoeffs.from_array(clm, normalization='ortho', csphase=1).expand(lat=90-deg(theta), lon=deg(phi)), "
                    "clm[0,n,m]=a_nm, clm[1,n,m]=b_nm (no rescaling)",
            "max_abs_diff_over_max_r": err,
            "excluded": "the 2 directions within 1e-6 rad of a pole: pyshtools takes sin(theta) = sqrt(1-cos^2) "
                        f"there and loses the m>=1 terms (diff/max|r| there: {err_pole:.1e})",
        },
        "scipy_check": {
            "version": scipy.__version__,
            "call": "Re sph_harm_y(n, m, theta, 0) * (-1)^m * (sqrt2 if m>0) as Pbar_n^m, all directions",
            "max_abs_diff_over_max_r": err_sp,
        },
        "coefficients": coeffs,
        "directions": out_dirs,
    }
    with open(args.out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
