"""The errors of the SDFormat reader: every problem names its file:line and element.

`SdfError` is raised once per load with every problem found (as FMPy's ValidationError collects
its problems), so a user fixes several at once; nothing half-built is returned.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a model: where (`file:line`), the element, what, and the fix."""

    where: str
    element: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: <{self.element}>: {self.message}"


class SdfError(ValueError):
    """A model that cannot be read as it is. `problems` lists each one (file:line, element).
    (A ValueError, so callers that catch bad arguments catch a bad model too.)"""

    def __init__(self, problems: list[Problem] | Problem, *, source: str = "") -> None:
        self.problems = [problems] if isinstance(problems, Problem) else list(problems)
        head = f"manta.load_sdf({source!r}): " if source else "manta.load_sdf: "
        if len(self.problems) == 1:
            text = head + str(self.problems[0])
        else:
            text = head + f"{len(self.problems)} problems:\n" + "\n".join(
                f"  {p}" for p in self.problems)
        super().__init__(text)


class SdfSyntaxError(SdfError):
    """The file is not well-formed XML (or its template does not render)."""


class SdfUriError(SdfError):
    """A `model://` or relative URI names no file on the search paths."""


class SdfNotModelled(SdfError):
    """`strict=True`: the model uses something manta does not model (the report's entries)."""


class Collector:
    """Problems gathered while reading; `check()` raises them all at once."""

    def __init__(self) -> None:
        self.problems: list[Problem] = []
        #: (node, why): not errors, but not modelled as written (a plugin parameter Gazebo
        #: itself would not parse and replaces by its default): the caller reports them
        self.notes: list[tuple[object, str]] = []

    def add(self, where: str, element: str, message: str) -> None:
        problem = Problem(where, element, message)
        if problem not in self.problems:
            self.problems.append(problem)

    def check(self, *, source: str = "") -> None:
        if self.problems:
            raise SdfError(self.problems, source=source)
