"""Provenance: build_info() says how the extension was built, software_versions() adds
the Python stack, and the git commit is the checkout's."""

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import provenance

BUILD_KEYS = ("compiler", "compiler_version", "cxx_standard", "build_type", "eigen", "nlopt",
              "pybind11", "git_commit", "git_dirty")
SOURCE = Path(__file__).resolve().parents[2]


def _git(*args):
    try:
        out = subprocess.run(["git", "-C", str(SOURCE), *args], capture_output=True, text=True,
                             timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _is_ancestor(older, newer):
    out = subprocess.run(["git", "-C", str(SOURCE), "merge-base", "--is-ancestor", older, newer],
                         capture_output=True, timeout=30)
    return out.returncode == 0


def test_build_info_fields():
    info = qr.build_info()
    assert tuple(info) == BUILD_KEYS
    for key in BUILD_KEYS[:-1]:
        assert info[key] is None or isinstance(info[key], str), key
    assert info["git_dirty"] is None or isinstance(info["git_dirty"], bool)
    assert (info["git_commit"] is None) == (info["git_dirty"] is None)
    assert info["compiler"] and re.fullmatch(r"\d+(\.\d+)+", info["compiler_version"])
    assert re.fullmatch(r"C\+\+\d\d", info["cxx_standard"]) and int(info["cxx_standard"][3:]) >= 17
    for key in ("eigen", "nlopt", "pybind11"):
        assert re.fullmatch(r"\d+\.\d+\.\w+", info[key]), (key, info[key])
    assert int(info["eigen"].split(".")[1]) >= 4 or int(info["eigen"].split(".")[0]) > 3
    if info["git_commit"] is not None:
        assert re.fullmatch(r"[0-9a-f]{40}", info["git_commit"])


def test_git_commit_is_the_checkouts():
    head = _git("rev-parse", "HEAD")
    top = _git("rev-parse", "--show-toplevel")
    if head is None or top is None or Path(top).resolve() != SOURCE:
        pytest.skip("the tests do not run from a git checkout")
    recorded = qr.build_info()["git_commit"]
    assert recorded is not None, "built from this checkout, but build_info() has no commit"
    if recorded != head and _is_ancestor(recorded, head):
        # The commit is taken when CMake configures; a commit made since then is picked up
        # by the next build (HEAD's reflog is a configure dependency), not by this one.
        pytest.skip(f"HEAD moved from {recorded[:12]} to {head[:12]} after the extension was "
                    "configured: rebuild to record it")
    assert recorded == head


def test_software_versions_combines_build_and_python():
    versions = provenance.software_versions()
    assert set(BUILD_KEYS) <= set(versions)
    for key in ("quadrobust", "python", "numpy", "pandas", "matplotlib", "platform", "machine"):
        assert key in versions
    for key, value in versions.items():
        if key != "git_dirty":
            assert value is None or isinstance(value, str), (key, value)
    assert versions["quadrobust"] == qr.__version__
    assert versions["numpy"] == np.__version__
    assert versions["python"].split()[0].count(".") == 2
    assert {k: versions[k] for k in BUILD_KEYS} == qr.build_info()
