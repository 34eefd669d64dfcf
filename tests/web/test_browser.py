"""The web app in a real browser: Playwright drives Debian's chromium (/usr/bin/chromium; never a
browser Playwright downloads) against ``magswim app`` served by uvicorn on a free loopback port.

Screenshots go to a temporary folder (printed with -s); with ``MAGSWIM_SCREENSHOTS=docs`` the
final ones are also copied to docs/img/app-studio.png and docs/img/app-console.png (how the docs'
pictures are made). Skipped, saying why, where chromium or Playwright cannot start.
"""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
DOCS_IMG = Path(__file__).resolve().parents[2] / "docs" / "img"

sync_api = pytest.importorskip("playwright.sync_api", reason="the browser tests need playwright (the test extra)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    import uvicorn

    from magswim.web import create_app

    data = tmp_path_factory.mktemp("browserdata")
    app = create_app(data)
    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", ws_per_message_deflate=False))
    th = threading.Thread(target=srv.run, name="test-uvicorn", daemon=True)
    th.start()
    end = time.monotonic() + 20
    while not srv.started:
        if time.monotonic() > end or not th.is_alive():
            pytest.fail("the app's server did not start")
        time.sleep(0.05)
    yield app, f"http://127.0.0.1:{port}"
    srv.should_exit = True
    th.join(timeout=10)


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is missing: apt-get install -y chromium (.ci/run does)")
    pw = sync_api.sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
    except Exception as exc:  # noqa: BLE001 - the reason is the skip's message
        pw.stop()
        pytest.skip(f"chromium cannot start: {str(exc).splitlines()[0][:200]}")
    yield b
    b.close()
    pw.stop()


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    folder = tmp_path_factory.mktemp("screenshots")
    yield folder
    print(f"\nscreenshots in {folder}")


@pytest.fixture()
def page(browser, server):
    _app, url = server
    pg = browser.new_page(viewport={"width": 1600, "height": 1000})
    problems: list[str] = []
    pg.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    pg.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    pg.goto(url + "/")
    pg.wait_for_selector("#outputs tbody tr[data-output=thrust_per_flap_N]", timeout=30_000)
    yield pg
    pg.close()
    assert not problems, problems  # no script error, no refused resource (the CSP holds)


def _keep(pg, shots: Path, name: str, docs: str | None = None) -> Path:
    path = shots / f"{name}.png"
    pg.screenshot(path=str(path), full_page=False)
    if docs and os.environ.get("MAGSWIM_SCREENSHOTS") == "docs":
        DOCS_IMG.mkdir(exist_ok=True)
        shutil.copyfile(path, DOCS_IMG / docs)
    return path


def until(check, timeout: float = 10.0, what: str = "the page"):
    """Poll ``check()`` from Python until it is true (Playwright's wait_for_function would evaluate
    a string in the page, which the app's Content-Security-Policy forbids)."""
    end = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"{what}: timed out after {timeout:g} s")
        time.sleep(0.05)


def _thrust(pg) -> str:
    return pg.inner_text("#outputs tr[data-output=thrust_per_flap_N] td.num")


def test_studio_live_results_and_errors(page, shots):
    import magswim

    pg = page
    assert pg.input_value("#design-name") == "paper-prototype"
    assert pg.input_value("#f-flap-length") == "20"
    before = _thrust(pg)
    assert float(before) == pytest.approx(11.44, abs=0.01)  # mN, the prototype at 4 Hz
    pg.fill("#f-flap-length", "25")
    until(lambda: _thrust(pg) != before, what="the thrust after the edit")
    assert float(_thrust(pg)) != float(before)
    assert "plausible" not in pg.inner_text(".field[data-path='flap.length'] .msg")
    # an invalid value: the CLI's message beside the field, the results kept but marked stale
    pg.fill("#f-flap-length", "-5")
    msg = pg.locator(".field[data-path='flap.length'] .msg.error")
    msg.wait_for(timeout=10_000)
    with pytest.raises(magswim.DesignError) as exc:
        magswim.Design().with_changes({"flap.length": "-5 mm"})
    assert msg.inner_text() == str(exc.value)
    assert "invalid design" in pg.inner_text("#result-status")
    _keep(pg, shots, "studio-invalid")
    # an implausible one: a warning beside the field, results shown
    pg.fill("#f-flap-length", "70")
    warn = pg.locator(".field[data-path='flap.length'] .msg.warning")
    warn.wait_for(timeout=10_000)
    assert "outside the plausible range 2-60 mm" in warn.inner_text()
    pg.fill("#f-flap-length", "25")
    until(lambda: not pg.inner_text(".field[data-path='flap.length'] .msg"), what="the field's message cleared")
    assert "motor stall" in pg.inner_text(".field[data-path='drive.stall_torque'] .msg")
    assert "motor stall" in pg.inner_text("#result-status")  # said in the status line too
    # a value that is no number: the message speaks of the unit shown beside the field, not of SI
    pg.fill("#f-flap-length", "abc")
    bad = pg.locator(".field[data-path='flap.length'] .msg.error")
    bad.wait_for(timeout=10_000)
    assert "a plain number is read in the unit shown (mm)" in bad.inner_text()
    assert "SI units" not in bad.inner_text()
    pg.fill("#f-flap-length", "25")
    until(lambda: not pg.inner_text(".field[data-path='flap.length'] .msg"), what="the field's message cleared")
    # compare with B, and a sweep with its progress bar
    pg.click("#set-b")
    pg.wait_for_selector("#compare-table tbody tr", timeout=10_000)
    pg.click("#sweep-panel summary")
    pg.fill("#sweep-vary", "drive.frequency=2Hz:6Hz:0.5Hz")
    pg.click("#sweep-run")
    until(lambda: "9 / 9 points · done" in pg.inner_text("#sweep-msg"), 30, "the sweep")
    assert "9 ok" in pg.inner_text("#sweep-msg")  # the points per status
    assert pg.get_attribute("#sweep-progress", "value") == "9"
    pg.wait_for_selector("#sweep-plot .main-svg", timeout=10_000)
    pg.locator("header.top").scroll_into_view_if_needed()
    pg.fill("#f-flap-length", "20")
    until(lambda: _thrust(pg) == before, what="the thrust back at 20 mm")
    pg.mouse.move(5, 5)  # no plot's tool bar in the picture
    pg.wait_for_timeout(2500)  # the marks of what changed fade
    until(lambda: float(pg.inner_text("#anim-note").split("z - z0 = ")[1].split()[0]) > 5.0, what="the flap bent")
    pg.click("#anim-play")  # pause, with the flap bent
    pg.mouse.move(5, 5)
    _keep(pg, shots, "studio", "app-studio.png")


def test_console_drives_the_twin_and_shows_the_failsafe(page, server, shots):
    _app, _url = server
    pg = page
    pg.click("#tab-console")
    pg.fill("#speedup", "50")
    pg.click("#connect")
    pg.wait_for_selector("#link-state.connected", timeout=15_000)
    assert pg.get_attribute("#rpm", "max") == "540"
    pg.fill("#rpm", "300")
    pg.click("#start")
    until(lambda: pg.inner_text("#tm-rpm").startswith("300 / 2"), what="the spindle at speed")
    soc0 = float(pg.inner_text("#tm-soc").rstrip(" %"))
    pg.wait_for_timeout(1500)
    soc1 = float(pg.inner_text("#tm-soc").rstrip(" %"))
    assert soc1 < soc0  # telemetry arrives and the battery falls
    assert pg.inner_text("#pr-thrust").endswith("mN") and "min" in pg.inner_text("#pr-endurance")
    _keep(pg, shots, "console-running")
    # pull the link: the console says so, then the robot's failsafe shows when it comes back
    assert pg.is_visible("#drop-link")  # the twin's own control, shown for the sim transport only
    pg.fill("#drop-seconds", "3")
    assert pg.inner_text("#drop-link") == "simulate a link dropout (3 s)"
    pg.click("#drop-link")
    pg.wait_for_selector("#link-state.lost", timeout=5000)
    assert "link lost" in pg.inner_text("#alarms") and "failsafe stops it" in pg.inner_text("#alarms")
    pg.wait_for_selector("#link-state.connected", timeout=10_000)
    pg.wait_for_selector("#alarms li[data-code=failsafe]", timeout=5000)
    assert pg.inner_text("#tm-rpm").startswith("0 /")
    pg.mouse.move(5, 5)
    pg.wait_for_timeout(500)
    _keep(pg, shots, "console", "app-console.png")
    # the big red button, and the session log's replay
    pg.fill("#rpm", "200")
    pg.click("#start")
    pg.click("#estop")
    pg.wait_for_selector("#alarms li[data-code=emergency_stop]", timeout=5000)
    pg.click("#disconnect")
    until(lambda: pg.inner_text("#link-state") == "not connected", what="disconnected")
    pg.click(".replay summary")
    pg.click("#tab-studio")
    pg.click("#tab-console")  # the list of logs is read when the console is shown
    pg.wait_for_selector("#replay-list option", state="attached", timeout=5000)
    pg.click("#replay-load")
    until(lambda: "telemetry frames" in pg.inner_text("#replay-summary"), what="the replay")
