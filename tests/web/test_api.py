"""The web app's HTTP API (FastAPI's TestClient): the studio's form, live results, errors in the
CLI's words, uploads, downloads, sweeps, and the bounds of the security model (docs/app.md)."""

from __future__ import annotations

import os

import pytest
from fastapi.testclient import TestClient

import magswim
from magswim.design.schema import SECTIONS

from .conftest import BASE, browser_client, prototype_form


def evaluate(client, values, name="proto"):
    r = client.post("/api/design/evaluate", json={"values": values, "name": name})
    assert r.status_code == 200, r.text
    return r.json()


def output(res, name):
    return next(o["value"] for o in res["result"]["outputs"] if o["name"] == name)


def assert_clean_error(r, status=None):
    """A JSON error: one message, no traceback, no Python internals."""
    assert r.headers["content-type"].startswith("application/json"), r.text[:200]
    body = r.json()
    assert set(body) == {"error"} and body["error"], body
    assert "Traceback" not in body["error"] and 'File "' not in body["error"]
    if status is not None:
        assert r.status_code == status, (r.status_code, body)
    return body["error"]


# --------------------------------------------------------------------------- the form
def test_schema_lists_every_field_with_units_limits_and_sources(client):
    sc = client.get("/api/schema").json()
    fields = {f["path"]: f for s in sc["sections"] for f in s["fields"]}
    assert set(fields) == {f"{s}.{k}" for s, cls in SECTIONS.items() for k in cls.specs()}
    fl = fields["flap.length"]
    assert fl["display_unit"] == "mm" and fl["unit"] == "m"
    assert fl["plausible"] == pytest.approx([2, 60])  # shown in the display unit
    assert fl["limits"] == SECTIONS["flap"].specs()["length"].allowed()
    assert "paper" in fl["source"]
    assert fields["magnets.model"]["choices"] == ["dipole", "cuboid"]
    assert any(o["name"] == "thrust_per_flap_N" and o["unit"] == "mN" for o in sc["outputs"])


def test_the_prototype_opens_in_display_units_and_reloads_bit_for_bit(client):
    form = client.get("/api/design/bundled/paper-prototype").json()
    v = form["values"]
    assert v["flap.length"]["text"] == "20" and v["youngs_modulus" if False else "flap.youngs_modulus"]["text"] == "1.76"
    assert v["drive.stall_torque"]["text"] == "1.5"
    from magswim.parameter_sets import design

    from magswim.web.studio import build

    d, errors, _w, _g = build({p: t["exact"] for p, t in v.items()}, form["name"])
    assert not errors and d == design("paper-prototype")


def test_editing_the_flap_length_changes_the_thrust(client, form):
    base = evaluate(client, form)
    assert base["valid"] and base["result"]["ok"]
    longer = evaluate(client, {**form, "flap.length": "25", "flap.magnet_position": ""})  # mm; magnet at the tip
    assert longer["valid"]
    t0, t1 = output(base, "thrust_per_flap_N"), output(longer, "thrust_per_flap_N")
    assert t1 != t0
    from magswim.parameter_sets import design

    direct = magswim.simulate(design("paper-prototype").with_changes({"flap.length": "25 mm", "flap.magnet_position": None}))
    assert t1 == pytest.approx(direct.thrust_per_flap_N * 1e3, rel=1e-12)  # shown in mN
    assert longer["derived"]["flap.magnet_position"] == "23.41"  # follows the length (l - a/2)
    res = longer["result"]
    assert len(res["series"]["t_ms"]) == len(res["series"]["F_c"]) > 100
    assert len(res["animation"]["midline_z_mm"]) == len(res["animation"]["t_ms"])


def test_an_invalid_value_gets_the_cli_message_beside_its_field(client, form, tmp_path):
    res = evaluate(client, {**form, "flap.length": "-5 mm"})
    assert not res["valid"] and "result" not in res
    msg = res["errors"]["flap.length"]
    with pytest.raises(magswim.DesignError) as exc:
        magswim.Design().with_changes({"flap.length": "-5 mm"})
    assert msg == str(exc.value)
    # the CLI says the same (and where: the file)
    from typer.testing import CliRunner

    from magswim.cli import app

    path = tmp_path / "bad.toml"
    path.write_text('[flap]\nlength = "-5 mm"\n')
    out = CliRunner().invoke(app, ["info", str(path)])
    assert out.exit_code == 2
    assert " ".join(out.output.split()).startswith("error: " + msg)


def test_every_invalid_field_gets_its_own_message(client, form):
    res = evaluate(client, {**form, "flap.width": "wide", "rotor.n_magnets": "4.5", "magnets.model": "quadrupole"})
    assert set(res["errors"]) == {"flap.width", "rotor.n_magnets", "magnets.model"}
    assert "did you mean" not in res["errors"]["flap.width"]
    assert res["errors"]["rotor.n_magnets"].startswith("rotor.n_magnets: must be an integer")


def test_a_check_across_fields_names_its_field(client, form):
    res = evaluate(client, {**form, "flap.length": "2"})
    assert not res["valid"]
    assert res["errors"]["magnets.length"].startswith("magnets.length: must be <= flap.length")


def test_warnings_sit_beside_the_field_that_causes_them(client, form):
    res = evaluate(client, {**form, "flap.length": "100", "flap.magnet_position": ""})
    assert res["valid"]
    assert res["warnings"]["flap.length"] == [
        "flap.length = 100 mm is outside the plausible range 2-60 mm of a miniature swimming robot"]
    # the prototype's four flaps in phase exceed the motor's stall torque (docs/validation.md)
    stall = evaluate(client, form)["warnings"]["drive.stall_torque"][0]
    assert stall.startswith("motor stall: the peak torque of all 4 flaps, 4.906 mN·m with the flaps frozen")
    assert "drive.stall_torque" not in evaluate(client, {**form, "drive.stall_torque": "6"})["warnings"]
    fast = evaluate(client, {**form, "drive.frequency": "9.5"})
    assert any("max_frequency" in w for w in fast["warnings"]["drive.frequency"])


def test_a_fixed_contact_damping_that_lets_the_flap_through_the_wall_is_said(fresh_client):
    form = prototype_form(fresh_client)
    res = evaluate(fresh_client, {**form, "contact.damping": "0.5"})
    assert res["valid"]
    assert res["result"]["status"] == "penetrated"
    assert res["result"]["penetration"].startswith("the flap went through the wall")
    assert res["warnings"]["contact.damping"][0].startswith("penetration: the flap magnet went through the wall")
    assert "series" not in res["result"]  # a penetrated run has no steady window


def test_bad_requests_are_json_errors(client, form):
    assert_clean_error(client.post("/api/design/evaluate", content=b"{not json", headers={"content-type": "application/json"}), 400)
    assert_clean_error(client.post("/api/design/evaluate", json=[1, 2]), 400)
    assert_clean_error(client.post("/api/design/evaluate", json={"values": {"flap.lenght": "20"}}), 400)
    assert_clean_error(client.post("/api/design/evaluate", json={"values": {"flap.length": {"a": 1}}}), 400)
    assert_clean_error(client.post("/api/design/evaluate", json={"values": form, "name": "x" * 5000}), 400)
    deep = b'{"values": ' + b"[" * 50_000 + b"]" * 50_000 + b"}"
    assert_clean_error(client.post("/api/design/evaluate", content=deep, headers={"content-type": "application/json"}), 413)
    nested = b'{"values": ' + b"[" * 20_000 + b"]" * 20_000 + b"}"
    assert_clean_error(client.post("/api/design/evaluate", content=nested, headers={"content-type": "application/json"}), 400)
    assert_clean_error(client.get("/api/nothing-here"), 404)
    assert_clean_error(client.put("/api/design/evaluate"), 405)
    too_long = evaluate(client, {**form, "flap.length": "9" * 5000})
    assert too_long["errors"]["flap.length"].endswith("a value is at most 100 characters")
    name = evaluate(client, form, name="a\x00b")
    assert name["errors"]["name"].startswith("name:")


def test_no_traceback_reaches_the_browser(tmp_path, monkeypatch):
    from magswim.web import create_app, studio

    def boom(*a, **k):
        raise RuntimeError("secret internals /etc/x")

    monkeypatch.setattr(studio, "evaluate", boom)
    app = create_app(tmp_path, solver_processes=0)  # solved in this process, where the patch is
    with browser_client(app, raise_server_exceptions=False) as c:
        r = c.post("/api/design/evaluate", json={"values": {}})
    msg = assert_clean_error(r, 500)
    assert "secret" not in msg and msg.startswith("internal error (RuntimeError)")


def test_a_crashed_solver_process_is_replaced(app, client, form):
    import os
    import signal

    solver = app.state.solver
    assert solver.processes == 1
    evaluate(client, form)
    for p in list(solver._pool._processes.values()):
        os.kill(p.pid, signal.SIGKILL)  # as a crash in compiled code would
    r = client.post("/api/design/evaluate", json={"values": form, "name": "proto"})
    assert assert_clean_error(r, 503).startswith("the solver process stopped unexpectedly; it was restarted")
    assert evaluate(client, form)["valid"]  # the next one is solved by the new worker


@pytest.mark.parametrize("value", ["1000000000", 1e9, 1000000000])
def test_solver_settings_are_bounded_in_the_app(client, form, value):
    res = evaluate(client, {**form, "solver.max_steps": value})
    msg = res["errors"]["solver.max_steps"]
    assert msg.startswith("solver.max_steps: the web app solves with at most 2,000,000")
    assert "instead received 1,000,000,000." in msg  # an integer field's value as an integer, whatever the JSON type


# --------------------------------------------------------------------------- uploads
HOSTILE = [
    ("[flap]\nlength = " + "[" * 3000 + "1" + "]" * 3000 + "\n", "nested too deep"),
    ("[flap]\nlength = " + "9" * 5000 + "\n", "cannot be read"),
    ("[flap]\nlength = \"10**10**10 mm\"\n", "flap.length: must be a length"),
    ("[flap\nlength = 1", "not valid TOML"),
    ("name = 5\n", "name: must be a string"),
    ("[bogus]\na = 1\n", "bogus: must be one of name, flap"),
    ("[flap]\nlength = \"1\u202e mm\"\n", "flap.length"),
]


@pytest.mark.parametrize("text,words", HOSTILE)
def test_a_hostile_upload_is_a_clean_error(client, text, words):
    r = client.post("/api/design/upload", content=text.encode(), headers={"content-type": "application/toml", "x-filename": "../../evil%00.toml"})
    msg = assert_clean_error(r, 400)
    assert words in msg
    assert "../" not in msg and "\x00" not in msg  # the name was made safe (evil.toml)


TOML = {"content-type": "application/toml"}


def test_upload_bounds(client):
    big = b"#" * (1_000_001)
    assert "at most 1,000,000 bytes" in assert_clean_error(client.post("/api/design/upload", content=big, headers=TOML), 413)
    huge = b"#" * 3_000_000
    assert_clean_error(client.post("/api/design/upload", content=huge, headers=TOML), 413)
    assert "not UTF-8" in assert_clean_error(client.post("/api/design/upload", content=b"name = '\xff'\n", headers=TOML), 400)


def test_an_uploaded_design_opens_in_the_form(client):
    text = magswim.design.io.design_to_toml(magswim.Design(name="mine").with_changes({"flap.length": "22 mm"}))
    r = client.post("/api/design/upload", content=text.encode(), headers={"content-type": "application/toml", "x-filename": "mine.toml"})
    assert r.status_code == 200, r.text
    assert r.json()["values"]["flap.length"]["text"] == "22"
    part = client.post("/api/design/upload", content=b'[flap]\nlength = "21 mm"\n', headers={"content-type": "application/toml", "x-filename": "part.toml"}).json()
    assert part["name"] == "part" and any("[magnets]" in n for n in part["notes"])


# --------------------------------------------------------------------------- downloads and the data folder
def test_downloads_come_from_the_data_folder(client, form, data_dir):
    made = {}
    for kind in ("toml", "nc", "csv", "dynamics.png", "torque.png"):
        r = client.post("/api/export", json={"values": form, "name": "../../proto", "kind": kind})
        assert r.status_code == 200, r.text
        url = r.json()["url"]
        assert url.startswith("/files/exports/") and ".." not in url
        got = client.get(url)
        assert got.status_code == 200 and len(got.content) > 100
        made[kind] = got.content
    assert made["dynamics.png"][:8] == b"\x89PNG\r\n\x1a\n"
    assert made["nc"][:3] in (b"CDF", b"\x89HD")
    from magswim.parameter_sets import design

    assert magswim.loads_design(made["toml"].decode()) == design("paper-prototype").with_changes({"name": "../../proto"})
    files = {p.name for p in (data_dir / "exports").iterdir()}
    assert "proto_4Hz.nc" in files and not (data_dir.parent / "proto.toml").exists()
    assert_clean_error(client.post("/api/export", json={"values": form, "kind": "exe"}), 400)


@pytest.mark.parametrize("url", [
    "/files/../../etc/passwd", "/files/exports/..%2F..%2Fetc%2Fpasswd", "/files/exports/%2e%2e", "/files/%2e%2e/x.toml",
    "/files/exports/..", "/files/etc/passwd", "/files/exports/outside.toml", "/files/exports/link.toml",
    "/files/exports/.hidden.toml", "/files/exports/x.py", "/files//etc/passwd.toml", "/files/exports/a%5C..%5Cb.toml",
    "/files/exports/%00.toml", "/static/../app.py", "/static/%2e%2e/app.py", "/static/../../files.py",
])
def test_path_traversal_in_downloads_is_refused(client, data_dir, url):
    outside = data_dir.parent / "outside.toml"
    outside.write_text("secret")
    (data_dir / "exports").mkdir(exist_ok=True)
    link = data_dir / "exports" / "link.toml"
    if not link.exists():
        os.symlink(outside, link)
    (data_dir / "exports" / ".hidden.toml").write_text("hidden")
    r = client.get(url)
    assert r.status_code in (400, 404), (url, r.status_code)
    assert b"secret" not in r.content and b"hidden" not in r.content and b"import" not in r.content


def test_saved_designs_are_listed_and_open(client, form):
    r = client.post("/api/design/save", json={"values": {**form, "flap.length": "24"}, "name": "my/../robot"})
    assert r.status_code == 200, r.text
    assert r.json()["file"] == "my_._robot.toml"  # the name made safe: no separator, no '..'
    listed = client.get("/api/designs").json()
    assert r.json()["file"] in [s["name"] for s in listed["saved"]]
    assert [b["name"] for b in listed["bundled"]][0] == "paper-prototype"
    opened = client.get(f"/api/design/saved/{r.json()['file']}").json()
    assert opened["values"]["flap.length"]["text"] == "24"
    assert_clean_error(client.get("/api/design/saved/..%2Fexports%2Fproto_4Hz.csv"), 404)
    assert_clean_error(client.get("/api/design/bundled/nope"), 400)


def test_compare_two_designs(client, form):
    r = client.post("/api/compare", json={"a": {"values": form, "name": "A"},
                                          "b": {"values": {**form, "flap.length": "25"}, "name": "B"}})
    assert r.status_code == 200
    a, b = r.json()["a"], r.json()["b"]
    assert output(b, "thrust_per_flap_N") != output(a, "thrust_per_flap_N")
    assert "animation" not in a["result"]


# --------------------------------------------------------------------------- sweeps
def test_a_sweep_reports_its_progress_over_a_websocket(fresh_client, data_dir):
    form = prototype_form(fresh_client)
    r = fresh_client.post("/api/sweep", json={"values": form, "name": "sw", "vary": ["drive.frequency=2Hz:5Hz:0.5Hz"]})
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["total"] == 7
    seen = []
    with fresh_client.websocket_connect(f"ws://127.0.0.1/ws/sweep/{job['id']}") as ws:
        while True:
            msg = ws.receive_json()
            seen.append(msg)
            if msg["state"] in ("done", "failed"):
                break
    assert seen[-1]["state"] == "done", seen[-1]
    assert [m["done"] for m in seen] == sorted(m["done"] for m in seen) and seen[-1]["done"] == 7
    got = fresh_client.get(f"/api/sweep/{job['id']}").json()
    c = got["curves"]
    assert c["x_values"] == [2, 2.5, 3, 3.5, 4, 4.5, 5]
    assert len(c["lines"]) == 1 and len(c["lines"][0]["thrust_total_N"]) == 7
    assert (data_dir / "sweeps" / got["file"]).is_file()
    assert fresh_client.get(got["url"]).status_code == 200
    assert [j["id"] for j in fresh_client.get("/api/sweeps").json()["jobs"]] == [job["id"]]
    with browser_client(fresh_client.app, lifespan=False) as other:  # another browser does not see it
        assert_clean_error(other.get(f"/api/sweep/{job['id']}"), 404)
        assert other.get("/api/sweeps").json()["jobs"] == []
    # two fields: one line per value of the second; the magnet kept at the tip as the length changes
    two = fresh_client.post("/api/sweep", json={"values": form, "name": "sw2", "magnet_at_tip": True,
                                                "vary": ["drive.frequency=3Hz:4Hz:1Hz", "flap.length=20mm,25mm"]}).json()
    with fresh_client.websocket_connect(f"ws://127.0.0.1/ws/sweep/{two['id']}") as ws:
        while ws.receive_json()["state"] not in ("done", "failed"):
            pass
    c2 = fresh_client.get(f"/api/sweep/{two['id']}").json()["curves"]
    assert [ln["label"] for ln in c2["lines"]] == ["flap.length = 20 mm", "flap.length = 25 mm"]
    assert c2["lines"][0]["thrust_total_N"][1] == pytest.approx(c["lines"][0]["thrust_total_N"][4], rel=1e-9)
    assert c2["lines"][1]["thrust_total_N"][1] > c2["lines"][0]["thrust_total_N"][1]


def test_sweeps_are_bounded_and_speak_the_cli(client, form):
    big = client.post("/api/sweep", json={"values": form, "vary": ["drive.frequency=1Hz:9Hz:0.0000001Hz"]})
    assert "at most 2,000 points" in assert_clean_error(big, 400)
    grid = client.post("/api/sweep", json={"values": form, "vary": ["drive.frequency=1Hz:9Hz:0.1Hz", "flap.length=10mm:30mm:0.5mm"]})
    assert "at most 2,000 points" in assert_clean_error(grid, 400)
    bad = client.post("/api/sweep", json={"values": form, "vary": ["drive.frequency=2Hz:9Hz"]})
    assert assert_clean_error(bad, 400).startswith("--vary: must be start:stop:step")
    assert_clean_error(client.post("/api/sweep", json={"values": form, "vary": ["a=1"] * 3}), 400)
    assert_clean_error(client.post("/api/sweep", json={"values": form, "vary": "drive.frequency=2Hz:3Hz:1Hz"}), 400)
    assert_clean_error(client.get("/api/sweep/nope"), 404)


# --------------------------------------------------------------------------- sessions, hosts, rates
def test_sessions_are_limited_in_number(tmp_path):
    from magswim.web import create_app

    app = create_app(tmp_path, max_sessions=2)
    clients = [TestClient(app, base_url=BASE) for _ in range(3)]
    assert clients[0].get("/").status_code == 200
    assert clients[1].get("/").status_code == 200
    msg = assert_clean_error(clients[2].get("/"), 503)
    assert msg.startswith("too many sessions")
    assert clients[0].get("/api/schema").status_code == 200  # the sessions held keep working


def test_only_the_apps_own_host_is_served(app):
    with TestClient(app, base_url="http://attacker.example") as c:
        assert_clean_error(c.get("/"), 421)
    with TestClient(app, base_url="http://localhost:8765") as c:
        assert c.get("/").status_code == 200
        c.get("/api/schema")
        from starlette.websockets import WebSocketDisconnect

        with pytest.raises(WebSocketDisconnect):
            with c.websocket_connect("ws://localhost:8765/ws/sweep/x", headers={"origin": "http://attacker.example"}) as ws:
                ws.receive_json()


def test_design_updates_are_rate_limited(fresh_client, form):
    codes = [fresh_client.post("/api/design/evaluate", json={"values": {"flap.length": "x"}}).status_code
             for _ in range(80)]
    assert 429 in codes and codes[0] == 200


def test_the_page_and_its_scripts_are_served_with_a_strict_policy(client):
    r = client.get("/")
    assert r.status_code == 200 and "Design studio" in r.text
    csp = r.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe-eval" not in csp
    assert r.headers["x-frame-options"] == "DENY"
    js = client.get("/vendor/plotly.min.js")
    assert js.status_code == 200 and b"plotly.js v" in js.content[:200]
    assert client.get("/static/js/studio.js").status_code == 200
