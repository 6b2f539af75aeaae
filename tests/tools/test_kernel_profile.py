"""The per-stage kernel profile: its ablations still name code the engine has."""
from pathlib import Path

import pytest

from qcar_web import engine
from qcar_web.tools import kernel_profile


@pytest.mark.parametrize("name", sorted(kernel_profile.ABLATIONS))
def test_every_ablation_applies_to_the_engine_as_it_is(name):
    src = Path(engine.__file__).read_text(encoding="utf-8")
    for old, new in kernel_profile.ABLATIONS[name][1]:
        assert src.count(old) == 1, f"{name}: the engine no longer has this text once"
        assert new != old
