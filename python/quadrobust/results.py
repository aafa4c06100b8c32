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
    "euler_accelerations": ("phi_ddot_rad_s2", "theta_ddot_rad_s2", "psi_ddot_rad_s2"),
    "euler_estimate": ("phi_hat_rad", "theta_hat_rad", "psi_hat_rad"),
    "euler_rate_estimate": ("phi_dot_hat_rad_s", "theta_dot_hat_rad_s", "psi_dot_hat_rad_s"),
    "euler_acceleration_estimate": ("phi_ddot_hat_rad_s2", "theta_ddot_hat_rad_s2",
                                    "psi_ddot_hat_rad_s2"),
    "gyro_bias_estimate": ("bhat_x_rad_s", "bhat_y_rad_s", "bhat_z_rad_s"),
    "attitude_covariance": ("P_phi_rad2", "P_theta_rad2", "P_psi_rad2", "P_bx_rad2_s2",
                            "P_by_rad2_s2", "P_bz_rad2_s2"),
    "rate_covariance": ("P_p_rad2_s2", "P_q_rad2_s2", "P_r_rad2_s2", "P_pdot_rad2_s4",
                        "P_qdot_rad2_s4", "P_rdot_rad2_s4"),
    "attitude_command": ("phi_cmd_rad", "theta_cmd_rad", "psi_cmd_rad", "U1_cmd_N"),
}
# Scalars of the log kept in the file's metadata rather than as arrays.
_SCALARS = ("steps", "diverged", "divergence_time", "message", "wall_seconds",
            "allocation_fallbacks")
_FORMAT = "quadrobust-run-2"  # 2: chapter 6 series (estimates, covariances, allocation)


class RunResult:
    """One closed-loop run: the :class:`SimulationLog` and the scenario that made it.

    The log's series are attributes (``result.position``, ``result.time``, ...), numpy
    arrays with one row per control step.

    Parameters
    ----------
    log : SimulationLog
        What :func:`quadrobust.simulate` returned.
    scenario : Scenario
        The scenario that produced ``log``; a deep copy is kept, so later changes to
        the caller's object do not alter the record.
    """

    def __init__(self, log: _core.SimulationLog, scenario: _core.Scenario):
        self.log = log
        self.scenario = copy.deepcopy(scenario)

    def __getattr__(self, name):
        if name in _SERIES or name in ("time", "status", "allocation_iterations") or name in _SCALARS:
            return getattr(self.log, name)
        raise AttributeError(name)

    def metrics(self, window_start: float = 5.0) -> dict:
        """RMS/max errors (m, deg), X-Y areas and status over t >= window_start.

        Parameters
        ----------
        window_start : float
            Start of the metrics window [s].

        Returns
        -------
        dict
            :func:`quadrobust.experiments.summarize`: ``status``, ``steps``,
            ``wall_seconds``, ``rms`` and ``max`` (dicts over x, y, z [m] and phi, theta,
            psi [deg]), ``xy_hull_area`` and ``xy_ellipse_area`` [m^2]; NaN metrics if
            the run diverged or ended before ``window_start``.
        """
        return summarize(self.log, window_start)

    def to_dataframe(self):
        """One row per step; columns ``time_s``, then every series with its unit.

        Returns
        -------
        pandas.DataFrame
            ``time_s``, the position, reference, velocity, Euler angles, body rates,
            controls, rotor speeds, disturbance and its estimate, one column per
            component with the unit in the name (``x_m``, ``U2_Nm``, ``Dhat_X_m_s2``),
            and ``status``.
        """
        import pandas as pd

        data = {"time_s": np.asarray(self.log.time)}
        for field, names in _SERIES.items():
            values = np.asarray(getattr(self.log, field))
            for i, name in enumerate(names):
                data[name] = values[:, i]
        data["allocation_iterations"] = np.asarray(self.log.allocation_iterations)
        data["status"] = np.asarray(self.log.status)
        return pd.DataFrame(data)

    def save(self, path) -> Path:
        """Write an ``.npz`` with every series, the status and the pickled scenario.

        The scenario is stored as pickle bytes: load only files you trust.

        Parameters
        ----------
        path : str or path-like
            Target file; numpy appends ``.npz`` if the name lacks it.

        Returns
        -------
        pathlib.Path
            The file written (with the ``.npz`` suffix).
        """
        path = Path(path)
        state = self.log.__getstate__()
        arrays = {k: np.asarray(v) for k, v in state.items() if k not in _SCALARS}
        meta = {"format": _FORMAT, "version": _version(), **{k: state[k] for k in _SCALARS}}
        np.savez_compressed(path, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                            scenario=np.frombuffer(pickle.dumps(self.scenario), dtype=np.uint8),
                            **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path) -> "RunResult":
        """Read a file written by :meth:`save`; the arrays come back identical.

        Parameters
        ----------
        path : str or path-like
            An ``.npz`` written by :meth:`save` (it unpickles the scenario: trusted
            files only).

        Returns
        -------
        RunResult

        Raises
        ------
        ValueError
            If the file is not a quadrobust run file.
        """
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(f["meta"].tobytes().decode())
            if meta.get("format") == "quadrobust-run-1":
                raise ValueError(f"{path}: written by an older quadrobust (format quadrobust-run-1, "
                                 "without the chapter 6 series); re-run and save it again")
            if meta.get("format") != _FORMAT:
                raise ValueError(f"{path}: not a quadrobust run file (format {meta.get('format')!r})")
            state = {k: f[k] for k in f.files if k not in ("meta", "scenario")}
            scenario = pickle.loads(f["scenario"].tobytes())
        state.update({k: meta[k] for k in _SCALARS})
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
    """Simulate ``scenario`` (one C++ call, GIL released) and wrap the log.

    Parameters
    ----------
    scenario : Scenario
        Validated by the simulator; a diverging run does not raise, its log says when
        and why (``result.status``, ``result.message``).

    Returns
    -------
    RunResult
    """
    return RunResult(_core.simulate(scenario), scenario)
