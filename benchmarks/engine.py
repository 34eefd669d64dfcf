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


def python_rhs_child(cc):
    """Run under NUMBA_DISABLE_JIT=1: the reference engine with every kernel as plain Python.
    Prints the time to the steady state (+ window) and for ten revolutions [s]."""
    import magswim
    from magswim.analysis.steady import run_periodic
    from magswim.api import initial_phase
    from magswim.engine import ReferenceEngine
    from magswim.physics import model as m

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    d = magswim.load_design(os.path.join(root, "examples", "paper-prototype.toml")).with_changes({"contact.damping": cc})
    p = m.pack_parameters(d, cc, initial_phase(d))
    ref = ReferenceEngine(d.solver.rtol)
    t_ss = best(lambda: run_periodic(d, ref, p), 1)
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    c0, h0 = m.initial_mode(0.0, y0, p)
    t10 = best(lambda: ref.advance(p, y0, c0, h0, 0.0, 10.0 / d.drive.frequency), 1)
    print(t_ss, t10)


def main(argv=None):
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--python-rhs-child":
        return python_rhs_child(float(argv[1]))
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
    n_ref_ss = run_periodic(d, ref, p).stats.nsteps
    print(f"  time per step: fast {t_fast / r.stats.nsteps * 1e6:.2f} us ({r.stats.nsteps} steps), "
          f"reference {t_ref / n_ref_ss * 1e6:.1f} us ({n_ref_ss} steps)")

    # ---- the baseline: solve_ivp with a Python right-hand side (numba disabled), and the
    # paper's procedure (march a fixed ten revolutions); every engine on the same work
    ten = 10.0 / d.drive.frequency
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    c0, h0 = m.initial_mode(0.0, y0, p)
    fast_dp = FastEngine(d.solver.rtol, stiff=False)
    t_ref10 = best(lambda: ref.advance(p, y0, c0, h0, 0.0, ten), 1)
    t_fast10 = best(lambda: fast.advance(p, y0, c0, h0, 0.0, ten), args.repeat * 4)
    n_fast10 = fast.advance(p, y0, c0, h0, 0.0, ten).nsteps
    n_ref10 = ref.advance(p, y0, c0, h0, 0.0, ten).nsteps
    t_dp = best(lambda: run_periodic(d, fast_dp, p), args.repeat * 20)
    r_dp = run_periodic(d, fast_dp, p)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--python-rhs-child", repr(cc)], env=env,
                         capture_output=True, text=True, check=True)
    t_py_ss, t_py10 = (float(x) for x in out.stdout.split())
    print(f"  fast engine with contact_stepper = 'dopri5' (scipy's RK45 step for step: {r_dp.stats.nsteps} steps) "
          f"{t_dp * 1e3:.3f} ms")
    print("\nthe same work by every engine (reference = scipy solve_ivp RK45):")
    print(f"  {'':40s} {'steady state + window':>22s} {'ten revolutions':>16s}")
    print(f"  {'reference, Python right-hand side':40s} {t_py_ss * 1e3:19.1f} ms {t_py10 * 1e3:13.1f} ms")
    print(f"  {'reference, compiled right-hand side':40s} {t_ref * 1e3:19.1f} ms {t_ref10 * 1e3:13.1f} ms  ({n_ref10} steps)")
    print(f"  {'fast (default: Radau while resting)':40s} {t_fast * 1e3:19.3f} ms {t_fast10 * 1e3:13.3f} ms  ({n_fast10} steps)")
    print(f"  ratios: fast steady state vs reference steady state: {t_py_ss / t_fast:.0f}x (Python rhs), "
          f"{t_ref / t_fast:.0f}x (compiled rhs)")
    print(f"          fast ten revolutions vs reference ten revolutions: {t_py10 / t_fast10:.0f}x (Python rhs), "
          f"{t_ref10 / t_fast10:.0f}x (compiled rhs)")
    print(f"          fast steady state vs the issue's baseline (reference, Python rhs, ten revolutions): "
          f"{t_py10 / t_fast:.0f}x")

    # ---- contact stepper against C_c
    print("\ncontact stepper against C_c (steady state + window; the impact transient is always Dormand-Prince):")
    for cc_s in (cc, 15.0, 50.0):
        ds_ = d.with_changes({"contact.damping": cc_s})
        ps = m.pack_parameters(ds_, cc_s, p[m.P_PHI0])
        run_periodic(ds_, fast, ps)
        t_s = best(lambda: run_periodic(ds_, fast, ps), args.repeat * 4)
        t_d = best(lambda: run_periodic(ds_, fast_dp, ps), args.repeat * 4)
        t_r = best(lambda: run_periodic(ds_, ref, ps), 1)
        n_s = run_periodic(ds_, fast, ps).stats.nsteps
        n_d = run_periodic(ds_, fast_dp, ps).stats.nsteps
        print(f"  C_c = {cc_s:6.3g} N s/m: reference {t_r * 1e3:8.2f} ms ({n_d} steps), dopri5 {t_d * 1e3:7.3f} ms, "
              f"radau {t_s * 1e3:7.3f} ms ({n_s} steps); ratio reference/radau {t_r / t_s:6.1f}x")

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
