"""bridge's old names (bridge/_deprecated.py) import through manta's one shim mechanism, as the
same objects, with a warning naming the new path and the removal version."""
from __future__ import annotations

import importlib
import sys

import pytest

from bridge._deprecated import NAMES


@pytest.mark.parametrize("where, moved", sorted(NAMES.items()))
def test_an_old_bridge_name_is_the_new_object(where, moved, monkeypatch):
    module, name = where
    monkeypatch.delitem(sys.modules, module, raising=False)
    old = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=f"{module}.{name} moved to "
                      f"{moved.new.replace(':', '.')} in manta {moved.since} and will be "
                      f"removed in {moved.removed_in}"):
        assert getattr(old, name) is moved.resolve()


def test_the_old_assembly_import_still_works():
    with pytest.warns(DeprecationWarning):
        from bridge.assemble import px4_lockstep
    from bridge.px4.assemble import px4_lockstep as new
    assert px4_lockstep is new
