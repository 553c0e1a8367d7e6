#!/usr/bin/env python3
"""Generate independent reference values of fully normalised associated
Legendre functions for shtool's tests.

Writes
  tests/fixtures/legendre_ref.csv        Pbar_n^m(cos theta), n <= 2800 plus n = 5000, 10000
  tests/fixtures/legendre_deriv_ref.csv  d Pbar_n^m(cos theta) / d theta, n <= 100

Convention (the one shtool uses internally):

  Pbar_n^m(x) = sqrt((2n+1)/(4 pi) * (n-m)!/(n+m)!) * P_n^m(x) * (sqrt(2) if m > 0 else 1)
  P_n^m(x)    = (1-x^2)^{m/2} d^m/dx^m P_n(x)       (NO Condon-Shortley phase)

so Pbar_0^0 = 1/sqrt(4 pi), Pbar_1^1(cos t) = sqrt(3/(4 pi)) sin t > 0, and
the real harmonic Pbar_n^m(cos t) cos(m p) has unit L2 norm on the sphere.

Method (no Legendre recurrence in n or m is used anywhere):
  the terminating hypergeometric polynomial

    P_n^m(cos t) = (n+m)! / (2^m m! (n-m)!) * sin(t)^m * 2F1(m-n, n+m+1; m+1; sin^2(t/2))

  summed term by term in mpmath at a working precision chosen per value from
  the size of the largest term (so that the cancellation in the alternating
  sum costs nothing), for t <= pi/2; for t > pi/2 the exact reflection
  P_n^m(-x) = (-1)^(n+m) P_n^m(x) with t' = pi - t (computed in mpmath at
  working precision, t being an exact double) is used so the series argument
  stays <= 1/2.  Every value is computed twice, at two working precisions
  20 digits apart, and the two must agree to REQ_DIGITS significant digits.
  A sample is cross-checked against mpmath.legenp (whose type-2 Ferrers
  function INCLUDES the Condon-Shortley phase (-1)^m; we remove it).

theta: each theta is a Python float (IEEE double); it is printed with repr()
(17 significant digits at most, round-trips exactly) and the value is computed
at exactly that double (mpf(float(string)) is exact).

Derivatives: d/dt of the same function, by mpmath.diff (numerical
differentiation at elevated precision), cross-checked against the ladder
identity dP_n^m/dt = ( (n+m)(n-m+1) P_n^{m-1} - P_n^{m+1} ) / 2 (no CS phase,
unnormalised; for m = 0 dP_n/dt = -P_n^1).

Rows near a zero of Pbar (in the oscillatory region), where a relative
comparison is ill-conditioned, are left out: a row is kept if
|dPbar/dt| / ((n+1) |Pbar|) <= 30, or if the point lies beyond the turning
point (m > (n+1/2) sin t), where Pbar has no zeros.

Usage:  python benches/python/make_legendre_ref.py [--out-dir tests/fixtures] [--quick]
"""
import argparse
import math
import os
import random
import sys
import time

import mpmath as mp

BASE_DPS = 50          # digits asked of every value
REQ_DIGITS = 30        # digits that must agree between the two precisions
MANT_DIGITS = 20       # significant digits written


def pbar_series(n, m, theta):
    """Pbar_n^m(cos theta), theta an mpf (exact double), at precision mp.dps.

    The working precision is raised internally to absorb cancellation."""
    base = mp.mp.dps
    n = int(n)
    m = int(m)
    with mp.workdps(base + 20):
        th = mp.mpf(theta)
        sign = 1
        if th > mp.pi / 2:
            th = mp.pi - th
            if (n + m) % 2:
                sign = -1
    # size of the largest term and of the sum of |terms| (low precision, big exponent range)
    with mp.workdps(20):
        t_lo = mp.sin(th / 2) ** 2
        a = mp.mpf(1)
        big = mp.mpf(1)
        for k in range(n - m):
            a = a * (n - m - k) * (n + m + 1 + k) / ((m + 1 + k) * (k + 1)) * t_lo
            if a > big:
                big = a
        extra = int(mp.log10(big)) + 1 if big > 1 else 0
    extra_dps = extra + 30   # +30: the result may itself be smaller than 1
    while True:
        with mp.workdps(base + extra_dps):
            th_w = mp.mpf(th)
            t = mp.sin(th_w / 2) ** 2
            s = mp.sin(th_w)
            a = mp.mpf(1)
            F = mp.mpf(1)
            for k in range(n - m):
                a = a * (m - n + k) * (n + m + 1 + k) / ((m + 1 + k) * (k + 1)) * t
                F += a
            # check the cancellation budget
            if F != 0 and big > 1:
                lost = float(mp.log10(big) - mp.log10(abs(F)))
                if lost > extra_dps - 10:
                    extra_dps = int(lost) + 40
                    continue
            # normalisation * (n+m)!/(2^m m!(n-m)!) combined:
            # sqrt((2n+1)/(4pi) (n-m)!/(n+m)!) * (n+m)!/(2^m m! (n-m)!)
            #   = sqrt((2n+1)/(4pi)) * sqrt((n+m)!/(n-m)!) / (2^m m!)
            lg = (mp.loggamma(n + m + 1) - mp.loggamma(n - m + 1)) / 2 - mp.loggamma(m + 1) - m * mp.log(2)
            c = mp.sqrt((2 * n + 1) / (4 * mp.pi)) * mp.exp(lg)
            if m > 0:
                c *= mp.sqrt(2)
            val = sign * c * s ** m * F
        return +val


def pbar_checked(n, m, theta):
    """Value at BASE_DPS, verified against BASE_DPS+20."""
    with mp.workdps(BASE_DPS):
        v1 = pbar_series(n, m, theta)
    with mp.workdps(BASE_DPS + 20):
        v2 = pbar_series(n, m, theta)
        if v2 == 0:
            assert v1 == 0
        else:
            rel = abs((v1 - v2) / v2)
            if rel > mp.mpf(10) ** (-REQ_DIGITS):
                raise RuntimeError(f"precision check failed n={n} m={m} theta={theta}: {rel}")
    return v2


def pbar_legenp(n, m, theta):
    """Independent cross-check through mpmath.legenp (removing its CS phase)."""
    x = mp.cos(mp.mpf(theta))
    p = mp.legenp(n, m, x, type=2, maxprec=20000)
    p *= (-1) ** m  # mpmath type-2 Ferrers function includes (-1)^m
    c = mp.sqrt((2 * n + 1) / (4 * mp.pi) * mp.factorial(n - m) / mp.factorial(n + m))
    if m > 0:
        c *= mp.sqrt(2)
    return c * p


def dpbar_ladder(n, m, theta):
    """dPbar/dtheta from the m-ladder identity (normalised form)."""
    # unnormalised: dP^m/dt = ((n+m)(n-m+1) P^{m-1} - P^{m+1})/2, m>=1 ; dP^0/dt = -P^1
    # in terms of Pbar with c_nm = sqrt((2n+1)/(4pi)(n-m)!/(n+m)!) * (sqrt2 if m>0)
    def c(mm):
        v = mp.sqrt((2 * n + 1) / (4 * mp.pi) * mp.factorial(n - mm) / mp.factorial(n + mm))
        return v * (mp.sqrt(2) if mm > 0 else 1)

    def P(mm):  # unnormalised, no CS
        if mm > n or mm < 0:
            return mp.mpf(0)
        return pbar_series(n, mm, theta) / c(mm)

    if m == 0:
        d = -P(1)
    else:
        d = ((n + m) * (n - m + 1) * P(m - 1) - P(m + 1)) / 2
    return c(m) * d


def dpbar_diff(n, m, theta):
    th = mp.mpf(theta)
    return mp.diff(lambda t: pbar_series(n, m, t), th)


def fmt_value(v):
    """(mantissa string, exp10) with mantissa in [1,10) to MANT_DIGITS digits."""
    if v == 0:
        return "0", 0
    with mp.workdps(MANT_DIGITS + 10):
        av = abs(v)
        e = int(mp.floor(mp.log10(av)))
        mant = av / mp.mpf(10) ** e
        # correct a possible off-by-one in floor(log10)
        if mant >= 10:
            mant /= 10
            e += 1
        elif mant < 1:
            mant *= 10
            e -= 1
        s = mp.nstr(mant, MANT_DIGITS, strip_zeros=False, min_fixed=-100, max_fixed=100)
        if s.startswith("10."):  # rounding up to 10
            e += 1
            s = mp.nstr(mant / 10, MANT_DIGITS, strip_zeros=False, min_fixed=-100, max_fixed=100)
    if v < 0:
        s = "-" + s
    return s, e


def theta_str(th):
    s = repr(float(th))
    assert float(s) == th
    return s


def special_thetas():
    pi = math.pi
    return [1e-3, 1e-2, 0.1, 0.5, 1.0, pi / 2 - 1e-3, pi / 2, pi / 2 + 0.25, 2.0, 2.5,
            pi - 0.1, pi - 1e-2, pi - 1e-3, 1e-6, pi - 1e-6]


def build_rows(quick=False):
    rng = random.Random(20261214)
    ns = [0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 13, 16, 20, 25, 31, 32, 50, 64, 99, 100, 127, 128,
          200, 255, 256, 300, 400, 500, 511, 512, 700, 800, 1000, 1023, 1024, 1200, 1500,
          1800, 2000, 2047, 2048, 2300, 2500, 2700, 2799, 2800]
    ns += [rng.randint(2, 2800) for _ in range(10)]
    ns = sorted(set(ns))
    if quick:
        ns = [n for n in ns if n <= 200]
    spec = special_thetas()
    rows = []
    for n in ns:
        ms = {0, 1, n // 2, max(n - 1, 0), n}
        if n >= 4:
            ms.add(2)
            ms.add(rng.randint(0, n))
            ms.add(n // 4)
            ms.add((3 * n) // 4)
        for m in sorted(mm for mm in ms if mm <= n):
            # a rotating subset of the special thetas plus random ones
            k = len(rows)
            ths = [spec[(k + j * 5) % len(spec)] for j in range(3)]
            ths += [rng.uniform(0.0, math.pi)]
            for th in ths:
                rows.append((n, m, th))
    big = [] if quick else [5000, 10000]
    for n in big:
        for m in [0, 1, n // 2, n - 1, n, rng.randint(0, n)]:
            for th in [1e-3, 0.3, math.pi / 2 - 1e-3, 2.2, math.pi - 1e-2]:
                rows.append((n, m, th))
    return rows


def keep_row(n, m, th, v, d):
    """Well-conditioned for a relative comparison?"""
    if v == 0:
        return False
    s = math.sin(th)
    if m > (n + 0.5) * s:  # beyond the turning point: no zeros
        return True
    return float(abs(d) / ((n + 1) * abs(v))) <= 30.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out-dir", default=os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures"))
    ap.add_argument("--quick", action="store_true", help="n <= 200 only, for trying the script")
    args = ap.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    mp.mp.dps = BASE_DPS

    # --- self checks of the convention -------------------------------------------------
    with mp.workdps(40):
        assert abs(pbar_series(0, 0, mp.mpf(0.7)) - 1 / mp.sqrt(4 * mp.pi)) < mp.mpf(10) ** -35
        t = mp.mpf(0.7)
        assert abs(pbar_series(1, 1, t) - mp.sqrt(3 / (4 * mp.pi)) * mp.sin(t)) < mp.mpf(10) ** -35
        assert abs(pbar_series(1, 0, t) - mp.sqrt(3 / (4 * mp.pi)) * mp.cos(t)) < mp.mpf(10) ** -35
        # P_2^2 = 3 sin^2 (no CS), Pbar = sqrt(5/(4pi) * 1/24) * 3 sin^2 * sqrt2
        assert abs(pbar_series(2, 2, t) - mp.sqrt(5 / (4 * mp.pi) / 24) * 3 * mp.sin(t) ** 2 * mp.sqrt(2)) < mp.mpf(10) ** -35
        # unit norm on the sphere of Pbar_n^m cos(m phi): 2pi/2 (m>0) * int Pbar^2 sin dt
        for (n, m) in [(3, 0), (4, 2), (5, 5)]:
            I = mp.quad(lambda u: pbar_series(n, m, u) ** 2 * mp.sin(u), [0, mp.pi])
            I *= (mp.pi if m > 0 else 2 * mp.pi)
            assert abs(I - 1) < mp.mpf(10) ** -30, (n, m, I)
    # cross-check against mpmath.legenp on a sample
    rng = random.Random(7)
    nchk = 0
    for (n, m, th) in [(10, 3, 0.4), (50, 50, 0.01), (200, 7, 2.9), (300, 150, 1.2),
                       (1000, 999, 1.5), (25, 0, 3.1), (600, 1, 0.002)] + \
                      [(n, rng.randint(0, n), rng.uniform(0.01, 3.13)) for n in [5, 40, 90, 150, 400]]:
        a = pbar_checked(n, m, th)
        try:
            b = pbar_legenp(n, m, th)
        except ValueError:
            continue
        rel = abs((a - b) / a)
        assert rel < mp.mpf(10) ** -25, (n, m, th, a, b)
        nchk += 1
    print(f"cross-checked {nchk} values against mpmath.legenp", file=sys.stderr)

    header = [
        "# shtool Legendre reference values, generated by benches/python/make_legendre_ref.py",
        "# Pbar_n^m(x) = sqrt((2n+1)/(4pi) (n-m)!/(n+m)!) P_n^m(x) (sqrt(2) if m>0), x = cos(theta)",
        "# P_n^m(x) = (1-x^2)^(m/2) d^m/dx^m P_n(x): NO Condon-Shortley phase (sectorals positive)",
        "# => Pbar_0^0 = 1/sqrt(4pi); Pbar_n^m(cos t) cos(m p) has unit L2 norm on the unit sphere",
        "# theta: radians, an exact IEEE double (repr, parse with float); value computed at that exact double",
        "# value = value_mantissa * 10^value_exp10 (values below 1e-308 are representable)",
        f"# computed with mpmath {mp.__version__} (terminating 2F1 series, no recurrence), "
        f"{BASE_DPS} digits, verified at {BASE_DPS + 20} digits to {REQ_DIGITS} digits; mantissa rounded to {MANT_DIGITS} digits",
        "# rows near zeros of Pbar (|dPbar/dtheta|/((n+1)|Pbar|) > 30 inside the oscillatory region) are omitted",
    ]

    # --- values -------------------------------------------------------------------------
    t0 = time.time()
    rows = build_rows(args.quick)
    out = []
    dropped = 0
    for i, (n, m, th) in enumerate(rows):
        v = pbar_checked(n, m, th)
        with mp.workdps(25):
            d = dpbar_ladder(n, m, th) if n > 0 else mp.mpf(0)
        if not keep_row(n, m, th, v, d):
            dropped += 1
            continue
        ms, e = fmt_value(v)
        out.append(f"{n},{m},{theta_str(th)},{ms},{e}")
        if i % 200 == 0:
            print(f"  {i}/{len(rows)}  n={n} m={m}  {time.time() - t0:.0f}s", file=sys.stderr)
    # dedupe (the rotating choice may repeat a row)
    seen = set()
    uniq = []
    for line in out:
        key = line.split(",")[:3]
        key = tuple(key)
        if key not in seen:
            seen.add(key)
            uniq.append(line)
    path = os.path.join(args.out_dir, "legendre_ref.csv")
    with open(path, "w") as f:
        f.write("\n".join(header) + "\n")
        f.write("n,m,theta,value_mantissa,value_exp10\n")
        f.write("\n".join(uniq) + "\n")
    print(f"wrote {path}: {len(uniq)} rows ({dropped} near-zero rows omitted), {time.time() - t0:.0f}s", file=sys.stderr)

    # --- derivatives ----------------------------------------------------------------------
    rng = random.Random(99)
    drows = []
    for n in [0, 1, 2, 3, 4, 5, 7, 10, 16, 20, 31, 50, 64, 99, 100]:
        for m in sorted(mm for mm in {0, 1, n // 2, max(n - 1, 0), n, rng.randint(0, n)} if mm <= n):
            for th in [1e-3, 0.3, 1.2, math.pi / 2, 2.4, math.pi - 1e-3, rng.uniform(0, math.pi)]:
                drows.append((n, m, th))
    dout = []
    seen = set()
    for (n, m, th) in drows:
        if (n, m, th) in seen:
            continue
        seen.add((n, m, th))
        with mp.workdps(BASE_DPS):
            d1 = dpbar_diff(n, m, th)
            d2 = dpbar_ladder(n, m, th) if n > 0 else mp.mpf(0)
            scale = max(abs(d1), abs(pbar_series(n, m, th)) * (n + 1), mp.mpf(10) ** -40)
            assert abs(d1 - d2) / scale < mp.mpf(10) ** -35, (n, m, th, d1, d2)
        if abs(d1) < mp.mpf(10) ** -45 * scale:
            d1 = mp.mpf(0)  # exact zero (n = 0, or theta symmetric point)
        ms, e = fmt_value(d1)
        dout.append(f"{n},{m},{theta_str(th)},{ms},{e}")
    dheader = [h.replace("Legendre reference values", "Legendre derivative reference values d/dtheta Pbar_n^m(cos theta)")
               for h in header[:-1]]
    dheader.append("# derivative by mpmath.diff, cross-checked with the m-ladder identity; all rows kept "
                   "(compare with tolerance relative to max(|dPbar|, (n+1)|Pbar|))")
    path = os.path.join(args.out_dir, "legendre_deriv_ref.csv")
    with open(path, "w") as f:
        f.write("\n".join(dheader) + "\n")
        f.write("n,m,theta,value_mantissa,value_exp10\n")
        f.write("\n".join(dout) + "\n")
    print(f"wrote {path}: {len(dout)} rows, {time.time() - t0:.0f}s", file=sys.stderr)


if __name__ == "__main__":
    main()
