"""A proxy over libsumo or traci that counts every call into a TraCI domain: the audit of ``libsumo_calls``.

``libsumo_calls`` in a run's ``summary.json`` counts the calls into ``vehicle``, ``lane``, ``edge``,
``simulation`` and the other domains (reads, commands and subscriptions alike) that the facade and
the runner made while the controller ran; ``simulationStep`` and the set-up calls (``start``,
``close``) are module functions, not counted. The facade counts each call where it makes it (an
integer added to, about 0.01 us), since a proxy's Python call per libsumo call (about 0.1-0.2 us, on
calls of 0.2-1 us) was 7 % of CoMC's control time and about a fifth of fifo-optimal's.
:class:`CallCounter` counts the same calls from outside: ``tests/test_call_count.py`` runs every
controller through it and checks the two counts agree.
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
