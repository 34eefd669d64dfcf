"""The operator console's API: connect to the digital twin, drive it within the motor's limits,
telemetry over a websocket beside the model's predictions, alarms, the failsafe when the link is
pulled, the session log and its replay."""

from __future__ import annotations

import time

import pytest

from .conftest import browser_client
from .test_api import assert_clean_error


@pytest.fixture()
def console(tmp_path):
    from magswim.web import create_app

    app = create_app(tmp_path)
    with browser_client(app) as c:
        yield app, c, tmp_path
        c.post("/api/console/disconnect", json={})


def twin_of(app):
    links = [s.console.link for s in app.state.sessions.all() if s.console is not None and s.console.link is not None]
    assert len(links) == 1
    return links[0].transport.twin


def wait_for(pred, timeout=8.0, step=0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = pred()
        if value:
            return value
        time.sleep(step)
    raise AssertionError("timed out")


def test_drive_the_twin_and_watch_its_telemetry(console):
    app, c, data = console
    st = c.post("/api/console/connect", json={"transport": "sim", "speedup": 50}).json()
    assert st["connected"] and st["state"] == "connected" and st["max_rpm"] == 540
    assert st["log"].endswith(".csv")
    # the motor's limits, checked before anything is sent (the core's message)
    assert assert_clean_error(c.post("/api/console/rpm", json={"rpm": 600}), 400).startswith(
        "rpm: must be a number from 0 to 540 rpm (the motor's limit")
    assert_clean_error(c.post("/api/console/rpm", json={"rpm": "fast"}), 400)
    assert c.post("/api/console/rpm", json={"rpm": 300}).json()["commanded_rpm"] == 300
    with c.websocket_connect("ws://127.0.0.1/ws/telemetry") as ws:
        hello = ws.receive_json()
        assert hello["type"] == "hello" and hello["status"]["connected"]
        rows = []
        while len(rows) < 60:
            msg = ws.receive_json()
            assert msg["type"] == "telemetry"
            rows += msg["rows"]
    assert {"rpm_measured", "battery_V", "state_of_charge", "rssi_dBm", "packet_loss", "motor_current_mA",
            "flags", "model_rpm", "model_current_mA"} <= set(rows[-1])
    assert rows[-1]["rpm_command"] == 300 and rows[-1]["rpm_measured"] > 200
    assert rows[-1]["state_of_charge"] < rows[0]["state_of_charge"]  # the battery falls
    pred = c.get("/api/console/state").json()["prediction"]
    assert pred["thrust_N"] > 0 and pred["endurance_s"] > 0 and pred["steady_rpm"] == pytest.approx(rows[-1]["model_rpm"], rel=0.05)
    # emergency stop latches: set_rpm is refused until a stop
    st = c.post("/api/console/emergency-stop", json={}).json()
    assert st["acknowledged"] is True
    wait_for(lambda: "emergency_stop" in (c.get("/api/console/state").json()["latest"] or {}).get("flag_names", []))
    assert "emergency stop latched" in assert_clean_error(c.post("/api/console/rpm", json={"rpm": 100}), 400)
    assert c.post("/api/console/stop", json={}).json()["acknowledged"] is True
    assert c.post("/api/console/rpm", json={"rpm": 240}).status_code == 200
    c.post("/api/console/disconnect", json={})
    # the session was logged, and replays
    files = c.get("/api/sessions").json()["files"]
    assert len(files) == 1 and (data / "sessions" / files[0]["name"]).is_file()
    rep = c.get(f"/api/replay/{files[0]['name']}").json()
    # 600 rpm was refused before sending; 100 rpm was sent and refused by the robot (latched)
    assert [(x["name"], x["ok"]) for x in rep["commands"]] == [
        ("set_rpm", True), ("emergency_stop", True), ("set_rpm", False), ("stop", True), ("set_rpm", True), ("stop", True)]
    assert max(rep["series"]["rpm_measured"]) > 200 and "emergency_stop" in rep["summary"]
    assert_clean_error(c.get("/api/replay/..%2F..%2Fetc%2Fpasswd"), 404)


def test_pulling_the_link_shows_the_failsafe(console):
    app, c, _data = console
    c.post("/api/console/connect", json={"transport": "sim", "speedup": 20})
    c.post("/api/console/rpm", json={"rpm": 300})
    wait_for(lambda: c.get("/api/console/state").json()["latest"]["rpm_measured"] > 200)
    twin_of(app).drop_link(2.5)
    lost = wait_for(lambda: (lambda s: s if s["state"] == "link_lost" else None)(c.get("/api/console/state").json()))
    text = " ".join(a["text"] for a in lost["alarms"])
    # it says what happened: the motor was running, so the robot's failsafe stops it
    assert "link lost" in text and "was running at" in text and "failsafe stops it" in text
    back = wait_for(lambda: (lambda s: s if s["state"] == "connected" else None)(c.get("/api/console/state").json()))
    assert "failsafe" in back["latest"]["flag_names"] and back["latest"]["rpm_command"] == 0
    assert any(a["code"] == "failsafe" for a in back["alarms"])


def test_a_stalled_motor_is_an_alarm(console):
    app, c, _data = console
    c.post("/api/console/connect", json={"transport": "sim", "speedup": 20})
    c.post("/api/console/rpm", json={"rpm": 300})
    twin_of(app).set_extra_load(0.05)
    st = wait_for(lambda: (lambda s: s if any(a["code"] == "stalled" for a in s["alarms"]) else None)(
        c.get("/api/console/state").json()))
    assert st["latest"]["rpm_command"] == 0


@pytest.mark.parametrize("spec,words", [
    ("serial:/etc/passwd", "a serial device must be a serial port"),
    ("tcp:127.0.0.1:1", "cannot connect to tcp:127.0.0.1:1"),
    ("ftp:x", "transport: must be 'sim', 'tcp:HOST:PORT' or 'serial:DEVICE[:BAUD]'"),
    ("x" * 1000, "transport: must be"),
])
def test_transports_are_checked(console, spec, words):
    _app, c, _data = console
    assert words in assert_clean_error(c.post("/api/console/connect", json={"transport": spec}), 400)


def test_commands_need_a_link_and_the_model_design_is_checked(console):
    _app, c, _data = console
    assert "not connected" in assert_clean_error(c.post("/api/console/rpm", json={"rpm": 10}), 400)
    msg = assert_clean_error(c.post("/api/console/connect", json={
        "transport": "sim", "design": {"values": {"flap.length": "-1"}, "name": "x"}}), 400)
    assert msg.startswith("model design: flap.length: must be a length")
    assert_clean_error(c.post("/api/console/connect", json={"transport": "sim", "speedup": 1e9}), 400)
    with c.websocket_connect("ws://127.0.0.1/ws/telemetry") as ws:
        assert ws.receive_json()["type"] == "closed"
