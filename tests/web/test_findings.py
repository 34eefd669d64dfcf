"""Review findings of the studio and the console: invalid sweep points said, the twin's link
dropout from the console, and the words the operator reads."""

from __future__ import annotations

import time

from .conftest import browser_client
from .test_api import assert_clean_error


# --------------------------------------------------------------------------- 4. invalid sweep points
def test_a_sweep_says_how_many_points_are_invalid_and_why(client, form):
    r = client.post("/api/sweep", json={"values": form, "name": "inv",
                                        "vary": ["drive.frequency=3Hz:4Hz:1Hz", "flap.length=15mm,20mm"]})
    assert r.status_code == 200, r.text
    job = r.json()
    with client.websocket_connect(f"ws://127.0.0.1/ws/sweep/{job['id']}") as ws:
        while (last := ws.receive_json())["state"] not in ("done", "failed"):
            pass
    assert last["state"] == "done", last
    assert last["status_counts"] == {"invalid": 2, "ok": 2}
    first = last["first_invalid"]
    assert first.startswith("invalid at drive.frequency = 3 Hz, flap.length = 15 mm: flap.magnet_position:"), first
    got = client.get(f"/api/sweep/{job['id']}").json()
    assert got["status_counts"] == {"invalid": 2, "ok": 2} and got["first_invalid"] == first


def test_a_sweep_with_every_point_ok_says_so(client, form):
    job = client.post("/api/sweep", json={"values": form, "vary": ["drive.frequency=3Hz:4Hz:1Hz"]}).json()
    with client.websocket_connect(f"ws://127.0.0.1/ws/sweep/{job['id']}") as ws:
        while (last := ws.receive_json())["state"] not in ("done", "failed"):
            pass
    assert last["status_counts"] == {"ok": 2} and last["first_invalid"] == ""


# --------------------------------------------------------------------------- 5. the twin's link dropout
def test_the_console_pulls_the_twins_link(tmp_path):
    from magswim.web import create_app

    app = create_app(tmp_path)
    with browser_client(app) as c:
        assert "not connected" in assert_clean_error(c.post("/api/console/drop-link", json={"seconds": 2}), 400)
        st = c.post("/api/console/connect", json={"transport": "sim", "speedup": 20}).json()
        assert st["simulated"] is True
        for bad in (0, -1, 1e9, "3", True, None):
            assert "seconds" in assert_clean_error(c.post("/api/console/drop-link", json={"seconds": bad}), 400)
        st = c.post("/api/console/drop-link", json={"seconds": 2.0}).json()
        assert "2 s" in st["note"]
        end = time.monotonic() + 6
        while c.get("/api/console/state").json()["state"] != "link_lost":
            assert time.monotonic() < end, "the link was not lost"
            time.sleep(0.05)
        end = time.monotonic() + 10
        while c.get("/api/console/state").json()["state"] != "connected":
            assert time.monotonic() < end, "the link did not come back"
            time.sleep(0.05)
        c.post("/api/console/disconnect", json={})


# --------------------------------------------------------------------------- 6. wording
def test_the_emergency_stop_alarm_speaks_to_the_operator(tmp_path):
    from magswim.web import create_app

    app = create_app(tmp_path)
    with browser_client(app) as c:
        c.post("/api/console/connect", json={"transport": "sim", "speedup": 20})
        c.post("/api/console/emergency-stop", json={})
        end, text = time.monotonic() + 8, ""
        while not text:
            assert time.monotonic() < end, "no emergency-stop alarm"
            alarms = c.get("/api/console/state").json()["alarms"]
            text = " ".join(a["text"] for a in alarms if a["code"] == "emergency_stop")
            time.sleep(0.05)
        assert "press stop to clear it" in text and "stop()" not in text
        c.post("/api/console/disconnect", json={})


def test_download_names_have_no_double_underscore(client, form):
    from magswim.web.files import download_stem

    assert download_stem("a /_b") == "a_b" and download_stem("x__y") == "x_y" and download_stem("__") == "design"
    for name in ("my robot_", "a /_b", "x__y"):
        for kind in ("toml", "csv", "dynamics.png"):
            r = client.post("/api/export", json={"values": form, "name": name, "kind": kind})
            assert r.status_code == 200, r.text
            assert "__" not in r.json()["file"] and "__" not in r.json()["url"], r.json()
        saved = client.post("/api/design/save", json={"values": form, "name": name}).json()
        assert "__" not in saved["file"]
