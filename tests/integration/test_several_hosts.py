"""Two app instances, created separately with the same ``QCAR_SECRET_KEY`` over one Redis and
one celery worker, behave as one app (issue 25, item 7): a study started on A is polled to
its end on B, a second one is cancelled through B and stops, and a permalink made on A opens
with the same design on B; two pages running the same study at once, one on each
instance, both get its result.  HTTP replay of what the page sends (:mod:`qcar_web.tools.crosshost`)
through two Flask test clients; no browser."""
import pytest

from tests.integration.test_celery import celery_env, running_worker  # noqa: F401 (fixture)

pytestmark = [pytest.mark.redis, pytest.mark.celery]


@pytest.fixture
def prefork_worker(celery_env, tmp_path):  # noqa: F811 (the fixture)
    with running_worker(celery_env, tmp_path / "worker.log", pool="prefork") as w:
        yield w


def test_two_instances_share_studies_and_permalinks(celery_env, prefork_worker,  # noqa: F811
                                                    monkeypatch):
    import dash

    from qcar_web.tools import crosshost
    from qcar_web.ui import create_app
    from qcar_web.ui.server import background

    monkeypatch.setenv("QCAR_WARMUP", "0")
    app_a, app_b = create_app(), create_app()
    assert app_a.server is not app_b.server
    for app in (app_a, app_b):
        assert isinstance(background.manager_of(app), dash.CeleryManager)
    proc, client, log_path = prefork_worker
    a = crosshost.FlaskHost(app_a.server.test_client())
    b = crosshost.FlaskHost(app_b.server.test_client())

    out = crosshost.run(a, b, timeout_s=60, celery_client=client)

    assert "error" not in out, out
    assert out["permalink_on_b"], out
    assert "smc-epsilon=0.0065" in out["permalink"]
    assert out["study_polled_on_b"] and out["study_polls_on_b"] >= 1, out
    assert out["study_cancelled_on_b"] and out["cancel_job_state"] == "REVOKED", out
    assert out["twin_studies_answered"] == 2, out
    assert proc.poll() is None, log_path.read_text()[-2000:]


def test_an_instance_with_another_key_reads_nothing_of_a_study(celery_env,  # noqa: F811
                                                               monkeypatch):
    """Why the key must be shared: an instance with another ``QCAR_SECRET_KEY`` reads
    nothing through A's handles (no progress, no result), while A follows its queued study."""
    from qcar_web.tools import crosshost
    from qcar_web.ui import create_app
    from qcar_web.ui.server import dashreq

    monkeypatch.setenv("QCAR_WARMUP", "0")
    app_a = create_app()
    monkeypatch.setenv("QCAR_SECRET_KEY", "other-" + "z" * 40)
    app_c = create_app()
    a = crosshost.FlaskHost(app_a.server.test_client())
    c = crosshost.FlaskHost(app_c.server.test_client())
    cbs = dashreq.discover(app_a.server.test_client())
    _, design = crosshost.make_permalink(a, cbs)
    page = crosshost.StudyPage(cbs, crosshost.end_id(a.get("/")[1]), design)
    handles = page.start(a, 3)              # queued: no worker runs it in this test
    assert page.poll(a, handles)[0] == 200  # A: the job is pending, poll again
    status, out = page.poll(c, handles)     # C: not a handle it signed: nothing in it
    assert status in (200, 204) and not {"response", "progress"} & set(out or {}), out
