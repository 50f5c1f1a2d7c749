"""The modules that moved in 0.2.0 import by their old names, as the same module objects, with a
DeprecationWarning naming the new path."""
from __future__ import annotations

import importlib
import sys

import pytest

import manta
from manta._moved import MOVED


@pytest.mark.parametrize("old, new", sorted(MOVED.items()))
def test_an_old_module_path_is_the_new_module(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new} in manta 0.2.0"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)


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
