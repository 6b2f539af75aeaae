"""Memoization (flask-caching): hits and misses, the shared FileSystemCache, Redis, outages."""
import itertools
import logging
import os

import flask
import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.ui import ids
from qcar_web.ui.server import cache as C
from qcar_web.ui.server.dashreq import discover
from qcar_web.ui.viewmodels import views as V
from tests.helpers import post_update
from tests.servers import free_port

#: Breaker pause and warning interval longer than any test, so the number of outage warnings is
#: exact whatever the machine's speed (``cache.Memo``'s ``retry_after_s``/``warn_every_s``).
LONG_S = 24 * 3600.0



def _fs_memo(directory, namespace="test"):
    server = flask.Flask(f"t{id(directory)}")
    return C.Memo(C.init_cache(server, {"CACHE_TYPE": "FileSystemCache",
                                        "CACHE_DIR": str(directory)}), namespace=namespace)


def _counting(fn):
    calls = []

    def wrapped(*args, **kwargs):
        calls.append(args)
        return fn(*args, **kwargs)
    return wrapped, calls


def test_hits_on_equal_scalar_tuples_and_misses_on_change(tmp_path):
    memo = _fs_memo(tmp_path)
    fn, calls = _counting(lambda key, n: {"sum": sum(v for _, v in key) * n})
    f = memo.wrap("sum", fn)
    key = (("a", 1.0), ("b", 2.5))
    assert f(key, 2) == {"sum": 7.0}
    assert f((("a", 1.0), ("b", 2.5)), 2) == {"sum": 7.0}  # equal tuple, new object: a hit
    assert len(calls) == 1 and memo.stats["hits"] == 1 and memo.stats["misses"] == 1
    assert f((("a", 1.0), ("b", 2.6)), 2) == {"sum": 7.2}
    assert f(key, 3) == {"sum": 10.5}
    assert len(calls) == 3 and memo.stats["misses"] == 3
    assert f.uncached is fn


@pytest.mark.parametrize("bad", [np.zeros(3), [1.0, 2.0], {"a": 1}, float("nan"), (1, [2])])
def test_refuses_non_scalar_arguments(tmp_path, bad):
    f = _fs_memo(tmp_path).wrap("f", lambda x: 1)
    with pytest.raises(TypeError):
        f(bad)


def test_a_none_result_is_cached_too(tmp_path):
    memo = _fs_memo(tmp_path)
    fn, calls = _counting(lambda x: None)
    f = memo.wrap("none", fn)
    assert f(1) is None and f(1) is None and len(calls) == 1


def test_filesystem_cache_is_shared_between_two_caches_on_one_dir(tmp_path):
    a, b = _fs_memo(tmp_path), _fs_memo(tmp_path)
    assert a.cache is not b.cache
    fa, calls_a = _counting(lambda x: x * 2)
    fb, calls_b = _counting(lambda x: x * 2)
    assert a.wrap("double", fa)(21) == 42
    assert b.wrap("double", fb)(21) == 42
    assert len(calls_a) == 1 and calls_b == [] and b.stats["hits"] == 1


def test_namespaces_and_names_keep_keys_apart(tmp_path):
    a, b = _fs_memo(tmp_path, "v1"), _fs_memo(tmp_path, "v2")
    assert a.wrap("f", lambda x: "a")(1) == "a"
    assert b.wrap("f", lambda x: "b")(1) == "b"
    assert a.wrap("g", lambda x: "g")(1) == "g"


def test_config_from_environment(tmp_path):
    cfg = C.cache_config({"QCAR_CACHE_DIR": str(tmp_path)})
    assert cfg["CACHE_TYPE"] == C.FILE_CACHE_TYPE and cfg["CACHE_DIR"] == str(tmp_path)
    assert C.cache_config({})["CACHE_DIR"] == C.default_cache_dir()
    cfg = C.cache_config({"REDIS_URL": "redis://127.0.0.1:6399/0"})
    assert cfg["CACHE_TYPE"] == "RedisCache"
    assert cfg["CACHE_OPTIONS"]["socket_connect_timeout"] <= 0.5
    assert cfg["CACHE_OPTIONS"]["socket_timeout"] <= 1.0
    assert C._redacted("redis://user:pw@host:1/0") == "redis://***@host:1/0"


def test_view_functions_need_no_app():
    key = V.design_key("smc", P.DEFAULTS)
    out = V.evaluate_view(key, ())
    assert isinstance(out["response"], dict) and out["response"]["data"]
    assert V.extras_key(["dac", "force", "dac", "evil", 3]) == ("dac", "force")
    assert V.design_key("smc", dict(P.DEFAULTS, **{"ll-gain": 50.0})) == key  # other controller
    assert V.full_key(dict(P.DEFAULTS, **{"ll-gain": 50.0})) != V.full_key(P.DEFAULTS)


# --- through the app --------------------------------------------------------------------------
def _post(client, controller, params, extras=()):
    """The figures callback's answer for a design, asked as the renderer asks (the request
    built from the app's own dependencies)."""
    figs = next(cb for cb in discover(client) if f"..{ids.ATTENUATION}." in cb.output)
    return post_update(client, figs.body({
        f"{ids.DESIGN_STORE}.data": {"controller": controller, "params": params},
        f"{ids.EXTRA_TRACES}.value": list(extras), f"{ids.LOOP_VIEW}.value": "bode"}))


def _app(monkeypatch, **env):
    """The app under ``env``, its test client and its Memo (breaker pauses: :data:`LONG_S`)."""
    from qcar_web.ui import create_app

    for k in ("REDIS_URL", "QCAR_CACHE_DIR", "QCAR_JOBS_DIR"):
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    app = create_app()
    memo = app.server.extensions["qcar_memo"]
    memo.retry_after_s = memo.warn_every_s = LONG_S
    client = app.server.test_client()
    client.get("/")
    return app, client, memo


def test_app_memoizes_the_evaluate_path(monkeypatch, tmp_path):
    # the evaluation, through evaluate_view or (the detail on screen, as here: the request
    # has no flag) evaluate_parts, which caches the detail alongside
    fn, calls = _counting(V.evaluate)
    monkeypatch.setattr(V, "evaluate", fn)
    _, client, memo = _app(monkeypatch, QCAR_CACHE_DIR=str(tmp_path / "c"),
                           QCAR_JOBS_DIR=str(tmp_path / "j"))
    assert memo.cache.config["CACHE_TYPE"] == C.FILE_CACHE_TYPE
    first = _post(client, "smc", P.DEFAULTS)
    again = _post(client, "smc", dict(P.DEFAULTS))
    assert len(calls) == 1 and memo.stats["hits"] >= 1
    assert again["attenuation"] == first["attenuation"]
    assert again["response-graph"]["figure"] == first["response-graph"]["figure"]
    _post(client, "smc", dict(P.DEFAULTS, **{"smc-epsilon": 0.006}))
    _post(client, "smc", P.DEFAULTS, ["force"])
    assert len(calls) == 3
    assert len(list((tmp_path / "c").iterdir())) >= 3  # the entries are files on disk


def test_redis_outage_keeps_answering_and_warns_once(monkeypatch, tmp_path, caplog):
    dead = f"redis://127.0.0.1:{free_port()}/0"  # nothing listens there
    caplog.set_level(logging.WARNING, logger="qcar_web.cache")
    _, client, memo = _app(monkeypatch, REDIS_URL=dead)
    assert memo.cache.config["CACHE_TYPE"] == "RedisCache"
    seen = set()
    for gain in (6.0, 12.0, 24.0, 48.0):
        out = _post(client, "leadlag", dict(P.DEFAULTS, **{"ll-gain": gain}))
        seen.add(str(out["attenuation"]["children"]))
        assert out["response-graph"]["figure"]["data"]
    assert len(seen) == 4
    warnings = [r for r in caplog.records if r.name == "qcar_web.cache"
                and r.levelno == logging.WARNING]
    assert len(warnings) == 1, [r.getMessage() for r in warnings]  # once: the breaker holds
    assert "unavailable" in warnings[0].getMessage() and not warnings[0].exc_info
    assert memo.stats["errors"] >= 4 and memo.stats["hits"] == 0


def test_redis_outage_retries_after_the_pause(tmp_path, caplog):
    caplog.set_level(logging.WARNING, logger="qcar_web.cache")
    server = flask.Flask("dead")
    memo = C.Memo(C.init_cache(server, C.cache_config(
        {"REDIS_URL": f"redis://127.0.0.1:{free_port()}/0"})), namespace="t", retry_after_s=0.0,
        warn_every_s=LONG_S)
    f = memo.wrap("f", lambda x: x + 1)
    assert [f(i) for i in range(5)] == [1, 2, 3, 4, 5]
    assert memo.stats["errors"] >= 5  # every call tried the backend (no pause) and fell back
    assert len([r for r in caplog.records if r.name == "qcar_web.cache"]) == 1


@pytest.mark.redis
def test_values_land_in_redis(redis_server, tmp_path, monkeypatch):
    # processes share Redis entries through the secret key that signs them
    monkeypatch.setenv("QCAR_SECRET_KEY", "t" * 40)
    server = flask.Flask("redis")
    memo = C.Memo(C.init_cache(server, C.cache_config({"REDIS_URL": redis_server.url})),
                  namespace="t")
    fn, calls = _counting(lambda key: {"value": key})
    f = memo.wrap("thing", fn)
    assert f(("x", 1.5)) == {"value": ("x", 1.5)}
    keys = redis_server.client.keys(C.KEY_PREFIX + "thing:*")
    assert len(keys) == 1
    # a second process-like memo (new client) reads it back
    other = C.Memo(C.init_cache(flask.Flask("redis2"),
                                C.cache_config({"REDIS_URL": redis_server.url})), namespace="t")
    assert other.wrap("thing", lambda key: "recomputed")(("x", 1.5)) == {"value": ("x", 1.5)}
    assert len(calls) == 1 and other.stats["hits"] == 1
    # a memo with another key (a process of another deployment, or a planted entry) never
    # unpickles them: a miss, computed again
    monkeypatch.setenv("QCAR_SECRET_KEY", "u" * 40)
    third = C.Memo(C.init_cache(flask.Flask("redis3"),
                                C.cache_config({"REDIS_URL": redis_server.url})), namespace="t")
    assert third.wrap("thing", lambda key: "recomputed")(("x", 1.5)) == "recomputed"
    assert third.cache.cache.serializer.rejected == 1


@pytest.mark.redis
def test_killing_redis_mid_run_leaves_the_app_answering(redis_server, monkeypatch, caplog):
    caplog.set_level(logging.WARNING, logger="qcar_web.cache")
    _, client, memo = _app(monkeypatch, REDIS_URL=redis_server.url)
    a = _post(client, "leadlag", P.DEFAULTS)
    assert redis_server.client.keys(C.KEY_PREFIX + "evaluate:*")
    assert _post(client, "leadlag", P.DEFAULTS) == a and memo.stats["hits"] == 1
    redis_server.stop()
    for gain in (10.0, 14.0, 18.0):
        out = _post(client, "leadlag", dict(P.DEFAULTS, **{"ll-gain": gain}))
        assert out["loop-graph"]["figure"]["data"] and out["attenuation"]["children"]
    assert _post(client, "leadlag", P.DEFAULTS)["attenuation"] == a["attenuation"]
    warnings = [r for r in caplog.records if r.name == "qcar_web.cache"]
    assert len(warnings) == 1, [r.getMessage() for r in warnings]   # the outage, once
    assert "unavailable" in warnings[0].getMessage() and not warnings[0].exc_info


def test_full_file_cache_prunes_oldest_in_bulk(tmp_path):
    server = flask.Flask("prune")
    cache = C.init_cache(server, {"CACHE_TYPE": C.FILE_CACHE_TYPE, "CACHE_DIR": str(tmp_path),
                                  "CACHE_THRESHOLD": 20, "CACHE_DEFAULT_TIMEOUT": 3600})
    backend = cache.cache
    counts, t0 = [], 1_000_000_000.0
    for i in range(60):
        cache.set(f"k{i}", i)
        # each entry its own modification time, one second apart: quick writes would tie on
        # st_mtime (its resolution is coarse on some file systems), and the prune sorts by it
        os.utime(backend._get_filename(f"k{i}"), (t0 + i, t0 + i))
        counts.append(sum(1 for _ in tmp_path.iterdir()))
    drops = [a - b for a, b in itertools.pairwise(counts) if b < a]
    assert drops and min(drops) >= 3           # one prune removes many files, not one per write
    # the folder is counted once every COUNT_EVERY writes (no count file rewritten per write)
    assert max(counts) <= 20 + C.COUNT_EVERY and counts[-1] <= 20
    kept = [i for i in range(60) if cache.get(f"k{i}") == i]
    assert kept == list(range(60 - len(kept), 60)) and 0 < len(kept) < 60   # oldest go first
