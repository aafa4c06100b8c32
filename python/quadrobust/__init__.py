"""quadrobust: robust quadrotor control research on a C++ simulation core.

Everything heavy runs in C++ (:mod:`quadrobust._core`); this package re-exports
it and adds the Python-side workflow. Units are SI, world frame Z up, Euler
angles ZYX ``[phi, theta, psi]``.
"""

from ._core import *  # noqa: F401,F403
from ._core import __doc__ as _core_doc  # noqa: F401

from . import scenario_io  # noqa: E402,F401  (attaches Scenario.to_json/from_json, ...)

from .results import RunResult, run  # noqa: E402,F401
from .sweep import SweepInterrupted, save_table, sweep  # noqa: E402,F401
from .monte_carlo import monte_carlo  # noqa: E402,F401
from . import analysis, design, figures, provenance  # noqa: E402,F401  (design attaches QFilter.to_control)

__version__ = "0.1.0"
