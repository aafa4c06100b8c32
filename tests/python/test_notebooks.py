"""Every research notebook in notebooks/ runs top to bottom in a fresh python3 kernel
(nbclient), is stored without outputs, and draws its figures."""

import os
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

import quadrobust  # noqa: E402

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"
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
    # one extra cell (in memory only): which quadrobust the kernel ran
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
    used = nb.cells[-1].outputs[0]["text"].strip()
    assert os.path.abspath(used) == os.path.abspath(quadrobust.__file__)
