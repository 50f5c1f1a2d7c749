"""Declared hooks: the methods and values the framework calls on parts and couplings.

A hook is declared once, on a base class, with `@hook` (a method) or `@value_hook` (a value:
the decorated function computes the default; a subclass may set a class attribute or a property
instead, an instance may assign it), with its docstring; the framework calls or reads it on
every object, never probes for it with `getattr`/`hasattr`.

`HookHost.__init_subclass__` makes a misspelt hook an error at class definition instead of a
silently different physics. A name defined in a subclass body is refused when it is not a hook
but looks like one:

1. it equals a hook's name ignoring case and underscores (`finalizeInWorld`, `noiseframe`), or
2. it is one edit (insert, delete, replace, swap two neighbours) from a hook's name that leaves
   the last character of both alone, AND it has that hook's shape: a method with the same
   parameter names for a method hook, a property or plain value for a value hook
   (`def inertail(self)`, `def finalise_in_world(self, world, craft)`, `stat_roles = {...}`).

Why this cannot fire on a helper: rule 1 only matches the hook's own name written another way;
rule 2 leaves out edits at the end, which is where the real words next to a hook's name are
(`inertia`, `force`, `updates`, `state_role`, `attack`), and a helper of another shape (a
property `inertia`, `def state_role(self, name)`) never matches. Names starting with `_` are
never checked (private helpers), and neither are the hooks themselves. An overridden hook must
keep its kind: a method hook stays a method and a value hook is not a bare function (a
forgotten `@property`).
"""
from __future__ import annotations

import inspect
from typing import Any, Callable, TypeVar

_MARK = "__manta_hook__"

F = TypeVar("F", bound=Callable[..., Any])


def hook(fn: F) -> F:
    """Mark `fn` as a declared method hook of the class it is defined on (see the module
    docstring)."""
    setattr(fn, _MARK, True)
    return fn


class value_hook:
    """A declared value hook: reads as `default(obj)` unless a subclass (class attribute or
    property) or the instance (`self.<name> = ...`) sets it. A non-data descriptor, so an
    instance assignment wins."""

    def __init__(self, default: Callable[[Any], Any]) -> None:
        self.fget = hook(default)
        self.__doc__ = default.__doc__
        self.__name__ = default.__name__

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        return self if obj is None else self.fget(obj)


class HookError(TypeError):
    """A class defines a name that looks like a declared hook but is not one, or overrides a
    hook with the wrong kind of thing."""


def _target(value: Any) -> Any:
    """The function behind a class-body entry (a property's getter, a static/class method's
    function), or the value itself."""
    if isinstance(value, (property, value_hook)):
        return value.fget
    if isinstance(value, (staticmethod, classmethod)):
        return value.__func__
    return value


def _kind(value: Any) -> str:
    """'method' for a plain function, 'value' for a property, a value_hook or any other value."""
    if isinstance(value, property):
        return "value"
    if inspect.isfunction(value) or isinstance(value, (staticmethod, classmethod)):
        return "method"
    return "value"


def _signature(value: Any) -> tuple[str, ...]:
    try:
        return tuple(inspect.signature(_target(value)).parameters)
    except (TypeError, ValueError):
        return ()


def _fold(name: str) -> str:
    return name.replace("_", "").casefold()


def _one_inner_edit(a: str, b: str) -> bool:
    """True when `a` and `b` differ by one insert, delete, replace or neighbour swap that
    leaves both names' last characters alone. Edits at the end make the real words next to a
    hook's name (`inertia`, `force`, `updates`, `attack`), so they never count."""
    if a == b or abs(len(a) - len(b)) > 1 or a[-1:] != b[-1:]:
        return False
    if len(a) == len(b):
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        if len(diff) == 1:
            return True
        return (len(diff) == 2 and diff[1] == diff[0] + 1
                and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    i = next((k for k in range(len(short)) if short[k] != long_[k]), len(short))
    return short[i:] == long_[i + 1:]


class HookHost:
    """Base of the classes whose subclasses implement declared hooks (Part, Coupling)."""

    @classmethod
    def declared_hooks(cls) -> dict[str, Any]:
        """Every hook declared on this class or a base: name -> the base's declaration."""
        hooks: dict[str, Any] = {}
        for klass in reversed(cls.__mro__):
            for name, value in vars(klass).items():
                if getattr(_target(value), _MARK, False):
                    hooks[name] = value
        return hooks

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        problems = _problems(cls)
        if problems:
            raise HookError(f"{cls.__module__}.{cls.__qualname__}: " + "; ".join(problems))


def _problems(cls: type) -> list[str]:
    bases: dict[str, Any] = {}
    for base in cls.__mro__[1:]:
        if issubclass(base, HookHost):
            bases.update({k: v for k, v in base.declared_hooks().items() if k not in bases})
    problems = []
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if name in bases:
            problem = _wrong_kind(name, value, bases[name])
        else:
            problem = _looks_like_a_hook(name, value, bases)
        if problem:
            problems.append(problem)
    return problems


def _describe(name: str, decl: Any) -> str:
    if _kind(decl) == "method":
        return f"the method hook {name}({', '.join(_signature(decl))})"
    return f"the value hook {name}"


def _wrong_kind(name: str, value: Any, decl: Any) -> str | None:
    want, got = _kind(decl), _kind(value)
    if want == got or getattr(_target(value), _MARK, False):
        return None
    if want == "method":
        return (f"{name!r} overrides {_describe(name, decl)} with {value!r}, which is not a "
                f"method; define `def {name}({', '.join(_signature(decl))})`")
    return (f"{name!r} overrides {_describe(name, decl)} with a plain method; put @property "
            f"above it or assign the value (`{name} = ...`)")


def _looks_like_a_hook(name: str, value: Any, hooks: dict[str, Any]) -> str | None:
    for hook_name, decl in hooks.items():
        same_fold = _fold(name) == _fold(hook_name)
        near = (_one_inner_edit(name, hook_name) and _kind(value) == _kind(decl)
                and (_kind(decl) == "value" or _signature(value) == _signature(decl)))
        if same_fold or near:
            return (f"{name!r} is not a hook, but looks like {_describe(hook_name, decl)} "
                    f"(a misspelt hook is never called); rename it to {hook_name!r}, or, for a "
                    f"helper, to a name further from the hook's")
    return None
