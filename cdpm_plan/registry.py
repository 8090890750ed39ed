"""The one registry of cdpm's strategies: cable models, tension objectives, trajectory generators, rig transports
and output writers.

Each kind is a ``Registry`` filled by the package that provides it (``provider``), which is imported on the first
look-up, so that importing this module costs nothing and ``cdpm --help`` stays fast. A strategy registers itself
once, in its own module:

    from ..registry import CABLE_MODELS
    CABLE_MODELS.register(MyModel())            # or @CABLE_MODELS.register on a class or function

and everything else (the CLI's choices, ``PlanOptions``, the validators, the contract tests) asks the registry:
``CABLE_MODELS.get(name)``, ``CABLE_MODELS.names()``. docs/extending.md shows one of each kind.
"""
from __future__ import annotations

import importlib
from typing import Callable, Generic, Iterator, TypeVar

from .errors import InputError

T = TypeVar("T")


class Registry(Generic[T]):
    """Named strategies of one kind, in registration order.

    kind: what a strategy is called in messages ("cable model"); key: the parameter that chooses one
    ("cable_model"), carried by the InputError of an unknown name; provider: the module whose import registers
    the built-in strategies.
    """

    def __init__(self, kind: str, key: str, provider: str) -> None:
        self.kind = kind
        self.key = key
        self.provider = provider
        self._items: dict[str, T] = {}
        self._loaded = False

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True              # set first: the provider's own registrations call back in here
            importlib.import_module(self.provider)

    def register(self, item: T | None = None, *, name: str | None = None):
        """Register item under name (default: its ``name`` attribute). Usable as a decorator; returns the item.
        Raises ValueError on a duplicate or an empty name (a programming error, not user input)."""
        def add(obj: T) -> T:
            key = name if name is not None else getattr(obj, "name", None)
            if not isinstance(key, str) or not key:
                raise ValueError(f"a {self.kind} needs a non-empty string name, got {key!r}")
            if key in self._items:
                raise ValueError(f"{self.kind} {key!r} is registered twice")
            self._items[key] = obj
            return obj

        return add if item is None else add(item)

    def get(self, name: str) -> T:
        """The strategy called name; raises InputError naming the choices (``where`` key: this registry's key)."""
        self._load()
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise InputError(f"unknown {self.kind} {name!r}: choose one of {', '.join(self._items)}",
                             key=self.key) from None

    def names(self) -> tuple[str, ...]:
        """Registered names, in registration order."""
        self._load()
        return tuple(self._items)

    def items(self) -> tuple[tuple[str, T], ...]:
        self._load()
        return tuple(self._items.items())

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._items)!r})"


def choices(registry: Registry) -> Callable[[], tuple[str, ...]]:
    """A callable giving the registry's names when asked (for option choices built lazily)."""
    return registry.names


CABLE_MODELS: Registry = Registry("cable model", "cable_model", "cdpm_plan.cable")
OBJECTIVES: Registry = Registry("tension objective", "objective", "cdpm_plan.statics.objectives")
GENERATORS: Registry = Registry("trajectory generator", "generator", "cdpm_plan.trajectory.generators")
TRANSPORTS: Registry = Registry("rig transport", "transport.kind", "cdpm_plan.rig.transports")
WRITERS: Registry = Registry("output format", "format", "cdpm_plan.io.writers")
