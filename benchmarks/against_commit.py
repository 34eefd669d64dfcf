"""Benchmark: this checkout's batch and single solves against an earlier commit, in the same run.

Run:  .venv/bin/python benchmarks/against_commit.py [--ref 44f02fc] [--rounds 2] [--repeat 5]

Absolute rates move by tens of per cent between machines and between hours on a shared one; a
ratio against the code a target was set on, measured here and now, does not. The earlier commit
is checked out into a temporary git worktree (removed at the end) and imported from there in a
child process (``PYTHONPATH``), with its own empty numba cache, so that its first round also
compiles it; the two are measured in alternation, ``--rounds`` times each, and the best of each
is kept, of the wall time and of the CPU time (``time.process_time``: it moves less on a shared
machine). Both use only the public API that the earlier commit already had: ``load_design``,
``with_changes``, ``simulate`` and ``simulate_many`` on the bundled prototype, a 2..7 Hz sweep
with C_c by the paper's rule, then the same sweep at the C_c each design got. Two more rows use
each side's internal API (its layout is recognised: this checkout's ``pipeline.solve_batch``, or
44f02fc's ``engine._periodic.solve_batch``): the compiled batch call alone, without the Python
around it, which bounds what ``simulate_many`` can reach by cutting Python; and the CPU time
of the first call (the compile, with any helper process it waited for), which bounds its wall
time on this many cores.

The default ref, 44f02fc, is the code issue 9 measured its "now" column on (193 designs/s with
the rule, 1,078 at a fixed C_c, 12 ms and 4.4 ms for one design), so the issue's targets are
the ratios 2,000 / 193 = 10.4x and 3,000 / 1,078 = 2.8x of that code on any machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CHILD = r"""
import json, os, resource, sys, time
import numpy as np
import magswim
from magswim.batch import simulate_many
example, n, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
t = time.perf_counter()
base = magswim.load_design(example)
d4 = base.with_changes({"drive.frequency": 4.0})
magswim.simulate(d4)
first = time.perf_counter() - t
# the CPU time of that first call: this process's threads and any process it waited for (a compile helper)
first_cpu = time.process_time() + sum(getattr(resource.getrusage(resource.RUSAGE_CHILDREN), k) for k in ("ru_utime", "ru_stime"))


def packed(rows):
    # (P, Q): the designs' (parameters, settings) rows, the parameters zero-padded to one width
    P = np.zeros((len(rows), max(r[0].shape[0] for r in rows)))
    for k, (p, _q) in enumerate(rows):
        P[k, :p.shape[0]] = p
    return P, np.array([q for _p, q in rows])


def core(designs, threads):
    # the compiled batch call alone, without the Python around it (packing, statuses, the
    # Dataset): what simulate_many could reach with that Python free. Internal API, so by layout:
    # this checkout's pipeline.solve_batch, or 44f02fc's engine._periodic.solve_batch
    try:
        from magswim.analysis import pipeline as pl
    except ImportError:
        pl = None
    if pl is not None and hasattr(pl, "solve_batch"):
        from magswim.analysis.outputs import N_SC
        from magswim.engine import get_engine
        P, Q = packed([(pl.parameters(x), pl.settings(x)) for x in designs])
        SC, ST = np.full((len(designs), N_SC), np.nan), np.zeros((len(designs), pl.N_STATS))
        adv = get_engine("fast").handle(None)
        return lambda: pl.solve_batch(P, Q, pl.EVENT_ROWS, SC, ST, True, adv=adv, threads=threads)
    from magswim.engine import _periodic
    from magswim.engine.fast import design_rows
    P, Q = packed([design_rows(x) for x in designs])
    SC, ST = np.empty((len(designs), _periodic.N_SC)), np.zeros((len(designs), 8))
    if threads == 1:
        return lambda: _periodic.solve_batch_serial(P, Q, 16384, SC, ST)
    return lambda: _periodic.solve_batch(P, Q, 16384, SC, ST)
freqs = np.linspace(2.0, 7.0, n)
auto = [base.with_changes({"drive.frequency": float(f), "contact.damping": "auto"}) for f in freqs]
simulate_many(auto[:4])
cpu = {}
def best(fn, key):
    b, c, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter(); u = time.process_time(); out = fn()
        c = min(c, time.process_time() - u); b = min(b, time.perf_counter() - t)
    cpu[key] = c
    return b, out
ta, ds = best(lambda: simulate_many(auto), "auto_cpu_us")
cc = ds["contact_damping_Ns_per_m"].values
fixed = [d.with_changes({"contact.damping": float(c)}) for d, c in zip(auto, cc)]
tf, dsf = best(lambda: simulate_many(fixed), "fixed_cpu_us")
cc4 = float(magswim.simulate(d4).scalars["contact_damping_Ns_per_m"])
d4f = d4.with_changes({"contact.damping": cc4})
ts, _ = best(lambda: magswim.simulate(d4), "simulate_cpu_ms")
tsf, _ = best(lambda: magswim.simulate(d4f), "simulate_fixed_cpu_ms")
cores = os.cpu_count() or 1
core_auto, core_fixed, core_fixed_1 = core(auto, cores), core(fixed, cores), core(fixed, 1)
core_auto(); core_fixed(); core_fixed_1()
tca, _ = best(core_auto, "core_auto_cpu")
tcf, _ = best(core_fixed, "core_fixed_cpu")
best(core_fixed_1, "core_fixed_1t_cpu")  # one thread, in CPU time: the integration's own cost
best(lambda: simulate_many(fixed, n_workers=1), "fixed_1t_cpu")
print(json.dumps({"auto": n / ta, "fixed": n / tf, "core_auto": n / tca, "core_fixed": n / tcf, "first_cpu_s": first_cpu,
                  "core_fixed_1t_cpu_us": cpu["core_fixed_1t_cpu"] / n * 1e6, "fixed_1t_cpu_us": cpu["fixed_1t_cpu"] / n * 1e6,
                  "simulate_ms": ts * 1e3, "simulate_fixed_ms": tsf * 1e3,
                  "auto_cpu_us": cpu["auto_cpu_us"] / n * 1e6, "fixed_cpu_us": cpu["fixed_cpu_us"] / n * 1e6,
                  "simulate_cpu_ms": cpu["simulate_cpu_ms"] * 1e3, "simulate_fixed_cpu_ms": cpu["simulate_fixed_cpu_ms"] * 1e3,
                  "first_s": first, "ok": int((ds["status"].values == "ok").sum()),
                  "ok_fixed": int((dsf["status"].values == "ok").sum()),
                  "thrust_4Hz": float(magswim.simulate(d4f).scalars["thrust_per_flap_N"])}))
"""


def run_child(src: str, example: str, n: int, repeat: int, cache: str) -> dict:
    env = dict(os.environ, PYTHONPATH=src, NUMBA_CACHE_DIR=cache)
    p = subprocess.run([sys.executable, "-c", CHILD, example, str(n), str(repeat)], env=env, capture_output=True,
                       text=True, timeout=1800)
    if p.returncode != 0:
        raise RuntimeError(f"child for {src} failed: {(p.stderr or p.stdout).strip()[-800:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", default="44f02fc", help="the earlier commit (default: the code issue 9 measured)")
    ap.add_argument("--designs", type=int, default=400, help="points of the 2..7 Hz sweep")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many batches in each round")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds of the two")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}; {os.cpu_count()} cores; this checkout against {args.ref}")
    with tempfile.TemporaryDirectory(prefix="magswim-ref-") as tmp:
        tree = os.path.join(tmp, "ref")
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", tree, args.ref], check=True,
                       capture_output=True, text=True)
        try:
            sides = {"ref": (os.path.join(tree, "src"), os.path.join(tree, "examples", "paper-prototype.toml")),
                     "this": (os.path.join(ROOT, "src"), os.path.join(ROOT, "examples", "paper-prototype.toml"))}
            got: dict[str, list[dict]] = {"ref": [], "this": []}
            for r in range(args.rounds):
                for side, (src, example) in sides.items():
                    got[side].append(run_child(src, example, args.designs, args.repeat, os.path.join(tmp, f"numba-{side}")))
                    print(f"  round {r + 1}, {side}: {got[side][-1]}", flush=True)
        finally:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], capture_output=True)
    lower = ("simulate_ms", "simulate_fixed_ms", "auto_cpu_us", "fixed_cpu_us", "simulate_cpu_ms", "simulate_fixed_cpu_ms",
             "core_fixed_1t_cpu_us", "fixed_1t_cpu_us")
    best = {s: {k: (min if k in lower else max)(g[k] for g in v) for k in ("auto", "fixed", "core_auto", "core_fixed") + lower}
            for s, v in got.items()}
    rows = [("simulate_many, C_c by the rule [designs/s]", "auto", True, 2000 / 193),
            ("simulate_many, C_c fixed [designs/s]", "fixed", True, 3000 / 1078),
            ("simulate(), C_c by the rule [ms]", "simulate_ms", False, 12 / 2),
            ("simulate(), C_c fixed [ms]", "simulate_fixed_ms", False, 4.4 / 1)]
    print(f"\n{'measurement':<44} {args.ref:>10} {'this':>10} {'speed-up':>9} {'issue 9 target':>15}")
    for label, key, higher, target in rows:
        a, b = best["ref"][key], best["this"][key]
        ratio = b / a if higher else a / b
        print(f"{label:<44} {a:>10.4g} {b:>10.4g} {ratio:>8.2f}x {target:>14.2f}x")
    # CPU time moves less than wall time on a shared machine (it does not count the time another
    # tenant holds the core). For the batch it is the CPU time of every thread, per design: a thread
    # pool that spins while waiting counts too, and more threads never make it smaller.
    print(f"\n{'the same in CPU time (process_time)':<44} {args.ref:>10} {'this':>10} {'speed-up':>9}")
    for label, key in (("simulate_many, C_c by the rule [us/design]", "auto_cpu_us"),
                       ("simulate_many, C_c fixed [us/design]", "fixed_cpu_us"),
                       ("simulate(), C_c by the rule [ms]", "simulate_cpu_ms"),
                       ("simulate(), C_c fixed [ms]", "simulate_fixed_cpu_ms")):
        a, b = best["ref"][key], best["this"][key]
        print(f"{label:<44} {a:>10.4g} {b:>10.4g} {a / b:>8.2f}x")
    # The compiled batch call alone (no Python around it) bounds what simulate_many can reach by
    # cutting Python: the fixed-C_c target's ratio of the earlier commit, set against it.
    print(f"\n{'the compiled batch call alone [designs/s]':<44} {args.ref:>10} {'this':>10} {'speed-up':>9}")
    for label, key in (("C_c by the rule", "core_auto"), ("C_c fixed", "core_fixed")):
        a, b = best["ref"][key], best["this"][key]
        print(f"{label:<44} {a:>10.4g} {b:>10.4g} {b / a:>8.2f}x")
    print(f"{'one thread, CPU time [us/design], C_c fixed':<44} {args.ref:>10} {'this':>10}")
    for label, key in (("  the compiled batch call alone", "core_fixed_1t_cpu_us"),
                       ("  simulate_many(n_workers=1)", "fixed_1t_cpu_us")):
        print(f"{label:<44} {best['ref'][key]:>10.4g} {best['this'][key]:>10.4g}")
    py = {s_: best[s_]["fixed_1t_cpu_us"] - best[s_]["core_fixed_1t_cpu_us"] for s_ in best}
    print(f"  the Python around it: {args.ref} {py['ref']:.0f} us, this {py['this']:.0f} us a design")
    for label, key, target in (("by the rule", "auto", 2000 / 193), ("fixed", "fixed", 3000 / 1078)):
        need = target * best["ref"][key]
        print(f"simulate_many, C_c {label}: the target's ratio {target:.2f}x of {args.ref}'s {best['ref'][key]:.0f} designs/s "
              f"is {need:.0f} designs/s here; this checkout's compiled call alone gives {best['this']['core_' + key]:.0f} "
              f"({need / best['this']['core_' + key]:.2f}x short of it with no Python at all)"
              if need > best["this"]["core_" + key] else
              f"simulate_many, C_c {label}: the target's ratio {target:.2f}x of {args.ref} is {need:.0f} designs/s here, "
              f"below this checkout's compiled call alone ({best['this']['core_' + key]:.0f})")
    first = {s: v[0]["first_s"] for s, v in got.items()}
    first_cpu = {s: v[0]["first_cpu_s"] for s, v in got.items()}
    cores = os.cpu_count() or 1
    print(f"\nfirst import + simulate() with an empty numba cache (round 1): {args.ref} {first['ref']:.1f} s, "
          f"this {first['this']:.1f} s (issue 9's target: 15 s against its 46-53 s, i.e. about 0.3x)")
    print(f"  its CPU time, compile helper included: {args.ref} {first_cpu['ref']:.1f} s, this {first_cpu['this']:.1f} s; "
          f"spread over all {cores} cores the first call cannot take less than {first_cpu['this'] / cores:.1f} s here")
    t_ref, t_this = got["ref"][0]["thrust_4Hz"], got["this"][0]["thrust_4Hz"]
    print(f"thrust per flap at 4 Hz, the rule's C_c: {args.ref} {t_ref:.10g} N, this {t_this:.10g} N "
          f"(rel. diff {abs(t_this - t_ref) / abs(t_ref):.1e}; the rule was rewritten since 44f02fc, and two versions of "
          f"it may choose C_c differently within contact.damping_precision)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
