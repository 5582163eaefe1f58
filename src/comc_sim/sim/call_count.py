"""The SUMO handle a run's facade talks through, with every call into a TraCI domain counted.

``libsumo_calls`` in a run's ``summary.json``: the calls into ``vehicle``, ``lane``, ``edge``,
``simulation`` and the other domains (reads, commands and subscriptions alike) that the facade and
the runner made while the controller ran. ``simulationStep`` and the set-up calls (``start``,
``close``) are module functions, not counted. The count costs one Python call a libsumo call
(about 0.1 us against libsumo's 0.5-2 us), included in ``control_cpu_s``.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any


class CallCounter:
    """``module`` (libsumo or traci) with its domains' calls counted in :attr:`calls`."""

    def __init__(self, module: ModuleType) -> None:
        self._module = module
        self.calls = 0

    def __getattr__(self, name: str) -> Any:
        """A domain, counted (kept after its first use); anything else of the module as it is."""
        if name.startswith("_"):  # copy and pickle look for these before __init__ has run
            raise AttributeError(name)
        found = getattr(self._module, name)
        if name.islower() and hasattr(found, "subscribe"):  # libsumo's classes, traci's objects
            found = _CountedDomain(found, self)
            setattr(self, name, found)
        return found


class _CountedDomain:
    """One TraCI domain whose functions count each call on their :class:`CallCounter`."""

    def __init__(self, domain: Any, counter: CallCounter) -> None:
        self._domain = domain
        self._counter = counter

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        found = getattr(self._domain, name)
        if not callable(found):
            return found
        counted = _counted(found, self._counter)
        setattr(self, name, counted)
        return counted


def _counted(function: Callable[..., Any], counter: CallCounter) -> Callable[..., Any]:
    def call(*args: Any, **kwargs: Any) -> Any:
        counter.calls += 1
        return function(*args, **kwargs)

    return call
