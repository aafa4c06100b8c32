"""Every research notebook in notebooks/ runs top to bottom in a fresh python3 kernel
(nbclient), is stored without outputs, and draws its figures."""

import json
import os
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

import quadrobust  # noqa: E402

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"

# Run in the kernel: every time a figure is rendered for display (by display(), as a
# cell's value, or by the inline backend at the end of the cell), note the cell and the
# figure.
COUNT_FIGURES = """
import collections as _collections
from IPython import get_ipython as _get_ipython
from matplotlib.figure import Figure as _Figure
_shown = _collections.Counter()
_cell = [None]
def _entering(info):  # the inline backend's end-of-cell display runs before the next one
    _cell[0] = _get_ipython().execution_count
_get_ipython().events.register("pre_run_cell", _entering)
_formatter = _get_ipython().display_formatter
_format = _formatter.format
def _counted(obj, *args, **kwargs):
    if isinstance(obj, _Figure):
        _shown[(_cell[0], id(obj))] += 1
    return _format(obj, *args, **kwargs)
_formatter.format = _counted
"""
REPORT_TWICE = """
import json as _json
print(_json.dumps([[cell, n - 1] for (cell, _), n in sorted(_shown.items()) if n > 1]))
"""
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def test_there_are_notebooks():
    names = [p.name for p in NOTEBOOKS]
    assert "01_dob_tuning.ipynb" in names and "02_thesis_experiments.ipynb" in names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_stripped(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"cell {i} of {path.name} is stored with outputs"
            assert cell.execution_count is None, f"cell {i} of {path.name} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path, monkeypatch):
    # The kernel is a separate process: give it the quadrobust this test imports (e.g. a
    # dev build on PYTHONPATH) ahead of any installed copy.
    package_parent = os.path.dirname(os.path.dirname(os.path.abspath(quadrobust.__file__)))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [package_parent] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    # jupyter_core warns (DeprecationWarning, an error under filterwarnings=error) unless
    # the platformdirs migration is opted into
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    nb = nbformat.read(path, as_version=4)
    # extra cells (in memory only): after the first code cell (it sets up %matplotlib
    # inline), count every figure shown, per cell; at the end, the figures shown twice
    # in one cell and which quadrobust the kernel ran
    first = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells.insert(first + 1, nbformat.v4.new_code_cell(COUNT_FIGURES))
    nb.cells.append(nbformat.v4.new_code_cell(REPORT_TWICE))
    nb.cells.append(nbformat.v4.new_code_cell("import quadrobust; print(quadrobust.__file__)"))
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK_DIR)}})
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError on the first failing cell
    wall = time.perf_counter() - start
    print(f"{path.name}: {len(nb.cells)} cells executed in {wall:.1f} s")
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} drew no figure"
    # nothing shown twice: the inline backend shows pyplot's figures at the end of a cell,
    # so a figure also displayed (or left as the cell's value) would appear again
    twice = json.loads(nb.cells[-2].outputs[0]["text"])
    sources = {c.execution_count: c.source for c in nb.cells if c.cell_type == "code"}
    assert not twice, f"{path.name} shows figures twice in one cell: " + "; ".join(
        f"{n} extra time(s) by\n{sources.get(count)}" for count, n in twice)
    used = nb.cells[-1].outputs[0]["text"].strip()
    assert os.path.abspath(used) == os.path.abspath(quadrobust.__file__)
