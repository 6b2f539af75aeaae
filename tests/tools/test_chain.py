"""The browser-chain benchmark's bookkeeping (no browser, no timing): which recorded chain is
replayed, and that a replay posts every request of the chain with the new value."""
from qcar_web.tools import chain
from qcar_web.ui import ids
from qcar_web.ui.server.dashreq import discover
from tests.helpers import dash_test_client


def test_the_chain_most_changes_sent_is_replayed():
    a, b = {"requests": ["figs", "notes"], "n": 1}, {"requests": ["notes", "figs", "notes"]}
    assert chain.typical([a, b, dict(a, n=2)]) == dict(a, n=2)
    assert chain.typical([b]) == b


def test_a_replay_posts_the_chain_with_a_new_value_each_change(isolated_env, tmp_path):
    """Each change of the replay sends every body of the chain (figures, notes) with the
    slider's new value in their design stores; every answer is a 200."""
    client = dash_test_client()
    cbs = discover(client)
    store = {"controller": "leadlag", "params": {chain.SLIDER: 5.0}}
    figs = next(cb for cb in cbs if f"..{ids.ATTENUATION}." in cb.output)
    notes = next(cb for cb in cbs if cb.listens_to(ids.NOTES_TRIGGER, "data"))
    bodies = [figs.body({f"{ids.DESIGN_STORE}.data": store}),
              notes.body({f"{ids.NOTES_TRIGGER}.data": store})]
    out = chain.replay(chain.ROOT, bodies, 2, seed=1, cache=str(tmp_path / "cache"))
    assert len(out) == 2
    for change in out:
        assert change["status"] == [200, 200] and len(change["ms"]) == 2
        assert change["bytes"][0] > 10_000          # the figures were drawn, not skipped
