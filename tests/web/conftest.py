"""Fixtures of the web app's tests: the app on a temporary data folder, and a client for it."""

from __future__ import annotations

import pytest

pytest.importorskip("fastapi", reason="the web app needs fastapi (a dependency of magswim)")
pytest.importorskip("httpx", reason="FastAPI's TestClient needs httpx (the test extra)")

import contextlib  # noqa: E402
import warnings  # noqa: E402

with warnings.catch_warnings():  # Starlette asks for httpx2, which this project does not use yet
    warnings.filterwarnings("ignore", message=".*httpx.*")
    from fastapi.testclient import TestClient  # noqa: E402

#: requests name the loopback address, as a browser of `magswim app` does
BASE = "http://127.0.0.1"


@contextlib.contextmanager
def browser_client(app, base_url: str = BASE, *, lifespan: bool = True, **kwargs):
    """A TestClient that opens the page first, as a browser does: the page makes its session (the
    API refuses a request without one). ``lifespan=False``: another browser of an app a client
    already runs (the app's shutdown, at the end of a lifespan, closes every session)."""
    c = TestClient(app, base_url=base_url, **kwargs)
    with c if lifespan else contextlib.closing(c):
        r = c.get("/")
        assert r.status_code == 200, r.text[:200]
        yield c


def prototype_form(client) -> dict:
    """{path: exact text} of the paper prototype, as the browser sends an unedited form."""
    form = client.get("/api/design/bundled/paper-prototype").json()
    return {p: v["exact"] for p, v in form["values"].items()}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("appdata")


@pytest.fixture(scope="module")
def app(data_dir):
    from magswim.web import create_app

    return create_app(data_dir)


@pytest.fixture(scope="module")
def client(app):
    with browser_client(app) as c:
        yield c


@pytest.fixture()
def fresh_client(app):
    """A second browser (its own session and rate limits)."""
    with browser_client(app, lifespan=False) as c:
        yield c


@pytest.fixture(scope="module")
def form(client):
    return prototype_form(client)
