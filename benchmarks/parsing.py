"""Benchmark: refusing hostile values costs no more than parsing an ordinary one.

Run:  .venv/bin/python benchmarks/parsing.py [--repeat 200]

Times `magswim.units.parse_quantity` on an ordinary value ("20 mm") and on values that used to
hang or exhaust memory before the bounded grammar (a 1 MB field, unit arithmetic such as
"10**10**10 g"), and prints each as a ratio to the ordinary value, measured in this run.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import best  # noqa: E402

CASES = {
    "1 MB of digits": "9" * 1_000_000,
    "'10**10**10 g'": "10**10**10 g",
    "'(10**10)**(10**10) MPa'": "(10**10)**(10**10) MPa",
    "100 kB of unit text": "1 " + "m*" * 50_000 + "m",
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args(argv)
    from magswim.errors import DesignError
    from magswim.units import parse_quantity

    def run(text):
        def call():
            try:
                parse_quantity(text, "m", "flap.length")
            except DesignError:
                pass
        return call

    base, _ = best(run("20 mm"), args.repeat)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; best of {args.repeat}")
    label = "ordinary value '20 mm' (parsed)"
    print(f"  {label:36s} {base * 1e6:9.1f} us   1.0x")
    for name, text in CASES.items():
        t, _ = best(run(text), args.repeat)
        print(f"  {name + ' (refused)':36s} {t * 1e6:9.1f} us   {t / base:.2f}x the ordinary value")


if __name__ == "__main__":
    main()
