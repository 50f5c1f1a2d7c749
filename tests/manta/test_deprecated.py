"""The modules that moved in 0.2.0 import by their old names, as the same module objects, with a
DeprecationWarning naming the new path."""
from __future__ import annotations

import importlib
import sys

import pytest

import manta
from manta._deprecated import MODULES, NAMES, Moved, module_getattr, renamed_attribute


@pytest.mark.parametrize("old, moved", sorted(MODULES.items()))
def test_an_old_module_path_is_the_new_module(old, moved, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {moved.new} in manta "
                      f"{moved.since} and will be removed in {moved.removed_in}"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(moved.new)


@pytest.mark.parametrize("where, moved", sorted(NAMES.items()))
def test_an_old_name_is_the_new_object(where, moved):
    module, name = where
    with pytest.warns(DeprecationWarning, match=f"removed in {moved.removed_in}"):
        old = getattr(importlib.import_module(module), name)
    assert old is moved.resolve()


def test_a_module_getattr_serves_only_its_moved_names(monkeypatch):
    monkeypatch.setitem(NAMES, ("tests.fake", "old"), Moved("manta:Sim", "0.3.0", "0.4.0"))
    get = module_getattr("tests.fake")
    with pytest.warns(DeprecationWarning, match="tests.fake.old moved to manta.Sim in manta "
                      "0.3.0 and will be removed in 0.4.0"):
        assert get("old") is manta.Sim
    with pytest.raises(AttributeError, match="'tests.fake' has no attribute 'other'"):
        get("other")


def test_a_renamed_attribute_reads_and_writes_the_new_one():
    class Thing:
        _old = renamed_attribute("new", since="0.3.0", removed_in="0.4.0")

        def __init__(self):
            self.new = 1

    thing = Thing()
    with pytest.warns(DeprecationWarning, match=r"Thing._old moved to .*Thing.new"):
        assert thing._old == 1
    with pytest.warns(DeprecationWarning):
        thing._old = 2
    assert thing.new == 2


def test_the_documented_old_spellings_work(monkeypatch):
    for old in ("manta.batch", "manta.layout"):
        monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning):
        from manta.batch import BatchSim
        from manta.layout import UnknownNameError
    assert BatchSim is manta.BatchSim
    assert UnknownNameError is manta.UnknownNameError


def test_an_unknown_module_is_still_an_import_error():
    with pytest.raises(ModuleNotFoundError, match="manta.simulator"):
        importlib.import_module("manta.simulator")
