"""Every notebook in ``examples/`` runs top to bottom on the venv's kernel, in a scratch folder.

A notebook is committed without outputs; a cell tagged ``image`` (the quickstart's speed contour)
must show an image once run.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

pytestmark = pytest.mark.integration

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.ipynb"))

CELL_TIMEOUT_S = 600
"""Longest a cell may run (s)."""


def code_cells(nb: nbformat.NotebookNode) -> list[nbformat.NotebookNode]:
    return [cell for cell in nb.cells if cell.cell_type == "code"]


def test_the_quickstart_is_there() -> None:
    assert [p.name for p in EXAMPLES if p.name == "quickstart.ipynb"] == ["quickstart.ipynb"]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_the_notebook_is_committed_without_outputs(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert [(c.outputs, c.execution_count) for c in code_cells(nb)] == [([], None)] * len(code_cells(nb))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_the_notebook_runs_and_shows_its_figures(path: Path, tmp_path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=CELL_TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # a failing cell raises CellExecutionError with its traceback
    cells = code_cells(nb)
    errors = [o for c in cells for o in c.outputs if o.output_type == "error"]
    assert errors == []
    figures = [c for c in cells if "image" in c.metadata.get("tags", [])]
    assert figures or path.name != "quickstart.ipynb"  # the quickstart's contour is tagged
    for cell in figures:
        assert any("image/png" in o.get("data", {}) for o in cell.outputs), cell.source
