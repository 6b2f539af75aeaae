"""The attack pass of issue 28, one test per case that succeeded: each reproduces the attack
and checks that it now fails.  Case 6 (malformed callback bodies) is in
``test_fuzz_bodies.py``; the parsers' property tests are in ``test_parser_properties.py``.

1. a state folder another user prepared (0777, a link, not ours) and a pickle planted in it;
2. ``.fis`` ``NumMFs=3e7`` / ``1e18``;
3. a CSV header of 1.3 M empty columns;
4. cross-site callbacks: ``text/plain``, form and multipart bodies, a foreign ``Origin``;
5. markup in a pin's name reaching a Plotly figure;
7. a 5e-324 s step, 5000-digit integers in a JSON import and a ``.fis`` index;
8. ``QCAR_DEBUG=1`` with ``HOST=0.0.0.0``;
9. gunicorn's control socket.
"""
import base64
import json
import os
import pickle
import re
import sqlite3
import stat
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlencode

import pytest
import requests

from qcar_web.controllers.fis import read_fis, to_fis
from qcar_web.controllers.fuzzy import MAX_SETS, Fuzzy
from qcar_web.record import MAX_COLUMNS, RecordError, parse_csv
from qcar_web.ui import create_app
from qcar_web.ui.server import cache as C
from qcar_web.ui.server import rooms as R
from qcar_web.ui.server import security, statedirs
from qcar_web.ui.server.dashreq import UPDATE, discover
from qcar_web.ui.viewmodels import dataview
from qcar_web.ui.viewmodels import state as S
from tests.servers import free_port

ROOT = Path(__file__).resolve().parents[2]
EVIL = "https://evil.example"


def _one_sentence(msg: str) -> bool:
    """A short message for a person: no traceback, no internals, at most one sentence."""
    text = str(msg).rstrip(".")
    return (0 < len(text) < 300 and "Traceback" not in text and "\n" not in text
            and ". " not in text and "sys.set_int_max_str_digits" not in text
            and "infinity to integer" not in text)


# --- 1. state folders -------------------------------------------------------------------------
def _env(tmp_path, **extra):
    return {"QCAR_CACHE_DIR": str(tmp_path / "cache"), "QCAR_JOBS_DIR": str(tmp_path / "jobs"),
            "QCAR_ROOMS_DIR": str(tmp_path / "rooms"), **extra}


@pytest.mark.parametrize("var", ["QCAR_CACHE_DIR", "QCAR_JOBS_DIR", "QCAR_ROOMS_DIR"])
def test_a_folder_prepared_0777_stops_the_start(tmp_path, monkeypatch, var):
    for k, v in _env(tmp_path).items():
        monkeypatch.setenv(k, v)
    monkeypatch.delenv("REDIS_URL", raising=False)
    planted = Path(os.environ[var])
    planted.mkdir()
    planted.chmod(0o777)                # what the other user left (makedirs kept it so)
    with pytest.raises(statedirs.StateDirError) as err:
        create_app()
    msg = str(err.value)
    assert str(planted) in msg and var in msg and "0777" in msg and "chmod 700" in msg
    assert msg.count(". ") == 0 and msg.endswith(".")
    assert stat.S_IMODE(planted.stat().st_mode) == 0o777      # left as it was, not used


def test_links_files_and_other_owners_are_refused(tmp_path, monkeypatch):
    real = tmp_path / "real"
    real.mkdir(mode=0o700)
    link = tmp_path / "link"
    link.symlink_to(real)
    with pytest.raises(statedirs.StateDirError, match="symbolic link"):
        statedirs.private_dir(str(link), "QCAR_CACHE_DIR")
    (tmp_path / "file").write_text("x")
    with pytest.raises(statedirs.StateDirError, match="not a directory"):
        statedirs.private_dir(str(tmp_path / "file"), "QCAR_CACHE_DIR")
    # a folder of another user (as this process sees it: another effective uid)
    monkeypatch.setattr(statedirs.os, "geteuid", lambda: os.stat(real).st_uid + 1)
    with pytest.raises(statedirs.StateDirError, match="belongs to uid"):
        statedirs.private_dir(str(real), "QCAR_CACHE_DIR")
    monkeypatch.undo()
    assert statedirs.private_dir(str(real), "QCAR_CACHE_DIR") == str(real)
    made = statedirs.private_dir(str(tmp_path / "new" / "cache"), "QCAR_CACHE_DIR")
    assert stat.S_IMODE(os.lstat(made).st_mode) == 0o700


def test_defaults_are_private_and_never_under_tmp(tmp_path):
    assert statedirs.state_root({"QCAR_STATE_DIR": "/var/lib/qcar-web"}) == "/var/lib/qcar-web"
    assert statedirs.state_root({"XDG_RUNTIME_DIR": str(tmp_path)}) == \
        str(tmp_path / "qcar-web")
    # without a runtime folder: the user's own cache home, never the shared temp folder
    home_cache = os.path.join(os.path.expanduser("~"), ".cache", "qcar-web")
    for env in ({}, {"XDG_RUNTIME_DIR": "/no/such/dir"}, {"XDG_CACHE_HOME": "relative"}):
        assert statedirs.state_root(env) == home_cache
    assert statedirs.state_dir("QCAR_ROOMS_DIR", "rooms", {"XDG_CACHE_HOME": str(tmp_path)}) \
        == str(tmp_path / "qcar-web" / "rooms")
    assert R.rooms_dir({"QCAR_STATE_DIR": str(tmp_path)}) == str(tmp_path / "rooms")
    docker = (ROOT / "Dockerfile").read_text()
    assert "QCAR_STATE_DIR=/var/lib/qcar-web" in docker
    assert "install -d -m 0700 -o qcar -g qcar /var/lib/qcar-web" in docker
    for text in (docker, (ROOT / "docker-compose.yml").read_text()):
        assert not re.search(r"QCAR_\w*DIR[=:]\s*/tmp", text)


def test_the_rooms_database_is_0600(tmp_path):
    rooms = R.make_rooms({"QCAR_ROOMS_DIR": str(tmp_path / "rooms")})
    rooms.create("1.2.3.4")
    files = sorted((tmp_path / "rooms").iterdir())
    assert files[0].name == "rooms.sqlite3"
    for f in files:                         # the database and its -wal/-shm files
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f
    assert stat.S_IMODE((tmp_path / "rooms").stat().st_mode) == 0o700


class _Payload:
    """A pickle that, when loaded, writes a marker file: the planted code."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "the payload ran"))


def test_a_planted_pickle_is_never_unpickled(tmp_path, monkeypatch, caplog):
    import flask

    monkeypatch.delenv("QCAR_SECRET_KEY", raising=False)
    monkeypatch.delenv("QCAR_SECRET_KEY_FILE", raising=False)
    marker = tmp_path / "pwned"
    payload = pickle.dumps(("qcar-memo", _Payload(marker)))
    pickle.loads(payload)                   # the payload is live: it runs when unpickled
    assert marker.read_text() == "the payload ran"
    marker.unlink()
    config = C.cache_config({"QCAR_CACHE_DIR": str(tmp_path / "cache")})
    memo = C.Memo(C.init_cache(flask.Flask("t"), config), namespace="t")
    backend = memo.cache.cache
    key = memo.key("thing", (1,))
    # planted where the entry for ("thing", (1,)) lives, as flask-caching writes one
    path = backend._get_filename(key)
    with open(path, "wb") as fh:
        fh.write((0).to_bytes(4, "little") + payload)   # expiry 0: never expires
    assert memo.wrap("thing", lambda x: "computed")(1) == "computed"
    assert not marker.exists()
    assert backend.serializer.rejected == 1
    # and what the cache wrote itself reads back (signed with the folder's key, 0600)
    assert memo.wrap("thing", lambda x: "again")(1) == "computed"
    keyfile = tmp_path / "cache" / C.KEY_FILE
    assert stat.S_IMODE(keyfile.stat().st_mode) == 0o600


def test_app_py_refuses_a_shared_folder_with_one_sentence(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    env = dict(os.environ, **_env(tmp_path, QCAR_CACHE_DIR=str(shared)), QCAR_WARMUP="0",
               PORT="70000")
    env.pop("REDIS_URL", None)
    proc = subprocess.run([sys.executable, "app.py"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)   # hang guard only
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("app.py: qcar-web refuses to start: its state folder " + str(shared))
    assert "Traceback" not in proc.stderr


# --- 2, 7: the .fis file ----------------------------------------------------------------------
SHIPPED_FIS = to_fis(Fuzzy())


@pytest.mark.parametrize("count", ["3e7", "1e18", "1e999", "-1", "2.5", "nan", "1" * 5000],
                         ids=lambda c: c if len(c) < 10 else "5000 digits")
def test_fis_counts_are_bounded_before_anything_is_built(count):
    text = SHIPPED_FIS.replace("NumMFs=7", f"NumMFs={count}", 1)
    assert text != SHIPPED_FIS
    with pytest.raises(ValueError) as err:
        read_fis(text)
    msg = str(err.value)
    assert "NumMFs" in msg and _one_sentence(msg), msg
    if len(count) < 10:
        assert f"0 to {MAX_SETS}" in msg


@pytest.mark.parametrize("line", ["MF" + "9" * 5000 + "='X':'trimf',[0 1 2]",
                                  "MF99='X':'trimf',[0 1 2]",
                                  "MF1='X':'trimf',[0 1 " + "9" * 5000 + "]"],
                         ids=["5000-digit index", "index 99", "5000-digit point"])
def test_fis_indices_and_numbers_are_bounded(line):
    text = SHIPPED_FIS.replace("MF1=", line + "\nMF1=", 1)
    with pytest.raises(ValueError) as err:
        read_fis(text)
    assert _one_sentence(str(err.value)), str(err.value)


def test_fis_rule_index_of_5000_digits_is_a_sentence():
    rules = SHIPPED_FIS.index("[Rules]")
    text = SHIPPED_FIS[:rules] + "[Rules]\n" + "1" * 5000 + ", 1 (1) : 1\n"
    with pytest.raises(ValueError) as err:
        read_fis(text)
    assert _one_sentence(str(err.value)), str(err.value)


# --- 3, 7: the CSV record ---------------------------------------------------------------------
def _upload(text: str) -> str:
    return "data:text/csv;base64," + base64.b64encode(text.encode()).decode()


def test_a_header_of_a_million_empty_columns_is_refused_at_once():
    text = "t," + "," * 1_300_000 + "\n0,0\n"
    assert len(text) < dataview.MAX_UPLOAD_BYTES          # under the caps, as in the attack
    with pytest.raises(RecordError) as err:
        dataview.decode_upload(_upload(text))
    msg = str(err.value)
    assert f"more than {MAX_COLUMNS} columns" in msg and msg.startswith("line 1:")
    # 64 columns are still read
    cols = ["t_s", "force_n"] + [f"extra{k}" for k in range(MAX_COLUMNS - 2)]
    rec = parse_csv(",".join(cols) + "\n0,1" + ",0" * 62 + "\n0.001,2" + ",0" * 62 + "\n")
    assert rec.names == ("force",) and len(rec.ignored) == MAX_COLUMNS - 2


@pytest.mark.parametrize("rows, words", [
    ("0,1\n5e-324,2\n1e-323,3\n", "time step"),
    ("0,1\n1,2\n2,1e300\n", "beyond"),
    ("0,1\n" + "9" * 5000 + ",2\n", "beyond")], ids=["5e-324 s step", "1e300", "5000 digits"])
def test_tiny_steps_and_huge_values_are_sentences(rows, words):
    with pytest.raises(RecordError) as err:
        dataview.decode_upload(_upload("t_s,force_n\n" + rows))
    msg = str(err.value)
    assert words in msg and _one_sentence(msg), msg


# --- 7: JSON imports --------------------------------------------------------------------------
@pytest.mark.parametrize("doc", [
    '{"format": "qcar-web-design", "params": {"duration": 1' + "0" * 5000 + "}}",
    '{"format": "qcar-web-design", "params": {"duration": 1.' + "0" * 5000 + "}}",
    '{"format": "qcar-web-design", "params": ' + "[" * 10_000 + "]" * 10_000 + "}"],
    ids=["5000-digit int", "5000-digit float", "10000 deep"])
def test_json_imports_bound_numbers_and_depth_before_parsing(doc):
    with pytest.raises(ValueError) as err:
        S.import_design(doc)
    assert _one_sentence(str(err.value)), str(err.value)


# --- 4. cross-site requests -------------------------------------------------------------------
@pytest.fixture
def room_app(tmp_path, monkeypatch):
    for k, v in _env(tmp_path).items():
        monkeypatch.setenv(k, v)
    monkeypatch.delenv("REDIS_URL", raising=False)
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    cb = next(c for c in discover(client) if c.listens_to("room-create", "n_clicks"))
    body = cb.body({"room-create.n_clicks": 1}, changed="room-create.n_clicks")
    db = tmp_path / "rooms" / "rooms.sqlite3"

    def rooms_open():
        with sqlite3.connect(db) as con:
            return con.execute("SELECT COUNT(*) FROM rooms").fetchone()[0]
    return client, body, rooms_open


def test_cross_site_bodies_create_no_room(room_app):
    client, body, rooms_open = room_app
    text = json.dumps(body)
    attempts = [
        dict(data=text, content_type="text/plain", headers={"Origin": EVIL}),
        dict(data=text, content_type="text/plain"),
        dict(data={text: ""}, content_type="application/x-www-form-urlencoded",
             headers={"Origin": EVIL}),
        dict(data={"x": text}, content_type="multipart/form-data", headers={"Origin": EVIL}),
        dict(data=text, content_type="application/json", headers={"Origin": EVIL}),
        dict(data=text, content_type="application/json", headers={"Origin": "null"}),
        dict(data=text, content_type="application/json",
             headers={"Sec-Fetch-Site": "cross-site"}),
        dict(data=text, content_type="application/json",
             headers={"Sec-Fetch-Site": "same-site", "Origin": "http://localhost"}),
        # a forwarded host names the proxy's origin; a foreign Origin is still foreign
        dict(data=text, content_type="application/json",
             headers={"Origin": EVIL, "X-Forwarded-Host": "qcar.example"})]
    for kw in attempts:
        resp = client.post(UPDATE, **kw)
        assert resp.status_code in (403, 415), (kw.get("headers"), resp.status_code)
        msg = resp.get_json()["error"]
        assert msg.startswith("Refused: ") and _one_sentence(msg), msg
    assert rooms_open() == 0
    # the app's own page: no Origin (old browsers), its own, or the proxy's public one
    for headers in ({}, {"Origin": "http://localhost", "Sec-Fetch-Site": "same-origin"},
                    {"Origin": "https://qcar.example", "X-Forwarded-Host": "qcar.example",
                     "X-Forwarded-Proto": "https", "Sec-Fetch-Site": "same-origin"},
                    {"Origin": "https://qcar.example",
                     "Forwarded": 'for=1.2.3.4;proto=https;host="qcar.example"'}):
        resp = client.post(UPDATE, data=text, content_type="application/json; charset=utf-8",
                           headers=headers)
        assert resp.status_code == 200, (headers, resp.get_data(as_text=True)[:200])
    assert rooms_open() == 4


def test_origin_helpers():
    from werkzeug.test import EnvironBuilder

    def req(**headers):
        from flask import Request

        return Request(EnvironBuilder(base_url="http://127.0.0.1:8050", headers=headers,
                                      method="POST", content_type="application/json")
                       .get_environ())
    assert security.own_origins(req()) >= {"http://127.0.0.1:8050"}
    assert "https://a.example" in security.own_origins(
        req(**{"X-Forwarded-Host": "a.example, b", "X-Forwarded-Proto": "https"}))
    assert "https://a.example:443" in security.own_origins(
        req(**{"X-Forwarded-Host": "a.example", "X-Forwarded-Proto": "https"}))
    assert security.cross_site_problem(req(Origin="http://127.0.0.1:8050")) is None
    assert security.cross_site_problem(req(Origin=EVIL))[0] == 403


# --- 5. markup through pin names --------------------------------------------------------------
LINK = "<a href='https://ev.il/s'>Solution</a>"


def test_a_pin_name_reaches_the_figures_as_text(isolated_env):
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    cbs = discover(client)
    search = "?" + urlencode({"pins": json.dumps([[LINK + "<b>x</b><br>y",
                                                     "?controller=leadlag&ll-gain=50"]])})
    pins_cb = next(c for c in cbs if c.listens_to("pins-search", "data")
                   and c.output.startswith("..pins-store.data"))
    resp = client.post(UPDATE, json=pins_cb.body({"pins-search.data": search},
                                                 changed="pins-search.data"))
    pins = resp.get_json()["response"]["pins-store"]["data"]
    assert pins and pins[0]["name"].startswith(LINK)      # kept as the user typed it
    ev = next(c for c in cbs if c.listens_to("pins-shown", "data")     # the figures' copy
              and "loop-graph.figure" in c.output)
    store = {"controller": "leadlag", "params": {"duration": 2.0, "switch-off": 1.0}}
    resp = client.post(UPDATE, json=ev.body({"design-store.data": store,
                                             "pins-shown.data": pins},
                                            changed="pins-shown.data"))
    assert resp.status_code == 200
    figures = resp.get_json()["response"]
    names = [t.get("name", "") for g in ("response-graph", "current-graph", "loop-graph")
             for t in (figures.get(g, {}).get("figure") or {}).get("data", [])]
    ghosts = [n for n in names if "Solution" in n]
    assert ghosts, names
    for n in ghosts:     # Plotly draws entities as the characters: no tag reaches it
        assert "<" not in n and ">" not in n and "&lt;a href='https://ev.il/s'&gt;" in n


def test_messages_echoing_values_reach_empty_figures_as_text():
    from qcar_web.ui.plots import figures as fg

    fig = fg.empty_figure(f"No loop analysis: value {LINK}", title="<b>t</b>")
    assert "<a" not in json.dumps(fig) and "&lt;a href=" in fig["layout"]["annotations"][0][
        "text"]


# --- 8. debug only on loopback ----------------------------------------------------------------
def test_debug_is_refused_off_loopback():
    for host in ("0.0.0.0", "::", "192.168.1.10", "example.org", "", "127.0.0.1.example"):
        with pytest.raises(RuntimeError, match="refused with HOST"):
            security.debug_requested({"QCAR_DEBUG": "1", "HOST": host})
    for host in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost", "LOCALHOST"):
        assert security.debug_requested({"QCAR_DEBUG": "1", "HOST": host}) is True
    assert security.debug_requested({"QCAR_DEBUG": "1"}) is True       # default HOST
    assert security.debug_requested({"HOST": "0.0.0.0"}) is False      # no debug asked


def test_app_py_refuses_debug_on_every_interface(tmp_path):
    env = dict(os.environ, **_env(tmp_path), QCAR_DEBUG="1", HOST="0.0.0.0", PORT="70000",
               QCAR_WARMUP="0")
    env.pop("REDIS_URL", None)
    env.pop("QCAR_CONTAINER", None)
    proc = subprocess.run([sys.executable, "app.py"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)   # hang guard only
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "app.py: QCAR_DEBUG=1 is refused with HOST=0.0.0.0" in proc.stderr


# --- 9. gunicorn's control socket -------------------------------------------------------------
@pytest.mark.gunicorn
def test_gunicorn_opens_no_control_socket(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    port = free_port()
    env = dict(os.environ, **_env(tmp_path), HOME=str(home), PORT=str(port),
               WEB_CONCURRENCY="1", QCAR_WARMUP="0", QCAR_SECRET_KEY="g" * 40)
    for k in ("REDIS_URL", "XDG_RUNTIME_DIR"):
        env.pop(k, None)
    log = open(tmp_path / "gunicorn.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "gunicorn", "-c", "gunicorn.conf.py",
                             "-b", f"127.0.0.1:{port}", "app:server"], cwd=ROOT, env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 180          # bound of the poll for "serving"
        up = False
        while time.monotonic() < deadline and proc.poll() is None and not up:
            try:
                up = requests.get(f"http://127.0.0.1:{port}/", timeout=2).status_code == 200
            except requests.RequestException:
                time.sleep(0.3)
        assert up, (tmp_path / "gunicorn.log").read_text()[-3000:]
        # gunicorn 27 puts it at ~/.gunicorn/gunicorn.ctl (no XDG_RUNTIME_DIR) unless disabled
        assert not (home / ".gunicorn").exists(), list(home.rglob("*"))
        assert "control socket" not in (tmp_path / "gunicorn.log").read_text().lower()
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=60)
        log.close()


def test_gunicorn_config_disables_the_control_socket():
    from gunicorn.config import Config

    cfg = Config()
    namespace = {}
    exec(compile((ROOT / "gunicorn.conf.py").read_text(), "gunicorn.conf.py", "exec"),
         namespace)
    for k, v in namespace.items():
        if k in cfg.settings:
            cfg.set(k, v)
    assert cfg.control_socket_disable is True


def test_a_students_name_reaches_the_class_scatter_as_text():
    """The teacher's snapshot labels each point with the student's name (what they typed to
    join): drawn as text, like a pin's name."""
    from qcar_web.ui.plots import figures as fg

    fig = fg.class_scatter_figure([{"name": LINK, "attenuation_pct": 40.0, "peak_a": 3.0}],
                                  names=True)
    trace = fig["data"][0]
    for shown in (trace["text"][0], trace["hovertext"][0]):
        assert "<" not in shown and ">" not in shown and shown.startswith("&lt;a href=")
