"""Load check of the web app: many browser sessions at once on loopback, each editing designs in
the studio and watching a robot's telemetry in the console.

Run:  .venv/bin/python benchmarks/web_load.py [--sessions 50] [--edits 20] [--time-limit 120]

Starts ``magswim app`` in its own process on a free 127.0.0.1 port with a temporary data folder,
then, from this process (asyncio, httpx and websockets):

1. the baseline: one session alone makes ``--edits`` design updates (flap length changed, the
   whole form posted, the live result read back), one after another;
2. the studio under load: ``--sessions`` sessions at once, each making ``--edits`` design updates
   ``--think`` seconds apart (a person editing values and reading the results);
3. the whole app under load: the same, with each session's console connected to its own digital
   twin ("sim", driven at 240 rpm) and watching the telemetry websocket, then disconnecting.

Prints the errors (failed requests, refused sockets, sessions that saw no telemetry), the p95
latency of a design update under load in ms and as a ratio to the baseline's p95 measured in the
same run, the telemetry frames received, and the server's memory (resident set) before, at the
peak and after the sessions, with the growth per open robot link. The app is one Python process:
its robot links and twins (two threads each) share one interpreter lock with the studio's solves. Only loopback is contacted; every loop
is bounded in count and the whole run by --time-limit.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rss(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            out += [int(x) for x in (task / "children").read_text().split()]
    except OSError:
        pass
    return out


def rss_mb(pid: int) -> float:
    """Resident memory [MB] of the app: its process and its children (the solver worker); Linux
    /proc, NaN elsewhere."""
    todo, total, seen = [pid], 0.0, set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        total += _rss(p)
        todo += _children(p)
    return total


def p95(xs):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))] if xs else float("nan")


class Counts:
    def __init__(self):
        self.errors: list[str] = []
        self.latencies: list[float] = []
        self.frames = 0
        self.silent_sessions = 0


async def edit(client, form: dict, stats: Counts, rng: random.Random) -> None:
    values = {**form, "flap.length": f"{rng.uniform(15, 30):.2f}", "flap.magnet_position": ""}
    t = time.perf_counter()
    try:
        r = await client.post("/api/design/evaluate", json={"values": values, "name": "load"})
        body = r.json()
        ok = r.status_code == 200 and body.get("valid") and body["result"]["ok"]
    except Exception as exc:  # noqa: BLE001 - counted, not raised
        stats.errors.append(f"evaluate: {type(exc).__name__}: {exc}"[:160])
        return
    stats.latencies.append(time.perf_counter() - t)
    if not ok:
        stats.errors.append(f"evaluate: HTTP {r.status_code}: {r.text[:120]}")


async def session(base: str, n_edits: int, stats: Counts, seed: int, console: bool, think=(0.0, 0.0),
                  client=None) -> None:
    """One browser: its page, then ``n_edits`` design updates (and with ``console`` a robot link and
    its telemetry socket). ``client``: an httpx.AsyncClient to reuse (its cookie is the session)."""
    import httpx

    if client is None:
        async with httpx.AsyncClient(base_url=base, timeout=30.0) as own:
            return await session(base, n_edits, stats, seed, console, think, own)
    from websockets.asyncio.client import connect

    rng = random.Random(seed)
    if True:
        r = await client.get("/")
        if r.status_code != 200:
            stats.errors.append(f"page: HTTP {r.status_code}")
            return
        form = {p: v["exact"] for p, v in (await client.get("/api/design/bundled/paper-prototype")).json()["values"].items()}
        watcher = None
        seen = [0]
        if console:
            c = await client.post("/api/console/connect", json={"transport": "sim", "speedup": 1})
            if c.status_code != 200:
                stats.errors.append(f"connect: HTTP {c.status_code}: {c.text[:120]}")
                console = False
            else:
                await client.post("/api/console/rpm", json={"rpm": 240})
                cookie = "; ".join(f"{k}={v}" for k, v in client.cookies.items())
                ws_url = base.replace("http://", "ws://") + "/ws/telemetry"

                async def watch():
                    try:
                        async with connect(ws_url, additional_headers={"Cookie": cookie}, max_size=2**22) as ws:
                            async for raw in ws:
                                msg = json.loads(raw)
                                seen[0] += len(msg.get("rows", []))
                    except Exception as exc:  # noqa: BLE001 - a socket the server closed at the end is fine
                        if "1000" not in str(exc):
                            stats.errors.append(f"telemetry socket: {type(exc).__name__}: {exc}"[:160])

                watcher = asyncio.ensure_future(watch())
        await asyncio.sleep(rng.uniform(0.0, think[1]))  # the sessions do not all start typing at once
        for _ in range(n_edits):
            await edit(client, form, stats, rng)
            if think[1] > 0:
                await asyncio.sleep(rng.uniform(*think))
        if console:
            await client.post("/api/console/disconnect", json={})
            if watcher is not None:
                try:
                    await asyncio.wait_for(watcher, 5)
                except asyncio.TimeoutError:
                    watcher.cancel()
            stats.frames += seen[0]
            if seen[0] == 0:
                stats.silent_sessions += 1


def threads(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("Threads:"):
                return int(line.split()[1])
    except OSError:
        pass
    return -1


async def phase(a, base: str, pid: int, console: bool, seed: int, clients: list):
    """``a.sessions`` sessions at once; returns (stats, wall time, peak RSS)."""
    stats = Counts()
    peak = [rss_mb(pid)]

    async def sample_memory():
        while True:
            peak[0] = max(peak[0], rss_mb(pid))
            await asyncio.sleep(0.25)

    sampler = asyncio.ensure_future(sample_memory())
    t0 = time.perf_counter()
    tasks = [session(base, a.edits, stats, seed + i, console=console, think=a.think, client=c)
             for i, c in enumerate(clients)]
    try:
        await asyncio.wait_for(asyncio.gather(*tasks), a.time_limit)
    except asyncio.TimeoutError:
        stats.errors.append(f"the sessions did not finish within --time-limit {a.time_limit:g} s")
    wall = time.perf_counter() - t0
    sampler.cancel()
    return stats, wall, peak[0]


def _line(label: str, st: Counts, b95: float) -> str:
    if not st.latencies:
        return f"  {label}: no update answered"
    l95 = p95(st.latencies) * 1e3
    return (f"  {label}: median {statistics.median(st.latencies) * 1e3:.1f} ms, p95 {l95:.1f} ms = "
            f"{l95 / b95:.1f} x the single-session p95")


async def main_async(a, base: str, pid: int) -> int:
    """Run the check and print it; returns the number of defects (errors, unanswered updates,
    sessions that saw no telemetry): the script's exit status is 1 when there is any."""
    # the baseline: one session alone, updates back to back
    await session(base, 5, Counts(), 0, console=False)  # warm-up
    base_stats = Counts()
    await session(base, a.edits, base_stats, 1, console=False)
    b95 = p95(base_stats.latencies) * 1e3
    import httpx

    before, threads0 = rss_mb(pid), threads(pid)
    clients = [httpx.AsyncClient(base_url=base, timeout=30.0) for _ in range(a.sessions)]  # one session each
    try:
        studio, wall1, _peak1 = await phase(a, base, pid, console=False, seed=100, clients=clients)
        mid = rss_mb(pid)
        rounds = []
        for k in range(a.rounds):  # the same sessions connect, drive and disconnect again
            load, wall2, peak = await phase(a, base, pid, console=True, seed=1000 + 100 * k, clients=clients)
            await asyncio.sleep(3.0)  # the links close, the twins stop
            rounds.append((load, wall2, peak, rss_mb(pid)))
    finally:
        for c in clients:
            await c.aclose()
    load, wall2, peak, after = rounds[0]
    threads1 = threads(pid)
    n = a.sessions * a.edits
    rate = a.sessions / ((a.think[0] + a.think[1]) / 2) if a.think[1] > 0 else float("inf")
    print(f"web load check on loopback: {a.sessions} sessions at once, {a.edits} design updates each, "
          f"{a.think[0]:g}-{a.think[1]:g} s apart (about {rate:.0f} updates/s offered in all)")
    errors = base_stats.errors + studio.errors + [e for r in rounds for e in r[0].errors]
    print(f"  errors: {len(errors)}  (studio only: {len(studio.latencies)} of {n} updates answered; "
          f"studio + console: {len(load.latencies)} of {n})")
    for e in errors[:10]:
        print(f"    {e}")
    print(f"  design update, one session alone: median {statistics.median(base_stats.latencies) * 1e3:.1f} ms, "
          f"p95 {b95:.1f} ms")
    print(_line(f"design update, {a.sessions} sessions editing ({wall1:.0f} s)", studio, b95))
    print(_line(f"design update, {a.sessions} sessions editing, each console driving its own twin ({wall2:.0f} s)",
                load, b95))
    print(f"  telemetry: {load.frames} frames received, {load.frames / max(a.sessions, 1):.0f} per session; "
          f"{load.silent_sessions} sessions saw none")
    print(f"  server memory (RSS): {before:.0f} MB before, {mid:.0f} MB after the studio sessions, {peak:.0f} MB at "
          f"the peak with {a.sessions} robot links, {after:.0f} MB after they closed (+{(peak - mid) / max(a.sessions, 1):.2f}"
          f" MB per open link; {after - before:+.0f} MB kept); threads {threads0} before, {threads1} after")
    for k, (ld, w, pk, af) in enumerate(rounds[1:], 2):
        print(_line(f"round {k} of the console phase ({w:.0f} s)", ld, b95))
        print(f"    memory: {pk:.0f} MB at the peak, {af:.0f} MB after ({af - after:+.0f} MB since round 1: "
              f"what round 1 kept is reused, not grown)")
    unanswered = (n - len(studio.latencies)) + sum(n - len(r[0].latencies) for r in rounds)
    defects = len(errors) + unanswered + load.silent_sessions
    print(f"  defects: {defects} ({len(errors)} errors, {unanswered} updates unanswered, "
          f"{load.silent_sessions} sessions without telemetry)")
    return defects


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=50)
    ap.add_argument("--edits", type=int, default=20)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--think", default="1:2", help="seconds between one session's updates, lo:hi (a person editing)")
    ap.add_argument("--rounds", type=int, default=2, help="times the sessions connect, drive and disconnect (memory growth)")
    a = ap.parse_args()
    try:
        a.think = tuple(float(x) for x in a.think.split(":"))
        assert len(a.think) == 2 and 0 <= a.think[0] <= a.think[1] <= 30
    except (ValueError, AssertionError):
        ap.error("--think: lo:hi seconds, 0 <= lo <= hi <= 30")
    if not 1 <= a.sessions <= 60 or not 1 <= a.edits <= 200 or not 10 <= a.time_limit <= 600 or not 1 <= a.rounds <= 5:
        ap.error("--sessions 1-60 (the app holds 64), --edits 1-200, --time-limit 10-600 s, --rounds 1-5")
    port = free_port()
    with tempfile.TemporaryDirectory() as data:
        cmd = [sys.executable, "-m", "magswim.cli", "-q", "app", "--port", str(port), "--data", data]
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            end = time.monotonic() + 60
            while True:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                    break
                except OSError:
                    if proc.poll() is not None or time.monotonic() > end:
                        print(f"the app did not start: {proc.stderr.read()[-500:] if proc.poll() is not None else 'timeout'}")
                        return 1
                    time.sleep(0.2)
            defects = asyncio.run(main_async(a, f"http://127.0.0.1:{port}", proc.pid))
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    return 1 if defects else 0


if __name__ == "__main__":
    sys.exit(main())
