"""The digital twin and the console's link over real byte streams (loopback TCP, a pty)."""

import os
import re
import socket
import time

import pytest

from magswim.operator import protocol as P
from magswim.operator import robot as R
from magswim.operator.link import (CommandError, LinkError, RobotLink, SocketTransport, TcpTransport, open_transport,
                                   parse_spec)
from magswim.operator.predict import ModelPredictor
from magswim.operator.twin import Twin, TwinError

from .conftest import charge_balance, wait_for


def _link(**kw):
    twin_kw = {k: kw.pop(k) for k in ("speedup", "design", "link_timeout_s", "state_of_charge", "seed") if k in kw}
    return RobotLink(open_transport("sim", **twin_kw), **kw).connect()


def test_connect_set_300_rpm_telemetry_arrives_and_speed_settles_at_the_model_droop(prototype_design):
    with _link(speedup=5) as link:
        got = []
        link.subscribe(got.append)
        ack = link.set_rpm(300)
        assert ack.ok
        assert wait_for(lambda: len(got) >= 20, 5)
        tel = wait_for(lambda: (t := link.latest()) and t.rpm_command == 300 and t.rpm_measured > 250 and t, 5)
        assert tel, link.latest()
        pred = ModelPredictor(prototype_design).at_rpm(300)
        assert 0.85 * 300 < pred["steady_rpm"] < 300  # the speed loop droops under the flap load
        assert tel.rpm_measured == pytest.approx(pred["steady_rpm"], abs=1.0)
        assert tel.rpm_measured < 300
        assert not tel.flags and link.alarms() == []
        assert link.state == "connected" and link.rtt_s is not None
        assert link.history(60)[-1] == link.latest() and len(link.history()) >= 20


def test_battery_state_of_charge_falls_over_time():
    with _link(speedup=200) as link:
        link.set_rpm(450)
        first = wait_for(link.latest, 2)
        time.sleep(1.0)  # ~200 s of robot time
        last = link.latest()
        assert last.t_ms > first.t_ms + 100_000
        assert last.state_of_charge < first.state_of_charge - 0.03
        assert last.battery_V < first.battery_V


def test_charge_drawn_equals_the_integral_of_current(prototype_design):
    """Energy sanity: the state of charge the robot reports falls by the integral of the current it reports."""
    with _link(speedup=100) as link:
        twin = link.transport.twin
        link.set_rpm(300)
        time.sleep(0.3)  # past the spin-up
        q0 = twin.state()["charge_drawn_C"]
        rows = []
        link.subscribe(rows.append)
        time.sleep(1.5)
        q1 = twin.state()["charge_drawn_C"]
    rows = [r for r in rows if r.rpm_command == 300]
    assert len(rows) > 50
    drv = R.Drive.of(prototype_design)
    drawn, integral = charge_balance(rows, drv)
    assert integral > 1.0  # coulombs: enough to compare
    assert drawn == pytest.approx(integral, rel=0.02)
    assert q1 - q0 >= integral * 0.98  # the twin's own count covers at least the window seen


def test_drop_link_failsafe_stops_the_motor_link_lost_then_recovers():
    link = _link(speedup=2, link_timeout_s=0.5, heartbeat_s=0.05, link_lost_s=0.8)
    try:
        states = []
        link.on_state(states.append)
        link.set_rpm(300)
        assert wait_for(lambda: link.latest().rpm_measured > 200, 3)
        twin = link.transport.twin
        twin.drop_link(2.0)
        assert wait_for(lambda: "link_lost" in states, 3), states
        lost = [a for a in link.alarms() if a.startswith("link_lost:")]
        assert lost, link.alarms()
        # it says what happened, from the last telemetry before the loss
        assert re.fullmatch(r"link_lost: link lost \d+\.\d s ago \(no telemetry for more than 0\.8 s\); the robot was "
                            r"running at (2\d\d) rpm \(command 300 rpm\), so its failsafe stops it after 1\.0 s without "
                            r"commands; set the speed again once the link is back", lost[0]), lost[0]
        assert "stopped by itself" not in lost[0]
        assert wait_for(lambda: link.state == "connected", 4), link.state  # the radio is back
        tel = wait_for(lambda: (t := link.latest()) and t.has(P.FLAG_FAILSAFE) and t, 2)
        assert tel and tel.rpm_command == 0  # the twin stopped the motor by itself
        assert wait_for(lambda: link.latest().rpm_measured == 0, 2)
        assert any(a.startswith("failsafe:") for a in link.alarms())
        assert twin.counters["failsafe"] == 1
        link.set_rpm(300)  # the operator restarts it; no automatic restart
        assert wait_for(lambda: not link.latest().has(P.FLAG_FAILSAFE) and link.latest().rpm_measured > 200, 3)
        assert link.alarms() == []
        assert states[0] == "link_lost" and states[-1] == "connected"
    finally:
        link.close()
    assert link.state == "closed"


def test_link_lost_with_the_motor_stopped_says_so():
    with _link(speedup=2, link_timeout_s=0.5, heartbeat_s=0.05, link_lost_s=0.4) as link:
        assert wait_for(link.latest, 2)
        link.transport.twin.drop_link(1.5)
        lost = wait_for(lambda: [a for a in link.alarms() if a.startswith("link_lost:")], 3)
        assert lost, link.alarms()
        assert re.fullmatch(r"link_lost: link lost \d+\.\d s ago \(no telemetry for more than 0\.4 s\); "
                            r"the motor was stopped", lost[0]), lost[0]


def test_a_live_console_keeps_the_failsafe_quiet():
    with _link(speedup=1, link_timeout_s=0.5, heartbeat_s=0.05) as link:
        link.set_rpm(200)
        time.sleep(1.5)  # three link timeouts: the heartbeat must keep the motor running
        assert link.latest().rpm_command == 200 and not link.latest().has(P.FLAG_FAILSAFE)


def test_a_stall_sets_the_flag_and_the_alarm(prototype_design):
    weak = prototype_design.with_changes({"drive.stall_torque": "0.2 mN*m"})
    pred = ModelPredictor(weak).at_rpm(300)
    assert pred["stalls"] and pred["mean_load_torque_Nm"] > weak.drive.stall_torque
    with _link(design=weak, speedup=2) as link:
        link.set_rpm(300)
        tel = wait_for(lambda: (t := link.latest()) and t.has(P.FLAG_STALLED) and t, 3)
        assert tel and tel.rpm_command == 0 and tel.rpm_measured == 0  # stall protection cut the drive
        assert any(a.startswith("stalled:") for a in link.alarms())


def test_a_forced_high_load_stalls_the_prototype():
    with _link(speedup=2) as link:
        link.set_rpm(300)
        assert wait_for(lambda: link.latest().rpm_measured > 200, 3)
        link.transport.twin.set_extra_load(1.4e-3)  # with the flaps' ~0.4 mN m: above the 1.5 mN m stall torque
        assert wait_for(lambda: link.latest().has(P.FLAG_STALLED), 3)
        assert any(a.startswith("stalled:") for a in link.alarms())
        link.transport.twin.set_extra_load(0.0)
        link.set_rpm(300)  # a new command clears the stall
        assert wait_for(lambda: not link.latest().has(P.FLAG_STALLED) and link.latest().rpm_measured > 200, 3)


def test_set_rpm_outside_the_motor_limits_is_refused_before_sending():
    with _link() as link:
        sent = link.counters["frames_out"]
        for bad in (541, -1, float("nan"), float("inf"), "300", True, None):
            with pytest.raises(CommandError) as e:
                link.set_rpm(bad)
            msg = str(e.value)
            assert msg.startswith("rpm: must be a number from 0 to 540 rpm") and "instead received" in msg
        assert link.counters["frames_out"] - sent < 3  # at most heartbeats went out
        assert link.set_rpm(540).ok  # the limit itself is allowed


def test_the_twin_refuses_commands_beyond_its_motor_with_a_reason(prototype_design):
    fast = prototype_design.with_changes({"drive.max_frequency": "20 Hz"})  # a console that believes in a faster motor
    transport = open_transport("sim", design=prototype_design)
    with RobotLink(transport, design=fast).connect() as link:
        with pytest.raises(CommandError, match="refused 900 rpm: rpm above the motor's maximum speed"):
            link.set_rpm(900)


def test_emergency_stop_latches_until_stop():
    with _link(speedup=2) as link:
        link.set_rpm(300)
        assert link.emergency_stop()
        assert wait_for(lambda: link.latest().has(P.FLAG_EMERGENCY) and link.latest().rpm_command == 0, 2)
        assert any(a.startswith("emergency_stop:") for a in link.alarms())
        with pytest.raises(CommandError, match="emergency stop latched"):
            link.set_rpm(300)
        assert link.stop()
        assert link.set_rpm(300).ok
        assert wait_for(lambda: not link.latest().has(P.FLAG_EMERGENCY), 2)


def test_the_twin_ignores_a_replayed_command_frame():
    twin = Twin(speedup=1)
    try:
        host, port = twin.serve_tcp()
        with socket.create_connection((host, port), timeout=2) as s:
            frame = P.encode(P.SetSpeed(120), 500)
            s.sendall(frame + frame)  # the same frame twice
            d, acks = P.Decoder(), []
            end = time.monotonic() + 1.0
            s.settimeout(0.1)
            while time.monotonic() < end:
                try:
                    data = s.recv(4096)
                except socket.timeout:
                    continue
                acks += [m for _, m in d.feed(data) if isinstance(m, P.Ack)]
        assert acks == [P.Ack(500, True, 0)]
        assert twin.counters["replays"] == 1
    finally:
        twin.close()


def test_the_link_ignores_a_replayed_telemetry_frame():
    a, b = socket.socketpair()
    link = RobotLink(SocketTransport(a, "pair"))
    try:
        tel = P.Telemetry(1, 0, 0, 4.0, 1.0, -60, 0, 0, 0)
        frame = P.encode(tel, 7)
        b.sendall(frame)
        link.connect(timeout=2)
        b.sendall(frame)  # replayed
        b.sendall(P.encode(P.Telemetry(2, 0, 0, 4.0, 1.0, -60, 0, 0, 0), 8))
        assert wait_for(lambda: link.latest().t_ms == 2, 2)
        assert [t.t_ms for t in link.history()] == [1, 2]
        assert link.counters["replays"] == 1
    finally:
        link.close()
        b.close()


def test_connect_times_out_when_nothing_answers():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    try:
        t0 = time.monotonic()
        link = RobotLink(TcpTransport(*server.getsockname()))
        with pytest.raises(LinkError, match="no telemetry from tcp:127.0.0.1:.* within 0.3 s"):
            link.connect(timeout=0.3)
        assert time.monotonic() - t0 < 3
        assert link.state == "closed"
    finally:
        server.close()


def test_when_the_robot_side_closes_the_link_is_lost_with_the_reason():
    twin = Twin()
    try:
        host, port = twin.serve_tcp()
        link = RobotLink(open_transport(f"tcp:{host}:{port}"), link_lost_s=0.5).connect()
        twin.close()
        assert wait_for(lambda: link.state == "link_lost", 3)
        assert any("closed the connection" in a for a in link.alarms())
        link.close()
        assert link.state == "closed"
    finally:
        twin.close()


def test_low_battery_alarm():
    with _link(state_of_charge=0.15) as link:
        tel = link.latest()
        assert tel.has(P.FLAG_LOW_BATTERY)
        assert any(a.startswith("low_battery: 15 % state of charge") for a in link.alarms())


def test_transport_specs_and_bad_arguments():
    assert parse_spec("sim") == ("sim",)
    assert parse_spec("tcp:127.0.0.1:5000") == ("tcp", "127.0.0.1", 5000)
    assert parse_spec("tcp:[::1]:5000") == ("tcp", "::1", 5000)
    assert parse_spec("serial:/dev/ttyUSB0") == ("serial", "/dev/ttyUSB0", 115200)
    assert parse_spec("serial:COM3:9600") == ("serial", "COM3", 9600)
    for bad in ("", "udp:x:1", "tcp:host", "tcp:host:0", "tcp:host:99999", "serial:", "serial:/dev/x:10",
                "sim:3", None, 5, "x" * 1000):
        with pytest.raises(LinkError, match="transport"):
            parse_spec(bad)
    with pytest.raises(LinkError, match="cannot open serial port"):
        open_transport("serial:/nonexistent/tty")
    with pytest.raises(TwinError, match="host: must be a loopback address"):
        Twin().serve_tcp("0.0.0.0")
    for kw, field in ((dict(speedup=0), "speedup"), (dict(speedup=1e9), "speedup"), (dict(link_timeout_s=-1), "link_timeout_s"),
                      (dict(state_of_charge=2), "state_of_charge"), (dict(design="x"), "design"), (dict(seed=1.5), "seed")):
        with pytest.raises(TwinError, match=field):
            Twin(**kw)
    a, b = socket.socketpair()
    try:
        with pytest.raises(LinkError, match="link_lost_s"):
            RobotLink(SocketTransport(a), heartbeat_s=1.0, link_lost_s=0.5)
        with pytest.raises(LinkError, match="transport"):
            RobotLink("sim")
        link = RobotLink(SocketTransport(a))
        with pytest.raises(LinkError, match="closed"):
            link.set_rpm(100)
        with pytest.raises(LinkError, match="callback"):
            link.subscribe(42)
    finally:
        a.close()
        b.close()
    twin = Twin()
    with pytest.raises(TwinError, match="seconds"):
        twin.drop_link(-1)
    with pytest.raises(TwinError, match="torque_Nm"):
        twin.set_extra_load(float("nan"))
    twin.close()


def test_a_failing_subscriber_does_not_stop_the_link():
    with _link(speedup=2) as link:
        def boom(_):
            raise RuntimeError("subscriber bug")

        link.subscribe(boom)
        n = len(link.history())
        assert wait_for(lambda: len(link.history()) > n + 5, 3)
        assert link.callback_errors > 0 and link.state == "connected"
        errors = link.callback_errors
        link.subscribe(lambda _: link.set_rpm(100))  # a blocking command on the link's own thread
        assert wait_for(lambda: isinstance(link.last_callback_error, LinkError), 3)
        assert "wait=False" in str(link.last_callback_error) and link.callback_errors > errors


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="no pseudo-terminals on this system")
def test_the_twin_over_a_pty_through_pyserial():
    pytest.importorskip("serial")
    twin = Twin(speedup=2)
    try:
        path = twin.serve_pty()
        with RobotLink(open_transport(f"serial:{path}")).connect() as link:
            assert link.set_rpm(300).ok
            assert wait_for(lambda: link.latest().rpm_measured > 200, 3)
    finally:
        twin.close()
    assert twin._pty is None and not twin.running


def test_closing_releases_sockets():
    link = _link()
    sock = link.transport.sock
    twin = link.transport.twin
    link.close()
    assert sock.fileno() == -1
    assert twin._listener is None and twin._client is None and not twin.running
    link.close()  # idempotent
    with pytest.raises(LinkError):
        link.connect()
