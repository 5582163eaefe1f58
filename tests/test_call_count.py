"""The call counter: every domain call counted, nothing else changed; the facade counts the same."""

from __future__ import annotations

import types
from pathlib import Path
from types import ModuleType
from typing import cast

import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim import runner
from comc_sim.sim.call_count import CallCounter
from comc_sim.sim.runner import simulate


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


@pytest.mark.parametrize(
    ("scenario", "controller", "duration_s"),
    [
        ("2C", "comc-oracle", 300.0),
        ("2C", "virtual-platoon", 200.0),
        ("2C", "fifo-optimal", 200.0),
        ("2C", "alinea", 300.0),
        ("2C", "comc", 600.0),
        ("2L-2C", "comc-oracle", 300.0),
    ],
)
def test_the_facade_counts_every_call_a_proxy_counts(
    scenario: str, controller: str, duration_s: float, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A real run through the proxy: the facade's count (``libsumo_calls``) is the proxy's, call for call."""
    proxies: list[CallCounter] = []
    real = runner._libsumo

    def counted() -> ModuleType:
        proxies.append(CallCounter(real()))
        return cast(ModuleType, proxies[-1])

    monkeypatch.setattr(runner, "_libsumo", counted)
    sc = load_scenario(scenario).with_duration(duration_s)
    summary = simulate(sc, CONTROLLERS[controller](sc, 1), 1, tmp_path)
    assert len(proxies) == 1 and proxies[0].calls > 1000
    assert summary["libsumo_calls"] == proxies[0].calls
