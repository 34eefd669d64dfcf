"""Benchmark: reference engine vs the compiled fast engine, one design and batches.

Run:  .venv/bin/python benchmarks/engine.py [--designs 400] [--repeat 5]

Everything is measured in this one run on this machine; compare the ratios, not
absolute times, across machines (and note the load average printed first).
Timings are the best of ``--repeat`` runs unless said otherwise.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time

import numpy as np


def best(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=400, help="designs in the batch measurement")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    t_import = time.perf_counter()
    import numba

    import magswim
    from magswim.analysis.steady import run_periodic
    from magswim.api import initial_phase
    from magswim.engine import FastEngine, ReferenceEngine, _periodic
    from magswim.engine.fast import design_rows
    from magswim.physics import model as m

    t_import = time.perf_counter() - t_import
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numba {numba.__version__}, load average {os.getloadavg()}")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proto = magswim.load_design(os.path.join(root, "examples", "paper-prototype.toml"))
    # C_c already set (the rule's value for the prototype at 4 Hz)
    t = time.perf_counter()
    cc = magswim.simulate(proto, engine="fast").contact_damping_Ns_per_m
    t_first_auto = time.perf_counter() - t
    d = proto.with_changes({"contact.damping": cc, "solver.engine": "fast"})
    p = m.pack_parameters(d, cc, initial_phase(d))
    ref, fast = ReferenceEngine(d.solver.rtol), FastEngine(d.solver.rtol)

    # ---- one design to periodic steady state (+ averaging window with samples)
    t = time.perf_counter()
    run_periodic(d, fast, p)
    t_fast_first = time.perf_counter() - t
    t_ref = best(lambda: run_periodic(d, ref, p), max(2, args.repeat // 2))
    t_fast = best(lambda: run_periodic(d, fast, p), args.repeat * 20)
    P, Q = design_rows(d)
    sc = np.empty(_periodic.N_SC)
    st = np.zeros(8)
    ev = np.empty((16384, 4))
    t_core = best(lambda: _periodic.solve_design(P, Q, ev, sc, st), args.repeat * 20)
    t_sim_ref = best(lambda: magswim.simulate(d, engine="reference"), 2)
    t_sim_fast = best(lambda: magswim.simulate(d, engine="fast"), args.repeat)
    r = run_periodic(d, fast, p)
    print(f"\nprototype at {d.drive.frequency:g} Hz, rtol {d.solver.rtol:g}, C_c = {cc:.4g} N s/m: "
          f"{r.periods} periods to steady state ({r.stats.extra['steady_path']}), {r.stats.nsteps} steps, {r.stats.nfev} rhs evaluations")
    print(f"  import of magswim (loads the disk cache)          {t_import * 1e3:9.1f} ms")
    print(f"  first simulate() in this process (C_c rule)         {t_first_auto * 1e3:9.1f} ms")
    print(f"  reference engine, steady state + window             {t_ref * 1e3:9.3f} ms")
    print(f"  fast engine, first call (after compile/cache load)  {t_fast_first * 1e3:9.3f} ms")
    print(f"  fast engine, steady state + window (cached)         {t_fast * 1e3:9.3f} ms   ratio {t_ref / t_fast:7.1f}x")
    print(f"  fast compiled solve_design (solve + all scalars)     {t_core * 1e3:9.3f} ms   ratio {t_ref / t_core:7.1f}x")
    print(f"  simulate() end to end: reference {t_sim_ref * 1e3:.1f} ms, fast {t_sim_fast * 1e3:.2f} ms, ratio {t_sim_ref / t_sim_fast:.1f}x")
    print(f"  time per step: fast {t_fast / r.stats.nsteps * 1e6:.2f} us, reference {t_ref / r.stats.nsteps * 1e6:.1f} us")

    # ---- opt-in exponential contact steps (FastEngine(stiff=True))
    print("\nstiff contact phase, FastEngine(stiff=True) (opt-in; another step sequence):")
    for cc_s in (cc, 50.0):
        ds_ = d.with_changes({"contact.damping": cc_s})
        ps = m.pack_parameters(ds_, cc_s, p[m.P_PHI0])
        es = FastEngine(ds_.solver.rtol, stiff=True)
        run_periodic(ds_, es, ps)
        t_s = best(lambda: run_periodic(ds_, es, ps), args.repeat * 4)
        t_d = best(lambda: run_periodic(ds_, fast, ps), args.repeat * 4)
        t_r = best(lambda: run_periodic(ds_, ref, ps), 1)
        n_s = run_periodic(ds_, es, ps).stats.nsteps
        n_d = run_periodic(ds_, fast, ps).stats.nsteps
        print(f"  C_c = {cc_s:6.3g} N s/m: reference {t_r * 1e3:8.2f} ms, fast {t_d * 1e3:7.3f} ms ({n_d} steps), "
              f"fast+stiff {t_s * 1e3:7.3f} ms ({n_s} steps); ratio reference/stiff {t_r / t_s:6.1f}x")

    # ---- C_c by the paper's rule
    da = proto.with_changes({"solver.engine": "fast"})
    Pa, Qa = design_rows(da)
    st_a = np.zeros(8)
    t_rule_fast = best(lambda: _periodic.solve_design(Pa, Qa, ev, sc, st_a), args.repeat)
    from magswim.analysis.contact_rule import choose_contact_damping

    t_rule_ref = best(lambda: choose_contact_damping(da, ref, p[m.P_PHI0]), 1)
    print(f"\nC_c rule (paper, {int(st_a[6])} solves, early stop at the first penetration):")
    print(f"  reference {t_rule_ref * 1e3:.1f} ms, fast (rule + solve + scalars) {t_rule_fast * 1e3:.2f} ms, "
          f"ratio {t_rule_ref / t_rule_fast:.1f}x")

    # ---- batches
    designs = random_designs(d, args.designs)
    rows = [design_rows(x) for x in designs]
    width = max(r[0].shape[0] for r in rows)
    PB = np.zeros((len(rows), width))
    for k, (pp, _q) in enumerate(rows):
        PB[k, :pp.shape[0]] = pp
    QB = np.array([q for _p, q in rows])
    SC = np.empty((len(rows), _periodic.N_SC))
    ST = np.zeros((len(rows), 8))
    _periodic.solve_batch_serial(PB[:2], QB[:2], 16384, SC[:2], ST[:2])
    _periodic.solve_batch(PB[:4], QB[:4], 16384, SC[:4], ST[:4])
    t1 = best(lambda: _periodic.solve_batch_serial(PB, QB, 16384, SC, ST), 2)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    tn = best(lambda: _periodic.solve_batch(PB, QB, 16384, SC, ST), 2)
    ok = int(np.sum(ST[:, 0] == _periodic.DS_OK))
    from magswim.batch import simulate_many

    t_api = best(lambda: simulate_many(designs), 1)
    print(f"\nbatch of {len(rows)} designs (C_c set; {ok} ok), compiled call:")
    print(f"  1 core          {len(rows) / t1:9.0f} designs/s")
    print(f"  {numba.get_num_threads()} threads       {len(rows) / tn:9.0f} designs/s   speed-up {t1 / tn:.2f}x")
    print(f"  simulate_many() {len(rows) / t_api:9.0f} designs/s (including Design -> parameter packing in Python)")
    nref = min(10, len(designs))
    t_refb = best(lambda: [run_periodic(x, ref, rows[i][0]) for i, x in enumerate(designs[:nref])], 1) / nref
    print(f"  reference engine {1 / t_refb:8.1f} designs/s (1 core, solve only)   ratio fast-all-cores/reference {t_refb * len(rows) / tn:.0f}x")

    # ---- compile cache: a second process
    code = ("import time; t=time.perf_counter(); import magswim; from magswim.engine import _periodic;"
            "import numpy as np; d=magswim.Design().with_changes({'contact.damping': 4.22, 'solver.engine': 'fast'});"
            "r=magswim.simulate(d); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    print(f"\nsecond process: import + first simulate() {float(out.stdout.strip()) * 1e3:.0f} ms (compiled code from the disk cache)")


if __name__ == "__main__":
    main()
