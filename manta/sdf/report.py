"""What an SDF import did not model, and what it modelled differently: each entry names its
element and file:line, once."""
from __future__ import annotations

from dataclasses import dataclass, field

from .errors import Problem, SdfNotModelled
from .xml import Node


@dataclass(frozen=True)
class Entry:
    where: str
    element: str
    why: str
    visual: bool = False         # visual only: never changes the flight, so `strict` allows it

    def __str__(self) -> str:
        return f"{self.where}: <{self.element}>: {self.why}"


@dataclass
class Report:
    not_modelled: list[Entry] = field(default_factory=list)
    approximated: list[Entry] = field(default_factory=list)
    _seen: set[tuple[str, str, str]] = field(default_factory=set)

    def skip(self, node: Node, why: str, *, visual: bool = False) -> None:
        """`node` is not modelled (each element and reason listed once)."""
        key = (node.where, node.tag, why)
        if key not in self._seen:
            self._seen.add(key)
            self.not_modelled.append(Entry(node.where, node.tag, why, visual))

    def approximate(self, node: Node, why: str) -> None:
        self.approximated.append(Entry(node.where, node.tag, why))

    def enforce(self, *, source: str) -> None:
        """`strict=True`: anything that changes the flight and is not modelled is an error."""
        bad = [e for e in self.not_modelled if not e.visual]
        if bad:
            raise SdfNotModelled([Problem(e.where, e.element, f"not modelled: {e.why} (strict)")
                                  for e in bad], source=source)
