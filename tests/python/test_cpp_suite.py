"""Runs the C++ GoogleTest suite as part of pytest.

The suite is configured and built with CMake into build/cpp-tests (incremental
after the first run), then each area's executable (tests/cpp/<area>) runs as
its own pytest case, so one `pytest` call runs every test of the project.
Set QUADROBUST_CPP_BUILD_DIR to reuse another build tree.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("QUADROBUST_CPP_BUILD_DIR", ROOT / "build" / "cpp-tests"))
AREAS = sorted(p.name for p in (ROOT / "tests" / "cpp").iterdir() if any(p.glob("*_test.cpp")))


def _cmake():
    found = shutil.which("cmake")
    if found:
        return found
    pytest.fail("cmake not found: pip install cmake (it is in the [test] extra)")


@pytest.fixture(scope="session")
def cpp_build():
    cmake = _cmake()
    generator = ["-G", "Ninja"] if shutil.which("ninja") else []
    configure = [cmake, "-S", str(ROOT), "-B", str(BUILD), *generator,
                 "-DCMAKE_BUILD_TYPE=Release", "-DQUADROBUST_BUILD_TESTS=ON",
                 "-DQUADROBUST_BUILD_PYTHON=OFF", "-DQUADROBUST_BUILD_BENCHMARKS=ON"]
    for cmd in (configure, [cmake, "--build", str(BUILD), "--parallel", str(os.cpu_count() or 2)]):
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            pytest.fail(f"{' '.join(cmd)} failed:\n{done.stdout[-6000:]}\n{done.stderr[-6000:]}")
    return BUILD


@pytest.mark.parametrize("area", AREAS)
def test_cpp_area(cpp_build, area):
    exe = cpp_build / f"quadrobust_{area}_tests"
    done = subprocess.run([str(exe), "--gtest_brief=1"], capture_output=True, text=True)
    sys.stdout.write(done.stdout[-4000:])
    assert done.returncode == 0, f"{area} C++ tests failed:\n{done.stdout[-8000:]}\n{done.stderr[-2000:]}"
    assert "PASSED" in done.stdout, done.stdout[-2000:]
