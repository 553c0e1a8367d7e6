"""Time ducc0.sht.synthesis_general (pointwise evaluation of a real band-limited series at
random directions), single thread, as `shtool bench sht` times PointEvaluator.

Problem: lmax N, random coefficients with a decaying spectrum, npts directions uniform on the
sphere (cos θ uniform in [-1, 1], φ uniform in [0, 2π)), one warm-up call, then `--repeats`
calls; median, min and max of the wall-clock time (and of the thread CPU time) are printed.
ducc0 evaluates by a 2D transform onto an oversampled grid plus a non-uniform FFT; its
accuracy is set by `epsilon` (one line per epsilon). r with gradient is timed as the spin-0
call plus the spin-1 "DERIV1" call. The max difference against the tightest epsilon (2.1e-13)
on 2000 of the points is printed too.

    OMP_NUM_THREADS=1 python benches/python/ducc0_points.py --lmax 20 --points 200000
"""
import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import ducc0  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lmax", type=int, default=20)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=11)
    ap.add_argument("--epsilon", type=float, nargs="+", default=[1e-5, 1e-10, 3e-13])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--dump", metavar="DIR",
                    help="write the problem (coeffs.f64, points.f64), a 40-digit mpmath reference "
                         "at the first --ref-points directions (ref.f64: r, dr/dθ, dr/dφ) and "
                         "ducc0's errors against it, for examples/points_vs_ducc0.rs")
    ap.add_argument("--ref-points", type=int, default=2000)
    a = ap.parse_args()
    rng = np.random.default_rng(7)
    L = a.lmax
    nalm = (L + 1) * (L + 2) // 2
    alm = np.zeros((1, nalm), dtype=np.complex128)
    i = 0
    for m in range(L + 1):
        for n in range(m, L + 1):
            s = 1.0 / (n + 1)
            alm[0, i] = rng.standard_normal() * s + (1j * rng.standard_normal() * s if m > 0 else 0)
            i += 1
    alm[0, 0] = 10.0
    loc = np.empty((a.points, 2))
    loc[:, 0] = np.arccos(1.0 - 2.0 * rng.random(a.points))
    loc[:, 1] = 2.0 * np.pi * rng.random(a.points)
    out = np.empty((1, a.points))
    refs = None
    if a.dump:
        refs = dump(a.dump, L, alm, loc, a.ref_points)
    # reference: epsilon-free evaluation of a few points through ducc0's exact 2D synthesis is not
    # available for scattered points, so use the tightest epsilon as the reference
    ref = ducc0.sht.synthesis_general(alm=alm, spin=0, lmax=L, loc=loc[:2000], epsilon=2.1e-13,
                                      nthreads=1)
    rows = []
    out2 = np.empty((2, a.points))
    for eps in a.epsilon:
        # r and its gradient: the spin-0 values plus the spin-1 "DERIV1" synthesis of the same
        # coefficients (∂r/∂θ and (1/sin θ) ∂r/∂φ), two calls
        def grad():
            ducc0.sht.synthesis_general(alm=alm, spin=0, lmax=L, loc=loc, epsilon=eps,
                                        nthreads=1, map=out)
            ducc0.sht.synthesis_general(alm=alm, spin=1, lmax=L, loc=loc, epsilon=eps,
                                        nthreads=1, map=out2, mode="DERIV1")
        grad()
        gcpu = []
        for _ in range(a.repeats):
            c0 = time.thread_time()
            grad()
            gcpu.append(time.thread_time() - c0)
        gcpu.sort()
        f = lambda: ducc0.sht.synthesis_general(alm=alm, spin=0, lmax=L, loc=loc, epsilon=eps,
                                                nthreads=1, map=out)
        f()
        wall, cpu = [], []
        for _ in range(a.repeats):
            t0, c0 = time.perf_counter(), time.thread_time()
            f()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
        wall.sort()
        cpu.sort()
        err = float(np.max(np.abs(out[0, :2000] - ref[0])))
        r = dict(lmax=L, points=a.points, epsilon=eps, wall_median=wall[len(wall) // 2],
                 wall_min=wall[0], wall_max=wall[-1], cpu_median=cpu[len(cpu) // 2],
                 cpu_min=cpu[0], cpu_max=cpu[-1],
                 mpts_wall=a.points / wall[len(wall) // 2] / 1e6,
                 mpts_cpu=a.points / cpu[len(cpu) // 2] / 1e6, max_abs_diff_vs_eps_2e13=err,
                 grad_cpu_median=gcpu[len(gcpu) // 2], grad_cpu_min=gcpu[0], grad_cpu_max=gcpu[-1],
                 grad_mpts_cpu=a.points / gcpu[len(gcpu) // 2] / 1e6)
        if refs is not None:
            k = len(refs)
            rr = np.array([v[0] for v in refs])
            ducc0.sht.synthesis_general(alm=alm, spin=1, lmax=L, loc=loc[:k], epsilon=eps,
                                        nthreads=1, map=out2[:, :k], mode="DERIV1")
            dth = np.array([v[1] for v in refs])
            dph = np.array([v[2] for v in refs]) / np.sin(loc[:k, 0])
            r["max_abs_err_vs_mpmath"] = float(np.max(np.abs(out[0, :k] - rr)))
            r["max_rel_err_vs_mpmath"] = r["max_abs_err_vs_mpmath"] / float(np.max(np.abs(rr)))
            # DERIV1 returns (∂θ r, (1/sin θ) ∂φ r) up to the sign convention of each component
            eg = [min(float(np.max(np.abs(out2[i, :k] - sg * ref))) for sg in (1.0, -1.0))
                  for i, ref in ((0, dth), (1, dph))]
            r["grad_max_abs_err_vs_mpmath"] = max(eg)
        rows.append(r)
        if not a.json:
            print(f"ducc0 {ducc0.__version__} synthesis_general lmax={L} eps={eps:.1e}: "
                  f"wall median {r['wall_median']*1e3:.2f} ms ({r['wall_min']*1e3:.2f}-"
                  f"{r['wall_max']*1e3:.2f}) = {r['mpts_wall']:.2f} M points/s; cpu median "
                  f"{r['cpu_median']*1e3:.2f} ms ({r['cpu_min']*1e3:.2f}-{r['cpu_max']*1e3:.2f})"
                  f" = {r['mpts_cpu']:.2f} M points/s; r+gradient cpu median "
                  f"{r['grad_cpu_median']*1e3:.2f} ms = {r['grad_mpts_cpu']:.2f} M points/s; "
                  f"|diff| vs eps 2.1e-13: {err:.1e}")
            if refs is not None:
                print(f"  vs 40-digit mpmath at {len(refs)} points: max |r err| "
                      f"{r['max_abs_err_vs_mpmath']:.2e} (relative to max|r| "
                      f"{r['max_rel_err_vs_mpmath']:.2e}), max |grad err| "
                      f"{r['grad_max_abs_err_vs_mpmath']:.2e}")
    if a.json:
        print(json.dumps(rows, indent=1))


def dump(d, L, alm, loc, k):
    """Problem files for examples/points_vs_ducc0.rs and a 40-digit reference (mpmath) of r and
    its θ-, φ-derivatives at the first k directions, from the real-form sum with fully
    normalised P̄_n^m (no Condon–Shortley phase): a = (−1)^m √2 Re a_nm, b = −(−1)^m √2 Im a_nm."""
    import mpmath as mp
    mp.mp.dps = 40
    os.makedirs(d, exist_ok=True)
    tri = []
    i = 0
    idx = {}
    for m in range(L + 1):
        for n in range(m, L + 1):
            idx[(n, m)] = i
            i += 1
    for n in range(L + 1):
        for m in range(n + 1):
            z = alm[0, idx[(n, m)]]
            tri += [z.real, z.imag]
    np.asarray([L] + tri, dtype="<f8").tofile(os.path.join(d, "coeffs.f64"))
    np.ascontiguousarray(loc, dtype="<f8").tofile(os.path.join(d, "points.f64"))
    sq2 = mp.sqrt(2)
    ab = {}
    for n in range(L + 1):
        for m in range(n + 1):
            z = alm[0, idx[(n, m)]]
            if m == 0:
                ab[(n, m)] = (mp.mpf(z.real), mp.mpf(0))
            else:
                sg = -1 if m % 2 else 1
                ab[(n, m)] = (sg * sq2 * mp.mpf(z.real), -sg * sq2 * mp.mpf(z.imag))
    refs = []
    for j in range(k):
        th, ph = mp.mpf(loc[j, 0]), mp.mpf(loc[j, 1])
        x, s = mp.cos(th), mp.sin(th)
        r = dt = dp = mp.mpf(0)
        pmm = 1 / mp.sqrt(4 * mp.pi)
        for m in range(L + 1):
            if m == 1:
                pmm = mp.sqrt(3) * s / mp.sqrt(4 * mp.pi)
            elif m > 1:
                pmm = pmm * mp.sqrt(mp.mpf(2 * m + 1) / (2 * m)) * s
            cm, sm = mp.cos(m * ph), mp.sin(m * ph)
            prev, cur = mp.mpf(0), pmm
            for n in range(m, L + 1):
                if n > m:
                    al = mp.sqrt(mp.mpf(4 * n * n - 1) / ((n - m) * (n + m)))
                    be = mp.sqrt(mp.mpf((2 * n + 1) * (n - 1 - m) * (n - 1 + m))
                                 / ((2 * n - 3) * (n - m) * (n + m))) if n > m + 1 else 0
                    prev, cur = cur, al * x * cur - be * prev
                e = mp.sqrt(mp.mpf((2 * n + 1) * (n - m) * (n + m)) / (2 * n - 1)) if n else 0
                dpd = (n * x * cur - e * prev) / s
                a_, b_ = ab[(n, m)]
                r += cur * (a_ * cm + b_ * sm)
                dt += dpd * (a_ * cm + b_ * sm)
                dp += cur * m * (b_ * cm - a_ * sm)
        refs.append((float(r), float(dt), float(dp)))
    np.asarray(refs, dtype="<f8").tofile(os.path.join(d, "ref.f64"))
    return refs


if __name__ == "__main__":
    main()
