#!/usr/bin/env python3
"""Side-by-side single-thread speed of scalar spherical-harmonic transforms on a
Gauss-Legendre grid: pyshtools (Fortran "shtools" backend; the "ducc" backend
too, for information), shtns, ducc0 and shtool (`shtool bench sht --json`).

    python benches/python/compare_sht.py [--shtool target/release/shtool]
        [--degrees 20,50,100,200,500,1000] [--min-time 0.3] [--out table.md]
        [--json-out results.json] [--python-only]

Every library does the real-valued scalar transform of band limit N
(coefficients n <= N, all m) on its own Gauss-Legendre grid of about
(N+1) x (2N+1) points (the exact sizes used are written in the results):

  pyshtools  MakeGridGLQ / SHExpandGLQ with zero, w from SHGLQ (precomputed),
             norm=4 (orthonormal), csphase=1, grid (N+1) x (2N+1)
  shtns      sht(N, N, 1, orthonormal, nthreads=1), set_grid(nlat, nphi, sht_gauss),
             in-place SH_to_spat / spat_to_SH on preallocated arrays
             (nlat = N+1 rounded up to even and >= 32, shtns' own minimum)
  ducc0      sht.synthesis_2d / sht.analysis_2d, geometry="GL", spin 0,
             ntheta = N+1, nthreads=1, preallocated output
  (shtns and ducc0: nphi = the smallest even 2,3,5,7-smooth length >= 2N+1,
   e.g. 42, 108, 210, 420, 1008, 2016: with 2N+1 or 2N+2 some N give a
   prime factor such as 101 and a slow FFT, which would flatter shtool;
   pyshtools' GLQ routines only take (N+1) x (2N+1))
  shtool     whatever `shtool bench sht --degrees ... --threads 1 --json` reports

Timing: one warm-up call, then repeated calls until at least --min-time seconds
and at least 5 calls have been spent (at most 200 calls); the median is reported.
All set-up (plans, nodes, weights, tables) is outside the timed region.
Single thread: OMP_NUM_THREADS=1 (and the BLAS variables) are set before numpy
is imported; shtns and ducc0 also get nthreads=1.
Each library's round trip synthesis -> analysis on random coefficients is
checked (max abs error / max |c|) so that a library doing the wrong thing shows.
"""
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

MIN_REPS = 5
MAX_REPS = 200


def timeit(fn, min_time):
    fn()  # warm-up
    ts = []
    t_start = time.perf_counter()
    while len(ts) < MIN_REPS or (time.perf_counter() - t_start < min_time and len(ts) < MAX_REPS):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), len(ts), min(ts)


def fft_nphi(N):
    """Smallest even 7-smooth length >= 2N+1 (FFT-friendly ring length, used for shtns and ducc0)."""
    n = 2 * N + 1
    while True:
        if n % 2 == 0:
            k = n
            for p in (2, 3, 5, 7):
                while k % p == 0:
                    k //= p
            if k == 1:
                return n
        n += 1


def random_real_coeffs(N, rng):
    """cilm[2, N+1, N+1] with a decaying spectrum; sine part of m = 0 zero."""
    n = np.arange(N + 1)[:, None]
    m = np.arange(N + 1)[None, :]
    c = rng.standard_normal((2, N + 1, N + 1)) / (1.0 + n) ** 1.0
    c[:, m[0] > n[:, 0][:, None]] = 0.0
    c[1, :, 0] = 0.0
    return c


# --------------------------------------------------------------------------------------
def bench_pyshtools(N, min_time, backend):
    import pyshtools as pysh

    if backend == "ducc":
        pysh.backends.select_preferred_backend("ducc", nthreads=1)
    else:
        pysh.backends.select_preferred_backend(backend)
    ex = pysh.backends.preferred_backend_module()
    rng = np.random.default_rng(N)
    cilm = random_real_coeffs(N, rng)
    zero, w = pysh.backends.shtools.SHGLQ(N)  # ignored by the ducc backend
    grid = ex.MakeGridGLQ(cilm, zero, norm=4, csphase=1)
    back = ex.SHExpandGLQ(grid, w, zero, norm=4, csphase=1)
    err = float(np.max(np.abs(back - cilm)) / np.max(np.abs(cilm)))
    ts, ns, ts_min = timeit(lambda: ex.MakeGridGLQ(cilm, zero, norm=4, csphase=1), min_time)
    ta, na, ta_min = timeit(lambda: ex.SHExpandGLQ(grid, w, zero, norm=4, csphase=1), min_time)
    pysh.backends.select_preferred_backend("shtools")
    return {"synthesis": ts, "analysis": ta, "reps": [ns, na], "min": [ts_min, ta_min], "grid": list(grid.shape), "roundtrip_max_abs_error": err}


def bench_shtns(N, min_time):
    import shtns

    sh = shtns.sht(N, N, 1, shtns.sht_orthonormal | shtns.SHT_NO_CS_PHASE, 1)
    nlat = max(32, N + 1 + ((N + 1) % 2))
    nphi = fft_nphi(N)
    sh.set_grid(nlat, nphi, shtns.sht_gauss, 1.0e-10)
    rng = np.random.default_rng(N)
    qlm = sh.spec_array()
    qlm[:] = rng.standard_normal(qlm.shape) + 1j * rng.standard_normal(qlm.shape)
    qlm[sh.m == 0] = qlm[sh.m == 0].real  # real field
    qlm /= (1.0 + sh.l)
    spat = sh.spat_array()
    back = sh.spec_array()
    sh.SH_to_spat(qlm, spat)
    sh.spat_to_SH(spat, back)
    err = float(np.max(np.abs(back - qlm)) / np.max(np.abs(qlm)))
    ts, ns, ts_min = timeit(lambda: sh.SH_to_spat(qlm, spat), min_time)
    ta, na, ta_min = timeit(lambda: sh.spat_to_SH(spat, back), min_time)
    return {"synthesis": ts, "analysis": ta, "reps": [ns, na], "min": [ts_min, ta_min], "grid": [int(sh.nlat), int(sh.nphi)],
            "roundtrip_max_abs_error": err}


def bench_ducc0(N, min_time):
    import ducc0

    ntheta, nphi = N + 1, fft_nphi(N)
    rng = np.random.default_rng(N)
    nalm = (N + 1) * (N + 2) // 2
    alm = (rng.standard_normal((1, nalm)) + 1j * rng.standard_normal((1, nalm)))
    alm[0, : N + 1] = alm[0, : N + 1].real  # m = 0 block (healpy order: m-major) is real
    ls = np.concatenate([np.arange(m, N + 1) for m in range(N + 1)])
    alm /= (1.0 + ls)[None, :]
    m = np.empty((1, ntheta, nphi))
    back = np.empty_like(alm)
    kw = dict(spin=0, lmax=N, geometry="GL", nthreads=1)
    ducc0.sht.synthesis_2d(alm=alm, ntheta=ntheta, nphi=nphi, map=m, **kw)
    ducc0.sht.analysis_2d(map=m, alm=back, **kw)
    err = float(np.max(np.abs(back - alm)) / np.max(np.abs(alm)))
    ts, ns, ts_min = timeit(lambda: ducc0.sht.synthesis_2d(alm=alm, ntheta=ntheta, nphi=nphi, map=m, **kw), min_time)
    ta, na, ta_min = timeit(lambda: ducc0.sht.analysis_2d(map=m, alm=back, **kw), min_time)
    return {"synthesis": ts, "analysis": ta, "reps": [ns, na], "min": [ts_min, ta_min], "grid": [ntheta, nphi], "roundtrip_max_abs_error": err}


# --------------------------------------------------------------------------------------
def machine_info():
    model = None
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except Exception:
        pass
    flags = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    fl = set(line.split(":", 1)[1].split())
                    flags = " ".join(x for x in ("avx2", "fma", "avx512f") if x in fl)
                    break
    except Exception:
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {"cpu": model or platform.processor(), "simd": flags, "loadavg_1min_at_end": load, "logical_cpus": os.cpu_count(),
            "python": platform.python_version(), "platform": platform.platform()}


def versions():
    v = {}
    for mod in ("numpy", "pyshtools", "ducc0", "shtns"):
        try:
            m = __import__(mod)
            v[mod] = getattr(m, "__version__", "?")
        except Exception as e:  # pragma: no cover
            v[mod] = f"not available ({e.__class__.__name__}: {e})"
    return v


def run_shtool(path, degrees):
    if not path or not os.path.exists(path):
        print(f"# shtool binary not found at {path!r}: showing the Python libraries only", file=sys.stderr)
        return None, None
    cmd = [path, "bench", "sht", "--degrees", ",".join(map(str, degrees)), "--threads", "1", "--json"]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    except Exception as e:
        print(f"# running {' '.join(cmd)} failed: {e}", file=sys.stderr)
        return None, cmd
    if p.returncode != 0:
        print(f"# {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()[:500]}", file=sys.stderr)
        return None, cmd
    try:
        recs = json.loads(p.stdout)
    except json.JSONDecodeError as e:
        print(f"# could not parse shtool output as JSON ({e}); first 300 chars: {p.stdout[:300]!r}", file=sys.stderr)
        return None, cmd
    return recs, cmd


def fmt_t(t):
    if t is None:
        return "–"
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.3f} s"


def fmt_r(x):
    return "–" if x is None else f"{x:.2f}"


def table(results, ours, ours_pps=None):
    libs = ["pyshtools", "shtns", "ducc0"]
    extra = "pyshtools-ducc" in next(iter(results.values()), {})
    head = ["N", "op", "pyshtools (Fortran)", "shtns", "ducc0"]
    if extra:
        head.append("pyshtools (ducc backend)")
    head += ["fastest of shtns/ducc0", "shtool", "shtool / pyshtools", "shtool / min(shtns, ducc0)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for N in sorted(results):
        for op in ("synthesis", "analysis"):
            r = results[N]
            t = {lib: (r.get(lib) or {}).get(op) for lib in libs}
            cands = [x for x in (t["shtns"], t["ducc0"]) if x is not None]
            best = min(cands) if cands else None
            o = (ours or {}).get((N, op))
            row = [str(N), op] + [fmt_t(t[lib]) for lib in libs]
            if extra:
                row.append(fmt_t((r.get("pyshtools-ducc") or {}).get(op)))
            row += [fmt_t(best), fmt_t(o),
                    fmt_r(o / t["pyshtools"] if o and t["pyshtools"] else None),
                    fmt_r(o / best if o and best else None)]
            lines.append("| " + " | ".join(row) + " |")
    if ours:
        pts = sorted((N, s) for (N, op), s in ours.items() if op == "points")
        for N, s in pts:
            pps = (ours_pps or {}).get(N)
            cell = f"{pps / 1e6:.1f} M points/s" if pps else fmt_t(s)
            lines.append(f"| {N} | points | – | – | – |" + (" – |" if extra else "") + f" – | {cell} | – | – |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shtool", default="target/release/shtool", help="path to the shtool binary")
    ap.add_argument("--degrees", default="20,50,100,200,500,1000")
    ap.add_argument("--min-time", type=float, default=0.3, help="seconds spent per (library, N, op) at least")
    ap.add_argument("--out", help="also write the markdown report here")
    ap.add_argument("--json-out", help="write raw results (JSON) here")
    ap.add_argument("--python-only", action="store_true", help="do not run shtool")
    ap.add_argument("--runs", type=int, default=1,
                    help="repeat the whole sweep; each entry keeps the lowest of the runs' medians "
                         "(damps the effect of other jobs on a shared machine)")
    ap.add_argument("--no-pyshtools-ducc", action="store_true", help="skip pyshtools' ducc backend column")
    args = ap.parse_args()
    degrees = [int(x) for x in args.degrees.split(",") if x.strip()]

    benches = [("pyshtools", lambda N: bench_pyshtools(N, args.min_time, "shtools")),
               ("shtns", lambda N: bench_shtns(N, args.min_time)),
               ("ducc0", lambda N: bench_ducc0(N, args.min_time))]
    if not args.no_pyshtools_ducc:
        benches.append(("pyshtools-ducc", lambda N: bench_pyshtools(N, args.min_time, "ducc")))

    t_all = time.time()
    results = {N: {} for N in degrees}
    all_runs = []
    for run in range(args.runs):
        this = {}
        for N in degrees:
            this[N] = {}
            for name, fn in benches:
                try:
                    r = fn(N)
                except Exception as e:
                    print(f"# {name} N={N} failed: {e.__class__.__name__}: {e}", file=sys.stderr)
                    r = None
                this[N][name] = r
                if r:
                    print(f"# run {run + 1} N={N:5d} {name:15s} synth {fmt_t(r['synthesis']):>10s}  "
                          f"analysis {fmt_t(r['analysis']):>10s}  grid {r['grid']}  "
                          f"roundtrip {r['roundtrip_max_abs_error']:.1e}", file=sys.stderr)
                # keep, per entry, the run with the lowest median
                best = results[N].get(name)
                if r and (best is None or best is False):
                    results[N][name] = dict(r)
                elif r:
                    for op in ("synthesis", "analysis"):
                        if r[op] < best[op]:
                            best[op] = r[op]
                elif name not in results[N]:
                    results[N][name] = None
        all_runs.append({str(N): v for N, v in this.items()})

    ours = None
    ours_pps = None
    ours_raw = None
    cmd = None
    if not args.python_only:
        ours_raw = []
        for run in range(args.runs):
            recs, cmd = run_shtool(args.shtool, degrees)
            if not recs:
                break
            ours_raw.append(recs)
            ours = ours if ours is not None else {}
            ours_pps = ours_pps if ours_pps is not None else {}
            for rec in recs:
                if rec.get("threads", 1) == 1 and "op" in rec and "degree" in rec:
                    key = (int(rec["degree"]), rec["op"])
                    ours[key] = min(float(rec["seconds"]), ours.get(key, float("inf")))
                    if rec["op"] == "points" and rec.get("points_per_second"):
                        N = int(rec["degree"])
                        ours_pps[N] = max(float(rec["points_per_second"]), ours_pps.get(N, 0.0))
        ours_raw = ours_raw or None

    mi = machine_info()
    ver = versions()
    report = []
    report.append(f"Machine: {mi['cpu']} ({mi['logical_cpus']} logical CPUs; {mi['simd']}), Python {mi['python']}, "
                  f"{mi['platform']}; 1-min load average at the end: {mi['loadavg_1min_at_end']}")
    report.append("Versions: " + ", ".join(f"{k} {v}" for k, v in ver.items()))
    report.append("Single thread (OMP_NUM_THREADS=1, nthreads=1); median of >= 5 calls and >= "
                  f"{args.min_time} s per entry" + (f", lowest median of {args.runs} sweeps" if args.runs > 1 else "")
                  + f"; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    if cmd:
        report.append("shtool: `" + " ".join(cmd) + "`" + ("" if ours else " (failed, see stderr)"))
    else:
        report.append("shtool: not run")
    report.append("")
    report.append(table(results, ours, ours_pps))
    text = "\n".join(report)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json_out:
        doc = {"machine": mi, "versions": ver, "min_time": args.min_time, "degrees": degrees,
               "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "wall_seconds": round(time.time() - t_all, 1),
               "runs": args.runs,
               "results": {str(N): v for N, v in results.items()},
               "results_per_run": all_runs,
               "shtool_command": cmd, "shtool_records": ours_raw}
        with open(args.json_out, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
