"""The web app: FastAPI routes over the studio (:mod:`magswim.web.studio`), the sweeps
(:mod:`magswim.web.sweeps`) and the operator console (:mod:`magswim.web.console`).

``create_app(data)`` builds it; ``magswim app`` serves it with uvicorn. Every error reaches the
browser as JSON ``{"error": message}``, the message a magswim error's own (the CLI's text); any
other exception is logged on the server and said in one line, never as a traceback.
"""

from __future__ import annotations

import asyncio
import contextlib
import types
import gzip
import json
import logging
import sys
import threading
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.middleware.gzip import GZipMiddleware
from starlette.staticfiles import StaticFiles

from ..errors import MagswimError, MagswimNote
from . import limits as L
from . import studio
from .files import DataFolder, NotServed
from .sessions import COOKIE, Session, SessionTable
from .solver import Solver, SolverError, compare_json, evaluate_json
from .sweeps import SweepManager

log = logging.getLogger("magswim.web")

STATIC = resources.files("magswim.web") / "static"
LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}

#: response headers of every HTTP answer
SECURITY_HEADERS = [
    (b"content-security-policy", b"default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                                 b"img-src 'self' data: blob:; connect-src 'self'; frame-ancestors 'none'; "
                                 b"base-uri 'none'; form-action 'self'; object-src 'none'"),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
]


class ApiError(Exception):
    """An error the browser is told as JSON with this HTTP status."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


def _json(body: bytes) -> Response:
    return Response(body, media_type="application/json")


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": " ".join(str(message).split())}, status_code=status)


# --------------------------------------------------------------------------- ASGI guard
#: methods that change state: they must come from the app's own page
UNSAFE_METHODS = {"POST", "PUT", "PATCH", "DELETE"}
#: the body types the app reads: JSON everywhere, and the design file's own type on its upload
JSON_TYPE = "application/json"
BODY_TYPES = {"/api/design/upload": {"application/toml", JSON_TYPE}}


def _origin_reason(headers: dict, host: str) -> str | None:
    """Why a request that changes state is refused as cross-site, or None when it is the app's own.

    With an Origin header it must name the Host the app is served on; without one, a browser's
    Sec-Fetch-Site must not say it comes from another site (a client that sends neither is not a
    browser, so not a page of another site)."""
    origin = headers.get(b"origin", b"").decode("latin-1").strip()
    if origin:
        scheme, sep, rest = origin.partition("://")
        if not sep or scheme.lower() not in ("http", "https") or rest.rstrip("/").lower() != host.lower():
            return f"cross-site request refused: its Origin {origin[:100]!r} is not this app ({host[:100]})"
        return None
    site = headers.get(b"sec-fetch-site", b"").decode("latin-1").strip().lower()
    if site in ("cross-site", "same-site"):
        return f"cross-site request refused (Sec-Fetch-Site: {site})"
    return None


class _BodyTooLarge:
    """What the guard knows of a body counted past its bound."""

    def __init__(self):
        self.over = False


class Guard:
    """The outer layer: refuses a request whose Host is not one this app serves (a page of another
    site rebinding a name to 127.0.0.1), a request that changes state (POST, PUT, PATCH, DELETE, a
    websocket) sent from another origin (403), a body that is not JSON (or, on the upload, a design
    file; 415), and a body over ``max_body`` bytes (by its Content-Length, and by counting what
    arrives: 413); adds the security headers to every answer."""

    def __init__(self, app, hosts: set[str] | None, max_body: int):
        self.app, self.hosts, self.max_body = app, hosts, max_body

    def _host_ok(self, scope) -> tuple[bool, str]:
        headers = dict(scope.get("headers") or [])
        host = headers.get(b"host", b"").decode("latin-1")
        name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
        if self.hosts is not None and name.lower() not in self.hosts:
            return False, host
        return True, host

    async def _refuse_socket(self, scope, send, status: int, message: str) -> None:
        if "websocket.http.response" in (scope.get("extensions") or {}):
            body = json.dumps({"error": message}).encode()
            await send({"type": "websocket.http.response.start", "status": status,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(body)).encode())] + SECURITY_HEADERS})
            await send({"type": "websocket.http.response.body", "body": body})
        else:  # the server answers 403 to a websocket closed before it is accepted
            await send({"type": "websocket.close", "code": 1008, "reason": message[:120]})

    async def __call__(self, scope, receive, send):
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        ok, host = self._host_ok(scope)
        headers = dict(scope.get("headers") or [])
        if kind == "websocket":
            if not ok:
                return await self._refuse_socket(scope, send, 421, "this app serves only its own host name")
            why = _origin_reason(headers, host)
            if why:
                return await self._refuse_socket(scope, send, 403, why)
            return await self.app(scope, receive, send)
        if not ok:
            return await _error(421, "this app serves only its own host name (see docs/app.md, security)")(scope, receive, send)
        method = scope.get("method", "GET").upper()
        if method in UNSAFE_METHODS:
            why = _origin_reason(headers, host)
            if why:
                return await _error(403, why)(scope, receive, send)
        try:
            length = int(headers.get(b"content-length", b"0") or 0)
        except ValueError:
            length = -1
        if length < 0 or length > self.max_body:
            return await _error(413, f"request body: must be at most {self.max_body:,} bytes")(scope, receive, send)
        if method in UNSAFE_METHODS and (length > 0 or b"transfer-encoding" in headers or b"content-type" in headers):
            ctype = headers.get(b"content-type", b"").decode("latin-1").split(";", 1)[0].strip().lower()
            allowed = BODY_TYPES.get(scope.get("path", ""), {JSON_TYPE})
            if ctype not in allowed:
                return await _error(415, f"request body: its Content-Type must be {' or '.join(sorted(allowed))}; "
                                         f"instead received {ctype[:60]!r}")(scope, receive, send)
        seen, state = [0], _BodyTooLarge()
        too_large = _error(413, f"request body: must be at most {self.max_body:,} bytes")

        async def limited_receive():
            if state.over:  # the body was cut: the app reads no more of it
                return {"type": "http.request", "body": b"", "more_body": False}
            message = await receive()
            if message["type"] == "http.request":
                seen[0] += len(message.get("body", b""))
                if seen[0] > self.max_body:
                    # raising here would be wrapped in an ExceptionGroup by a middleware's task group
                    # (a 500 and a logged traceback): the body ends here, and the answer is a 413
                    state.over = True
                    return {"type": "http.request", "body": message.get("body", b""), "more_body": False}
            return message

        replaced = [False]

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                if state.over:
                    replaced[0] = True
                    message = {"type": "http.response.start", "status": too_large.status_code,
                               "headers": list(too_large.raw_headers)}
                message = dict(message)
                message["headers"] = list(message.get("headers", [])) + SECURITY_HEADERS
            elif message["type"] == "http.response.body" and replaced[0]:
                if message.get("more_body", False):
                    return
                message = {"type": "http.response.body", "body": too_large.body, "more_body": False}
                replaced[0] = False
            await send(message)

        await self.app(scope, limited_receive, send_with_headers)


# --------------------------------------------------------------------------- helpers
async def read_body(request: Request, limit: int) -> bytes:
    """The request body, refused past ``limit`` bytes before it is all read."""
    length = request.headers.get("content-length")
    if length is not None:
        try:
            if int(length) > limit:
                raise ApiError(413, f"request body: must be at most {limit:,} bytes; instead received {int(length):,}")
        except ValueError:
            raise ApiError(400, "request body: a bad Content-Length") from None
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise ApiError(413, f"request body: must be at most {limit:,} bytes")
        chunks.append(chunk)
    return b"".join(chunks)


async def json_body(request: Request, limit: int = L.MAX_JSON_BYTES) -> dict:
    raw = await read_body(request, limit)
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ApiError(400, "request body: must be a JSON object") from None
    if not isinstance(data, dict):
        raise ApiError(400, "request body: must be a JSON object")
    return data


def _form(data: dict) -> tuple[dict, str]:
    values = data.get("values", {})
    name = data.get("name", "design")
    if not isinstance(name, str) or len(name) > 4 * L.MAX_NAME_CHARS:
        raise ApiError(400, f"name: must be text of at most {L.MAX_NAME_CHARS} characters")
    return values, name


#: matplotlib is not thread-safe: one figure at a time
_MPL_LOCK = threading.Lock()


def _plotly_js() -> tuple[bytes, bytes, str] | None:
    """(plotly.min.js, its gzip, plotly.js version) from the Python ``plotly`` package, or None."""
    try:
        import plotly
    except ImportError:
        return None
    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        return None
    raw = path.read_bytes()
    head = raw[:200].decode("latin-1")
    version = head.split("plotly.js v", 1)[1].split()[0] if "plotly.js v" in head else plotly.__version__
    return raw, gzip.compress(raw, 6), version


# --------------------------------------------------------------------------- the app
def create_app(data: str | Path = "magswim-data", *, host: str = "127.0.0.1", max_sessions: int = L.MAX_SESSIONS,
               session_idle_s: float = L.SESSION_IDLE_S, solver_processes: int = 1) -> Any:
    """The ASGI app serving the studio and the console, with ``data`` as its data folder.

    ``host``: the address it is served on; requests must name it (or a loopback name) as their
    Host, unless it is a wildcard address (0.0.0.0, ::), when any Host is taken.
    ``solver_processes``: the studio's solves run in this many worker processes
    (:mod:`magswim.web.solver`; 0: in the server's threads)."""
    if not (STATIC / "index.html").is_file():
        raise MagswimError(f"magswim app: its page files ({STATIC}) are missing from this installation; install "
                           "magswim with its package data (pip install magswim, or pip install -e . from the sources)")
    folder = DataFolder(data)
    solver = Solver(solver_processes)
    sessions = SessionTable(max_sessions, session_idle_s)
    sweeps = SweepManager(folder)
    plotly_js = _plotly_js()
    @contextlib.asynccontextmanager
    async def lifespan(_app):
        solver.warm()  # the worker loads the compiled engine while the first page loads
        yield
        sessions.close_all()  # every robot link stopped and closed, every session log closed
        solver.close()

    api = FastAPI(title="magswim app", docs_url=None, redoc_url=None, openapi_url=None, lifespan=lifespan)
    api.state.data, api.state.sessions, api.state.sweeps, api.state.solver = folder, sessions, sweeps, solver

    from .console import ConsoleRoutes  # the operator console (magswim.operator)

    consoles = ConsoleRoutes(folder, sessions)
    api.state.consoles = consoles

    # ---------------------------------------------------------------- sessions
    def session_of(request: Request, response: Response | None = None, kind: str = "other", *,
                   create: bool = False) -> Session:
        """The request's session. Only the page itself (``create``: GET /) makes one: an API call
        without a valid session cookie is refused (401), so requests without cookies cannot fill
        the table."""
        s = sessions.get(request.cookies.get(COOKIE))
        if s is None and not create:
            raise ApiError(401, "no session: this request needs the app's page; reload the page")
        if s is None:
            s = sessions.new()
            if s is None:
                raise ApiError(503, f"too many sessions: this app serves at most {sessions.max_sessions} browsers "
                                    "at once; close another or wait")
            if response is not None:
                response.set_cookie(COOKIE, s.id, httponly=True, samesite="strict", path="/")
            request.state.new_session = s
        if kind and not s.allow(kind):
            rate = {"eval": L.EVAL_RATE, "command": L.COMMAND_RATE, "other": L.OTHER_RATE}[kind]
            raise ApiError(429, f"too many requests: at most {rate:g} a second of this kind; slow down")
        return s

    @api.middleware("http")
    async def _session_cookie(request: Request, call_next):
        response = await call_next(request)
        s = getattr(request.state, "new_session", None)
        if s is not None and COOKIE not in response.headers.get("set-cookie", ""):
            response.set_cookie(COOKIE, s.id, httponly=True, samesite="strict", path="/")
        return response

    api.state.session_of = session_of

    ctx = types.SimpleNamespace(folder=folder, solver=solver, sessions=sessions, sweeps=sweeps,
                                session_of=session_of, plotly_js=plotly_js)
    _add_error_handlers(api)
    _add_pages(api, ctx)
    _add_studio_routes(api, ctx)
    _add_sweep_routes(api, ctx)

    async def socket_session(ws: WebSocket) -> Session | None:
        """The session of a websocket (it must have one: the page made it), or close it (1008)."""
        s = sessions.get(ws.cookies.get(COOKIE))
        if s is None or s.sockets >= L.MAX_SOCKETS_PER_SESSION:
            await ws.close(code=1008, reason="no session, or too many sockets: reload the page")
            return None
        s.sockets += 1
        return s

    api.state.socket_session = socket_session
    consoles.add_routes(api, session_of, socket_session, json_body, ApiError)

    hosts = None if host in ("0.0.0.0", "::", "") else (LOOPBACK | {host.lower(), f"[{host.lower()}]"})
    guard = Guard(GZipMiddleware(api, minimum_size=2000), hosts, L.MAX_UPLOAD_BYTES + 4096)
    guard.state = api.state  # the sessions, the data folder, the sweeps (for tests and embedding)
    return guard



def _add_error_handlers(api) -> None:
    """Every error the app answers is JSON with a one-line message; no traceback reaches the browser."""
    # ---------------------------------------------------------------- errors as JSON
    @api.exception_handler(ApiError)
    async def _api_error(request, exc: ApiError):
        return _error(exc.status, exc.message)

    @api.exception_handler(MagswimError)
    async def _magswim_error(request, exc: MagswimError):
        status = 503 if isinstance(exc, SolverError) else 404 if isinstance(exc, NotServed) else 400
        return _error(status, str(exc))

    @api.exception_handler(StarletteHTTPException)
    async def _http_error(request, exc: StarletteHTTPException):
        text = {404: "not found", 405: "method not allowed"}.get(exc.status_code, str(exc.detail))
        return _error(exc.status_code, text)

    @api.exception_handler(RequestValidationError)
    async def _validation_error(request, exc):
        return _error(422, "request: parameters of the wrong form")

    @api.exception_handler(Exception)
    async def _internal(request, exc: Exception):
        log.exception("internal error on %s", request.url.path)
        return _error(500, f"internal error ({type(exc).__name__}); the server's log has the details")


def _add_pages(api, ctx) -> None:
    """The page, its static files, the local Plotly.js, downloads from the data folder."""
    session_of, plotly_js = ctx.session_of, ctx.plotly_js
    # ---------------------------------------------------------------- pages and static files
    @api.get("/", include_in_schema=False)
    async def index(request: Request):
        session_of(request, None, kind="", create=True)
        html = (STATIC / "index.html").read_bytes()
        return Response(html, media_type="text/html; charset=utf-8", headers={"cache-control": "no-store"})

    api.mount("/static", StaticFiles(directory=str(STATIC)), name="static")

    @api.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly(request: Request):
        if plotly_js is None:
            return Response("window.Plotly = null;", media_type="text/javascript")
        raw, packed, version = plotly_js
        head = {"cache-control": "public, max-age=86400", "x-plotly-version": version}
        if "gzip" in request.headers.get("accept-encoding", ""):
            return Response(packed, media_type="text/javascript", headers={**head, "content-encoding": "gzip",
                                                                           "vary": "accept-encoding"})
        return Response(raw, media_type="text/javascript", headers=head)

    @api.get("/files/{folder}/{name}", include_in_schema=False)
    async def download(folder: str, name: str, request: Request):
        session_of(request)
        path = api.state.data.resolve_download(f"{folder}/{name}")  # NotServed: 404
        return FileResponse(path, media_type=None, filename=path.name,
                            headers={"cache-control": "no-store"})


def _add_studio_routes(api, ctx) -> None:
    """The design studio's API: schema, designs, evaluate, save, export, compare."""
    folder, solver, session_of = ctx.folder, ctx.solver, ctx.session_of
    # ---------------------------------------------------------------- studio
    @api.get("/api/schema")
    async def get_schema(request: Request):
        session_of(request)
        return studio.schema()

    @api.get("/api/designs")
    async def designs(request: Request):
        from ..parameter_sets import PARAMETER_SETS

        session_of(request)
        bundled = [{"name": p.name, "description": p.description, "citation": p.citation} for p in PARAMETER_SETS.values()]
        return {"bundled": bundled, "saved": folder.listing("designs", ".toml")}

    def _loaded(text: str, name: str, where: str) -> dict:
        from ..design.io import loads_design

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            design = loads_design(text, name=name, where=where)
        out = studio.form_values(design)
        out["notes"] = [str(w.message) for w in caught if issubclass(w.category, MagswimNote)]
        return out

    @api.get("/api/design/bundled/{name}")
    async def bundled(name: str, request: Request):
        from ..parameter_sets import design_text

        session_of(request)
        return _loaded(design_text(name), name, f"parameter set {name!r}")

    @api.get("/api/design/saved/{name}")
    async def saved(name: str, request: Request):
        session_of(request)
        path = folder.resolve_download(f"designs/{name}")  # NotServed: 404
        if path.stat().st_size > L.MAX_UPLOAD_BYTES:
            raise ApiError(413, f"{path.name}: a design file is at most {L.MAX_UPLOAD_BYTES:,} bytes")
        return _loaded(path.read_text(encoding="utf-8", errors="replace"), path.stem, path.name)

    @api.post("/api/design/upload")
    async def upload(request: Request):
        from ..outpaths import safe_stem

        session_of(request)
        raw = await read_body(request, L.MAX_UPLOAD_BYTES)
        from urllib.parse import unquote

        filename = unquote(request.headers.get("x-filename", "upload.toml")[:600])[:255]
        stem = safe_stem(Path(filename.replace("\\", "/")).stem or "upload", "upload")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ApiError(400, f"{stem}.toml: not a design file: it is not UTF-8 text") from None
        return await run_in_threadpool(_loaded, text, stem, f"{stem}.toml")

    @api.post("/api/design/evaluate")
    async def evaluate(request: Request):
        session_of(request, kind="eval")
        data = await json_body(request)
        values, name = _form(data)
        return _json(await solver.run(evaluate_json, values, name, bool(data.get("animation", True))))

    @api.post("/api/design/save")
    async def save(request: Request):
        from ..design.io import design_to_toml

        session_of(request)
        values, name = _form(await json_body(request))
        d, errors, _w, general = studio.build(values, name)
        if d is None:
            raise ApiError(400, next(iter(errors.values()), None) or (general[0] if general else "the design is invalid"))
        path = folder.path("designs", d.name, ".toml")
        folder.write_text(path, design_to_toml(d, header=f"magswim design {d.name}, saved from magswim app"))
        return {"file": path.name, "url": folder.url(path)}

    @api.post("/api/export")
    async def export(request: Request):
        session_of(request)
        data = await json_body(request)
        values, name = _form(data)
        kind = data.get("kind")
        kinds = ("toml", "nc", "csv", "dynamics.png", "torque.png")
        if kind not in kinds:
            raise ApiError(400, f"kind: must be one of {', '.join(map(repr, kinds))}; instead received {str(kind)[:40]!r}")
        return await run_in_threadpool(_export, values, name, kind)

    def _export(values, name, kind) -> dict:
        from ..design.io import design_to_toml

        if kind == "toml":
            d, errors, _w, general = studio.build(values, name)
            if d is None:
                raise ApiError(400, next(iter(errors.values()), None) or (general[0] if general else "the design is invalid"))
            path = folder.path("exports", d.name, ".toml")
            folder.write_text(path, design_to_toml(d))
            return {"file": path.name, "url": folder.url(path)}
        d, result = studio.result_of(values, name)
        if "time" not in result.timeseries.dims:
            raise ApiError(400, f"{d.name}: no time series to export ({result.status}: {result.message})")
        stem = f"{d.name}_{d.drive.frequency:g}Hz"
        if kind == "nc":
            path = folder.path("exports", stem, ".nc")
            result.to_netcdf(path)
        elif kind == "csv":
            path = folder.path("exports", stem, ".csv")
            result.to_csv(path)
        else:
            import matplotlib

            with _MPL_LOCK:
                if "matplotlib.pyplot" not in sys.modules:
                    matplotlib.use("Agg")
                from ..viz import plots

                which = kind.split(".")[0]
                path = folder.path("exports", f"{stem}_{which}", ".png")
                (plots.plot_dynamics if which == "dynamics" else plots.plot_torque)(result, path)
        return {"file": path.name, "url": folder.url(path)}

    @api.post("/api/compare")
    async def compare(request: Request):
        session_of(request, kind="eval")
        data = await json_body(request, 2 * L.MAX_JSON_BYTES)
        sides = []
        for key in ("a", "b"):
            side = data.get(key)
            if not isinstance(side, dict):
                raise ApiError(400, f"{key}: must be a design form {{values, name}}")
            sides.append(_form(side))
        return _json(await solver.run(compare_json, *sides))


def _add_sweep_routes(api, ctx) -> None:
    """Sweeps: start, status, list, and their progress over a websocket."""
    folder, sweeps, session_of = ctx.folder, ctx.sweeps, ctx.session_of
    # ---------------------------------------------------------------- sweeps
    @api.post("/api/sweep")
    async def start_sweep(request: Request):
        s = session_of(request)
        data = await json_body(request)
        values, name = _form(data)
        job = await run_in_threadpool(sweeps.start, s.id, values, name, data.get("vary"), data.get("magnet_at_tip") is True)
        return job.snapshot()

    @api.get("/api/sweep/{jid}")
    async def get_sweep(jid: str, request: Request):
        s = session_of(request)
        job = sweeps.get(jid)
        if job is None or job.session_id != s.id:  # a session sees its own sweeps (the files: every session)
            raise ApiError(404, "sweep: no such sweep")
        out = job.snapshot()
        if job.state == "done":
            out["curves"] = job.curves
            out["url"] = folder.url(job.path)
        return out

    @api.get("/api/sweeps")
    async def list_sweeps(request: Request):
        s = session_of(request)
        return {"jobs": [j.snapshot() for j in list(sweeps.jobs.values()) if j.session_id == s.id],
                "files": folder.listing("sweeps", ".nc")}

    @api.websocket("/ws/sweep/{jid}")
    async def sweep_socket(ws: WebSocket, jid: str):
        s = await api.state.socket_session(ws)
        if s is None:
            return
        try:
            job = sweeps.get(jid)
            if job is None or job.session_id != s.id:
                await ws.accept()
                await ws.send_json({"error": "sweep: no such sweep"})
                await ws.close(code=1000)
                return
            await ws.accept()
            loop = asyncio.get_running_loop()
            queue: asyncio.Queue = asyncio.Queue(maxsize=1000)

            def push(snap):
                loop.call_soon_threadsafe(_put_latest, queue, snap)

            stop = job.listen(push)
            try:
                await ws.send_json(job.snapshot())
                snap = job.snapshot()
                while snap["state"] not in ("done", "failed"):
                    snap = await queue.get()
                    await ws.send_json(snap)
                await ws.close(code=1000)
            finally:
                stop()
        except WebSocketDisconnect:
            pass
        finally:
            s.sockets -= 1


def _put_latest(queue: asyncio.Queue, item) -> None:
    """Put ``item`` on ``queue``; when full, the oldest item goes (a slow browser sees fewer)."""
    if queue.full():
        try:
            queue.get_nowait()
        except asyncio.QueueEmpty:
            pass
    queue.put_nowait(item)

