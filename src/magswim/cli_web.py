"""``magswim app``: serve the web app (design studio and operator console) on this machine.

Imports nothing heavy at start-up: FastAPI, uvicorn and the engine load when the command runs.
"""

from __future__ import annotations

from pathlib import Path

import typer

from .errors import MagswimError

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def register(app: typer.Typer) -> None:
    @app.command("app")
    def serve(
        host: str = typer.Option("127.0.0.1", "--host", help="address to listen on; anything but loopback lets other machines reach the app"),
        port: int = typer.Option(8765, "--port", help="TCP port to listen on (1-65535)"),
        data: Path = typer.Option(Path("magswim-data"), "--data", help="the app's data folder: the only folder it reads designs from and writes to"),
    ):
        """Start the web app: the design studio and the operator console, at http://HOST:PORT/."""
        from .cli import compile_notice, fail, note, out_console

        try:
            if isinstance(port, bool) or not 1 <= port <= 65535:
                raise MagswimError(f"--port: must be an integer from 1 to 65535; instead received {port!r}")
            if not host or len(host) > 255 or any(c.isspace() for c in host):
                raise MagswimError(f"--host: must be a host name or address; instead received {host[:60]!r}")
            try:
                import uvicorn

                from .web import create_app
            except ImportError as exc:  # pragma: no cover - the dependencies are in pyproject.toml
                raise MagswimError(f"magswim app needs fastapi and uvicorn ({exc}); pip install fastapi uvicorn websockets") from None
            application = create_app(data, host=host)
        except MagswimError as exc:
            fail(exc)
        if host not in LOOPBACK:
            note(f"--host {host}: the app is reachable from other machines and has no login; anyone who can reach "
                 "it can drive the robot (docs/app.md, security model)", "warning")
        compile_notice()
        shown = f"[{host}]" if ":" in host else host
        out_console.print(f"magswim app at http://{shown}:{port}/ (data folder {Path(data).resolve()}); Ctrl-C stops it",
                          markup=False, highlight=False)

        try:
            # no per-message deflate: telemetry frames are small, and compressing each costs the server more
            # than it saves on a local link
            uvicorn.run(application, host=host, port=port, log_level="warning", ws_max_size=64 * 1024,
                        ws_per_message_deflate=False, timeout_graceful_shutdown=5)
        except OSError as exc:
            fail(MagswimError(f"--port: must be a free port on {host}; instead received {port} ({exc.strerror or exc})"))
