"""The backend registry: spec prefixes (``sim``, ``nidaq``) mapped to backend factories, found
through the ``rig.backends`` entry points, so ``drivers/`` never imports ``sim/``. It opens a
backend for a spec string, and asks a backend class for its emergency zero (the contract's
optional part, :class:`drivers.base.EmergencyZero`)."""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable
from typing import Any

from drivers.base import Backend, BackendRequest, BackendSpec, BackendSpecError

BackendFactory = Callable[[BackendSpec, BackendRequest], Backend]

ENTRY_POINT_GROUP = "rig.backends"


class BackendRegistry:
    """Maps spec prefixes to backend factories.

    A factory is a class (or callable) with a ``from_spec(spec, request)`` classmethod, or a
    plain callable ``factory(spec, request)``. Build one with :meth:`from_entry_points` to get
    every installed backend; tests build their own.
    """

    def __init__(self) -> None:
        self._factories: dict[str, Callable[[], Any]] = {}

    def register(self, prefix: str, factory: Any) -> None:
        self._factories[prefix.lower()] = lambda: factory

    def register_lazy(self, prefix: str, load: Callable[[], Any]) -> None:
        self._factories[prefix.lower()] = load

    @classmethod
    def from_entry_points(cls) -> BackendRegistry:
        reg = cls()
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            reg.register_lazy(ep.name, ep.load)
        return reg

    @property
    def prefixes(self) -> list[str]:
        return sorted(self._factories)

    def emergency_zero(self, spec: str | BackendSpec, request: BackendRequest) -> bool | None:
        """0 V on the output of the backend ``spec`` names, from any process: True if
        written, False if it could not be, None if that backend has no emergency zero (its
        output ends with the process that runs it). Never raises."""
        try:
            parsed = BackendSpec.parse(spec) if isinstance(spec, str) else spec
            factory = self._factories[parsed.prefix]()
        except Exception:  # noqa: BLE001 - an unknown backend has nothing to zero
            return None
        zero = getattr(factory, "emergency_zero", None)
        if zero is None:
            return None
        try:
            return bool(zero(parsed, request))
        except Exception:  # noqa: BLE001 - never raises: the supervisor goes on
            return False

    def open(self, spec: str | BackendSpec, request: BackendRequest) -> Backend:
        parsed = BackendSpec.parse(spec) if isinstance(spec, str) else spec
        try:
            load = self._factories[parsed.prefix]
        except KeyError:
            raise BackendSpecError(
                f"unknown backend {parsed.prefix!r}; known backends: {', '.join(self.prefixes)}"
            ) from None
        factory = load()
        build = getattr(factory, "from_spec", factory)
        return build(parsed, request)
