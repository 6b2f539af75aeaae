"""A Monte Carlo study split in chunks through a real celery worker and Redis: the arrays are
those of the local, unsplit study with the same seed."""
import numpy as np
import pytest

import qcar_web as qw
from qcar_web import batch
from tests.integration.test_celery import celery_env, celery_worker  # noqa: F401 (fixtures)

pytestmark = [pytest.mark.redis, pytest.mark.celery]


def test_chunked_monte_carlo_through_celery(celery_worker):  # noqa: F811 (the fixture)
    _, client, log_path = celery_worker
    kw = dict(n=1200, spread={"ms": 0.3, "k": 0.1, "c_inv": 0.1}, seed=11,
              road=qw.CamRoad(3.5, 0.03), duration_s=2.0)
    done = []
    remote = batch.monte_carlo_celery(client, qw.LeadLag(), chunk_size=300, timeout_s=300,
                                      progress=lambda i, n: done.append((i, n)), **kw)
    local = qw.monte_carlo(qw.LeadLag(), **kw)
    for f in ("attenuation_pct", "peak_current_a", "fraction_at_limit", "stable",
              "max_pole_abs"):
        np.testing.assert_array_equal(getattr(remote, f), getattr(local, f))
    for k in local.samples:
        np.testing.assert_array_equal(remote.samples[k], local.samples[k])
    assert done == [(1, 4), (2, 4), (3, 4), (4, 4)]
    log = log_path.read_text()
    assert log.count("qcar_web.monte_carlo_chunk") >= 4 and "succeeded" in log, log[-2000:]
