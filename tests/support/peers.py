"""The peer programs the tests run, and where each is found: autopilots (PX4, ArduCopter,
ArduPlane), FMU importers (OMSimulator, the FMU Compliance Checker, Reference-FMUs' fmusim),
emulators (wine, qemu-aarch64), the cross compilers and Chromium.

Each peer is found through its environment variable (`MANTA_...`) first, then on PATH. A test
that needs one calls `require(name)`: the peer's path, or a skip that names the variable and
the one command that builds or installs it. A variable that is set but points at nothing
usable (a missing file, one that is not executable, a folder without the program) is the
user's mistake, not a missing peer: `find` raises `PeerError` and `require` fails the test
with that message. An empty variable counts as unset.

The table here is the one docs/sitl.md lists ("The peers the tests run"); tests/house/
test_peers.py keeps the two in step.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest


class PeerError(RuntimeError):
    """A peer's environment variable (or the program found on PATH) is not usable."""


@dataclass(frozen=True)
class Peer:
    """One peer program: how a user points at it and how to get it.

    `variable` is None for the cross compilers: the FMU exporter (fmu/build.py) finds them on
    PATH only, so a test that found one elsewhere would disagree with the exporter.
    `program` is set for a peer that is a build folder (PX4): the variable names the folder
    (or the program in it), `program` is the program's path inside it and `beside` the
    folders the folder must also hold; `find` returns the folder.
    """

    name: str
    what: str
    variable: str | None
    path_names: tuple[str, ...]
    build: str
    program: str | None = None
    beside: tuple[str, ...] = ()
    #: fixed places a distribution's package installs it off PATH (Debian's wine64)
    known: tuple[str, ...] = ()

    def hint(self) -> str:
        """How to make the peer available: the variable (if any), PATH, and the build."""
        where = (f"set {self.variable}={self._value_shape()} or put "
                 if self.variable else "put ")
        return (f"{where}{' or '.join(self.path_names)} on PATH; "
                f"get it: {self.build}")

    def _value_shape(self) -> str:
        return "<build folder>" if self.program else f"<path to {self.path_names[0]}>"

    def _problem(self, path: Path) -> str | None:
        """Why `path` is not this peer (None when it is)."""
        if self.program is None:
            if not path.is_file():
                return "no such file" if not path.exists() else "not a file"
            return None if os.access(path, os.X_OK) else "not executable"
        folder = self._folder(path)
        exe = folder / self.program
        if not exe.is_file() or not os.access(exe, os.X_OK):
            return f"no executable {self.program} in {folder}"
        missing = [b for b in self.beside if not (folder / b).is_dir()]
        return f"{folder} has no {', '.join(missing)} folder" if missing else None

    def _folder(self, path: Path) -> Path:
        """The build folder of `path`: the folder itself, or the one its program sits in."""
        if path.is_dir() or self.program is None:
            return path
        depth = len(Path(self.program).parts)
        return path.parents[depth - 1] if len(path.parents) >= depth else path

    def find(self) -> Path | None:
        value = os.environ.get(self.variable, "") if self.variable else ""
        if value:
            path = Path(value).expanduser()
            problem = self._problem(path)
            if problem:
                raise PeerError(f"{self.variable}={value!r}: {problem}. Point {self.variable} "
                                f"at {self.what} (get it: {self.build}), or unset it to look "
                                f"on PATH")
            return self._folder(path)
        for name in self.path_names:
            found = shutil.which(name)
            if found:
                return self._from_path(Path(found), name)
        for place in self.known:
            if os.access(place, os.X_OK) and Path(place).is_file():
                return Path(place)
        return None

    def _from_path(self, found: Path, name: str) -> Path:
        if self.program is None:
            return found
        real = found.resolve()
        problem = self._problem(real)
        if problem:
            raise PeerError(f"{name} on PATH ({found}) is not in {self.what}: {problem}. "
                            f"Set {self.variable}=<build folder>, or take it off PATH")
        return self._folder(real)


PEERS: dict[str, Peer] = {p.name: p for p in (
    Peer("px4", "a PX4 SITL build folder (bin/px4, etc/)", "MANTA_PX4_BUILD", ("px4",),
         "in a PX4-Autopilot checkout, `make px4_sitl` (the folder: build/px4_sitl_default; "
         "the leaner board of docs/sitl.md's fixed-wing section builds faster)",
         program="bin/px4", beside=("etc",)),
    Peer("arducopter", "ArduCopter SITL", "MANTA_ARDUCOPTER", ("arducopter",),
         "in an ardupilot checkout with its submodules, `./waf configure --board sitl && "
         "./waf copter` (build/sitl/bin/arducopter)"),
    Peer("arduplane", "ArduPlane SITL (in its ardupilot checkout)", "MANTA_ARDUPLANE",
         ("arduplane",),
         "in an ardupilot checkout with its submodules, `./waf configure --board sitl && "
         "./waf plane` (build/sitl/bin/arduplane)"),
    Peer("omsimulator", "OpenModelica's OMSimulator", "MANTA_OMSIMULATOR",
         ("OMSimulator",),
         "in a checkout of github.com/OpenModelica/OMSimulator at 287953c4 (2026-01-28, the "
         "first with FMI 3.0 model exchange) with its 3rdParty submodule (that commit's pin, "
         "or OMSimulator-3rdParty 1168b8e where the pin cannot be fetched), `cmake -S . -B "
         "build -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=install "
         "-DOMS_ENABLE_TESTSUITE=OFF -DOMS_ENABLE_PIP=OFF -DOMS_ENABLE_OMSimulatorGui=OFF && "
         "make -C build -j2 install` (install/bin/OMSimulator; its Python package in "
         "install/lib/OMSimulator)"),
    Peer("fmucheck", "the FMU Compliance Checker", "MANTA_FMUCHECK",
         ("fmuCheck.linux64", "fmuCheck"),
         "in a checkout of github.com/modelica-tools/FMUComplianceChecker, `cmake -S . -B "
         "build && cmake --build build --target install` (install/fmuCheck.linux64; offline, "
         "first clone github.com/modelon-community/fmi-library at tag 2.0.3 into FMIL/ and set "
         "CMakeLists.txt's fmil GIT_REPOSITORY/GIT_TAG to DOWNLOAD_COMMAND \"\")"),
    Peer("fmusim", "Reference-FMUs' fmusim", "MANTA_FMUSIM", ("fmusim",),
         "in a checkout of github.com/modelica/Reference-FMUs at tag v0.0.39, `apt-get install "
         "libsundials-dev libxml2-dev libminizip-dev zlib1g-dev`, fmusim/CMakeLists.txt "
         "pointed at them (docs/sitl.md, the peers table), then `cmake -S fmusim -B "
         "build/fmusim -DCMAKE_BUILD_TYPE=Release '-DFMUSIM_VERSION=\"0.0.39\"' && cmake "
         "--build build/fmusim` (build/fmusim/fmusim)"),
    Peer("wine", "wine64", "MANTA_WINE", ("wine64",),
         "`apt-get install wine64` (as root; bash .ci/run does it in CI)",
         known=("/usr/lib/wine/wine64",)),
    Peer("qemu-aarch64", "qemu's aarch64 user-mode emulator", "MANTA_QEMU_AARCH64",
         ("qemu-aarch64", "qemu-aarch64-static"),
         "`apt-get install qemu-user` (as root; bash .ci/run does it in CI)"),
    Peer("x86_64-w64-mingw32-gcc", "the mingw-w64 cross compiler", None,
         ("x86_64-w64-mingw32-gcc",),
         "`apt-get install gcc-mingw-w64-x86-64` (as root; bash .ci/run does it in CI)"),
    Peer("aarch64-linux-gnu-gcc", "the aarch64 Linux cross compiler", None,
         ("aarch64-linux-gnu-gcc",),
         "`apt-get install gcc-aarch64-linux-gnu libc6-dev-arm64-cross` (as root; bash "
         ".ci/run does it in CI)"),
    Peer("chromium", "a headless-capable Chromium", "MANTA_CHROMIUM",
         ("chromium", "chromium-browser"),
         "`apt-get install chromium` (as root; Debian's Chromium runs headless)"),
)}


def peer(name: str) -> Peer:
    try:
        return PEERS[name]
    except KeyError:
        raise KeyError(f"no peer {name!r} in tests/support/peers.py; known peers: "
                       f"{', '.join(PEERS)}") from None


def find(name: str) -> Path | None:
    """The peer's path (for PX4 its build folder) from its variable, then PATH; None when it
    is in neither. Raises PeerError when the variable is set to something unusable."""
    return peer(name).find()


def require(name: str) -> Path:
    """The peer's path, or skip the calling test naming the variable and the build command
    (a variable set to something unusable fails the test instead)."""
    p = peer(name)
    try:
        found = p.find()
    except PeerError as e:
        pytest.fail(str(e), pytrace=False)
    if found is None:
        pytest.skip(f"needs {p.what}: {p.hint()}")
    return found
