"""The call counter the facade talks to SUMO through: every domain call counted, nothing else changed."""

from __future__ import annotations

import types

from comc_sim.sim.call_count import CallCounter


class _Vehicle:
    """A stand-in of one of libsumo's domain classes."""

    DEPART_NOW = -3

    @staticmethod
    def getSpeed(veh: str) -> float:
        return 12.5 if veh == "a" else 0.0

    @staticmethod
    def subscribe(veh: str) -> None:
        return None


def test_domain_calls_are_counted_module_functions_and_constants_are_not() -> None:
    module = types.ModuleType("fake_sumo")
    module.vehicle = _Vehicle  # type: ignore[attr-defined]
    module.simulationStep = lambda t: t  # type: ignore[attr-defined]
    module.TraCIException = RuntimeError  # type: ignore[attr-defined]
    sumo = CallCounter(module)
    assert sumo.vehicle.getSpeed("a") == 12.5 and sumo.vehicle.getSpeed("b") == 0.0
    sumo.vehicle.subscribe("a")
    assert sumo.simulationStep(1.0) == 1.0 and sumo.TraCIException is RuntimeError
    assert sumo.vehicle.DEPART_NOW == -3
    assert sumo.calls == 3
