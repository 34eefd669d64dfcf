"""Benchmark: the compiled fast engine against the reference engine, one design and batches.

Run:  .venv/bin/python benchmarks/engine.py [--designs 400] [--repeat 5]

Everything is measured in this one run on this machine; compare the ratios, not
absolute times, across machines (and note the load average printed first). Every
ratio is against a baseline measured in this same run. Timings are the best of
``--repeat`` runs unless said otherwise; the reference engine with pure-Python
kernels runs in a child process (``MAGSWIM_NO_JIT=1``) and is timed once.

Rows:
  1. the prototype (examples/paper-prototype.toml, C_c = 4.22 N s/m) to the periodic
     steady state + averaging window: fast (radau / dopri5 contact stepper), reference
     (compiled kernels), reference (Python kernels);
  2. the same at C_c = 50 N s/m (stiff contact);
  3. ten revolutions with ``magswim.engine.integrate``;
  4. the contact stepper against C_c: steps and time, radau vs dopri5;
  5. batch throughput (compiled batch on 1 and 2 threads, ``simulate_many``);
  6. a second process: import + first ``simulate()`` from numba's disk cache;
  and the paper's C_c rule on the prototype, fast vs reference.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import best  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
EXAMPLE = os.path.join(ROOT, "examples", "paper-prototype.toml")
CC_PROTO = 4.22  # N s/m: the paper's rule's C_c for the prototype at 4 Hz, rounded
CC_STIFF = 50.0  # N s/m
CC_SWEEP = (CC_PROTO, 15.0, 50.0, 500.0)
REVOLUTIONS = 10


def random_designs(base, n, seed=1):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(base.with_changes({
            "drive.frequency": float(rng.uniform(3.0, 6.0)),
            "flap.youngs_modulus": float(rng.uniform(1.4e6, 2.2e6)),
            "magnets.dipole_moment": float(rng.uniform(8e-3, 1.0e-2)),
            "fluid.drag_coefficient": float(rng.uniform(0.2, 0.5)),
            "contact.damping": float(rng.uniform(5.0, 15.0)),
        }))
    return out


def prototype(cc):
    import magswim

    return magswim.load_design(EXAMPLE).with_changes({"contact.damping": cc})


def ten_revolutions(engine, design, stepper="radau"):
    """``integrate`` REVOLUTIONS rotor revolutions from rest; returns a callable -> Interval."""
    from magswim.api import initial_phase
    from magswim.engine import integrate
    from magswim.physics import model as m

    cc = float(design.contact.damping)
    p = m.pack_parameters(design, cc, initial_phase(design))
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    c0, h0 = m.initial_mode(0.0, y0, p)
    t1 = REVOLUTIONS / design.drive.frequency
    return lambda: integrate(engine, p, y0, c0, h0, 0.0, t1, design.solver.rtol, stepper=stepper)


def python_kernels_child():
    """Run with MAGSWIM_NO_JIT=1: the reference engine with every magswim kernel (physics and
    pipeline) as plain Python. Each measurement once; prints one JSON object."""
    from magswim.analysis import pipeline as pl
    from magswim.engine import Rec

    # the pipeline's kernels must be plain functions here, not numba dispatchers
    assert not hasattr(pl.steady, "py_func") and not hasattr(pl.solve_design, "py_func"), "MAGSWIM_NO_JIT ignored"
    out = {}
    for cc in (CC_PROTO, CC_STIFF):
        d = prototype(cc)
        t, s = best(lambda: pl.solve(d, "reference", shoot=False), 1)
        out[repr(cc)] = {"t": t, "status": s.status, "nsteps": s.stat(pl.Stats.NSTEPS), "nfev": s.stat(pl.Stats.NFEV),
                         "periods": s.stat(pl.Stats.PERIODS), "path": s.stat(pl.Stats.PATH),
                         "thrust": s.scalars.get("thrust_total_N", float("nan"))}
    t, iv = best(ten_revolutions("reference", prototype(CC_PROTO)), 1)
    out["ten"] = {"t": t, "status": iv.status, "nsteps": iv[Rec.NSTEPS], "nfev": iv[Rec.NFEV]}
    print(json.dumps(out))


def run_child(args, env=None):
    p = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"child {args[:2]} exit {p.returncode}: {(p.stderr or p.stdout).strip()[-800:]}")
    return p.stdout


def ms(t):
    return f"{t * 1e3:9.3f} ms" if t < 1 else f"{t * 1e3:9.1f} ms"


def rel(a, b):
    return abs(a - b) / abs(b) if b else abs(a - b)


def main(argv=None):
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--python-kernels-child":
        return python_kernels_child()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=400, help="designs in the batch measurement")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many runs")
    args = ap.parse_args(argv)
    rep = max(1, args.repeat)
    t_all = time.perf_counter()
    la = os.getloadavg()
    print(f"load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}; {os.cpu_count()} cores, "
          f"{platform.processor() or platform.machine()}, python {platform.python_version()}")

    t_import = time.perf_counter()
    import numba

    import magswim
    from magswim.analysis import outputs
    from magswim.analysis import pipeline as pl
    from magswim.batch import simulate_many
    from magswim.engine import _loop
    from magswim.engine import Rec, Status

    t_import = time.perf_counter() - t_import
    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads at most; "
          f"import of magswim + pipeline {t_import * 1e3:.0f} ms\n")

    path_name = {pl.PATH_SHOOTING: "shooting", pl.PATH_MARCH: "march"}

    def stats(s):
        return (int(s.stat(pl.Stats.NSTEPS)), int(s.stat(pl.Stats.NFEV)), int(s.stat(pl.Stats.PERIODS)),
                path_name.get(int(s.stat(pl.Stats.PATH)), "?"))

    d0 = prototype(CC_PROTO)
    t, s = best(lambda: pl.solve(d0, "fast"), 1)
    print(f"first pl.solve(prototype, 'fast') in this process (loads the compiled code from numba's disk cache): "
          f"{t * 1e3:.1f} ms ({s.status})")
    pl.solve(d0, "fast", stepper="dopri5")
    pl.solve(d0, "reference")

    # ---- the reference engine with Python kernels, once, in a child process (before the
    # in-process measurements, so its numbers are at hand for every section)
    env = dict(os.environ, MAGSWIM_NO_JIT="1")
    t_child = time.perf_counter()
    py = json.loads(run_child([os.path.abspath(__file__), "--python-kernels-child"], env=env).strip().splitlines()[-1])
    t_child = time.perf_counter() - t_child

    # ---- 1, 2: one design to the periodic steady state + window
    for label, cc in (("1", CC_PROTO), ("2", CC_STIFF)):
        d = prototype(cc)
        f_r = lambda: pl.solve(d, "fast", stepper="radau")  # noqa: E731
        f_d = lambda: pl.solve(d, "fast", stepper="dopri5")  # noqa: E731
        f_ref = lambda: pl.solve(d, "reference")  # noqa: E731
        f_r()
        f_d()
        t_r, s_r = best(f_r, rep * 20)
        t_d, s_d = best(f_d, rep * 20)
        t_ref, s_ref = best(f_ref, rep)
        pyr = py[repr(cc)]
        stiff = " (stiff contact)" if cc == CC_STIFF else ""
        print(f"\n{label}. prototype at {d.drive.frequency:g} Hz, rtol {d.solver.rtol:g}, C_c = {cc:g} N s/m{stiff}: "
              f"periodic steady state + averaging window ({d.solver.average_cycles} cycle, "
              f"{d.solver.samples_per_period} samples/period)")
        print(f"   {'engine':42s} {'time':>12s} {'steps':>7s} {'rhs evals':>9s} {'periods':>7s} {'path':>9s}  "
              f"{'radau speed-up':>16s}  {'dopri5 speed-up':>16s}")
        rows = [("fast, radau contact stepper", t_r, stats(s_r)),
                ("fast, dopri5 contact stepper", t_d, stats(s_d)),
                ("reference, compiled kernels", t_ref, stats(s_ref)),
                ("reference, Python kernels (1 run, march)", pyr["t"],
                 (int(pyr["nsteps"]), int(pyr["nfev"]), int(pyr["periods"]), path_name.get(int(pyr["path"]), "?")))]
        for i, (name, t, (ns, nf, per, path)) in enumerate(rows):
            r1 = "" if i == 0 else f"{t / t_r:14.1f}x"
            r2 = "" if i < 2 else f"{t / t_d:14.1f}x"
            print(f"   {name:42s} {ms(t)} {ns:7d} {nf:9d} {per:7d} {path:>9s}  {r1:>16s}  {r2:>16s}")
        print(f"   statuses: {s_r.status}, {s_d.status}, {s_ref.status}, {pyr['status']}; "
              f"per step: fast radau {t_r / max(1, stats(s_r)[0]) * 1e6:.2f} us, dopri5 "
              f"{t_d / max(1, stats(s_d)[0]) * 1e6:.2f} us, reference {t_ref / max(1, stats(s_ref)[0]) * 1e6:.1f} us, "
              f"Python kernels {pyr['t'] / max(1, pyr['nsteps']) * 1e6:.0f} us")
        th = s_ref.scalars.get("thrust_total_N", np.nan)
        th_r = s_r.scalars.get("thrust_total_N", np.nan)
        th_d = s_d.scalars.get("thrust_total_N", np.nan)
        print(f"   agreement: thrust_total_N relative to the compiled reference: radau {rel(th_r, th):.1e}, "
              f"dopri5 {rel(th_d, th):.1e}, Python kernels {rel(pyr['thrust'], th):.1e}; "
              f"dopri5 and reference take the same steps: {'yes' if stats(s_d)[0] == stats(s_ref)[0] else 'no'}")

    # ---- 3: ten revolutions, one interval
    d = prototype(CC_PROTO)
    f_r, f_d, f_ref = (ten_revolutions("fast", d, "radau"), ten_revolutions("fast", d, "dopri5"),
                       ten_revolutions("reference", d))
    f_r()
    f_d()
    t_r, iv_r = best(f_r, rep * 4)
    t_d, iv_d = best(f_d, rep * 4)
    t_ref, iv_ref = best(f_ref, rep)
    pyt = py["ten"]
    print(f"\n3. ten revolutions from rest ({REVOLUTIONS / d.drive.frequency:g} s, "
          f"{REVOLUTIONS * d.rotor.n_magnets} flap periods), one engine.integrate interval, C_c = {CC_PROTO:g} N s/m")
    print(f"   {'engine':42s} {'time':>12s} {'steps':>7s} {'rhs evals':>9s}  {'radau speed-up':>16s}")
    for i, (name, t, ns, nf) in enumerate((("fast, radau contact stepper", t_r, iv_r[Rec.NSTEPS], iv_r[Rec.NFEV]),
                            ("fast, dopri5 contact stepper", t_d, iv_d[Rec.NSTEPS], iv_d[Rec.NFEV]),
                            (f"reference, compiled kernels (best of {rep})", t_ref, iv_ref[Rec.NSTEPS],
                             iv_ref[Rec.NFEV]),
                            ("reference, Python kernels (1 run)", pyt["t"], pyt["nsteps"], pyt["nfev"]))):
        r1 = "" if i == 0 else f"{t / t_r:14.1f}x"
        print(f"   {name:42s} {ms(t)} {int(ns):7d} {int(nf):9d}  {r1:>16s}")
    print("   (speed-up: that row's time over the fast engine's; the radau column is fast with the radau contact stepper)")
    print(f"   statuses: {iv_r.status}, {iv_d.status}, {iv_ref.status}, {pyt['status']}")

    # ---- 4: the contact stepper against C_c
    print("\n4. contact stepper against C_c (fast engine, prototype, steady state + window; "
          "the impact transient is always Dormand-Prince)")
    print(f"   {'C_c [N s/m]':>11s} {'radau steps':>11s} {'radau time':>12s} {'dopri5 steps':>12s} {'dopri5 time':>12s}"
          f" {'dopri5/radau':>12s}  status")
    for cc in CC_SWEEP:
        ds = prototype(cc)
        f_r = lambda: pl.solve(ds, "fast", stepper="radau")  # noqa: E731
        f_d = lambda: pl.solve(ds, "fast", stepper="dopri5")  # noqa: E731
        t_r, s_r = best(f_r, rep * 4)
        t_d, s_d = best(f_d, rep * 4)
        print(f"   {cc:11g} {stats(s_r)[0]:11d} {ms(t_r)} {stats(s_d)[0]:12d} {ms(t_d)} {t_d / t_r:11.1f}x  "
              f"{s_r.status}/{s_d.status}")

    # ---- the paper's C_c rule on the prototype
    da = magswim.load_design(EXAMPLE).with_changes({"contact.damping": "auto"})
    t_rf, s_rf = best(lambda: pl.solve(da, "fast"), rep * 4)
    t_rr, s_rr = best(lambda: pl.solve(da, "reference"), rep)
    print(f"\nC_c rule (contact.damping = 'auto', prototype): {int(s_rf.stat(pl.Stats.CC_SOLVES))} solves, "
          f"C_c = {s_rf.scalars.get('contact_damping_Ns_per_m', np.nan):.5g} N s/m (reference: "
          f"{int(s_rr.stat(pl.Stats.CC_SOLVES))} solves, {s_rr.scalars.get('contact_damping_Ns_per_m', np.nan):.5g})")
    print(f"   rule + solve + scalars: fast {t_rf * 1e3:.2f} ms, reference (compiled kernels, best of "
          f"{rep}) {t_rr * 1e3:.1f} ms, ratio {t_rr / t_rf:.1f}x")

    # ---- 5: batches
    designs = random_designs(prototype(CC_PROTO), args.designs)
    n = len(designs)
    rows = [(pl.parameters(x), pl.settings(x)) for x in designs]
    width = max(r[0].shape[0] for r in rows)
    PB = np.zeros((n, width))
    for k, (pp, _q) in enumerate(rows):
        PB[k, :pp.shape[0]] = pp
    QB = np.array([q for _p, q in rows])
    SC = np.full((n, outputs.N_SC), np.nan)
    ST = np.zeros((n, pl.N_STATS))
    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    adv = _loop.handle()
    pl.solve_batch(PB[:2], QB[:2], pl.EVENT_ROWS, SC[:2], ST[:2], True, adv=adv)
    pl.solve_batch(PB[:4], QB[:4], pl.EVENT_ROWS, SC[:4], ST[:4], True, adv=adv, threads=threads)

    def serial():
        SC[:] = np.nan
        ST[:] = 0.0
        pl.solve_batch(PB, QB, pl.EVENT_ROWS, SC, ST, True, adv=adv, threads=1, nblock=1)

    def parallel():
        SC[:] = np.nan
        ST[:] = 0.0
        pl.solve_batch(PB, QB, pl.EVENT_ROWS, SC, ST, True, adv=adv, threads=threads)

    def counts():
        return int(np.sum(ST[:, pl.Stats.STATUS] == int(Status.OK))), float(np.sum(ST[:, pl.Stats.NSTEPS]))

    # the four are interleaved, repeat by repeat, so that a burst of load hits them alike
    t1 = tn = t_api1 = t_api2 = np.inf
    for _ in range(rep):
        t, _ = best(serial, 1)
        t1 = min(t1, t)
        ok1, steps1 = counts()
        t, _ = best(parallel, 1)
        tn = min(tn, t)
        okn, _ = counts()
        t, ds1 = best(lambda: simulate_many(designs, n_workers=1), 1)
        t_api1 = min(t_api1, t)
        t, ds2 = best(lambda: simulate_many(designs, n_workers=threads), 1)
        t_api2 = min(t_api2, t)
    ok_api1 = int(np.sum(ds1["status"].values == "ok"))
    ok_api2 = int(np.sum(ds2["status"].values == "ok"))
    nref = min(10, n)
    t_refb, _ = best(lambda: [pl.solve(x, "reference") for x in designs[:nref]], rep)
    t_refb /= nref
    print(f"\n5. batch of {n} random designs (frequency 3-6 Hz, E, dipole moment, C_d, C_c 5-15 N s/m fixed), "
          f"warm start on; {steps1 / n:.0f} steps per design on average")
    print(f"   compiled pl.solve_batch, 1 thread          {n / t1:8.0f} designs/s   ({ok1}/{n} ok)")
    print(f"   compiled pl.solve_batch, {threads} threads        {n / tn:8.0f} designs/s   ({okn}/{n} ok)   "
          f"speed-up over 1 thread {t1 / tn:.2f}x")
    print(f"   simulate_many(n_workers=1)                 {n / t_api1:8.0f} designs/s   ({ok_api1}/{n} ok)   "
          f"{t_api1 / t1:.2f}x the compiled call's time (Design -> rows packing, Dataset)")
    print(f"   simulate_many(n_workers={threads})                 {n / t_api2:8.0f} designs/s   ({ok_api2}/{n} ok)   "
          f"{t_api2 / tn:.2f}x the compiled call's time")
    print(f"   reference engine, pl.solve one by one      {1 / t_refb:8.1f} designs/s   (1 core, first {nref} designs, "
          f"best of {rep})   compiled {threads} threads / reference: {t_refb * n / tn:.0f}x, 1 thread / reference: "
          f"{t_refb * n / t1:.0f}x")

    # ---- 6: a second process, compiled code from the disk cache
    code = ("import time; t=time.perf_counter(); import magswim; ti=time.perf_counter()-t; "
            f"d=magswim.load_design({EXAMPLE!r}).with_changes({{'contact.damping': {CC_PROTO!r}}}); "
            "r=magswim.simulate(d); print(ti, time.perf_counter()-t, r.status)")
    tw = time.perf_counter()
    out = run_child(["-c", code]).split()
    tw = time.perf_counter() - tw
    print(f"\n6. second process: import magswim {float(out[0]) * 1e3:.0f} ms (public names resolve lazily), "
          f"import + first simulate() {float(out[1]) * 1e3:.0f} ms ({out[2]}; compiled code from numba's disk cache); "
          f"whole child process incl. interpreter start {tw * 1e3:.0f} ms")
    print(f"   (the Python-kernel child process of rows 1-3 took {t_child:.1f} s in all)")
    la = os.getloadavg()
    print(f"\ntotal {time.perf_counter() - t_all:.1f} s; load average at the end {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}")


if __name__ == "__main__":
    main()
