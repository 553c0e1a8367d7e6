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
        rows.append(r)
        if not a.json:
            print(f"ducc0 {ducc0.__version__} synthesis_general lmax={L} eps={eps:.1e}: "
                  f"wall median {r['wall_median']*1e3:.2f} ms ({r['wall_min']*1e3:.2f}-"
                  f"{r['wall_max']*1e3:.2f}) = {r['mpts_wall']:.2f} M points/s; cpu median "
                  f"{r['cpu_median']*1e3:.2f} ms ({r['cpu_min']*1e3:.2f}-{r['cpu_max']*1e3:.2f})"
                  f" = {r['mpts_cpu']:.2f} M points/s; r+gradient cpu median "
                  f"{r['grad_cpu_median']*1e3:.2f} ms = {r['grad_mpts_cpu']:.2f} M points/s; "
                  f"|diff| vs eps 2.1e-13: {err:.1e}")
    if a.json:
        print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
