"""`magswim twin`, `magswim operate`, `magswim replay`: output, logs and one-line errors."""

import pytest
from typer.testing import CliRunner

from magswim.cli import app

runner = CliRunner()


def _run(*args):
    return runner.invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})


def test_operate_prints_telemetry_each_second_logs_and_replays(tmp_path):
    log = tmp_path / "session.csv"
    res = _run("operate", "--transport", "sim", "--rpm", "300", "--seconds", "2.2", "--speedup", "5", "--log", log)
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("t ")]
    assert len(lines) == 3 and "rpm  300.0 ->" in lines[-1] and "(model" in lines[-1] and "battery" in lines[-1]
    assert "stopped" in res.stdout and str(log) in res.stdout
    rep = _run("replay", log)
    assert rep.exit_code == 0, rep.output
    assert "command set_rpm 300 rpm: ok" in rep.stdout and "command stop: ok" in rep.stdout
    assert "rows replayed" in rep.stdout


def test_twin_runs_and_prints_its_address():
    res = _run("twin", "--port", "0", "--seconds", "0.3")
    assert res.exit_code == 0, res.output
    assert "listening on tcp:127.0.0.1:" in res.stdout and "twin stopped" in res.stdout


@pytest.mark.parametrize("args,words", [
    (["operate", "--rpm", "900"], ["--rpm", "0 to 540 rpm", "900"]),
    (["operate", "--rpm", "abc"], ["--rpm", "plain number in rpm", "'abc'"]),
    (["operate", "--rpm", "300", "--seconds", "0"], ["--seconds", "above 0"]),
    (["operate", "--rpm", "300", "--transport", "bogus"], ["transport", "tcp:HOST:PORT", "'bogus'"]),
    (["operate", "--rpm", "300", "--transport", "tcp:127.0.0.1:1"], ["cannot connect"]),
    (["operate", "--rpm", "300", "--log", "x.txt"], ["session log", ".csv"]),
    (["operate", "--rpm", "300", "--speedup", "0"], ["--speedup"]),
    (["twin", "--host", "0.0.0.0", "--seconds", "0.1"], ["host", "loopback"]),
    (["twin", "--port", "70000", "--seconds", "0.1"], ["--port", "70000"]),
    (["twin", "--speedup", "nan", "--seconds", "0.1"], ["--speedup"]),
    (["replay", "/nonexistent/session.csv"], ["cannot read"]),
    (["replay", "{notes}"], ["header"]),
])
def test_bad_input_is_a_one_line_error(args, words, tmp_path):
    notes = tmp_path / "notes.csv"
    notes.write_text("not,a,session\n1,2,3\n")
    res = _run(*[a.replace("{notes}", str(notes)) for a in args])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_replay_of_a_log_with_absurd_times_is_a_one_line_error_not_a_traceback(tmp_path):
    from magswim.operator.session import HEADER

    path = tmp_path / "huge.csv"
    row = ["telemetry", "0", "300.0", "281.0", "4.1", "1.0", "-60.0", "0.0", "5.9", "0", "", "", "", "", ""]
    path.write_text(",".join(HEADER) + "\n" + ",".join(["1e300"] + row) + "\n" + ",".join(["2e300"] + row) + "\n")
    res = _run("replay", path, "--speed", "1")
    assert res.exit_code == 2, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    for w in ("huge.csv", "line 2", "t [s]", "1e300"):
        assert w in lines[0], (w, lines[0])


def test_replay_speed_error_has_no_stray_space():
    res = _run("replay", "/nonexistent/session.csv", "--speed", "0")
    assert res.exit_code == 2, res.output
    assert "at most 1e+09; instead received 0" in res.output, res.output
    assert " ;" not in res.output
