"""The tick's backends (manta.runtime.backend): generated C equals the VM, the fallback without a
compiler warns, unknown names are refused, and one rule picks the host compiler for Sim and fmu."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.parts import Mass


def _falling_body(mass: float = 2.0) -> World:
    """One body in gravity; a new mass is a new graph (so nothing comes from the cache)."""
    w = World()
    w.add(GravityField(g=(0.0, 0.0, -9.81)))
    w.add(Craft("c")).add(Mass("body", mass=mass, moi=(0.1, 0.2, 0.3)))
    return w


def test_c_backend_matches_vm():
    from quadrotor import build, hover_throttle, throttles
    vm = Sim(build(), 0.004, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)   # a C build that falls back fails here
        cc = Sim(build(), 0.004, seed=3, backend="c")
    u = throttles(hover_throttle() + 0.01)
    for _ in range(300):
        a, b = vm.step(u), cc.step(u)
    for k in a:
        assert np.allclose(a[k], b[k], rtol=0, atol=1e-12)
    assert np.allclose(vm.state["quad.position"], cc.state["quad.position"], atol=1e-12)


def test_c_backend_without_compiler_falls_back_to_vm_with_a_warning(monkeypatch):
    import manta.runtime.backend as backend
    monkeypatch.setattr(backend, "compiler", lambda: None)
    # a fresh graph (not in the cache) so the compiler is really asked for
    w = _falling_body(1.234567)
    with pytest.warns(RuntimeWarning, match="no C compiler found"):
        sim = Sim(w, 0.01, backend="c")
    sim.step()
    assert sim.state["c.velocity"][2] == pytest.approx(-0.0981)


def test_unknown_backend_and_integrator_are_refused():
    with pytest.raises(ValueError, match="unknown backend 'gpu'"):
        Sim(_falling_body(), 0.01, backend="gpu")
    with pytest.raises(ValueError, match="unknown integrator 'rk45'"):
        Sim(_falling_body(), 0.01, integrator="rk45")
    with pytest.raises(ValueError, match="dt must be a positive number"):
        Sim(_falling_body(), 0.0)


def test_one_compiler_rule_for_sim_and_fmu(monkeypatch, tmp_path):
    """manta's backends and the FMU builder pick the host compiler by the same rule: a set $CC is
    used as given, never silently swapped for cc/gcc; a missing one is named in the message."""
    import shutil

    from fmu import build
    from fmu.errors import MissingCompilerError
    from manta.runtime import backend
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler on PATH (apt-get install gcc)")
    monkeypatch.setenv("CC", gcc)
    assert backend.compiler() == build.compiler() == gcc
    missing = str(tmp_path / "no-such-cc")
    monkeypatch.setenv("CC", missing)
    assert backend.compiler() is None
    assert missing in backend.no_compiler_reason()
    with pytest.raises(MissingCompilerError, match="cannot run the C compiler CC="):
        build.compiler()
    monkeypatch.delenv("CC")
    assert backend.compiler() == build.compiler() == (shutil.which("cc") or shutil.which("gcc"))


def test_a_cached_library_is_keyed_by_its_compiler(monkeypatch, tmp_path):
    """After $CC changes, the library the old compiler built is not reused."""
    import shutil
    import stat

    from manta.runtime import backend
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler on PATH (apt-get install gcc)")
    monkeypatch.setenv("MANTA_CACHE", str(tmp_path / "cache"))
    wrapper = tmp_path / "my-cc"
    wrapper.write_text(f"#!/bin/sh\necho 'my-cc 1.0'; [ \"$1\" = --version ] && exit 0\n"
                       f"exec {gcc} \"$@\"\n")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IEXEC)
    src = "double twice(double x) { return 2 * x; }\n"
    monkeypatch.setenv("CC", gcc)
    first = backend.compile_shared(src, "twice")
    monkeypatch.setenv("CC", str(wrapper))
    second = backend.compile_shared(src, "twice")
    assert first is not None and second is not None and first != second
    monkeypatch.setenv("CC", gcc)
    assert backend.compile_shared(src, "twice") == first, "the same compiler reuses its build"


def test_a_failed_build_names_the_command_and_status(monkeypatch, tmp_path):
    from manta.runtime import backend
    monkeypatch.setenv("MANTA_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    with pytest.warns(RuntimeWarning, match=r"`\S*false -O2 \.\.\.` exited with status 1 "
                                            r"\(it printed nothing\)"):
        assert backend.compile_shared("int x;\n", "nothing") is None


def test_one_registry_declares_what_each_backend_runs():
    from manta.runtime.backend import BACKENDS, choices
    assert choices() == ("auto", "vm", "c") and choices(batch=True) == ("auto", "vm", "c", "simd")
    assert not BACKENDS["simd"].one_copy and BACKENDS["simd"].batch
    assert BACKENDS["c"].compiles and BACKENDS["c"].fallback == "vm"
    assert not BACKENDS["vm"].compiles and choices(functions=True) == ("auto", "vm", "c")


def test_unknown_backends_are_refused_by_the_registry_with_the_known_names(monkeypatch):
    from manta.estimation import EKF
    from manta.runtime.backend import resolve
    with pytest.raises(ValueError, match=r"Sim: unknown backend 'gpu'; choose 'auto' \(generated "
                                         r"C where a compiler exists, else the VM\), 'vm' \(.*\) "
                                         r"or 'c' \(generated C, needs a C compiler\)$"):
        resolve("gpu")
    with pytest.raises(ValueError, match="BatchSim: unknown backend 'gpu'.*'simd'"):
        Sim(_falling_body(), 0.01, batch=2, backend="gpu")
    with pytest.raises(ValueError, match="EKF: unknown backend 'simd'"):
        EKF(_falling_body(), 0.01, backend="simd")
    monkeypatch.delenv("MANTA_BACKEND", raising=False)
    assert resolve("auto", batch=True) == "simd" and resolve("vm", batch=True) == "vm"

