"""A finished closed-loop run as a research object: named arrays, a tidy
DataFrame, metrics, and a portable file that remembers the scenario."""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import numbers
import os
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import _core, scenario_io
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
    "rotor_thrust": ("T1_N", "T2_N", "T3_N", "T4_N"),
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
#: The run-file format :meth:`RunResult.save` writes and :meth:`RunResult.load` reads.
#: 3: the scenario as JSON (no pickle), dtype/shape of every array and a SHA-256 in the
#: meta. 2 had the chapter 6 series and a pickled scenario; 1 had neither.
FORMAT = "quadrobust-run-3"
_OLD_FORMATS = ("quadrobust-run-1", "quadrobust-run-2")
_META_KEYS = ("format", "quadrobust", "scenario", "log", "arrays", "sha256")
#: Series added to format 3 after its first files were written (issue 14's frequency
#: tracking): a format-3 file without them loads with NaN rows, what a run without a
#: periodic series or tracking logs.
_LATER_ARRAYS = ("fundamental_estimate", "fundamental_true")
_MAX_META_BYTES = 16 * 2**20  # the meta is a scenario and a few scalars: kilobytes
_MAX_NPY_HEADER = 10_000       # numpy's own default limit for .npy headers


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
        # Only reached for names RunResult itself lacks: the log's series and scalars.
        if name != "log" and not name.startswith("_") and "log" in vars(self):
            try:
                return getattr(self.log, name)
            except AttributeError:
                pass
        raise AttributeError(f"RunResult has no attribute {name!r}")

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
        data["fundamental_estimate_rad_s"] = np.asarray(self.log.fundamental_estimate)
        data["fundamental_true_rad_s"] = np.asarray(self.log.fundamental_true)
        data["allocation_iterations"] = np.asarray(self.log.allocation_iterations)
        data["status"] = np.asarray(self.log.status)
        return pd.DataFrame(data)

    def save(self, path) -> Path:
        """Write an ``.npz`` with every array of the log and a JSON meta (format 3).

        The meta holds the scenario as JSON (:meth:`Scenario.to_json`), the log's scalars,
        the dtype and shape of every array and a SHA-256 over all of it, so
        :meth:`load` can check a file completely before it builds anything, and loading
        runs no pickle: any file can be loaded without trusting it. The file is written
        under a temporary name and renamed, so an interrupted save leaves no half file.

        Parameters
        ----------
        path : str or path-like
            Target file; ``.npz`` is appended if the name lacks it.

        Returns
        -------
        pathlib.Path
            The file written (with the ``.npz`` suffix).

        Raises
        ------
        ValueError
            If the log does not fit its scenario (more rows or steps than the scenario
            makes: :meth:`load` would refuse the file) or the scenario has a non-finite
            value.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        state = self.log.__getstate__()
        arrays = {k: np.ascontiguousarray(v) for k, v in state.items() if isinstance(v, np.ndarray)}
        fields = {k: _json_value(v, k) for k, v in state.items() if not isinstance(v, np.ndarray)}
        meta = {"format": FORMAT, "quadrobust": _version(),
                "scenario": json.loads(self.scenario.to_json(indent=None)),
                "log": fields,
                "arrays": {k: {"dtype": a.dtype.str, "shape": list(a.shape)} for k, a in arrays.items()}}
        try:  # what load checks, so that load never refuses a file save wrote
            _check_against_format(meta, self.scenario, max_megabytes=math.inf)
        except _Refused as exc:
            raise ValueError(f"RunResult.save: the log does not fit its scenario: {exc}") from None
        meta["sha256"] = _digest(meta, arrays)
        tmp = path.with_name(path.name + ".part")
        try:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                                    **arrays)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return path

    @classmethod
    def load(cls, path, max_megabytes: float | None = None) -> "RunResult":
        """Read a file written by :meth:`save`; the arrays come back identical.

        Nothing in the file is trusted: the meta's format, the scenario (JSON, validated),
        every array's dtype and shape (against what this version's log holds, read from
        the ``.npy`` headers before any data), the sizes (no more rows and steps than the
        scenario makes, each member exactly as long as its header says) and the SHA-256
        are all checked before the log is built. Memory goes only to data whose size the
        zip directory, the ``.npy`` header, the meta and the scenario all agree on, and
        never beyond ``max_megabytes``.

        Parameters
        ----------
        path : str or path-like
            An ``.npz`` written by :meth:`save`.
        max_megabytes : float, optional
            The most the arrays may take in memory [MiB]; default the default
            ``Scenario.max_log_megabytes`` (4096), whatever the file's scenario says, so
            a small file cannot make this process allocate more than that.

        Returns
        -------
        RunResult

        Raises
        ------
        ValueError
            For every file that is not an intact quadrobust run file of format 3 (not a
            zip, truncated, foreign members, wrong meta, dtypes or shapes, checksum
            mismatch, a scenario that does not load), naming the file and what is wrong.
            Files of the older formats 1 and 2 are refused with a message saying how to
            re-save them (they store the scenario as a pickle, which loading would have
            to trust).
        OSError
            If the file cannot be opened at all (missing, a directory, no permission).
        """
        if max_megabytes is not None and not max_megabytes > 0:
            raise ValueError(f"RunResult.load: max_megabytes ({max_megabytes!r}) must be > 0")
        with open(path, "rb") as handle:  # a missing file stays FileNotFoundError
            try:
                scenario, state = _read_run_file(handle, max_megabytes)
            except _Refused as exc:
                raise ValueError(f"{path}: {exc}") from None
            except _DAMAGE as exc:
                raise ValueError(f"{path}: damaged file ({type(exc).__name__}: {exc})") from exc
        log = _core.SimulationLog.__new__(_core.SimulationLog)
        try:
            log.__setstate__(state)
        except (ValueError, TypeError, RuntimeError) as exc:  # checked above; kept as a net
            raise ValueError(f"{path}: the log does not load ({exc})") from exc
        return cls(log, scenario)

    def __repr__(self):
        return (f"RunResult(steps={self.log.steps}, status={self.log.message!r}, "
                f"reference={self.scenario.reference.kind.name})")


def _version() -> str:
    from . import __version__
    return __version__


# ------------------------------------------------------------------ run files


class _Refused(Exception):
    """A run file that is not what the format says (RunResult.load makes it a ValueError)."""


# What zipfile, zlib and numpy's .npy header parser (tokenize, ast) raise on damaged bytes.
_DAMAGE = (zipfile.BadZipFile, zlib.error, EOFError, struct.error, UnicodeDecodeError,
           ValueError, KeyError, TypeError, NotImplementedError, RuntimeError, OverflowError,
           OSError, SyntaxError, tokenize.TokenError)


class _ArraySpec(NamedTuple):
    """An array of the log state: its dtype and shape (after the row count if per_row)."""
    dtype: np.dtype
    shape: tuple
    per_row: bool

    def full_shape(self, rows: int) -> tuple:
        return (rows, *self.shape) if self.per_row else self.shape


@functools.lru_cache(maxsize=1)
def _log_format() -> dict:
    """What this version's SimulationLog state holds: name -> _ArraySpec for the arrays,
    name -> an example value for the rest.

    Read from the states of a one-step and a two-step run (an array is per row if its
    length differs between them), so the file check follows every entry the log has
    without a list to keep in step with the C++ (bindings/sim.cpp, simulation_log.hpp).
    """
    states = []
    for steps in (1, 2):
        s = _core.Scenario()
        s.duration = steps * s.dt
        states.append(_core.simulate(s).__getstate__())
    out = {}
    for name, value in states[1].items():
        if isinstance(value, np.ndarray):
            per_row = value.shape[:1] != np.shape(states[0][name])[:1]
            out[name] = _ArraySpec(value.dtype, value.shape[1:] if per_row else value.shape, per_row)
        else:
            out[name] = value
    return out


def _json_value(value, where: str):
    """A log scalar as JSON data (numpy scalars made plain); TypeError for anything else."""
    from .scenario_io import NOT_PLAIN, plain_scalar

    scalar = plain_scalar(value)
    if scalar is not NOT_PLAIN:
        return scalar
    if isinstance(value, dict):
        return {str(k): _json_value(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(f"RunResult.save: SimulationLog state entry {where} is a "
                    f"{type(value).__name__}; a run file stores arrays and JSON values only")


def _same_kind(example, value, where: str) -> None:
    """Refuse a meta value whose JSON type differs from the log's own (``example``)."""
    if isinstance(example, bool):
        ok = isinstance(value, bool)
    elif isinstance(example, numbers.Integral):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(example, numbers.Real):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif isinstance(example, str):
        ok = isinstance(value, str)
    elif isinstance(example, dict):
        ok = isinstance(value, dict) and set(value) == set(example)
        if ok:
            for k in example:
                _same_kind(example[k], value[k], f"{where}.{k}")
    elif isinstance(example, (list, tuple)):
        ok = isinstance(value, list)
        if ok and example:
            for i, v in enumerate(value):
                _same_kind(example[0], v, f"{where}[{i}]")
    else:
        ok = example is None and value is None
    if not ok:
        raise _Refused(f"meta log.{where} ({_short(value)}) must be a {type(example).__name__} "
                       "like this version's SimulationLog holds")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_against_format(meta: dict, scenario: _core.Scenario, max_megabytes: float) -> None:
    """Refuse a meta whose log entries, dtypes or shapes are not this version's, whose
    sizes are not what its scenario makes, or whose arrays exceed ``max_megabytes``: the
    bound on every allocation of load."""
    expected = _log_format()
    arrays, fields = meta["arrays"], meta["log"]
    if not isinstance(arrays, dict) or not isinstance(fields, dict):
        raise _Refused("meta 'arrays' and 'log' must be JSON objects")
    for name in list(arrays) + list(fields):
        if name not in expected or (name in arrays) != isinstance(expected[name], _ArraySpec):
            kind = "an array" if name in arrays else "a scalar"
            raise _Refused(f"meta names {name!r}, which is not {kind} of this version's "
                           "SimulationLog (a file from another quadrobust?)")
        if name in arrays and name in fields:
            raise _Refused(f"meta names {name!r} both as an array and as a scalar")
    for name, example in expected.items():
        if name not in arrays and name not in fields and name not in _LATER_ARRAYS:
            raise _Refused(f"meta lacks the log entry {name!r}")
    rows = None
    for name, spec in arrays.items():
        want = expected[name]
        if not isinstance(spec, dict) or set(spec) != {"dtype", "shape"}:
            raise _Refused(f"meta arrays.{name} ({_short(spec)}) must be {{'dtype', 'shape'}}")
        if spec["dtype"] != want.dtype.str:
            raise _Refused(f"meta arrays.{name}.dtype ({_short(spec['dtype'])}) must be "
                           f"{want.dtype.str!r}")
        shape = spec["shape"]
        if (not isinstance(shape, list)
                or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)
                or tuple(shape) != want.full_shape(shape[0] if shape else -1)):
            text = (("(rows" + "".join(f", {n}" for n in want.shape) + ")") if want.per_row
                    else str(list(want.shape)))
            raise _Refused(f"meta arrays.{name}.shape ({_short(shape)}) must be {text}")
        if not want.per_row:
            continue
        if rows is None:
            rows = shape[0]
        elif shape[0] != rows:
            raise _Refused(f"meta arrays.{name} has {shape[0]} rows, the other arrays {rows}")
    for name, value in fields.items():
        _same_kind(expected[name], value, name)
    # The scenario bounds the log: no more steps than it has (its validation bounds those
    # by Scenario.kMaxSteps), and exactly the rows a run of that many steps keeps (steps
    # k = 0, log_every, 2 log_every, ... < steps; none without series).
    steps = fields.get("steps")
    if isinstance(steps, int) and not 0 <= steps <= scenario.steps():
        raise _Refused(f"meta log.steps ({steps}) must be within [0, {scenario.steps()}], the "
                       f"scenario's step count (duration {scenario.duration:g} s / dt {scenario.dt:g} s)")
    log_every = getattr(scenario, "log_every", 1)
    if "log_every" in fields and fields["log_every"] != log_every:
        raise _Refused(f"meta log.log_every ({_short(fields['log_every'])}) differs from the "
                       f"scenario's ({log_every})")
    if rows is not None and isinstance(steps, int):
        kept = -(-steps // log_every) if getattr(scenario, "log_series", True) else 0
        if rows != kept:
            keeps = "every step" if log_every == 1 else f"one step in {log_every}"
            raise _Refused(f"the arrays have {rows} rows; a run of {steps} steps keeping {keeps} "
                           f"has {kept}")
    if rows is not None:
        megabytes = sum(expected[n].dtype.itemsize
                        * int(np.prod(expected[n].full_shape(rows), dtype=np.int64))
                        for n in arrays) / 2**20
        if megabytes > max_megabytes:
            raise _Refused(f"the arrays need {megabytes:.6g} MiB, more than max_megabytes "
                           f"({max_megabytes:g} MiB; RunResult.load(path, max_megabytes=...) "
                           "raises the limit)")


def _digest(meta: dict, arrays: dict) -> str:
    """SHA-256 over the meta (without its sha256 entry) and every array's bytes."""
    h = hashlib.sha256()
    body = {k: v for k, v in meta.items() if k != "sha256"}
    h.update(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())
    for name in meta["arrays"]:
        h.update(b"\0" + name.encode() + b"\0")
        h.update(np.ascontiguousarray(arrays[name]).tobytes())
    return h.hexdigest()


def _npy_header(fp, member: str):
    """(shape, fortran_order, dtype, header bytes) of the .npy member open as fp."""
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp, max_header_size=_MAX_NPY_HEADER)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp, max_header_size=_MAX_NPY_HEADER)
    else:
        raise _Refused(f"member {member} is a .npy of version {version}; the format writes 1.0")
    return shape, fortran, dtype, fp.tell()


def _read_member(zf: zipfile.ZipFile, name: str, dtype: np.dtype, shape: tuple,
                 max_bytes: int | None = None) -> np.ndarray:
    """The array in member ``name.npy``, refused unless its header says exactly ``dtype`` and
    ``shape`` (C order) and the member is exactly that long; the data is read only then."""
    member = name + ".npy"
    info = zf.getinfo(member)
    with zf.open(info) as fp:
        file_shape, fortran, file_dtype, header = _npy_header(fp, member)
        if file_dtype != dtype or fortran:
            raise _Refused(f"array {name} is {file_dtype.str}{' (Fortran order)' if fortran else ''}; "
                           f"the format stores {dtype.str} in C order")
        if max_bytes is not None:  # the meta: only its size is fixed in advance
            if len(file_shape) != 1 or file_shape[0] > max_bytes:
                raise _Refused(f"member {member} has shape {file_shape}; the meta is at most "
                               f"{max_bytes} bytes")
            shape = file_shape
        elif tuple(file_shape) != tuple(shape):
            raise _Refused(f"array {name} has shape {tuple(file_shape)}, the meta says {tuple(shape)}")
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if info.file_size != header + nbytes:
            raise _Refused(f"member {member} holds {info.file_size - header} data bytes; its "
                           f"shape {tuple(shape)} needs {nbytes}")
        data = fp.read(nbytes)  # bounded by the checks above; zipfile verifies the CRC
        if len(data) != nbytes or fp.read(1):
            raise _Refused(f"member {member} is truncated")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


def _read_run_file(handle, max_megabytes: float | None):
    """(scenario, SimulationLog state) of an open run file; _Refused or a _DAMAGE error."""
    if max_megabytes is None:
        max_megabytes = _core.Scenario().max_log_megabytes
    try:
        zf = zipfile.ZipFile(handle)
    except zipfile.BadZipFile as exc:
        raise _Refused("not a quadrobust run file: not an .npz (zip) archive, or truncated "
                       f"({exc})") from None
    with zf:
        members = zf.namelist()
        if len(members) != len(set(members)):
            raise _Refused("the archive names a member twice")
        if "meta.npy" not in members:
            raise _Refused("not a quadrobust run file (no 'meta' member; members: "
                           + ", ".join(m.removesuffix(".npy") for m in members[:8]) + ")")
        raw = _read_member(zf, "meta", np.dtype(np.uint8), (), max_bytes=_MAX_META_BYTES)
        try:
            meta = json.loads(raw.tobytes().decode())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise _Refused(f"the meta is not JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise _Refused(f"the meta ({_short(meta)}) must be a JSON object")
        fmt = meta.get("format")
        if fmt in _OLD_FORMATS:
            raise _Refused(
                f"written by an older quadrobust (format {fmt}), which stored the scenario as a "
                "pickle; this version loads no pickles (unpickling runs whatever the file says). "
                "Re-save it: if you trust the file, scenario = pickle.loads(numpy.load(path)"
                "['scenario'].tobytes()), then quadrobust.run(scenario).save(path) (same seed, "
                "same numbers)")
        if fmt != FORMAT:
            raise _Refused(f"not a quadrobust run file (format {_short(fmt)}; this version reads {FORMAT})")
        if sorted(meta) != sorted(_META_KEYS):
            missing = [k for k in _META_KEYS if k not in meta]
            extra = [k for k in meta if k not in _META_KEYS]
            raise _Refused(f"meta entries must be {', '.join(_META_KEYS)}"
                           + (f"; missing {', '.join(missing)}" if missing else "")
                           + (f"; unknown {', '.join(map(str, extra))}" if extra else ""))
        try:
            scenario = scenario_io.scenario_from_document(meta["scenario"])
        except ValueError as exc:
            raise _Refused(f"the scenario does not load: {exc}") from None
        _check_against_format(meta, scenario, max_megabytes)
        expected = {f"{k}.npy" for k in meta["arrays"]} | {"meta.npy"}
        unexpected = [m for m in members if m not in expected]
        if unexpected:
            raise _Refused(f"unexpected member {unexpected[0]!r} (the meta lists "
                           + ", ".join(meta["arrays"]) + ")")
        arrays = {}
        log_format = _log_format()
        for name, spec in meta["arrays"].items():
            if f"{name}.npy" not in members:
                raise _Refused(f"the array {name} listed in the meta is missing")
            arrays[name] = _read_member(zf, name, log_format[name].dtype, tuple(spec["shape"]))
        if not isinstance(meta["sha256"], str) or meta["sha256"] != _digest(meta, arrays):
            raise _Refused("checksum mismatch: the arrays or the meta differ from what was saved "
                           "(the file is damaged or was edited)")
    state = {}
    for name, example in log_format.items():
        if name in arrays:
            state[name] = arrays[name]
        elif name in _LATER_ARRAYS:  # a file saved before these series existed
            state[name] = np.full(arrays["time"].shape, np.nan, dtype=example.dtype)
        else:
            value = meta["log"][name]
            state[name] = float(value) if isinstance(example, float) else value
    return scenario, state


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
