"""Benchmark: refusing hostile values costs no more than parsing an ordinary one.

Run:  .venv/bin/python benchmarks/parsing.py [--repeat 200]

Times `magswim.units.parse_quantity` on an ordinary value ("20 mm") and on values that used to
hang or exhaust memory before the bounded grammar (a 1 MB field, unit arithmetic such as
"10**10**10 g"), and prints each as a ratio to the ordinary value, measured in this run. Then the same for whole
design files: loading the paper prototype against refusing hostile files (deep nesting, a
5,000-digit integer, a 1 MB value, a file over 1 MB).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import best  # noqa: E402

CASES = {
    "1 MB of digits": "9" * 1_000_000,
    "'10**10**10 g'": "10**10**10 g",
    "'(10**10)**(10**10) MPa'": "(10**10)**(10**10) MPa",
    "100 kB of unit text": "1 " + "m*" * 50_000 + "m",
}

FILES = {
    "arrays nested 3,000 deep": "[flap]\nlength = " + "[" * 3000 + "1" + "]" * 3000 + "\n",
    "a 5,000-digit integer": "[flap]\nlength = " + "9" * 5000 + "\n",
    "a 1 MB value": "[flap]\nlength = \"" + "9" * 999_000 + " mm\"\n",
    "a 2 MB file": "# " + "x" * 2_000_000 + "\n",
}


def _files(repeat):
    import magswim
    from magswim.errors import MagswimError

    def run(path):
        def call():
            try:
                magswim.load_design(path)
            except MagswimError:
                pass
        return call

    with tempfile.TemporaryDirectory() as tmp:
        proto = Path(tmp) / "proto.toml"
        magswim.save_design(magswim.Design(), proto)
        base, _ = best(run(proto), repeat)
        label = "paper prototype (loaded)"
        print(f"  {label:36s} {base * 1e6:9.1f} us   1.0x")
        for name, text in FILES.items():
            path = Path(tmp) / "bad.toml"
            path.write_text(text)
            t, _ = best(run(path), max(3, repeat // 20))
            print(f"  {name + ' (refused)':36s} {t * 1e6:9.1f} us   {t / base:.2f}x the prototype")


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
    print("design files:")
    _files(args.repeat)


if __name__ == "__main__":
    main()
