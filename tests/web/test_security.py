"""Review findings of the security model: requests from other sites, sessions made only by the
page, and a chunked body over its bound."""

from __future__ import annotations

import logging

import pytest
from fastapi.testclient import TestClient

from .conftest import BASE, browser_client, prototype_form
from .test_api import assert_clean_error

EVIL = "http://evil.example"


# --------------------------------------------------------------------------- 1. cross-site requests
def test_a_simple_cross_site_post_is_refused(client, form, data_dir):
    """The form a page of another site can send without asking (text/plain, no preflight)."""
    before = sorted(p.name for p in (data_dir / "designs").glob("*")) if (data_dir / "designs").exists() else []
    import json

    body = json.dumps({"values": form, "name": "csrf"})
    for path in ("/api/design/save", "/api/sweep", "/api/console/connect"):
        r = client.post(path, content=body, headers={"content-type": "text/plain", "origin": EVIL})
        assert "cross-site" in assert_clean_error(r, 403)
    after = sorted(p.name for p in (data_dir / "designs").glob("*")) if (data_dir / "designs").exists() else []
    assert after == before and not any("csrf" in n for n in after)
    assert client.get("/api/console/state").json()["connected"] is False


def test_state_changes_need_the_apps_own_origin(client, form):
    own = {"origin": BASE}
    assert client.post("/api/design/evaluate", json={"values": form}, headers=own).status_code == 200
    for headers in ({"origin": EVIL}, {"origin": "null"}, {"origin": "http://127.0.0.1:9999"},
                    {"sec-fetch-site": "cross-site"}):
        for method in ("POST", "PUT", "DELETE"):
            r = client.request(method, "/api/design/evaluate", json={"values": form}, headers=headers)
            assert_clean_error(r, 403)
    # the page's own GETs are not refused for their Origin (they change nothing)
    assert client.get("/api/schema", headers={"sec-fetch-site": "cross-site"}).status_code == 200


def test_a_body_that_is_not_json_is_refused(client, form):
    import json

    body = json.dumps({"values": form})
    for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", None):
        headers = {"origin": BASE} | ({"content-type": ctype} if ctype else {})
        msg = assert_clean_error(client.post("/api/design/evaluate", content=body, headers=headers), 415)
        assert "application/json" in msg
    ok = client.post("/api/design/evaluate", content=body, headers={"content-type": "application/json; charset=utf-8"})
    assert ok.status_code == 200
    # the upload takes the design file's own type (what studio.js sends), never text/plain
    toml = b'[flap]\nlength = "21 mm"\n'
    assert client.post("/api/design/upload", content=toml, headers={"content-type": "application/toml"}).status_code == 200
    assert_clean_error(client.post("/api/design/upload", content=toml, headers={"content-type": "text/plain"}), 415)


def test_a_websocket_from_another_origin_is_refused(client):
    from starlette.testclient import WebSocketDenialResponse

    for headers in ({"origin": EVIL}, {"sec-fetch-site": "cross-site"}):
        with pytest.raises(WebSocketDenialResponse) as exc:
            with client.websocket_connect("ws://127.0.0.1/ws/telemetry", headers=headers):
                pass
        assert exc.value.status_code == 403 and "cross-site" in exc.value.json()["error"]
    with client.websocket_connect("ws://127.0.0.1/ws/telemetry", headers={"origin": BASE}) as ws:
        assert ws.receive_json()["type"] == "closed"


# --------------------------------------------------------------------------- 2. sessions
def test_only_the_page_makes_a_session(tmp_path):
    from magswim.web import create_app

    app = create_app(tmp_path, max_sessions=3, solver_processes=0)
    for _ in range(20):  # cookie-less API calls: refused, and no session made
        with TestClient(app, base_url=BASE) as c:
            msg = assert_clean_error(c.get("/api/schema"), 401)
            assert "reload the page" in msg
            assert_clean_error(c.post("/api/design/evaluate", json={"values": {}}), 401)
    assert len(app.state.sessions) == 0
    with TestClient(app, base_url=BASE) as c:
        r = c.get("/")
        assert r.status_code == 200 and "magswim_session" in r.headers["set-cookie"]
        assert c.get("/api/schema").status_code == 200
        f = TestClient(app, base_url=BASE, cookies={"magswim_session": "forged"})
        assert_clean_error(f.get("/api/schema"), 401)
        assert len(app.state.sessions) == 1


# --------------------------------------------------------------------------- 3. a chunked body too big
def test_an_oversized_chunked_upload_is_a_clean_413(client, caplog):
    def chunks():
        for _ in range(40):
            yield b"#" * 100_000

    with caplog.at_level(logging.DEBUG):
        r = client.post("/api/design/upload", content=chunks(), headers={"content-type": "application/toml"})
    assert "content-length" not in {k.lower() for k in r.request.headers}
    assert "at most" in assert_clean_error(r, 413)
    assert not [rec for rec in caplog.records if rec.exc_info or "Traceback" in rec.getMessage()]
    assert client.get("/api/schema").status_code == 200  # the app goes on
