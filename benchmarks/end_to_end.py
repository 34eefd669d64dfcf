"""Benchmark: magswim end to end against a plain scipy + Python implementation of the same pipeline.

Run:  .venv/bin/python benchmarks/end_to_end.py [--repeat 3] [--designs 400]

The plain implementation (``benchmarks/_plain.py``) is solve_ivp RK45 with a Python
right-hand side, terminal events for the mode switches, the period-by-period march to
the steady state and the paper's C_c rule; it reads only the design's numbers from
magswim. Everything in the table is measured in this one run on this machine (the load
average is printed first): times are the best of ``--repeat`` unless said otherwise, and
every magswim row carries its ratio against the plain implementation measured here.
Only magswim's public API is used.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import traceback

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
EXAMPLE = os.path.join(ROOT, "examples", "paper-prototype.toml")
FIXED_CC = 4.22  # N s/m: the rule's C_c for the prototype at 4 Hz, rounded
sys.path.insert(0, HERE)

from _plain import plain_initial_phase, plain_simulate  # noqa: E402
from _timing import best  # noqa: E402


def rel(a, b):
    return abs(a - b) / abs(b) if b else abs(a - b)


def child(cmd, env=None):
    """Wall time [s] of a child process; raises with its stderr when it fails."""
    t = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"exit {p.returncode}: {(p.stderr or p.stdout).strip()[-600:]}")
    return dt


def magswim_cli():
    exe = os.path.join(os.path.dirname(sys.executable), "magswim")
    return [exe] if os.path.exists(exe) else [sys.executable, "-c", "import sys; from magswim.cli import main; sys.exit(main())"]


class Table:
    def __init__(self):
        self.rows = []

    def add(self, what, mag, plain, ratio, note=""):
        self.rows.append((what, mag, plain, ratio, note))

    def show(self):
        head = ("measurement", "magswim", "plain scipy+Python", "speed-up", "notes")
        w = [max(len(str(r[i])) for r in self.rows + [head]) for i in range(4)]
        line = f"{head[0]:<{w[0]}}  {head[1]:>{w[1]}}  {head[2]:>{w[2]}}  {head[3]:>{w[3]}}  {head[4]}"
        print(line)
        print("-" * len(line))
        for r in self.rows:
            print(f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:>{w[2]}}  {r[3]:>{w[3]}}  {r[4]}")


def ms(t):
    return f"{t * 1e3:.1f} ms" if t < 10 else f"{t:.1f} s"


def phase_of(magswim, design, notes):
    """(initial phase, True) as magswim uses it (from simulate's scalars), or (the plain one, False)
    when magswim.simulate fails."""
    try:
        r = magswim.simulate(design)
        if "initial_phase_rad" not in r.scalars:  # a failed run (penetration) carries no phase: ask the rule's run
            r = magswim.simulate(design.with_changes({"contact.damping": "auto"}))
        return float(r.scalars["initial_phase_rad"]), True
    except Exception as exc:  # the core may be mid-rewrite: the plain part still runs
        msg = (f"initial phase from _plain.plain_initial_phase, not from magswim (magswim.simulate failed: "
               f"{type(exc).__name__}: {exc})")
        if msg not in notes:
            notes.append(msg)
        return plain_initial_phase(design), False


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    ap.add_argument("--designs", type=int, default=400, help="points of the 2..7 Hz frequency sweep (simulate_many)")
    ap.add_argument("--plain-designs", type=int, default=3, help="sweep points the plain implementation is timed on (scaled)")
    ap.add_argument("--skip-cli", action="store_true", help="skip the child-process (CLI, compile-cache) rows")
    args = ap.parse_args(argv)
    t_all = time.perf_counter()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}; "
          f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, python {platform.python_version()}")

    import magswim  # noqa: F401  (cheap: public names resolve lazily)

    table = Table()
    notes: list[str] = []
    agreement: list[str] = []
    failures: list[str] = []

    def attempt(label, fn):
        try:
            return fn()
        except Exception as exc:
            failures.append(f"{label}: {type(exc).__name__}: {exc}")
            traceback.print_exc(limit=3, file=sys.stderr)
            return None

    base = magswim.load_design(EXAMPLE).with_changes({"drive.frequency": 4.0})
    import numba

    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads; design {base.name}, "
          f"rtol {base.solver.rtol:g}, steady_tolerance {base.solver.steady_tolerance:g}, "
          f"C_c precision {base.contact.damping_precision:g}\n")
    auto = base.with_changes({"contact.damping": "auto"})
    fixed = base.with_changes({"contact.damping": FIXED_CC})

    # ---------------------------------------------------------------- one design
    t = time.perf_counter()
    phase0, from_magswim = phase_of(magswim, auto, notes)  # first simulate() in this process: loads compiled code
    t_first = time.perf_counter() - t
    if from_magswim:
        notes.append(f"first magswim.simulate() in this process (loads compiled code from numba's disk cache, or compiles "
                     f"when that cache is stale): {ms(t_first)}")

    def one_auto():
        r = magswim.simulate(auto)
        assert r.ok, f"{r.status}: {r.message}"
        return r

    t_pa, pl_auto = best(lambda: plain_simulate(auto, phase0), args.repeat)
    res = attempt("simulate, C_c auto", lambda: best(one_auto, args.repeat))
    if res:
        t_ma, r_auto = res
        sol = r_auto.solver.get("contact_rule_solves")
        table.add("simulate() prototype 4 Hz, C_c auto", ms(t_ma), ms(t_pa), f"{t_pa / t_ma:.0f}x",
                  f"C_c rule solves: magswim {sol}, plain {pl_auto['solves']}")
        cm, cp = r_auto.scalars["contact_damping_Ns_per_m"], pl_auto["contact_damping_Ns_per_m"]
        prec = auto.contact.damping_precision
        agreement.append(
            f"prototype 4 Hz, C_c auto: C_c magswim {cm:.6g}, plain {cp:.6g} N s/m (rel. diff {rel(cp, cm):.1e}; two runs of the "
            f"rule may differ within contact.damping_precision = {prec:g}: {'yes' if rel(cp, cm) <= prec else 'NO'}); "
            f"thrust {rel(pl_auto['thrust_per_flap_N'], r_auto.scalars['thrust_per_flap_N']):.1e}, "
            f"energy/rev {rel(pl_auto['energy_per_revolution_per_flap_J'], r_auto.scalars['energy_per_revolution_per_flap_J']):.1e}")
    else:
        table.add("simulate() prototype 4 Hz, C_c auto", "FAILED", ms(t_pa), "-", f"plain C_c rule solves {pl_auto['solves']}")

    def one_fixed():
        r = magswim.simulate(fixed)
        assert r.ok, f"{r.status}: {r.message}"
        return r

    t_pf, pl_fixed = best(lambda: plain_simulate(fixed, phase0, FIXED_CC), args.repeat)
    res = attempt("simulate, C_c fixed", lambda: best(one_fixed, args.repeat))
    if res:
        t_mf, r_fixed = res
        table.add(f"simulate() prototype 4 Hz, C_c = {FIXED_CC:g} N s/m", ms(t_mf), ms(t_pf), f"{t_pf / t_mf:.0f}x",
                  f"steps: magswim {r_fixed.solver.get('nsteps')}, plain {pl_fixed['nsteps']} (RK45)")
        s = r_fixed.scalars
        agreement.append(
            f"prototype 4 Hz, C_c = {FIXED_CC:g} N s/m: thrust/flap magswim {s['thrust_per_flap_N']:.10g} N, plain "
            f"{pl_fixed['thrust_per_flap_N']:.10g} N (rel. diff {rel(pl_fixed['thrust_per_flap_N'], s['thrust_per_flap_N']):.1e}); "
            f"energy/rev/flap magswim {s['energy_per_revolution_per_flap_J']:.10g} J, plain "
            f"{pl_fixed['energy_per_revolution_per_flap_J']:.10g} J "
            f"(rel. diff {rel(pl_fixed['energy_per_revolution_per_flap_J'], s['energy_per_revolution_per_flap_J']):.1e}); "
            f"beats/min {s.get('beats_per_minute', float('nan')):g} vs {pl_fixed['beats_per_minute']:g}; "
            f"periods to steady state {s.get('periods_to_steady_state')} vs {pl_fixed['periods']}")
    else:
        table.add(f"simulate() prototype 4 Hz, C_c = {FIXED_CC:g} N s/m", "FAILED", ms(t_pf), "-", "")
    agreement.append(f"initial phase: used {phase0:.12g} rad ({'magswim' if from_magswim else 'plain, magswim failed'}), "
                     f"_plain.plain_initial_phase {plain_initial_phase(auto):.12g} rad")

    # ---------------------------------------------------------------- the sweep
    freqs = np.linspace(2.0, 7.0, args.designs)
    sweep_auto = [auto.with_changes({"drive.frequency": float(f)}) for f in freqs]
    k = max(1, min(args.plain_designs, len(freqs)))
    pick = sorted(set(int(round(i)) for i in np.linspace(0, len(freqs) - 1, k)))
    phases = {i: phase_of(magswim, sweep_auto[i], notes)[0] for i in pick}
    res_auto = None
    try:
        from magswim.batch import simulate_many

        simulate_many(sweep_auto[:4])  # warm-up (compiled batch kernel from the disk cache)
        t_ba, res_auto = best(lambda: simulate_many(sweep_auto), args.repeat)
        st = res_auto["status"].values
        n_ok = int(np.sum(st == "ok"))
        if n_ok == 0:
            msg = str(res_auto["message"].values[0])
            res_auto = None
            raise RuntimeError(f"no design solved; the first says: {msg}")
    except Exception as exc:
        failures.append(f"simulate_many, C_c auto: {type(exc).__name__}: {exc}")
        traceback.print_exc(limit=3, file=sys.stderr)
    # C_c set: each design gets the C_c the rule chose for it (the same final solve, without the search);
    # where the batch failed, the plain rule's value at the nearest timed point
    plain_auto_rows = {}
    t_pba, _ = best(lambda: [plain_auto_rows.__setitem__(i, plain_simulate(sweep_auto[i], phases[i])) for i in pick],
                    args.repeat)
    cc_plain_max = max(r["contact_damping_Ns_per_m"] for r in plain_auto_rows.values())
    cc_sweep = np.full(len(freqs), np.nan)
    if res_auto is not None:
        cc_sweep[:] = res_auto["contact_damping_Ns_per_m"].values.astype(float)
    for i in pick:
        if not np.isfinite(cc_sweep[i]):
            cc_sweep[i] = plain_auto_rows[i]["contact_damping_Ns_per_m"]
    if not np.all(np.isfinite(cc_sweep)):
        notes.append(f"{int(np.sum(~np.isfinite(cc_sweep)))} sweep designs got no C_c from magswim's rule: "
                     f"C_c set to the plain rule's largest, {cc_plain_max:.4g} N s/m, for them")
        cc_sweep[~np.isfinite(cc_sweep)] = cc_plain_max
    sweep_fixed = [d.with_changes({"contact.damping": float(c)}) for d, c in zip(sweep_auto, cc_sweep)]
    plain_fixed_rows = {}
    t_pbf, _ = best(lambda: [plain_fixed_rows.__setitem__(i, plain_simulate(sweep_fixed[i], phases[i], float(cc_sweep[i])))
                             for i in pick], args.repeat)
    rate_pa, rate_pf = len(pick) / t_pba, len(pick) / t_pbf
    plain_note = (f"plain: 1 process, timed on {len(pick)} of the designs ({', '.join(f'{freqs[i]:.2f}' for i in pick)} Hz), scaled")
    nthreads = numba.config.NUMBA_NUM_THREADS
    if res_auto is not None:
        table.add(f"simulate_many() {len(freqs)} designs 2..7 Hz, C_c auto", f"{len(freqs) / t_ba:.0f} designs/s",
                  f"{rate_pa:.2f} designs/s", f"{len(freqs) / t_ba / rate_pa:.0f}x",
                  f"{n_ok}/{len(freqs)} ok, {ms(t_ba)} for the batch, magswim on {nthreads} threads; {plain_note}")
    else:
        table.add(f"simulate_many() {len(freqs)} designs 2..7 Hz, C_c auto", "FAILED", f"{rate_pa:.2f} designs/s", "-", plain_note)
    try:
        from magswim.batch import simulate_many

        t_bf, res_fixed = best(lambda: simulate_many(sweep_fixed), args.repeat)
        st = res_fixed["status"].values
        n_ok = int(np.sum(st == "ok"))
        if n_ok == 0:
            raise RuntimeError(f"no design solved; the first says: {res_fixed['message'].values[0]}")
        table.add(f"simulate_many() {len(freqs)} designs 2..7 Hz, C_c set", f"{len(freqs) / t_bf:.0f} designs/s",
                  f"{rate_pf:.2f} designs/s", f"{len(freqs) / t_bf / rate_pf:.0f}x",
                  f"{n_ok}/{len(freqs)} ok, {ms(t_bf)} for the batch; C_c per design = the rule's (from the auto batch); "
                  f"{plain_note}")
    except Exception as exc:
        res_fixed = None
        failures.append(f"simulate_many, C_c set: {type(exc).__name__}: {exc}")
        traceback.print_exc(limit=3, file=sys.stderr)
        table.add(f"simulate_many() {len(freqs)} designs 2..7 Hz, C_c set", "FAILED", f"{rate_pf:.2f} designs/s", "-", plain_note)
    for label, res_b, rows in (("C_c set", res_fixed, plain_fixed_rows), ("C_c auto", res_auto, plain_auto_rows)):
        if res_b is None:
            continue
        ok = [i for i in pick if res_b["status"].values[i] == "ok" and rows[i]["status"] == "ok"]
        if not ok:
            agreement.append(f"sweep, {label}: none of the timed designs solved by both")
            continue
        dt = max(rel(rows[i]["thrust_per_flap_N"], float(res_b["thrust_per_flap_N"].values[i])) for i in ok)
        de = max(rel(rows[i]["energy_per_revolution_per_flap_J"], float(res_b["energy_per_revolution_per_flap_J"].values[i]))
                 for i in ok)
        dc = max(rel(rows[i]["contact_damping_Ns_per_m"], float(res_b["contact_damping_Ns_per_m"].values[i])) for i in ok)
        agreement.append(f"sweep, {label}, {len(ok)} timed designs ({', '.join(f'{freqs[i]:.2f}' for i in ok)} Hz): largest rel. "
                         f"diff thrust {dt:.1e}, energy/rev {de:.1e}, C_c {dc:.1e}")

    # ---------------------------------------------------------------- child processes
    if not args.skip_cli:
        cli = magswim_cli()
        cache = tempfile.mkdtemp(prefix="magswim-numba-cache-")
        out = tempfile.mkdtemp(prefix="magswim-out-")
        try:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            cmd = cli + ["simulate", EXAMPLE, "--no-plot", "--out", out]
            # the plain counterpart: a fresh Python running the plain pipeline (C_c rule) on the same design
            pcode = ("import sys; sys.path.insert(0, sys.argv[1]); import magswim; from _plain import plain_simulate; "
                     "d = magswim.load_design(sys.argv[2]); plain_simulate(d, float(sys.argv[3]))")
            t_pc = child([sys.executable, "-c", pcode, HERE, EXAMPLE, repr(phase0)])
            pnote = "plain: fresh python, import magswim (to read the design) + plain_simulate with the C_c rule, once"
            try:
                t_cold = child(cmd, env)
                table.add("`magswim simulate <prototype> --no-plot`, empty numba cache", ms(t_cold), ms(t_pc),
                          f"{t_pc / t_cold:.2f}x", "COMPILE time (numba, fresh NUMBA_CACHE_DIR), not the pip install; once; " + pnote)
                t_warm = min(child(cmd, env) for _ in range(args.repeat))
                table.add("`magswim simulate <prototype> --no-plot`, cached", ms(t_warm), ms(t_pc), f"{t_pc / t_warm:.2f}x",
                          "same NUMBA_CACHE_DIR, filled by the run above; " + pnote)
            except Exception as exc:
                failures.append(f"magswim simulate (CLI): {exc}")
                table.add("`magswim simulate <prototype> --no-plot`", "FAILED", ms(t_pc), "-", pnote)
            t_py = min(child([sys.executable, "-c", "pass"]) for _ in range(3))
            try:
                t_help = min(child(cli + ["--help"]) for _ in range(3))
                table.add("`magswim --help`", ms(t_help), "-", "-", f"best of 3 (python -c pass: {ms(t_py)})")
            except Exception as exc:
                failures.append(f"magswim --help: {exc}")
                table.add("`magswim --help`", "FAILED", "-", "-", "")
        finally:
            shutil.rmtree(cache, ignore_errors=True)
            shutil.rmtree(out, ignore_errors=True)

    print(f"best of {args.repeat}; speed-up = plain time / magswim time (or magswim designs/s / plain designs/s)\n")
    table.show()
    print("\nagreement, magswim vs plain (relative differences):")
    for a in agreement:
        print("  " + a)
    if notes:
        print("\nnotes:")
        for n_ in notes:
            print("  " + n_)
    if failures:
        print("\nFAILED magswim calls (the plain implementation ran regardless):")
        for f_ in failures:
            print("  " + f_)
    print(f"\nwhole benchmark: {time.perf_counter() - t_all:.0f} s; load average now {os.getloadavg()[0]:.2f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
