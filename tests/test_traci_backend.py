"""The TraCI path (what ``comc run --gui`` drives) gives the same run as libsumo, headless with ``sumo``.

With a display (CI runs the suite under ``xvfb-run -a``) the run in ``sumo-gui`` is checked too, and
leaves a screenshot of the controller's roles in colour as an artefact (:func:`artifacts_dir`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, cast

import pandas as pd
import pytest
import traci
from PIL import Image

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import Controller, Facade, Role
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim import runner as sim
from comc_sim.sim.facade import ROLE_COLOURS
from comc_sim.sim.metrics import RunSummary, simulated
from comc_sim.sim.runner import GUI_VIEW, Backend, simulate

pytestmark = pytest.mark.integration

needs_display = pytest.mark.skipif(
    not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
    reason="sumo-gui needs a display and DISPLAY is unset (CI runs the suite under xvfb-run -a)",
)

GUI_RUN_S = 300.0
"""Simulated time of the sumo-gui run (s): 2C's first released platoon passes the merge at about 210 s."""
SCREENSHOT_FILE = "gui-2C-comc-oracle.png"
IN_VIEW_MARGIN_M = 10.0
"""How far inside the view's edges a vehicle must be to count as in view (m): a car's length and the
distance it drives until sumo-gui takes the screenshot, at the next simulation step."""
MIN_SCREENSHOT_PX = (300, 100)
"""Smallest sensible screenshot (width, height px): sumo-gui's default 600x400 window gives about 590x156."""
MIN_ROLE_PIXELS = 5
"""Pixels of a role's colour that show a vehicle drawn in it (F alone covers about 10)."""


def test_traci_and_libsumo_runs_of_2c_comc_are_identical(tmp_path: Path) -> None:
    scenario = load_scenario("2C").with_duration(900.0)
    summaries = {}
    for backend in (Backend.LIBSUMO, Backend.TRACI):
        controller = CONTROLLERS["comc-oracle"](scenario, 1)
        summary = simulate(scenario, controller, 1, tmp_path / backend.value, backend=backend)
        summaries[backend] = simulated(summary)
    assert summaries[Backend.LIBSUMO]["cycles"] > 0  # the controller did act
    assert summaries[Backend.TRACI] == summaries[Backend.LIBSUMO]
    for table in ("vehicles", "cycles", "trajectories"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "traci" / f"{table}.parquet"),
            pd.read_parquet(tmp_path / "libsumo" / f"{table}.parquet"),
        )


def artifacts_dir() -> Path:
    """Where tests leave files for people to look at: ``$COMC_ARTIFACTS``, else the repo's ``artifacts/``."""
    given = os.environ.get("COMC_ARTIFACTS")
    return Path(given) if given else Path(__file__).resolve().parents[1] / "artifacts"


class RoleNotingFacade:
    """The run's facade, noting the role each vehicle was last marked with (the colour sumo-gui draws)."""

    def __init__(self, facade: Facade, roles: dict[str, Role]) -> None:
        self._facade = facade
        self._roles = roles

    def mark(self, veh: str, role: Role) -> None:
        self._roles[veh] = role
        self._facade.mark(veh, role)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._facade, name)


class ScreenshotController:
    """A controller that decides as ``inner`` does and asks sumo-gui for one screenshot of its roles.

    The screenshot is requested at the first decision step with F and a platoon member in the view
    (:data:`IN_VIEW_MARGIN_M` inside it); sumo-gui saves it at the next simulation step. It only reads
    from SUMO, so the run stays the run of ``inner`` alone.
    """

    def __init__(self, inner: Controller, screenshot: Path) -> None:
        self._inner = inner
        self.decision_period_s = inner.decision_period_s
        self.needs = inner.needs
        self.screenshot = screenshot
        self.roles: dict[str, Role] = {}
        """The role each vehicle was last marked with."""
        self.requested_at_s: float | None = None
        """Simulation time of the step that requested the screenshot (None: not yet)."""

    def _noting(self, sim: Facade) -> Facade:
        return cast(Facade, RoleNotingFacade(sim, self.roles))

    def start(self, sim: Facade) -> None:
        self._inner.start(self._noting(sim))

    def step(self, sim: Facade) -> None:
        self._inner.step(self._noting(sim))
        if self.requested_at_s is None and self._in_view(Role.FACILITATOR) and self._in_view(Role.MEMBER):
            traci.gui.screenshot(GUI_VIEW, str(self.screenshot))
            self.requested_at_s = sim.time_s()

    def _in_view(self, role: Role) -> int:
        """How many vehicles last marked ``role`` are in sumo-gui's view, at least the margin inside it."""
        marked = [veh for veh, r in self.roles.items() if r is role]
        if not marked:
            return 0
        (x0_m, y0_m), (x1_m, y1_m) = traci.gui.getBoundary(GUI_VIEW)
        m = IN_VIEW_MARGIN_M
        present = set(traci.vehicle.getIDList())
        positions_m = (traci.vehicle.getPosition(veh) for veh in marked if veh in present)
        return sum(x0_m + m <= x <= x1_m - m and y0_m + m <= y <= y1_m - m for x, y in positions_m)

    def summary(self) -> dict[str, object]:
        return self._inner.summary()

    def tables(self) -> dict[str, pd.DataFrame]:
        return self._inner.tables()


@pytest.fixture(scope="module")
def gui_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunSummary, ScreenshotController]:
    """One sumo-gui run of 2C under comc-oracle that leaves its screenshot in :func:`artifacts_dir`.

    Shared by the GUI tests: a sumo-gui run is the slow part of each.
    """
    screenshot = artifacts_dir() / SCREENSHOT_FILE
    screenshot.parent.mkdir(parents=True, exist_ok=True)
    screenshot.unlink(missing_ok=True)  # an earlier run's must not pass for this one's
    scenario = load_scenario("2C").with_duration(GUI_RUN_S)
    controller = ScreenshotController(CONTROLLERS["comc-oracle"](scenario, 1), screenshot)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(sim, "GUI_DELAY_MS", 0.0)  # no pause per step: nobody is watching
        summary = simulate(scenario, controller, 1, tmp_path_factory.mktemp("gui"), backend=Backend.GUI)
    return summary, controller


@needs_display
def test_the_gui_run_is_the_same_run(
    gui_run: tuple[RunSummary, ScreenshotController], tmp_path: Path
) -> None:
    scenario = load_scenario("2C").with_duration(GUI_RUN_S)
    libsumo = simulate(
        scenario, CONTROLLERS["comc-oracle"](scenario, 1), 1, tmp_path, backend=Backend.LIBSUMO
    )
    gui, _ = gui_run
    assert simulated(gui) == simulated(libsumo)


@needs_display
def test_the_gui_run_leaves_a_screenshot_of_f_and_the_platoon_in_colour(
    gui_run: tuple[RunSummary, ScreenshotController],
) -> None:
    _, controller = gui_run
    assert controller.requested_at_s is not None, "F and a platoon member were never in sumo-gui's view"
    assert controller.screenshot.is_file(), f"sumo-gui saved no screenshot at {controller.screenshot}"
    with Image.open(controller.screenshot) as image:
        assert image.format == "PNG"
        assert image.width >= MIN_SCREENSHOT_PX[0] and image.height >= MIN_SCREENSHOT_PX[1], image.size
        rgb = image.convert("RGB")
        counts = {colour: n for n, colour in rgb.getcolors(maxcolors=rgb.width * rgb.height) or []}
    for role in (Role.FACILITATOR, Role.MEMBER):
        colour = ROLE_COLOURS[role][:3]
        assert counts.get(colour, 0) >= MIN_ROLE_PIXELS, f"no {role.name} vehicle drawn in {colour}"
