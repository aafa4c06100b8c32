"""Where a result came from: the versions of everything that produced it.

:func:`software_versions` is what ``quadrobust reproduce`` writes into its report: the
C++ build of :mod:`quadrobust._core` (:func:`quadrobust.build_info`: compiler, build
type, Eigen/NLopt/pybind11, the git commit it was configured from) and the Python side
(interpreter, numpy, pandas, matplotlib, platform).
"""

from __future__ import annotations

import platform

from . import _core

__all__ = ["software_versions"]


def _module_version(name: str):
    try:
        module = __import__(name)
    except ImportError:
        return None
    return str(getattr(module, "__version__", None))


def software_versions() -> dict:
    """The versions of the C++ build and of the Python stack, as one flat dict.

    Returns
    -------
    dict
        ``quadrobust`` (package version); from :func:`quadrobust.build_info`:
        ``compiler``, ``compiler_version``, ``cxx_standard``, ``build_type``, ``eigen``,
        ``nlopt``, ``pybind11``, ``git_commit`` (None unless built from a git checkout)
        and ``git_dirty`` (bool, None without a checkout); then ``python``
        (version and implementation), ``numpy``, ``pandas``, ``matplotlib`` (None if not
        installed), ``platform`` and ``machine``. Every value is a string or None,
        except ``git_dirty``.
    """
    from . import __version__

    out = {"quadrobust": __version__}
    out.update(_core.build_info())
    out["python"] = f"{platform.python_version()} ({platform.python_implementation()})"
    for name in ("numpy", "pandas", "matplotlib"):
        out[name] = _module_version(name)
    out["platform"] = platform.platform()
    out["machine"] = platform.machine() or None
    return out
