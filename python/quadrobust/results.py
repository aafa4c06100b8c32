"""A finished closed-loop run as a research object: named arrays, a tidy
DataFrame, metrics, and a portable file that remembers the scenario."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np

from . import _core
from .experiments import summarize

__all__ = ["RunResult", "run"]

_SERIES = {  # log field -> column names (with units) of to_dataframe()
    "position": ("x_m", "y_m", "z_m"),
    "reference_position": ("x_ref_m", "y_ref_m", "z_ref_m"),
    "velocity": ("vx_m_s", "vy_m_s", "vz_m_s"),
    "reference_velocity": ("vx_ref_m_s", "vy_ref_m_s", "vz_ref_m_s"),
    "euler": ("phi_rad", "theta_rad", "psi_rad"),
    "euler_reference": ("phi_ref_rad", "theta_ref_rad", "psi_ref_rad"),
    "body_rates": ("p_rad_s", "q_rad_s", "r_rad_s"),
    "controls": ("U1_N", "U2_Nm", "U3_Nm", "U4_Nm"),
    "rotor_speeds": ("omega1_rad_s", "omega2_rad_s", "omega3_rad_s", "omega4_rad_s"),
    "disturbance": ("D_X_m_s2", "D_Y_m_s2", "D_Z_m_s2", "D_phi_rad_s2", "D_theta_rad_s2",
                    "D_psi_rad_s2"),
    "disturbance_estimate": ("Dhat_X_m_s2", "Dhat_Y_m_s2", "Dhat_Z_m_s2", "Dhat_phi_rad_s2",
                             "Dhat_theta_rad_s2", "Dhat_psi_rad_s2"),
}
_FORMAT = "quadrobust-run-1"


class RunResult:
    """One closed-loop run: the :class:`SimulationLog` and the scenario that made it.

    The log's series are attributes (``result.position``, ``result.time``, ...), numpy
    arrays with one row per control step.
    """

    def __init__(self, log: _core.SimulationLog, scenario: _core.Scenario):
        self.log = log
        self.scenario = copy.deepcopy(scenario)

    def __getattr__(self, name):
        if name in _SERIES or name in ("time", "status", "steps", "diverged", "message",
                                       "divergence_time", "wall_seconds"):
            return getattr(self.log, name)
        raise AttributeError(name)

    def metrics(self, window_start: float = 5.0) -> dict:
        """RMS/max errors (m, deg), X-Y areas and status over t >= window_start."""
        return summarize(self.log, window_start)

    def to_dataframe(self):
        """One row per step; columns ``time_s``, then every series with its unit."""
        import pandas as pd

        data = {"time_s": np.asarray(self.log.time)}
        for field, names in _SERIES.items():
            values = np.asarray(getattr(self.log, field))
            for i, name in enumerate(names):
                data[name] = values[:, i]
        data["status"] = np.asarray(self.log.status)
        return pd.DataFrame(data)

    def save(self, path) -> Path:
        """Write an ``.npz`` with every series, the status and the pickled scenario.

        The scenario is stored as pickle bytes: load only files you trust.
        """
        path = Path(path)
        state = self.log.__getstate__()
        arrays = {k: np.asarray(v) for k, v in state.items()
                  if k not in ("steps", "diverged", "divergence_time", "message", "wall_seconds")}
        meta = {"format": _FORMAT, "steps": state["steps"], "diverged": state["diverged"],
                "divergence_time": state["divergence_time"], "message": state["message"],
                "wall_seconds": state["wall_seconds"], "version": _version()}
        np.savez_compressed(path, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                            scenario=np.frombuffer(pickle.dumps(self.scenario), dtype=np.uint8),
                            **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path) -> "RunResult":
        """Read a file written by :meth:`save`; the arrays come back identical."""
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(f["meta"].tobytes().decode())
            if meta.get("format") != _FORMAT:
                raise ValueError(f"{path}: not a quadrobust run file (format {meta.get('format')!r})")
            state = {k: f[k] for k in f.files if k not in ("meta", "scenario")}
            scenario = pickle.loads(f["scenario"].tobytes())
        state.update({k: meta[k] for k in ("steps", "diverged", "divergence_time", "message",
                                           "wall_seconds")})
        log = _core.SimulationLog.__new__(_core.SimulationLog)
        log.__setstate__(state)
        return cls(log, scenario)

    def __repr__(self):
        return (f"RunResult(steps={self.log.steps}, status={self.log.message!r}, "
                f"reference={self.scenario.reference.kind.name})")


def _version() -> str:
    from . import __version__
    return __version__


def run(scenario: _core.Scenario) -> RunResult:
    """Simulate ``scenario`` (one C++ call, GIL released) and wrap the log."""
    return RunResult(_core.simulate(scenario), scenario)
