"""The large fuzzing run: random and adversarial inputs on every surface, counted.

    python scripts/fuzz.py --cases 10000 [--workers 2] [--seed 0] [--timeout 60]

Cases are split over the surfaces (design files 45 %, CLI flags 12 %, calibration CSVs 13 %,
output names and paths 10 %, corner designs 10 %, radio-protocol byte streams 5 %, web-studio
requests 5 %) and run in worker processes; a case that has not ended after --timeout seconds is
killed and counted as a hang. Prints, per surface and in all: cases, results, clean errors,
tracebacks, hangs, NaN without a status, and the seeds of every defect (rerun one with
``tests.fuzzing.SURFACES[surface](seed, folder)``). Exit status 1 when any defect was found.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing as mp
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SHARE = {"design": 0.45, "cli": 0.12, "csv": 0.13, "output": 0.10, "corner": 0.10, "frame": 0.05, "form": 0.05}


def _worker(jobs, results, folder):
    import warnings

    from magswim import MagswimWarning
    from tests import fuzzing as F

    warnings.simplefilter("ignore", MagswimWarning)  # files that leave tables out, by design

    while True:
        job = jobs.get()
        if job is None:
            return
        surface, seed = job
        results.put((surface, seed, "started", "", 0.0))
        try:
            o = F.SURFACES[surface](seed, Path(folder))
            results.put((surface, seed, o.kind, o.detail, o.seconds))
        except BaseException as exc:  # the harness itself must not die silently
            results.put((surface, seed, "traceback", f"harness: {type(exc).__name__}: {exc}"[:200], 0.0))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    from tests.fuzzing import OUTCOMES

    jobs_list = []
    for surface, share in SHARE.items():
        n = int(round(a.cases * share))
        jobs_list += [(surface, a.seed + i) for i in range(n)]
    ctx = mp.get_context("spawn")
    counts = {s: collections.Counter() for s in SHARE}
    defects = []
    slowest = []
    t0 = time.time()
    with tempfile.TemporaryDirectory() as folder:
        jobs, results = ctx.Queue(), ctx.Queue()
        for j in jobs_list:
            jobs.put(j)
        workers = {}

        def spawn():
            w = ctx.Process(target=_worker, args=(jobs, results, folder), daemon=True)
            w.start()
            workers[w.pid] = [w, None, 0.0]
            jobs.put(None)  # one stop marker per worker, at the end of the queue

        for _ in range(a.workers):
            spawn()
        running = {}  # (surface, seed) -> start time
        done = 0
        while done < len(jobs_list):
            try:
                surface, seed, kind, detail, secs = results.get(timeout=1.0)
            except Exception:
                surface = None
            now = time.time()
            if surface is not None:
                if kind == "started":
                    running[(surface, seed)] = now
                    continue
                running.pop((surface, seed), None)
                counts[surface][kind] += 1
                done += 1
                slowest.append((secs, surface, seed, detail[:60]))
                if kind not in ("result", "clean_error"):
                    defects.append((surface, seed, kind, detail))
                if done % 500 == 0:
                    print(f"  {done}/{len(jobs_list)} cases, {time.time() - t0:.0f} s", flush=True)
            for key, start in list(running.items()):
                if now - start > a.timeout:  # a hang: kill every worker (the hung one is among them), go on
                    running.pop(key)
                    counts[key[0]]["hang"] += 1
                    done += 1
                    defects.append((key[0], key[1], "hang", f"> {a.timeout:g} s"))
                    for w, _, _ in list(workers.values()):
                        if w.is_alive():
                            w.kill()
                    workers.clear()
                    for k2 in list(running):  # the others were cut off too: run them again
                        jobs.put(k2)
                        running.pop(k2)
                    for _ in range(a.workers):
                        spawn()
                    break
    total = collections.Counter()
    print(f"\nfuzzing: {len(jobs_list)} cases in {time.time() - t0:.0f} s ({a.workers} workers)")
    print(f"{'surface':10s}" + "".join(f"{k:>20s}" for k in ("cases", *OUTCOMES)))
    for s, c in counts.items():
        total.update(c)
        print(f"{s:10s}{sum(c.values()):20d}" + "".join(f"{c[k]:20d}" for k in OUTCOMES))
    print(f"{'all':10s}{sum(total.values()):20d}" + "".join(f"{total[k]:20d}" for k in OUTCOMES))
    over = collections.Counter(s for secs, s, _seed, _d in slowest if secs > 1.0)
    print("cases over 1 s:", sum(over.values()), dict(over),
          "; results with status 'budget':", sum(1 for *_x, d in slowest if d.startswith("budget")))
    slowest.sort(reverse=True)
    print("slowest cases:", ", ".join(f"{s}#{seed} {secs:.2f} s ({d})" for secs, s, seed, d in slowest[:8]))
    for d in defects[:50]:
        print("DEFECT", *d)
    return 1 if defects else 0


if __name__ == "__main__":
    sys.exit(main())
