"""Benchmark: every buildable corner design of a plausible box, solved whole (C_c rule included).

Run:  .venv/bin/python benchmarks/corners.py [--over 1.0]

The box is :data:`tests.fuzzing.PLAUSIBLE` (flap 5-40 mm long, 3-15 mm wide, 0.5-3 mm thick,
0.5-10 MPa, magnets 1-5 mm long and 0.5-3 mm thick, 1-8 rotor magnets, 0.5-20 Hz, C_d 0.1-2): its
2^9 corners, of which those that are buildable robots (:func:`tests.fuzzing.corner_design`).
Each is solved once with `magswim.simulate`; the script prints the count per status and regime,
how many take longer than ``--over`` seconds, the slowest, and each time as a ratio to the
paper prototype's solve measured in the same run (the best of 5).
"""

from __future__ import annotations

import argparse
import collections
import itertools
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import best  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--over", type=float, default=1.0, help="seconds that count as slow")
    a = ap.parse_args()
    import magswim
    from tests.fuzzing import PLAUSIBLE, corner_design

    proto = magswim.Design()
    magswim.simulate(proto)  # compile, and warm the caches
    t_proto, _ = best(lambda: magswim.simulate(proto), 5)
    counts = collections.Counter()
    times = []
    for bits in itertools.product((0, 1), repeat=len(PLAUSIBLE)):
        try:
            d = corner_design(bits)
        except magswim.MagswimError:
            continue  # not a buildable robot
        t0 = time.perf_counter()
        r = magswim.simulate(d)
        dt = time.perf_counter() - t0
        counts[(r.status, r.solver.get("regime"))] += 1
        times.append((dt, "".join(map(str, bits)), r.status, r.solver.get("regime")))
    times.sort(reverse=True)
    print(f"paper prototype: {t_proto * 1e3:.1f} ms (best of 5)")
    print(f"{len(times)} buildable corner designs; status and regime:")
    for (st, rg), n in sorted(counts.items()):
        print(f"  {st:14s} {rg:13s} {n}")
    slow = [t for t in times if t[0] > a.over]
    print(f"over {a.over:g} s: {len(slow)}; median {times[len(times) // 2][0] * 1e3:.0f} ms "
          f"({times[len(times) // 2][0] / t_proto:.1f}x the prototype)")
    print("slowest (corner bits in the order of PLAUSIBLE, 0 = low end):")
    for dt, bits, st, rg in times[:8]:
        print(f"  {bits}  {dt:6.2f} s  {dt / t_proto:7.0f}x the prototype  {st} {rg}")


if __name__ == "__main__":
    main()
