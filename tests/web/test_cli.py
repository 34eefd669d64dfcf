"""`magswim app`: its options, its one-line errors, and the real server on loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

from typer.testing import CliRunner

from magswim.cli import app


def test_app_is_a_command_with_its_options():
    r = CliRunner().invoke(app, ["app", "--help"])
    assert r.exit_code == 0
    for opt in ("--host", "--port", "--data"):
        assert opt in r.output
    assert "127.0.0.1" in r.output


def test_bad_options_are_one_line_errors(tmp_path):
    r = CliRunner().invoke(app, ["app", "--port", "70000", "--data", str(tmp_path)])
    assert r.exit_code == 2 and r.output.strip().startswith("error: --port: must be an integer from 1 to 65535")
    (tmp_path / "file").write_text("x")
    r = CliRunner().invoke(app, ["app", "--data", str(tmp_path / "file" / "sub")])
    assert r.exit_code == 2 and r.output.strip().startswith("error: --data: must be a folder")


def test_the_server_listens_on_loopback_and_serves_the_page(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    data = tmp_path / "data"
    proc = subprocess.Popen([sys.executable, "-m", "magswim.cli", "app", "--port", str(port), "--data", str(data)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        end = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as r:
                    page = r.read().decode()
                break
            except (urllib.error.URLError, ConnectionError):
                assert proc.poll() is None and time.monotonic() < end, proc.stdout.read() if proc.poll() is not None else "timeout"
                time.sleep(0.2)
        assert "Design studio" in page and "Operator console" in page
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/vendor/plotly.min.js", timeout=5) as r:
            assert b"plotly.js" in r.read(300)
        assert data.is_dir()
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
    assert f"magswim app at http://127.0.0.1:{port}/" in out
    assert "Traceback" not in out
