"""bridge's old names (bridge/_deprecated.py) import through manta's one shim mechanism, as the
same objects, with a warning naming the new path and the removal version."""
from __future__ import annotations

import importlib
import importlib.util
import sys

import pytest

from bridge._deprecated import MODULES, NAMES


@pytest.mark.parametrize("where, moved", sorted(NAMES.items()))
def test_an_old_bridge_name_is_the_new_object(where, moved, monkeypatch):
    module, name = where
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:     # a module of moved names: made afresh
        monkeypatch.delitem(sys.modules, module, raising=False)
    old = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=f"{module}.{name} moved to "
                      f"{moved.new.replace(':', '.')} in manta {moved.since} and will be "
                      f"removed in {moved.removed_in}"):
        assert getattr(old, name) is moved.resolve()


@pytest.mark.parametrize("old, moved", sorted(MODULES.items()))
def test_an_old_bridge_module_is_the_new_module(old, moved, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {moved.new} in manta "
                      f"{moved.since} and will be removed in {moved.removed_in}"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(moved.new)


def test_the_old_paths_users_and_docs_name_still_work(monkeypatch):
    for old in ("bridge.assemble", "bridge.signals", "bridge.transport"):
        monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning):
        from bridge.assemble import px4_lockstep
    from bridge.px4.assemble import px4_lockstep as new
    assert px4_lockstep is new
    with pytest.warns(DeprecationWarning, match="bridge.signals moved to bridge.maps.signals"):
        from bridge.signals import SignalView
    from bridge.maps.signals import SignalView as view
    assert SignalView is view
    with pytest.warns(DeprecationWarning, match="bridge.transport.TcpServer moved to "
                                                "bridge.transports.tcp.TcpServer"):
        from bridge.transport import TcpServer
    from bridge.transports.tcp import TcpServer as tcp
    assert TcpServer is tcp


def test_an_old_name_that_never_was_is_an_attribute_error():
    import bridge.fleet
    with pytest.raises(AttributeError, match="module 'bridge.fleet' has no attribute 'nothing'"):
        bridge.fleet.nothing  # noqa: B018
