"""Real flight logs through the chapter 6 estimator (EKF + KF cascade).

The check of the cascade on data the simulator did not make: PX4 flight logs
(``.ulg`` files read with :func:`load_ulog`, which needs pyulog, ``pip install
quadrobust[ulog]``; or ``.npz`` extracts with a JSON sidecar, see
``quadrobust/data/README.md``, read with :func:`load_px4_log`) are replayed
through :func:`quadrobust.replay_flight_log` (one C++ call, GIL released) and the
roll/pitch and gyro bias are compared with PX4's own EKF2 estimate. EKF2 is an
estimate too, not ground truth.

Frames. PX4 logs body vectors in FRD (x forward, y right, z down) and the world in
NED; quadrobust uses body FLU (z up, the thrust axis) and a Z-up world (here NWU:
x north, y west, z up). Both changes are the rotation D = diag(1, -1, -1) (pi about
x), so body vectors map as v_FLU = D v_FRD (flip y and z: at rest the accelerometer
reads (0, 0, -g) in FRD and (0, 0, +g) in FLU) and rotations as R_ours = D R_px4 D.
With ZYX Euler angles R = Rz(psi) Ry(theta) Rx(phi), D Rx(phi) D = Rx(phi),
D Ry(theta) D = Ry(-theta), D Rz(psi) D = Rz(-psi), so
``roll -> roll, pitch -> -pitch, yaw -> -yaw``; a magnetic declination (east
positive in NED) becomes -declination about our +Z. :func:`euler_px4_to_ours` and
the tests check this on the log's own quaternions.

Replay parameters (:func:`px4_replay_params`) are set once, on physical grounds,
from the log's EKF2 parameters and its IMU data; they are not fitted to the
reference, which is used only for scoring in :func:`compare_to_reference`.

Beside the thesis cascade, :func:`replay_extended` runs the optional bias-augmented
EKF (:class:`quadrobust.BiasAugmentedEkf`: attitude, velocity, position, gyro and
accelerometer biases) aided by the log's ``vehicle_local_position``, with parameters
from the log's EKF2 settings (:func:`px4_extended_params`); :func:`accel_bias_comparison`
scores its accelerometer bias against EKF2's. It is meant for flights with position or
velocity aiding (vision or GNSS) and gentle manoeuvres; the horizontal accelerometer
bias becomes observable only as the attitude (above all the heading) changes.

The package ships one real flight (a PX4 v6C quadrotor, MIT licence; origin in
``quadrobust/data/README.md``): ``load_px4_log(sample_log_path())`` works from an
installed wheel as from the source tree. :func:`write_replay_report` (the
``quadrobust replay LOG --out DIR`` command) replays a log and writes a report with
figures against EKF2.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _core

__all__ = [
    "FlightLog",
    "ReplayResult",
    "SAMPLE_LOG",
    "sample_log_path",
    "load_px4_log",
    "load_ulog",
    "load_flight_log",
    "ULOG_TOPICS",
    "rate_comparison",
    "write_replay_report",
    "px4_replay_params",
    "replay",
    "px4_extended_params",
    "AidedReplayResult",
    "replay_extended",
    "accel_bias_comparison",
    "compare_to_reference",
    "frd_to_flu",
    "euler_px4_to_ours",
    "euler_ours_to_px4",
    "quaternion_to_euler",
]

#: D = diag(1, -1, -1): FRD <-> FLU body vectors and NED <-> NWU world vectors.
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])

#: EKF2's filter update period [s] (EKF2_PREDICT_US default 10 ms): the interval its
#: per-step noise parameters (EKF2_GYR_NOISE, EKF2_GYR_B_NOISE) refer to.
EKF2_PERIOD = 0.01

#: Seconds before take-off left out of the rest window (the motors spin up).
REST_MARGIN = 0.5

#: File name of the flight log shipped with the package (:func:`sample_log_path`).
SAMPLE_LOG = "battery_brownout_v6c.npz"


def sample_log_path() -> Path:
    """Path of the real PX4 flight shipped in the package (``quadrobust/data``).

    ``battery_brownout_v6c.npz`` with its JSON sidecar: a PX4 v6C quadrotor flight with
    heavy vibration and a disturbed magnetometer (MIT; origin, licence and arrays in
    ``quadrobust/data/README.md``). Use it as ``load_px4_log(sample_log_path())``.

    Returns
    -------
    pathlib.Path
        The ``.npz`` file (the ``.json`` sidecar is next to it).

    Raises
    ------
    FileNotFoundError
        If the installation lacks the data files.
    """
    # resolve(): in the development layout this module is a link into python/quadrobust,
    # next to which the data directory is
    path = Path(__file__).resolve().parent / "data" / SAMPLE_LOG
    if not path.is_file():
        raise FileNotFoundError(f"the sample flight log is not installed at {path} "
                                "(the package data quadrobust/data is missing)")
    return path


def frd_to_flu(v) -> np.ndarray:
    """Body FRD (or world NED) vectors to FLU (NWU): flip y and z. Works on (..., 3)."""
    v = np.asarray(v, dtype=float)
    return v * np.array([1.0, -1.0, -1.0])


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def euler_px4_to_ours(euler) -> np.ndarray:
    """PX4 (FRD body, NED world) ZYX Euler angles to ours: (roll, -pitch, -yaw). (..., 3)."""
    e = np.array(euler, dtype=float, copy=True)
    e[..., 1] *= -1.0
    e[..., 2] = _wrap(-e[..., 2])
    return e


def euler_ours_to_px4(euler) -> np.ndarray:
    """Our ZYX Euler angles to PX4's (FRD body, NED world); the map is its own inverse."""
    return euler_px4_to_ours(euler)


def quaternion_to_euler(q) -> np.ndarray:
    """ZYX (roll, pitch, yaw) [rad] of Hamilton quaternions (w, x, y, z), shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


@dataclass
class FlightLog:
    """One recorded flight: the ``.npz`` arrays (PX4 frames, as stored) and the sidecar.

    Attributes
    ----------
    arrays : dict of numpy.ndarray
        Every array of the ``.npz`` (``t_imu``, ``gyro``, ``accel``, ``t_mag``, ``mag``,
        ``t_att``, ``euler_ref``, ``q_ref``, ``t_bias``, ``gyro_bias_ref``,
        ``flying_intervals``, ...), body FRD / world NED, SI units, gauss.
    meta : dict
        The JSON sidecar (source, licence, EKF2 parameters, notes), empty if absent.
    path : pathlib.Path or None
        Where it was read from.
    """

    arrays: dict
    meta: dict = field(default_factory=dict)
    path: Path | None = None

    def __getattr__(self, name):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def __contains__(self, name):
        return name in self.arrays

    @property
    def takeoff_time(self) -> float | None:
        """Start of the first flying interval [s], or None."""
        fi = self.arrays.get("flying_intervals")
        if fi is None or np.size(fi) == 0:
            return None
        return float(np.asarray(fi).reshape(-1, 2)[0, 0])


def load_px4_log(path) -> FlightLog:
    """Read a PX4 log extract (``.npz``) and its JSON sidecar (same name, ``.json``).

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file (the ``.json`` next to it is read when present). For a PX4
        ``.ulg`` use :func:`load_ulog` (or :func:`load_flight_log`, which picks by suffix).

    Returns
    -------
    FlightLog

    Raises
    ------
    ValueError
        If the file is not a readable ``.npz`` or lacks ``t_imu``, ``gyro`` or ``accel``.
    FileNotFoundError
        If ``path`` does not exist.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except FileNotFoundError:
        raise
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as err:
        # np.load's own messages do not name the file (and speak of pickles for any
        # file that is not an .npy/.npz)
        raise ValueError(f"{path}: not a readable .npz flight log ({type(err).__name__}: "
                         f"{' '.join(str(err).split())})") from err
    for required in ("t_imu", "gyro", "accel"):
        if required not in arrays:
            raise ValueError(f"{path}: the log has no '{required}' array")
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text()) if sidecar.exists() else {}
    return FlightLog(arrays=arrays, meta=meta, path=path)


# ---- reading PX4 .ulg files directly (pyulog) ----

#: Topics :func:`load_ulog` reads, and the arrays each one gives (``FlightLog.arrays``).
ULOG_TOPICS = {
    "sensor_combined": ("t_imu", "gyro", "accel", "gyro_integral_dt", "accel_integral_dt"),
    "vehicle_magnetometer": ("t_mag", "mag"),
    "vehicle_attitude": ("t_att", "q_ref", "euler_ref"),
    "vehicle_angular_velocity": ("t_rate", "rate_ref", "ang_accel_ref"),
    "estimator_sensor_bias": ("t_bias", "gyro_bias_ref", "accel_bias_ref"),
    "vehicle_local_position": ("t_pos", "pos_ned", "vel_ned", "pos_valid"),
    "vehicle_status": ("t_status", "armed", "nav_state"),
    "vehicle_land_detected": ("t_land", "landed"),
    "actuator_motors": ("t_motors", "motor_control"),
    "actuator_outputs": ("t_outputs", "outputs"),
    "esc_status": ("t_esc", "esc_rpm"),
}

#: Parameter name prefixes copied into ``FlightLog.meta["params"]`` by :func:`load_ulog`.
ULOG_PARAM_PREFIXES = ("EKF2_", "IMU_", "SENS_BOARD_", "CAL_MAG", "CA_AIRFRAME", "CA_ROTOR_COUNT",
                       "MAV_TYPE", "SYS_AUTOSTART", "SYS_HITL", "SDLOG_PROFILE")

#: ``vehicle_status.arming_state`` of an armed vehicle (PX4 ARMING_STATE_ARMED).
PX4_ARMING_STATE_ARMED = 2

#: ULog message header: uint16 payload size, uint8 type (the ULog file format).
_ULOG_HEADER_BYTES = 16
_ULOG_MSG_HEADER_BYTES = 3


def _ulog_truncation(path: Path, raw: bytes | None = None) -> str | None:
    """Why the file ends inside a message (a cut-off write), or None if it ends cleanly.

    Walks the message headers from the end of the 16-byte file header; pyulog stops
    quietly at a partial last message, so a cut file would otherwise read as complete.
    A cut exactly on a message boundary cannot be told from a normal end.
    """
    raw = path.read_bytes() if raw is None else raw
    offset = _ULOG_HEADER_BYTES
    size = len(raw)
    while offset + _ULOG_MSG_HEADER_BYTES <= size:
        payload = int.from_bytes(raw[offset:offset + 2], "little")
        offset += _ULOG_MSG_HEADER_BYTES + payload
    if offset != size:
        return (f"the file ends inside a ULog message ({size} bytes; the last message "
                f"needs {offset - size} more)")
    return None


def _ulog_time(values, t0_us: int) -> np.ndarray:
    # uint64 microseconds; samples taken before the log start (timestamp_sample < t0)
    # must come out negative, not wrap around
    return (np.asarray(values).astype(np.int64) - np.int64(t0_us)) / 1e6


def _ulog_vector(data: Mapping, name: str, count: int = 3, field: str = "") -> np.ndarray:
    """(N, count) of the flattened array fields ``name[i]`` (``name[i].field`` for structs)."""
    n = len(data["timestamp"])
    columns = [np.asarray(data[f"{name}[{i}]{field}"], dtype=float) for i in range(count)]
    return np.stack(columns, axis=1) if columns else np.zeros((n, 0))


def _esc_arrays(data: Mapping, t0_us: int) -> tuple[np.ndarray, np.ndarray]:
    """``esc_status``: times and (N, esc_count) RPM of the ESCs that report (max esc_count)."""
    count = int(np.max(data["esc_count"])) if "esc_count" in data and len(data["esc_count"]) else 0
    count = min(count, sum(1 for k in data if k.startswith("esc[") and k.endswith("].esc_rpm")))
    return _ulog_time(data["timestamp"], t0_us), _ulog_vector(data, "esc", count, ".esc_rpm")


def _ulog_sample_time(data: Mapping, t0_us: int) -> np.ndarray:
    """``timestamp_sample`` (when the measurement was taken) where the topic has it."""
    key = "timestamp_sample" if "timestamp_sample" in data else "timestamp"
    return _ulog_time(data[key], t0_us)


def _hold_intervals(t_status, armed, t_land, landed, t_end: float) -> np.ndarray:
    """[start, end) intervals where armed AND not landed, each series held between samples.

    Before its first sample a vehicle counts as disarmed and landed; an interval still
    open at the log's last timestamp ends there.
    """
    events = np.unique(np.concatenate([np.asarray(t_status, float), np.asarray(t_land, float)]))
    intervals, start = [], None
    for t in events:
        i = int(np.searchsorted(t_status, t, side="right")) - 1
        j = int(np.searchsorted(t_land, t, side="right")) - 1
        flying = i >= 0 and bool(armed[i]) and not (j < 0 or bool(landed[j]))
        if flying and start is None:
            start = float(t)
        elif not flying and start is not None:
            intervals.append((start, float(t)))
            start = None
    if start is not None:
        intervals.append((start, float(max(t_end, start))))
    return np.asarray(intervals, dtype=float).reshape(-1, 2)


def load_ulog(path, strict: bool = True) -> FlightLog:
    """Read a PX4 ``.ulg`` log into the same :class:`FlightLog` as :func:`load_px4_log`.

    Needs pyulog (``pip install quadrobust[ulog]``). The arrays are those of the ``.npz``
    layout (``quadrobust/data/README.md``), in PX4's frames (body FRD, world NED) and SI
    units, times in seconds since the log start (``t0_us``), each topic timed by its
    ``timestamp_sample`` (the IMU sample the value belongs to) where it has one:

    - ``sensor_combined`` (required): ``t_imu`` (its ``timestamp``, the gyro sample
      time), ``gyro`` [rad/s], ``accel`` [m/s^2, specific force], ``gyro_integral_dt``
      and ``accel_integral_dt`` (logged in microseconds, here seconds);
    - ``vehicle_magnetometer``: ``t_mag``, ``mag`` [gauss] (calibrated by PX4);
    - ``vehicle_attitude``: ``t_att``, ``q_ref`` (w, x, y, z; FRD to NED; normalised,
      it is logged in float32) and
      ``euler_ref`` (its ZYX roll, pitch, yaw, :func:`quaternion_to_euler`);
    - ``vehicle_angular_velocity``: ``t_rate``, ``rate_ref``, ``ang_accel_ref``;
    - ``estimator_sensor_bias`` of the primary EKF2 instance (the most frequent
      ``estimator_selector_status.primary_instance``, else instance 0): ``t_bias``,
      ``gyro_bias_ref``, ``accel_bias_ref``;
    - ``vehicle_local_position``: ``t_pos``, ``pos_ned``, ``vel_ned``, ``pos_valid``
      (xy_valid, z_valid, v_xy_valid, v_z_valid as uint8);
    - ``vehicle_status``: ``t_status``, ``armed`` (arming_state == 2), ``nav_state``;
    - ``vehicle_land_detected``: ``t_land``, ``landed``;
    - ``flying_intervals`` [s, [start, end)]: armed and not landed, both held between
      samples (needs the two topics above);
    - when logged: ``actuator_motors`` (``t_motors``, ``motor_control``: normalised
      commands of the first ``CA_ROTOR_COUNT`` motors, default 4),
      ``actuator_outputs`` instance 0 (``t_outputs``, ``outputs``: the first
      ``noutputs`` outputs, PWM/DShot units) and ``esc_status`` (``t_esc``,
      ``esc_rpm``).

    Topics other than ``sensor_combined`` are optional: a missing one leaves its arrays
    out and is named in ``meta["missing_topics"]`` (a log without
    ``vehicle_magnetometer`` then replays with gyro-only yaw; the raw ``sensor_mag``
    is not read). ``meta`` holds ``params`` (EKF2_*, IMU_*, SENS_BOARD_*, CAL_MAG*,
    ...), ``t0_us``, ``duration_s``, ``hardware`` (``ver_hw``, ...), ``source``
    (file, size, SHA-256), ``ekf2_primary_instance``, ``dropouts`` and
    ``attitude_time_key``, so :func:`px4_replay_params` and :func:`replay` work on it
    unchanged.

    Parameters
    ----------
    path : str or path-like
        The ``.ulg`` file.
    strict : bool
        Refuse a damaged file (True, the default): one that ends inside a message
        (a cut-off write) or where pyulog had to skip corrupt bytes. With False the
        readable part is returned and ``meta["damaged"]`` says what was wrong.

    Returns
    -------
    FlightLog

    Raises
    ------
    ValueError
        If the file is not a ULog file, is damaged (``strict``), or has no
        ``sensor_combined`` data.
    FileNotFoundError
        If ``path`` does not exist.
    ImportError
        If pyulog is not installed.
    """
    import hashlib
    import io
    import warnings

    try:
        from pyulog import ULog
    except ImportError as err:  # pragma: no cover - exercised only without the extra
        raise ImportError("load_ulog needs pyulog: pip install 'quadrobust[ulog]'") from err
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    raw = path.read_bytes()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # from memory: pyulog leaves a file it opened itself unclosed when it raises
            ulog = ULog(io.BytesIO(raw))
    except Exception as err:  # pyulog raises ULogException, OSError, struct.error, ...
        raise ValueError(f"{path}: not a readable PX4 ULog file ({type(err).__name__}: "
                         f"{' '.join(str(err).split()) or 'no detail'})") from err
    damaged = []
    if ulog.file_corruption:
        damaged.append("corrupt bytes inside the data section (pyulog skipped them)")
    cut = _ulog_truncation(path, raw)
    if cut:
        damaged.append(cut)
    if damaged and strict:
        raise ValueError(f"{path}: damaged ULog file: {'; '.join(damaged)}; "
                         "load_ulog(path, strict=False) reads the readable part")

    t0 = int(ulog.start_timestamp)
    topics = {}
    for d in ulog.data_list:
        topics.setdefault(d.name, {})[d.multi_id] = d.data
    params = dict(ulog.initial_parameters)

    def topic(name, instance=0):
        inst = topics.get(name, {})
        if not inst:
            return None
        return inst.get(instance, inst[min(inst)])

    sc = topic("sensor_combined")
    if sc is None or len(sc["timestamp"]) == 0:
        raise ValueError(f"{path}: the log has no 'sensor_combined' topic (the IMU data "
                         "load_ulog needs); was it logged (SDLOG_PROFILE)?")
    arrays: dict = {
        "t_imu": _ulog_time(sc["timestamp"], t0),
        "gyro": _ulog_vector(sc, "gyro_rad"),
        "accel": _ulog_vector(sc, "accelerometer_m_s2"),
        "gyro_integral_dt": np.asarray(sc["gyro_integral_dt"], dtype=float) * 1e-6,
        "accel_integral_dt": np.asarray(sc["accelerometer_integral_dt"], dtype=float) * 1e-6,
    }
    missing = []

    d = topic("vehicle_magnetometer")
    if d is not None:
        arrays["t_mag"] = _ulog_sample_time(d, t0)
        arrays["mag"] = _ulog_vector(d, "magnetometer_ga")
    else:
        missing.append("vehicle_magnetometer")
    d = topic("vehicle_attitude")
    if d is not None:
        arrays["t_att"] = _ulog_sample_time(d, t0)
        q = _ulog_vector(d, "q", 4)
        # logged in float32, |q| off 1 by up to ~1e-7: normalised, as the .npz extract did
        arrays["q_ref"] = q / np.linalg.norm(q, axis=1, keepdims=True)
        arrays["euler_ref"] = quaternion_to_euler(arrays["q_ref"])
    else:
        missing.append("vehicle_attitude")
    d = topic("vehicle_angular_velocity")
    if d is not None:
        arrays["t_rate"] = _ulog_sample_time(d, t0)
        arrays["rate_ref"] = _ulog_vector(d, "xyz")
        arrays["ang_accel_ref"] = _ulog_vector(d, "xyz_derivative")
    else:
        missing.append("vehicle_angular_velocity")
    primary = 0
    sel = topic("estimator_selector_status")
    if sel is not None and len(sel["primary_instance"]):
        values, counts = np.unique(np.asarray(sel["primary_instance"]), return_counts=True)
        primary = int(values[np.argmax(counts)])
    d = topic("estimator_sensor_bias", primary)
    if d is not None:
        arrays["t_bias"] = _ulog_sample_time(d, t0)
        arrays["gyro_bias_ref"] = _ulog_vector(d, "gyro_bias")
        arrays["accel_bias_ref"] = _ulog_vector(d, "accel_bias")
    else:
        missing.append("estimator_sensor_bias")
    d = topic("vehicle_local_position")
    if d is not None:
        arrays["t_pos"] = _ulog_sample_time(d, t0)
        arrays["pos_ned"] = np.stack([np.asarray(d[k], dtype=float) for k in "xyz"], axis=1)
        arrays["vel_ned"] = np.stack([np.asarray(d[k], dtype=float) for k in ("vx", "vy", "vz")], axis=1)
        arrays["pos_valid"] = np.stack([np.asarray(d[k]).astype(np.uint8) for k in
                                        ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid")], axis=1)
    else:
        missing.append("vehicle_local_position")
    d = topic("vehicle_status")
    if d is not None:
        arrays["t_status"] = _ulog_time(d["timestamp"], t0)
        arrays["armed"] = (np.asarray(d["arming_state"]) == PX4_ARMING_STATE_ARMED).astype(np.uint8)
        arrays["nav_state"] = np.asarray(d["nav_state"]).astype(np.uint8)
    else:
        missing.append("vehicle_status")
    d = topic("vehicle_land_detected")
    if d is not None:
        arrays["t_land"] = _ulog_time(d["timestamp"], t0)
        arrays["landed"] = np.asarray(d["landed"]).astype(np.uint8)
    else:
        missing.append("vehicle_land_detected")
    t_end = (int(ulog.last_timestamp) - t0) / 1e6
    if "t_status" in arrays and "t_land" in arrays:
        arrays["flying_intervals"] = _hold_intervals(arrays["t_status"], arrays["armed"],
                                                     arrays["t_land"], arrays["landed"], t_end)
    d = topic("actuator_motors")
    if d is not None:
        rotors = int(params.get("CA_ROTOR_COUNT") or 4)
        rotors = min(rotors, sum(1 for k in d if k.startswith("control[")))
        arrays["t_motors"] = _ulog_sample_time(d, t0)
        arrays["motor_control"] = _ulog_vector(d, "control", rotors)
    else:
        missing.append("actuator_motors")
    d = topic("actuator_outputs")
    if d is not None:
        count = int(np.max(d["noutputs"])) if len(d["noutputs"]) else 0
        count = min(count, sum(1 for k in d if k.startswith("output[")))
        arrays["t_outputs"] = _ulog_time(d["timestamp"], t0)
        arrays["outputs"] = _ulog_vector(d, "output", count)
    else:
        missing.append("actuator_outputs")
    d = topic("esc_status")
    if d is not None:
        arrays["t_esc"], arrays["esc_rpm"] = _esc_arrays(d, t0)
    else:
        missing.append("esc_status")

    info = ulog.msg_info_dict
    meta = {
        "source": {"file": path.name, "size_bytes": len(raw),
                   "sha256": hashlib.sha256(raw).hexdigest(), "reader": "quadrobust.load_ulog"},
        "hardware": {k: info.get(k) for k in ("sys_name", "ver_hw", "ver_hw_subtype",
                                              "sys_os_name", "ver_sw", "ver_sw_release")},
        "params": {k: v for k, v in params.items() if k.startswith(ULOG_PARAM_PREFIXES)},
        "t0_us": t0,
        "duration_s": t_end,
        "ekf2_primary_instance": primary,
        "attitude_time_key": "timestamp_sample",
        "missing_topics": missing,
        "dropouts": len(ulog.dropouts),
        "flying_intervals_s": np.asarray(arrays.get("flying_intervals", np.zeros((0, 2)))).tolist(),
    }
    if damaged:
        meta["damaged"] = damaged
    return FlightLog(arrays=arrays, meta=meta, path=path)


def load_flight_log(path, **kwargs) -> FlightLog:
    """:func:`load_ulog` for a ``.ulg`` file, :func:`load_px4_log` for anything else (``.npz``).

    Parameters
    ----------
    path : str or path-like
    **kwargs
        Passed to :func:`load_ulog` (``strict``).

    Returns
    -------
    FlightLog
    """
    path = Path(path)
    if path.suffix.lower() == ".ulg":
        return load_ulog(path, **kwargs)
    return load_px4_log(path)


def _ekf2_param(meta: Mapping, name: str, default: float) -> float:
    value = (meta or {}).get("params", {}).get(name)
    return float(default if value is None else value)


def px4_replay_params(log: FlightLog | None = None) -> "_core.CascadeEstimatorParams":
    """Cascade parameters for a PX4 log, chosen on physical grounds (not fitted).

    - gyro white noise: EKF2_GYR_NOISE [rad/s] is the per-step std at EKF2's 10 ms
      update, i.e. a density EKF2_GYR_NOISE * sqrt(0.01 s) (0.015 -> 1.5e-3
      rad/s/sqrt(Hz); the log's gyro at rest with motors idling measures 0.7-2.2e-3);
    - gyro bias random walk: EKF2_GYR_B_NOISE * sqrt(0.01 s) (1e-3 -> 1e-4 rad/s^2/sqrt(Hz));
    - accelerometer: set realistically high, to the log's own in-flight scatter: the RMS
      over x and y of the raw accelerometer's standard deviation inside
      ``flying_intervals`` (IMU data only; 1.70 m/s^2 on the sample log of
      :func:`sample_log_path`; 1.0 m/s^2 if the log has no flying interval). Rotor vibration dominates it (90 % of the power
      above 80 Hz); a first-order low-pass leaves the low-frequency noise density, and so
      the white-noise-equivalent per-sample std, unchanged, so the raw scatter is the
      right weight also for the filtered signal, and it leaves room for the vehicle's own
      acceleration, which the gravity model does not know. Tilt-correction time constant
      about (1.7 / 9.81) sqrt(0.0045) / 1.5e-3 = 7.8 s;
    - accelerometer low-pass 5 Hz: far below the 80-110 Hz band of the vibration
      (attenuated 16-22x), far above the < 1 Hz tilt information; 32 ms of delay against
      a correction time constant of seconds; the 10 % norm gate then sees the filtered norm;
    - heading: std EKF2_MAG_NOISE / B_h (0.05 G on the ~0.27 G horizontal field of the
      first sample: ~0.19 rad); norm gate 15 % (calibration residuals, temperature) and
      inclination gate 5 deg against the first sample (taken before take-off, motors
      idling). The inclination of a clean field only scatters by the tilt error (< 1 deg)
      and the sensor noise (a few mG on 0.28 G, < 1 deg), so 5 deg is 3-5 sigma of a clean
      sample; the field is disturbed in flight, the gates are meant to reject it and yaw
      then comes from the gyro;
    - initial std: angles 0.02 rad (tilt from the averaged rest accelerometer is good to
      its bias, ~0.5 deg), bias 2e-3 rad/s (the rest-window gyro mean of ~800 samples has
      a std of 0.033 / sqrt(800) = 1.2e-3 on the noisiest axis);
    - rate KF: per-sample gyro std = density / sqrt(median dt) (0.022 rad/s at 4.5 ms)
      and the same 20 Hz natural frequency as the simulator defaults
      (jerk density = (2 pi 20)^2 * density).

    Parameters
    ----------
    log : FlightLog, optional
        Supplies the EKF2 parameters, the IMU interval and the first mag sample; the
        PX4 defaults and a 4.5 ms interval are used when absent.

    Returns
    -------
    CascadeEstimatorParams
    """
    meta = log.meta if log is not None else {}
    gyro_density = _ekf2_param(meta, "EKF2_GYR_NOISE", 0.015) * math.sqrt(EKF2_PERIOD)
    bias_density = _ekf2_param(meta, "EKF2_GYR_B_NOISE", 0.001) * math.sqrt(EKF2_PERIOD)
    mag_noise = _ekf2_param(meta, "EKF2_MAG_NOISE", 0.05)
    declination_ned = math.radians(_ekf2_param(meta, "EKF2_MAG_DECL", 0.0))
    dt = 0.0045
    horizontal_field = 0.27
    accel_std = 1.0
    if log is not None:
        t = np.asarray(log.t_imu, dtype=float)
        dt = float(np.median(np.diff(t)))
        if "flying_intervals" in log and np.size(log.flying_intervals):
            flying = _flying_mask(t, log.flying_intervals)
            if flying.sum() > 100:
                a = np.asarray(log.accel, dtype=float)[flying]
                accel_std = float(np.sqrt(0.5 * (a[:, 0].var() + a[:, 1].var())))
        if "mag" in log and len(log.mag):
            m0 = frd_to_flu(np.asarray(log.mag[0], dtype=float))
            horizontal_field = max(float(np.hypot(m0[0], m0[1])), 0.05)

    ekf = _core.AttitudeEkfParams(
        gyro_noise_density=gyro_density,
        gyro_bias_random_walk=bias_density,
        accel_noise_std=accel_std,
        yaw_noise_std=min(mag_noise / horizontal_field, 1.0),
        initial_angle_std=0.02,
        initial_bias_std=2e-3,
        gravity=9.80665,
        accel_gate=0.1,
        accel_gate_mode="skip",
        accel_lowpass_cutoff=5.0,
        use_magnetometer=True,
        mag_norm_gate=0.15,
        mag_dip_gate=math.radians(5.0),
        mag_norm_reference=0.0,
        mag_reference_samples=1,
        mag_declination=-declination_ned,
    )
    rate = _core.RateKalmanFilterParams(
        jerk_noise_density=(2.0 * math.pi * 20.0) ** 2 * gyro_density,
        measurement_noise_std=gyro_density / math.sqrt(dt),
    )
    return _core.CascadeEstimatorParams(ekf=ekf, rate=rate, gravity=9.80665)


class _Px4Views:
    """What both replays' results show in PX4's frames (their ``euler`` and ``gyro_bias``
    are ours: FLU body, NWU world)."""

    @property
    def euler_px4(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw [rad] in PX4's convention (FRD body, NED world)."""
        return euler_ours_to_px4(self.euler)

    @property
    def gyro_bias_px4(self) -> np.ndarray:
        """(N, 3) gyro bias [rad/s] in body FRD."""
        return frd_to_flu(self.gyro_bias)


@dataclass
class ReplayResult(_Px4Views):
    """Per-IMU-sample estimates of a replayed log, in our frames (body FLU, world Z up).

    The ``*_px4`` properties give the same estimates in PX4's convention (FRD body, NED
    world) for comparison with the log's reference.
    """

    time: np.ndarray                      #: (N,) [s]
    euler: np.ndarray                     #: (N, 3) [rad] roll, pitch, yaw (ours)
    gyro_bias: np.ndarray                 #: (N, 3) [rad/s] body FLU
    body_rates: np.ndarray                #: (N, 3) [rad/s] KF Omega, body FLU
    body_angular_acceleration: np.ndarray  #: (N, 3) [rad/s^2] KF alpha, body FLU
    euler_rates: np.ndarray               #: (N, 3) [rad/s]
    euler_accelerations: np.ndarray       #: (N, 3) [rad/s^2]
    ekf_covariance_diagonal: np.ndarray   #: (N, 6)
    rate_covariance_diagonal: np.ndarray  #: (N, 6)
    mag_used: np.ndarray                  #: (M,) 1 fused, 0 rejected, -1 after the last IMU sample
    counters: dict                        #: accel/mag updates used, skipped, rejected, references
    initial_euler: np.ndarray             #: (3,) [rad] the start used (ours)
    initial_gyro_bias: np.ndarray         #: (3,) [rad/s] the start used (FLU)
    input_frame: str = "FRD"              #: frame of the arrays that were replayed
    params: Any = None                    #: the CascadeEstimatorParams used

    @property
    def body_rates_px4(self) -> np.ndarray:
        """(N, 3) KF body rates [rad/s] in body FRD."""
        return frd_to_flu(self.body_rates)

    @property
    def body_angular_acceleration_px4(self) -> np.ndarray:
        """(N, 3) KF angular acceleration [rad/s^2] in body FRD."""
        return frd_to_flu(self.body_angular_acceleration)

    def to_dataframe(self):
        """One row per IMU sample, columns with units (our frames).

        Returns
        -------
        pandas.DataFrame
            ``time_s``, ``roll_rad``/``pitch_rad``/``yaw_rad``, ``bias_x_rad_s``..,
            ``p_rad_s``.., ``pdot_rad_s2``.., ``phidot_rad_s``.., ``phiddot_rad_s2``..,
            ``P_roll``.. (EKF diagonal) and ``P_p``.. (rate KF diagonal).
        """
        import pandas as pd

        cols = {"time_s": self.time}
        groups = [
            ("euler", ("roll_rad", "pitch_rad", "yaw_rad")),
            ("gyro_bias", ("bias_x_rad_s", "bias_y_rad_s", "bias_z_rad_s")),
            ("body_rates", ("p_rad_s", "q_rad_s", "r_rad_s")),
            ("body_angular_acceleration", ("pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2")),
            ("euler_rates", ("phidot_rad_s", "thetadot_rad_s", "psidot_rad_s")),
            ("euler_accelerations", ("phiddot_rad_s2", "thetaddot_rad_s2", "psiddot_rad_s2")),
            ("ekf_covariance_diagonal", ("P_roll", "P_pitch", "P_yaw", "P_bx", "P_by", "P_bz")),
            ("rate_covariance_diagonal", ("P_p", "P_q", "P_r", "P_pdot", "P_qdot", "P_rdot")),
        ]
        for name, labels in groups:
            values = getattr(self, name)
            for i, label in enumerate(labels):
                cols[label] = values[:, i]
        return pd.DataFrame(cols)


def _as_log(log_or_arrays) -> FlightLog:
    if isinstance(log_or_arrays, FlightLog):
        return log_or_arrays
    if isinstance(log_or_arrays, (str, Path)):
        return load_flight_log(log_or_arrays)
    if isinstance(log_or_arrays, Mapping):
        arrays = {k: np.asarray(v) for k, v in log_or_arrays.items()}
        if "t" in arrays and "t_imu" not in arrays:
            arrays["t_imu"] = arrays.pop("t")
        for required in ("t_imu", "gyro", "accel"):
            if required not in arrays:
                raise ValueError(f"replay: the arrays have no '{required}' (or 't') entry")
        return FlightLog(arrays=arrays)
    raise TypeError("replay: expected a FlightLog, a path to an .npz or .ulg, or a dict of arrays, "
                    f"not {type(log_or_arrays).__name__}")


def _rest_window(t: np.ndarray, takeoff: float | None, margin: float) -> np.ndarray | None:
    if takeoff is None:
        return None
    mask = t < takeoff - margin
    return mask if mask.sum() >= 50 else None


def _initial_attitude(log, t, gyro, accel, t_mag, mag, frame, initial_yaw, rest_margin, declination):
    """Start of a replay: roll/pitch (and the gyro bias) from the rest window, yaw as asked."""
    initial_euler = initial_bias = None
    rest = _rest_window(t, log.takeoff_time, rest_margin)
    if rest is not None:
        initial_euler = np.array(_core.euler_from_gravity(accel[rest].mean(axis=0)))
        initial_bias = gyro[rest].mean(axis=0)
    elif len(t):
        initial_euler = np.array(_core.euler_from_gravity(accel[0]))
    if initial_euler is not None:
        if initial_yaw == "reference":
            if "euler_ref" not in log:
                raise ValueError("replay: initial_yaw='reference' needs the log's euler_ref")
            ref0 = np.asarray(log.euler_ref[0], dtype=float)
            initial_euler[2] = (euler_px4_to_ours(ref0) if frame == "FRD" else ref0)[2]
        elif len(t_mag):
            initial_euler[2] = _core.heading_from_magnetometer(mag[0], initial_euler[0], initial_euler[1],
                                                               declination)
        else:
            initial_euler[2] = 0.0
    return initial_euler, initial_bias


def replay(log_or_arrays, params=None, frame: str = "FRD", initial_yaw: str = "mag",
           rest_margin: float = REST_MARGIN) -> ReplayResult:
    """Replay a recorded IMU log through the :class:`CascadeEstimator` (one C++ call).

    Parameters
    ----------
    log_or_arrays : FlightLog, path or dict
        A log from :func:`load_px4_log` or :func:`load_ulog`, a path to an ``.npz`` or a
        ``.ulg`` (read by :func:`load_flight_log`), or a dict with ``t`` (or
        ``t_imu``), ``gyro``, ``accel`` and optionally ``t_mag``, ``mag``,
        ``flying_intervals``, ``euler_ref``.
    params : CascadeEstimatorParams, optional
        Default :func:`px4_replay_params` of the log.
    frame : {'FRD', 'FLU'}
        Frame of the body vectors given: ``'FRD'`` (PX4: body FRD, world NED; converted
        here) or ``'FLU'`` (already ours).
    initial_yaw : {'mag', 'reference'}
        Start yaw from the first magnetometer sample (tilt-compensated) or from the
        log's first ``euler_ref`` sample.
    rest_margin : float
        The rest window used to initialise is ``t < takeoff - rest_margin`` [s]; roll and
        pitch come from its mean specific force, the gyro bias from its mean rate. Without
        ``flying_intervals`` (or with fewer than 50 rest samples) roll/pitch come from the
        first sample and the bias starts at zero.

    Returns
    -------
    ReplayResult
    """
    if frame not in ("FRD", "FLU"):
        raise ValueError(f"replay: frame ('{frame}') must be 'FRD' or 'FLU'")
    if initial_yaw not in ("mag", "reference"):
        raise ValueError(f"replay: initial_yaw ('{initial_yaw}') must be 'mag' or 'reference'")
    log = _as_log(log_or_arrays)
    if params is None:
        params = px4_replay_params(log)
    convert = frd_to_flu if frame == "FRD" else (lambda v: np.asarray(v, dtype=float))
    t = np.ascontiguousarray(log.t_imu, dtype=float).reshape(-1)
    gyro = np.ascontiguousarray(convert(log.gyro))
    accel = np.ascontiguousarray(convert(log.accel))
    if "t_mag" in log and "mag" in log and len(log.t_mag):
        t_mag = np.ascontiguousarray(log.t_mag, dtype=float).reshape(-1)
        mag = np.ascontiguousarray(convert(log.mag))
    else:
        t_mag, mag = np.zeros(0), np.zeros((0, 3))

    initial_euler, initial_bias = _initial_attitude(log, t, gyro, accel, t_mag, mag, frame, initial_yaw,
                                                    rest_margin, params.ekf.mag_declination)
    out = _core.replay_flight_log(params, t, gyro, accel, t_mag, mag,
                                  initial_euler=initial_euler, initial_gyro_bias=initial_bias)
    counter_keys = ("accel_updates_used", "accel_updates_skipped", "accel_updates_downweighted",
                    "mag_updates_used", "mag_updates_rejected", "mag_norm_reference",
                    "mag_dip_reference")
    return ReplayResult(
        time=out["time"], euler=out["euler"], gyro_bias=out["gyro_bias"],
        body_rates=out["body_rates"], body_angular_acceleration=out["body_angular_acceleration"],
        euler_rates=out["euler_rates"], euler_accelerations=out["euler_accelerations"],
        ekf_covariance_diagonal=out["ekf_covariance_diagonal"],
        rate_covariance_diagonal=out["rate_covariance_diagonal"], mag_used=out["mag_used"],
        counters={k: out[k] for k in counter_keys},
        initial_euler=np.asarray(out["initial_euler"]),
        initial_gyro_bias=np.asarray(out["initial_gyro_bias"]),
        input_frame=frame, params=params)


# ---- the bias-augmented (aided inertial) EKF on a PX4 log ----

#: EKF2_EV_CTRL bits: horizontal position, vertical position, velocity, yaw (PX4 1.14+).
_EV_CTRL_YAW = 8


def px4_extended_params(log: FlightLog | None = None) -> "_core.BiasAugmentedEkfParams":
    """:class:`BiasAugmentedEkf` parameters for a PX4 log: EKF2's own where it has one.

    EKF2 states its noises per 10 ms prediction step (EKF2_PREDICT_US; the variance
    added per step is (dt * NOISE)^2 with dt = 10 ms), so each density is
    ``NOISE * sqrt(0.01 s)``:

    - gyro white noise ``EKF2_GYR_NOISE`` (0.015 -> 1.5e-3 rad/s/sqrt(Hz)), gyro-bias
      walk ``EKF2_GYR_B_NOISE`` (1e-3 -> 1e-4), accelerometer white noise
      ``EKF2_ACC_NOISE`` (0.35 -> 0.035 m/s^2/sqrt(Hz)), accelerometer-bias walk
      ``EKF2_ACC_B_NOISE`` (3e-3 -> 3e-4 m/s^3/sqrt(Hz));
    - aiding (``vehicle_local_position``): the external-vision noises and gates
      ``EKF2_EVV_NOISE``, ``EKF2_EVP_NOISE``, ``EKF2_EVV_GATE``, ``EKF2_EVP_GATE``
      when EKF2 fused vision (``EKF2_EV_CTRL`` > 0), otherwise the GNSS ones
      (``EKF2_GPS_V_NOISE``, ``EKF2_GPS_P_NOISE``, ``EKF2_GPS_V_GATE``,
      ``EKF2_GPS_P_GATE``). The local position is EKF2's fused output, smoother than the
      raw sensor, so these are conservative;
    - aiding timeout ``EKF2_NOAID_TOUT`` (5 s), fake-position std ``EKF2_NOAID_NOISE``
      (10 m), gravity reference ``EKF2_GRAV_NOISE`` (1 m/s^2; EKF2's gravity fusion,
      here used only unaided), accelerometer-bias learning limits
      ``EKF2_ABL_ACCLIM``, ``EKF2_ABL_GYRLIM`` and the bias limit ``EKF2_ABL_LIM``,
      initial accelerometer-bias std ``EKF2_ABIAS_INIT`` (0.2 m/s^2), heading noise
      ``EKF2_MAG_NOISE`` on the horizontal field (as :func:`px4_replay_params`);
    - magnetometer: not fused when EKF2 took its heading from vision (``EKF2_EV_CTRL``
      yaw bit): the local frame's north is then the vision frame's, not magnetic north
      (on the sample log the two differ by about 2 deg), and the heading comes from the
      velocity/position aiding during horizontal accelerations. Otherwise fused with the
      gates of :func:`px4_replay_params`;
    - chosen once (no EKF2 parameter): initial tilt std 0.02 rad and gyro-bias std
      2e-3 rad/s (as :func:`px4_replay_params`, the rest-window start), initial heading
      std 0.2 rad, velocity 0.5 m/s, position 0.5 m; gravity-reference low-pass 5 Hz and
      10 % norm gate (as :func:`px4_replay_params`).

    Parameters
    ----------
    log : FlightLog, optional
        Supplies the parameters and the first magnetometer sample; PX4 defaults without.

    Returns
    -------
    BiasAugmentedEkfParams
    """
    meta = log.meta if log is not None else {}
    root = math.sqrt(EKF2_PERIOD)
    vision = int(_ekf2_param(meta, "EKF2_EV_CTRL", 0)) > 0
    noise_v = _ekf2_param(meta, "EKF2_EVV_NOISE" if vision else "EKF2_GPS_V_NOISE", 0.1 if vision else 0.3)
    noise_p = _ekf2_param(meta, "EKF2_EVP_NOISE" if vision else "EKF2_GPS_P_NOISE", 0.1 if vision else 0.5)
    gate_v = _ekf2_param(meta, "EKF2_EVV_GATE" if vision else "EKF2_GPS_V_GATE", 3.0 if vision else 5.0)
    gate_p = _ekf2_param(meta, "EKF2_EVP_GATE" if vision else "EKF2_GPS_P_GATE", 5.0)
    vision_yaw = vision and (int(_ekf2_param(meta, "EKF2_EV_CTRL", 0)) & _EV_CTRL_YAW) != 0
    horizontal_field = 0.27
    if log is not None and "mag" in log and len(log.mag):
        m0 = frd_to_flu(np.asarray(log.mag[0], dtype=float))
        horizontal_field = max(float(np.hypot(m0[0], m0[1])), 0.05)
    return _core.BiasAugmentedEkfParams(
        gyro_noise_density=_ekf2_param(meta, "EKF2_GYR_NOISE", 0.015) * root,
        gyro_bias_random_walk=_ekf2_param(meta, "EKF2_GYR_B_NOISE", 0.001) * root,
        accel_noise_density=_ekf2_param(meta, "EKF2_ACC_NOISE", 0.35) * root,
        accel_bias_random_walk=_ekf2_param(meta, "EKF2_ACC_B_NOISE", 0.003) * root,
        velocity_noise_std=noise_v,
        position_noise_std=noise_p,
        velocity_gate=gate_v,
        position_gate=gate_p,
        aiding_timeout=_ekf2_param(meta, "EKF2_NOAID_TOUT", 5e6) * 1e-6,
        unaided_position_std=_ekf2_param(meta, "EKF2_NOAID_NOISE", 10.0),
        gravity_noise_std=_ekf2_param(meta, "EKF2_GRAV_NOISE", 1.0),
        accel_gate=0.1,
        accel_lowpass_cutoff=5.0,
        yaw_noise_std=min(_ekf2_param(meta, "EKF2_MAG_NOISE", 0.05) / horizontal_field, 1.0),
        use_magnetometer=not vision_yaw,
        mag_norm_gate=0.15,
        mag_dip_gate=math.radians(5.0),
        mag_reference_samples=1,
        mag_declination=-math.radians(_ekf2_param(meta, "EKF2_MAG_DECL", 0.0)),
        bias_learning_accel_limit=_ekf2_param(meta, "EKF2_ABL_ACCLIM", 25.0),
        bias_learning_gyro_limit=_ekf2_param(meta, "EKF2_ABL_GYRLIM", 3.0),
        accel_bias_limit=_ekf2_param(meta, "EKF2_ABL_LIM", 0.4),
        initial_tilt_std=0.02,
        initial_yaw_std=0.2,
        initial_velocity_std=0.5,
        initial_position_std=0.5,
        initial_gyro_bias_std=2e-3,
        initial_accel_bias_std=_ekf2_param(meta, "EKF2_ABIAS_INIT", 0.2),
        gravity=9.80665,
    )


@dataclass
class AidedReplayResult(_Px4Views):
    """Per-IMU-sample estimates of the bias-augmented EKF on a log (our frames).

    Has the ``time``, ``euler``, ``gyro_bias`` and ``*_px4`` members of
    :class:`ReplayResult`, so :func:`compare_to_reference` works on it unchanged.
    """

    time: np.ndarray                 #: (N,) [s]
    euler: np.ndarray                #: (N, 3) [rad] (ours)
    gyro_bias: np.ndarray            #: (N, 3) [rad/s] body FLU
    accel_bias: np.ndarray           #: (N, 3) [m/s^2] body FLU
    velocity: np.ndarray             #: (N, 3) [m/s] world NWU
    position: np.ndarray             #: (N, 3) [m] world NWU
    covariance_diagonal: np.ndarray  #: (N, 15) [dtheta (world), dv, dp, db_g, db_a]
    aided: np.ndarray                #: (N,) 1 while aided
    bias_learning: np.ndarray        #: (N,) 1 while the accelerometer bias may learn
    counters: dict                   #: updates used / rejected, unaided steps, bias limited
    initial_euler: np.ndarray        #: (3,) [rad] the start used (ours)
    initial_gyro_bias: np.ndarray    #: (3,) [rad/s] (FLU)
    params: Any = None               #: the BiasAugmentedEkfParams used

    @property
    def accel_bias_px4(self) -> np.ndarray:
        """(N, 3) accelerometer bias [m/s^2] in body FRD (as ``estimator_sensor_bias``)."""
        return frd_to_flu(self.accel_bias)


def _aiding_arrays(log: FlightLog, frame: str):
    """t, position, velocity (world, ours) of ``vehicle_local_position``, NaN where invalid."""
    if "t_pos" not in log or "pos_ned" not in log or "vel_ned" not in log or not len(log.t_pos):
        raise ValueError("replay_extended: the log has no 'vehicle_local_position' (t_pos, pos_ned, "
                         "vel_ned): the bias-augmented EKF needs position/velocity aiding")
    convert = frd_to_flu if frame == "FRD" else (lambda v: np.asarray(v, dtype=float))
    t = np.ascontiguousarray(log.t_pos, dtype=float).reshape(-1)
    pos = np.array(convert(log.pos_ned), dtype=float)
    vel = np.array(convert(log.vel_ned), dtype=float)
    if "pos_valid" in log:
        valid = np.asarray(log.pos_valid).astype(bool)  # xy, z, v_xy, v_z
        pos[~valid[:, 0], :2] = np.nan
        pos[~valid[:, 1], 2] = np.nan
        vel[~valid[:, 2], :2] = np.nan
        vel[~valid[:, 3], 2] = np.nan
    return t, np.ascontiguousarray(pos), np.ascontiguousarray(vel)


def replay_extended(log_or_arrays, params=None, frame: str = "FRD", initial_yaw: str = "auto",
                    rest_margin: float = REST_MARGIN) -> AidedReplayResult:
    """Replay a log through the bias-augmented EKF, aided by ``vehicle_local_position``.

    The start is that of :func:`replay` (roll/pitch and gyro bias from the rest window,
    accelerometer bias zero), velocity and position from the first aiding sample.

    Parameters
    ----------
    log_or_arrays : FlightLog, path or dict
        As :func:`replay`, plus ``t_pos``, ``pos_ned``, ``vel_ned`` (and optionally
        ``pos_valid``: invalid axes are not fused); in the dict form with
        ``frame='FLU'`` the position/velocity arrays are world Z up.
    params : BiasAugmentedEkfParams, optional
        Default :func:`px4_extended_params` of the log.
    frame : {'FRD', 'FLU'}
    initial_yaw : {'auto', 'mag', 'reference'}
        ``'mag'``: the tilt-compensated first magnetometer sample; ``'reference'``: EKF2's
        first ``euler_ref``; ``'auto'`` (default): ``'reference'`` when the filter does not
        fuse the magnetometer (the aiding's frame, EKF2's local frame, then defines the
        heading, and EKF2's first heading is that frame's), else ``'mag'``.
    rest_margin : float
        As :func:`replay`.

    Returns
    -------
    AidedReplayResult
    """
    if frame not in ("FRD", "FLU"):
        raise ValueError(f"replay_extended: frame ('{frame}') must be 'FRD' or 'FLU'")
    if initial_yaw not in ("auto", "mag", "reference"):
        raise ValueError(f"replay_extended: initial_yaw ('{initial_yaw}') must be 'auto', 'mag' or 'reference'")
    log = _as_log(log_or_arrays)
    if params is None:
        params = px4_extended_params(log)
    if initial_yaw == "auto":
        initial_yaw = "mag" if params.use_magnetometer or "euler_ref" not in log else "reference"
    convert = frd_to_flu if frame == "FRD" else (lambda v: np.asarray(v, dtype=float))
    t = np.ascontiguousarray(log.t_imu, dtype=float).reshape(-1)
    gyro = np.ascontiguousarray(convert(log.gyro))
    accel = np.ascontiguousarray(convert(log.accel))
    if "t_mag" in log and "mag" in log and len(log.t_mag):
        t_mag = np.ascontiguousarray(log.t_mag, dtype=float).reshape(-1)
        mag = np.ascontiguousarray(convert(log.mag))
    else:
        t_mag, mag = np.zeros(0), np.zeros((0, 3))
    t_aid, aid_pos, aid_vel = _aiding_arrays(log, frame)

    initial_euler, initial_bias = _initial_attitude(log, t, gyro, accel, t_mag, mag, frame, initial_yaw,
                                                    rest_margin, params.mag_declination)
    out = _core.replay_flight_log_aided(params, t, gyro, accel, t_mag, mag, t_aid, aid_pos, aid_vel,
                                        initial_euler=initial_euler, initial_gyro_bias=initial_bias)
    counter_keys = ("velocity_updates_used", "velocity_updates_rejected", "position_updates_used",
                    "position_updates_rejected", "gravity_updates_used", "gravity_updates_skipped",
                    "mag_updates_used", "mag_updates_rejected", "unaided_steps", "accel_bias_limited")
    return AidedReplayResult(
        time=out["time"], euler=out["euler"], gyro_bias=out["gyro_bias"], accel_bias=out["accel_bias"],
        velocity=out["velocity"], position=out["position"], covariance_diagonal=out["covariance_diagonal"],
        aided=out["aided"], bias_learning=out["bias_learning"], counters={k: out[k] for k in counter_keys},
        initial_euler=np.asarray(out["initial_euler"]), initial_gyro_bias=np.asarray(out["initial_gyro_bias"]),
        params=params)


def accel_bias_comparison(result: AidedReplayResult, log: FlightLog) -> dict | None:
    """The extended EKF's accelerometer bias against EKF2's ``estimator_sensor_bias``.

    Over the EKF2 samples inside ``flying_intervals`` (estimate interpolated to them),
    body FRD. Returns None without ``t_bias`` / ``accel_bias_ref``.

    Returns
    -------
    dict or None
        ``samples``; ``rms_error``, ``max_error`` (per axis, m/s^2) over the flight,
        ``final`` / ``final_ekf2`` / ``final_error`` at the end of the flight (lists of 3).
    """
    if "t_bias" not in log or "accel_bias_ref" not in log or "flying_intervals" not in log:
        return None
    t = np.asarray(log.t_bias, dtype=float)
    mask = _flying_mask(t, log.flying_intervals) & (t >= result.time[0]) & (t <= result.time[-1])
    if not mask.any():
        return None
    est = _interp_columns(t[mask], result.time, result.accel_bias_px4)
    ref = np.asarray(log.accel_bias_ref, dtype=float)[mask]
    diff = est - ref
    return {"samples": int(mask.sum()), "rms_error": np.sqrt(np.mean(diff ** 2, axis=0)).tolist(),
            "max_error": np.max(np.abs(diff), axis=0).tolist(), "final": est[-1].tolist(),
            "final_ekf2": ref[-1].tolist(), "final_error": diff[-1].tolist()}


def _flying_mask(t: np.ndarray, intervals) -> np.ndarray:
    mask = np.zeros(t.shape, dtype=bool)
    for start, end in np.asarray(intervals, dtype=float).reshape(-1, 2):
        mask |= (t >= start) & (t < end)
    return mask


def compare_to_reference(result: ReplayResult, log) -> dict:
    """Errors of a replay against the log's PX4 EKF2 estimate, in degrees.

    The estimate is linearly interpolated to the reference's ``t_att`` samples that lie
    inside ``flying_intervals`` (and inside the replayed time span). Errors are
    estimate minus reference, in PX4's convention (FRD body, NED world).

    Parameters
    ----------
    result : ReplayResult
    log : FlightLog or path
        The log that was replayed (needs ``t_att``, ``euler_ref``, ``flying_intervals``;
        ``t_bias``/``gyro_bias_ref`` for the bias figures).

    Returns
    -------
    dict
        ``roll`` and ``pitch``: dicts with ``rms``, ``max``, ``mean`` [deg]; ``tilt``
        (angle between the estimated and reference body z axes) ``rms``/``max`` [deg];
        ``yaw`` after removing its mean offset (``rms``, ``max``, ``offset`` [deg]);
        ``samples``; ``final_gyro_bias`` and ``final_gyro_bias_ref`` (FRD, rad/s) and
        ``gyro_bias_error`` (their difference) and ``gyro_bias_error_max`` [rad/s].
    """
    log = _as_log(log)
    t_ref = np.asarray(log.t_att, dtype=float)
    ref = np.asarray(log.euler_ref, dtype=float)
    mask = _flying_mask(t_ref, log.flying_intervals)
    mask &= (t_ref >= result.time[0]) & (t_ref <= result.time[-1])
    if not mask.any():
        raise ValueError("compare_to_reference: no reference sample inside the flying intervals")
    est = result.euler_px4
    # Interpolate yaw unwrapped (it may cross +-pi), then wrap the error.
    est_unwrapped = est.copy()
    est_unwrapped[:, 2] = np.unwrap(est[:, 2])
    at = np.stack([np.interp(t_ref[mask], result.time, est_unwrapped[:, i]) for i in range(3)], axis=1)
    err = at - ref[mask]
    err[:, 2] = _wrap(err[:, 2])
    deg = 180.0 / math.pi

    def stats(e):
        return {"rms": float(np.sqrt(np.mean(e ** 2)) * deg), "max": float(np.max(np.abs(e)) * deg),
                "mean": float(np.mean(e) * deg)}

    # Tilt error: the angle between the gravity directions in the body (yaw-free).
    def tilt_axis(e):
        cr, sr, cp, sp = np.cos(e[:, 0]), np.sin(e[:, 0]), np.cos(e[:, 1]), np.sin(e[:, 1])
        return np.stack([-sp, sr * cp, cr * cp], axis=1)  # gravity in body: R^T e_z

    dots = np.clip(np.sum(tilt_axis(at) * tilt_axis(ref[mask]), axis=1), -1.0, 1.0)
    tilt = np.arccos(dots)
    yaw_err = err[:, 2]
    offset = math.atan2(np.mean(np.sin(yaw_err)), np.mean(np.cos(yaw_err)))
    yaw_res = _wrap(yaw_err - offset)
    out = {
        "samples": int(mask.sum()),
        "roll": stats(err[:, 0]),
        "pitch": stats(err[:, 1]),
        "tilt": {"rms": float(np.sqrt(np.mean(tilt ** 2)) * deg), "max": float(np.max(tilt) * deg)},
        "yaw": {"rms": float(np.sqrt(np.mean(yaw_res ** 2)) * deg), "max": float(np.max(np.abs(yaw_res)) * deg),
                "offset": float(offset * deg)},
    }
    if "gyro_bias_ref" in log and "t_bias" in log:
        final = result.gyro_bias_px4[-1]
        ref_bias = np.asarray(log.gyro_bias_ref, dtype=float)
        t_bias = np.asarray(log.t_bias, dtype=float)
        # The reference bias at (or just before) the end of the replay.
        idx = int(np.searchsorted(t_bias, result.time[-1], side="right")) - 1
        ref_final = ref_bias[max(idx, 0)]
        out["final_gyro_bias"] = final
        out["final_gyro_bias_ref"] = ref_final
        out["gyro_bias_error"] = final - ref_final
        out["gyro_bias_error_max"] = float(np.max(np.abs(final - ref_final)))
    return out


# ---- the replay report (``quadrobust replay LOG --out DIR``) ----

#: Figure files :func:`write_replay_report` writes next to ``report.md``.
REPLAY_FIGURES = ("angles.png", "gyro_bias.png", "rates.png")
#: Written too when the log has ``vehicle_local_position`` (the extended EKF ran).
EXTENDED_FIGURE = "accel_bias.png"


def _interp_columns(t_new, t, values) -> np.ndarray:
    return np.stack([np.interp(t_new, t, values[:, i]) for i in range(values.shape[1])], axis=1)


def rate_comparison(result: ReplayResult, log: FlightLog) -> dict | None:
    """The cascade's body rates and angular accelerations against ``vehicle_angular_velocity``.

    The estimates are interpolated to the reference samples inside ``flying_intervals``
    (and the replayed span); PX4 filters its rate differently (and its derivative more),
    so this shows agreement of the signals, not an error against truth.

    Returns
    -------
    dict or None
        ``samples``; ``rate_rms_error``, ``rate_rms`` (of the reference) [rad/s],
        ``accel_rms_error``, ``accel_rms`` [rad/s^2] and ``accel_correlation``, each per
        FRD axis (lists of 3); None if the log has no ``t_rate`` / ``rate_ref``.
    """
    if "t_rate" not in log or "rate_ref" not in log or "flying_intervals" not in log:
        return None
    t = np.asarray(log.t_rate, dtype=float)
    mask = _flying_mask(t, log.flying_intervals) & (t >= result.time[0]) & (t <= result.time[-1])
    if mask.sum() < 3:
        return None
    rates = _interp_columns(t[mask], result.time, result.body_rates_px4)
    ref = np.asarray(log.rate_ref, dtype=float)[mask]
    out = {"samples": int(mask.sum()),
           "rate_rms_error": np.sqrt(np.mean((rates - ref) ** 2, axis=0)).tolist(),
           "rate_rms": np.sqrt(np.mean(ref ** 2, axis=0)).tolist()}
    if "ang_accel_ref" in log:
        acc = _interp_columns(t[mask], result.time, result.body_angular_acceleration_px4)
        acc_ref = np.asarray(log.ang_accel_ref, dtype=float)[mask]
        out["accel_rms_error"] = np.sqrt(np.mean((acc - acc_ref) ** 2, axis=0)).tolist()
        out["accel_rms"] = np.sqrt(np.mean(acc_ref ** 2, axis=0)).tolist()
        out["accel_correlation"] = [float(np.corrcoef(acc[:, i], acc_ref[:, i])[0, 1]) for i in range(3)]
    return out


def _bias_comparison(result: ReplayResult, log: FlightLog) -> dict | None:
    if "t_bias" not in log or "gyro_bias_ref" not in log:
        return None
    t = np.asarray(log.t_bias, dtype=float)
    mask = _flying_mask(t, log.flying_intervals) & (t >= result.time[0]) & (t <= result.time[-1])
    if not mask.any():
        return None
    est = _interp_columns(t[mask], result.time, result.gyro_bias_px4)
    diff = est - np.asarray(log.gyro_bias_ref, dtype=float)[mask]
    return {"samples": int(mask.sum()), "rms_error": np.sqrt(np.mean(diff ** 2, axis=0)).tolist(),
            "max_error": np.max(np.abs(diff), axis=0).tolist()}


def _replay_figures(result: ReplayResult, log: FlightLog, out_dir: Path,
                    extended: "AidedReplayResult | None" = None) -> list:
    # Figure objects, not pyplot: no GUI backend, nothing left open
    from matplotlib.figure import Figure

    deg = 180.0 / math.pi
    spans = np.asarray(log.flying_intervals, dtype=float).reshape(-1, 2)

    def shade(ax):
        for start, end in spans:
            ax.axvspan(start, end, color="0.92", zorder=0)

    est = result.euler_px4
    fig = Figure(figsize=(9, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"))):
        shade(ax)
        ref = np.asarray(log.euler_ref, dtype=float)[:, i]
        e = est[:, i]
        if i == 2:
            ref, e = np.unwrap(ref), np.unwrap(e)
        ax.plot(log.t_att, ref * deg, color="k", lw=1.0, label="PX4 EKF2 (vehicle_attitude)")
        ax.plot(result.time, e * deg, color="C0", lw=0.8, label="quadrobust cascade (thesis EKF)")
        if extended is not None:
            x = extended.euler_px4[:, i]
            ax.plot(extended.time, (np.unwrap(x) if i == 2 else x) * deg, color="C3", lw=0.8,
                    label="quadrobust extended EKF (accel-bias states)")
        ax.set_ylabel(f"{name} [deg]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time since log start [s] (grey: flying)")
    fig.suptitle("Attitude, PX4 convention (FRD body, NED world)")
    fig.savefig(out_dir / "angles.png", dpi=110)

    fig = Figure(figsize=(9, 6), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for i, ax in enumerate(axes):
        shade(ax)
        if "t_bias" in log and "gyro_bias_ref" in log:
            ax.plot(log.t_bias, np.asarray(log.gyro_bias_ref)[:, i] * 1e3, "k.-", ms=2, lw=0.8,
                    label="PX4 EKF2 (estimator_sensor_bias)")
        ax.plot(result.time, result.gyro_bias_px4[:, i] * 1e3, color="C0", lw=0.8, label="quadrobust EKF")
        if extended is not None:
            ax.plot(extended.time, extended.gyro_bias_px4[:, i] * 1e3, color="C3", lw=0.8,
                    label="quadrobust extended EKF")
        ax.set_ylabel(f"b_{'xyz'[i]} [mrad/s]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time since log start [s]")
    fig.suptitle("Gyro bias, body FRD")
    fig.savefig(out_dir / "gyro_bias.png", dpi=110)

    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    for i in range(3):
        for j, (ours, ref_name, unit) in enumerate(((result.body_rates_px4, "rate_ref", "rad/s"),
                                                     (result.body_angular_acceleration_px4,
                                                      "ang_accel_ref", "rad/s^2"))):
            ax = axes[i, j]
            shade(ax)
            if "t_rate" in log and ref_name in log:
                ax.plot(log.t_rate, np.asarray(getattr(log, ref_name))[:, i],
                        color="k", lw=0.8, label="PX4 vehicle_angular_velocity")
            ax.plot(result.time, ours[:, i], color="C1", lw=0.6, alpha=0.8, label="quadrobust rate KF")
            ax.set_ylabel(f"{'pqr'[i]}{'' if j == 0 else ' dot'} [{unit}]")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time since log start [s]")
    axes[-1, 1].set_xlabel("time since log start [s]")
    fig.suptitle("Body rates and angular accelerations, FRD")
    fig.savefig(out_dir / "rates.png", dpi=110)
    written = list(REPLAY_FIGURES)
    if extended is None:
        return written

    fig = Figure(figsize=(9, 6), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    sd = np.sqrt(extended.covariance_diagonal[:, 12:15])
    est = extended.accel_bias_px4
    for i, ax in enumerate(axes):
        shade(ax)
        if "t_bias" in log and "accel_bias_ref" in log:
            ax.plot(log.t_bias, np.asarray(log.accel_bias_ref)[:, i], "k.-", ms=2, lw=0.8,
                    label="PX4 EKF2 (estimator_sensor_bias)")
        ax.plot(extended.time, est[:, i], color="C3", lw=0.8, label="quadrobust extended EKF")
        ax.fill_between(extended.time, est[:, i] - sd[:, i], est[:, i] + sd[:, i], color="C3", alpha=0.15,
                        lw=0, label="+- 1 sigma (its covariance)")
        ax.set_ylabel(f"b_a{'xyz'[i]} [m/s^2]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time since log start [s]")
    fig.suptitle("Accelerometer bias, body FRD")
    fig.savefig(out_dir / EXTENDED_FIGURE, dpi=110)
    return written + [EXTENDED_FIGURE]


def _fmt3(values, scale=1.0, fmt="{:.3f}") -> str:
    return " / ".join(fmt.format(v * scale) for v in values)


def write_replay_report(log_path, out_dir, progress: bool | None = None, strict: bool = True) -> Path:
    """Replay a flight log through the cascade and write ``report.md``, figures and JSON.

    The log (``.ulg`` through :func:`load_ulog`, else ``.npz``) is replayed with
    :func:`px4_replay_params` (no tuning to the log's reference) and compared with
    PX4's EKF2 over the flying intervals: roll/pitch/yaw/tilt errors
    (:func:`compare_to_reference`), the gyro bias against ``estimator_sensor_bias`` and
    the rates / angular accelerations against ``vehicle_angular_velocity``
    (:func:`rate_comparison`). Writes ``report.md``, ``replay.json`` and the figures
    :data:`REPLAY_FIGURES` into ``out_dir``.

    Parameters
    ----------
    log_path : str or path-like
    out_dir : str or path-like
        Created if needed.
    progress : bool, optional
        Progress bar over the stages (load, replay, compare, figures, write); default
        on when a person watches (:func:`quadrobust.progress.progress_default`).
    strict : bool
        Passed to :func:`load_ulog`: refuse a damaged ``.ulg``.

    Returns
    -------
    pathlib.Path
        The ``report.md`` written.

    Raises
    ------
    ValueError
        If the log cannot be read or lacks what the comparison needs
        (``vehicle_attitude``; ``vehicle_status`` and ``vehicle_land_detected`` for the
        flying intervals, or no flying interval at all).
    """
    from .progress import progress_bar

    log_path, out_dir = Path(log_path), Path(out_dir)
    stages = ("load", "replay", "compare", "figures", "write")
    with progress_bar(len(stages), "quadrobust replay", enabled=progress, unit="stage") as bar:
        bar.set_description(f"replay: load {log_path.name}")
        if log_path.suffix.lower() == ".ulg":
            log = load_ulog(log_path, strict=strict)
        else:
            if not log_path.is_file():
                raise FileNotFoundError(f"{log_path}: no such file")
            log = load_px4_log(log_path)
        missing = log.meta.get("missing_topics", [])
        if "t_att" not in log or "euler_ref" not in log:
            raise ValueError(f"{log_path}: the log has no 'vehicle_attitude' (EKF2) topic to "
                             "compare against")
        if "flying_intervals" not in log:
            gone = [t for t in ("vehicle_status", "vehicle_land_detected") if t in missing]
            raise ValueError(f"{log_path}: no flying intervals: the log has no "
                             f"{' or '.join(repr(t) for t in gone) or 'flying_intervals'}")
        if np.size(log.flying_intervals) == 0:
            raise ValueError(f"{log_path}: the vehicle never flew (no interval armed and not "
                             "landed); nothing to compare")
        bar.update(1)
        bar.set_description("replay: cascade")
        result = replay(log)
        extended = None
        if "t_pos" in log and "pos_ned" in log and "vel_ned" in log and len(log.t_pos):
            extended = replay_extended(log)
        bar.update(1)
        bar.set_description("replay: compare")
        attitude = compare_to_reference(result, log)
        bias = _bias_comparison(result, log)
        rates = rate_comparison(result, log)
        ext = None
        if extended is not None:
            ext = {"attitude": compare_to_reference(extended, log),
                   "gyro_bias": _bias_comparison(extended, log),
                   "accel_bias": accel_bias_comparison(extended, log)}
        bar.update(1)
        bar.set_description("replay: figures")
        out_dir.mkdir(parents=True, exist_ok=True)
        figures = _replay_figures(result, log, out_dir, extended)
        bar.update(1)
        bar.set_description("replay: write")
        report = _replay_report_text(log_path, log, result, attitude, bias, rates)
        report += _extended_report_text(log, extended, ext, attitude)
        path = out_dir / "report.md"
        path.write_text(report)
        summary = {
            "log": str(log_path), "meta": {k: log.meta.get(k) for k in
                                           ("source", "hardware", "t0_us", "duration_s",
                                            "missing_topics", "damaged") if k in log.meta},
            "flying_intervals_s": np.asarray(log.flying_intervals).tolist(),
            "imu_samples": int(len(result.time)),
            "attitude_error_deg": {k: attitude[k] for k in ("samples", "roll", "pitch", "yaw", "tilt")},
            "gyro_bias": None if "final_gyro_bias" not in attitude else {
                "final": np.asarray(attitude["final_gyro_bias"]).tolist(),
                "final_ekf2": np.asarray(attitude["final_gyro_bias_ref"]).tolist(),
                "final_error_max": attitude["gyro_bias_error_max"],
                "in_flight": bias},
            "rates": rates,
            "counters": {k: (float(v) if isinstance(v, float) else int(v))
                         for k, v in result.counters.items()},
            "figures": figures,
            "extended_ekf": None if ext is None else _extended_summary(extended, ext),
        }
        (out_dir / "replay.json").write_text(json.dumps(summary, indent=1, allow_nan=False))
        bar.update(1)
    return path


def _replay_report_text(log_path, log, result, attitude, bias, rates) -> str:
    p = result.params
    hw = log.meta.get("hardware", {}) or {}
    spans = np.asarray(log.flying_intervals, dtype=float).reshape(-1, 2)
    flying = float(np.sum(spans[:, 1] - spans[:, 0]))
    lines = [
        f"# Replay of `{log_path.name}` through the chapter 6 cascade (EKF + rate KF)",
        "",
        f"- Log: {log.meta.get('duration_s', float(result.time[-1])):.1f} s, "
        f"{len(result.time)} IMU samples; hardware {hw.get('ver_hw', 'unknown')}; "
        f"flying {flying:.1f} s in {len(spans)} interval(s) "
        + ", ".join(f"[{a:.2f}, {b:.2f})" for a, b in spans) + " s.",
        "- Estimator: `flight_data.px4_replay_params` (from the log's EKF2 parameters and IMU "
        f"data, not fitted): accel std {p.ekf.accel_noise_std:.2f} m/s^2, low-pass "
        f"{p.ekf.accel_lowpass_cutoff:g} Hz, gyro density {p.ekf.gyro_noise_density:.2e} rad/s/sqrt(Hz).",
        "- Reference: PX4's own EKF2 (`vehicle_attitude`, `estimator_sensor_bias`, "
        "`vehicle_angular_velocity`), itself an estimate, not ground truth. Errors are "
        "ours minus EKF2 in PX4's convention (FRD body, NED world), at the reference samples "
        "inside the flying intervals.",
    ]
    if log.meta.get("missing_topics"):
        lines.append(f"- Topics not in the log: {', '.join(log.meta['missing_topics'])}.")
    if log.meta.get("damaged"):
        lines.append(f"- Damaged file, read in part: {'; '.join(log.meta['damaged'])}.")
    lines += ["", f"## Attitude error vs EKF2 ({attitude['samples']} samples in flight)", "",
              "| angle | RMS [deg] | max [deg] | mean [deg] |", "|---|---|---|---|"]
    for name in ("roll", "pitch"):
        s = attitude[name]
        lines.append(f"| {name} | {s['rms']:.3f} | {s['max']:.3f} | {s['mean']:+.3f} |")
    y = attitude["yaw"]
    lines.append(f"| yaw (mean offset {y['offset']:+.2f} deg removed) | {y['rms']:.3f} | "
                 f"{y['max']:.3f} | 0 |")
    lines.append(f"| tilt (angle between body z axes) | {attitude['tilt']['rms']:.3f} | "
                 f"{attitude['tilt']['max']:.3f} | |")
    lines += ["", "![angles](angles.png)", "", "## Gyro bias vs EKF2 (body FRD)", ""]
    if "final_gyro_bias" in attitude:
        lines.append(f"- Final: ours {_fmt3(attitude['final_gyro_bias'], 1e3)} mrad/s, EKF2 "
                     f"{_fmt3(attitude['final_gyro_bias_ref'], 1e3)} mrad/s; largest difference "
                     f"{attitude['gyro_bias_error_max']:.2e} rad/s.")
    if bias is not None:
        lines.append(f"- In flight ({bias['samples']} EKF2 samples): RMS difference "
                     f"{_fmt3(bias['rms_error'], 1e3)} mrad/s, max "
                     f"{_fmt3(bias['max_error'], 1e3)} mrad/s (x / y / z).")
    if "final_gyro_bias" not in attitude and bias is None:
        lines.append("- The log has no `estimator_sensor_bias`: no EKF2 bias to compare with.")
    lines += ["", "![gyro bias](gyro_bias.png)", "",
              "## Rates and angular accelerations vs `vehicle_angular_velocity` (body FRD)", ""]
    if rates is None:
        lines.append("- The log has no `vehicle_angular_velocity` samples in flight.")
    else:
        lines.append(f"- {rates['samples']} samples in flight. PX4 low-passes its rate and (more) its "
                     "derivative differently from the rate KF, so these show agreement, not error.")
        lines.append(f"- Rate RMS difference {_fmt3(rates['rate_rms_error'])} rad/s "
                     f"(reference RMS {_fmt3(rates['rate_rms'])}) (p / q / r).")
        if "accel_rms_error" in rates:
            lines.append("- Angular acceleration RMS difference "
                         f"{_fmt3(rates['accel_rms_error'], fmt='{:.2f}')} "
                         f"rad/s^2 (reference RMS {_fmt3(rates['accel_rms'], fmt='{:.2f}')}), correlation "
                         f"{_fmt3(rates['accel_correlation'], fmt='{:.2f}')}.")
    c = result.counters
    lines += ["", "![rates](rates.png)", "", "## Measurement updates", "",
              f"- Accelerometer updates used {int(c['accel_updates_used'])}, skipped "
              f"{int(c['accel_updates_skipped'])} (norm gate); magnetometer used "
              f"{int(c['mag_updates_used'])}, rejected {int(c['mag_updates_rejected'])} "
              f"(reference |B| {float(c['mag_norm_reference']):.3f} G).", ""]
    return "\n".join(lines)


def _extended_summary(extended: AidedReplayResult, ext: dict) -> dict:
    att = ext["attitude"]
    out = {"attitude_error_deg": {k: att[k] for k in ("samples", "roll", "pitch", "yaw", "tilt")},
           "gyro_bias": None if "final_gyro_bias" not in att else {
               "final": np.asarray(att["final_gyro_bias"]).tolist(),
               "final_ekf2": np.asarray(att["final_gyro_bias_ref"]).tolist(),
               "final_error_max": att["gyro_bias_error_max"], "in_flight": ext["gyro_bias"]},
           "accel_bias": ext["accel_bias"],
           "accel_bias_final_std": np.sqrt(extended.covariance_diagonal[-1, 12:15]).tolist(),
           "counters": {k: int(v) for k, v in extended.counters.items()}}
    return out


def _extended_report_text(log, extended, ext, thesis_attitude) -> str:
    lines = ["## Extended EKF (accelerometer-bias states) beside the thesis EKF", ""]
    if extended is None:
        lines += ["- The log has no `vehicle_local_position`: the extended EKF (which needs "
                  "position/velocity aiding to observe the accelerometer bias) was not run.", ""]
        return "\n".join(lines)
    p = extended.params
    att = ext["attitude"]
    lines += [
        "- `BiasAugmentedEkf` (error-state INS: attitude, velocity, position, gyro and accelerometer "
        "biases) aided by EKF2's own `vehicle_local_position` (so not independent of EKF2 in "
        "velocity/position), parameters `flight_data.px4_extended_params` from the log's EKF2 "
        f"settings: accel density {p.accel_noise_density:.3g} m/s^2/sqrt(Hz), accel-bias walk "
        f"{p.accel_bias_random_walk:.2g} m/s^3/sqrt(Hz), aiding noise {p.velocity_noise_std:g} m/s / "
        f"{p.position_noise_std:g} m, magnetometer {'fused' if p.use_magnetometer else 'not fused (EKF2 took its heading from vision)'}.",
        "", "| vs EKF2, in flight | thesis EKF (eq 6.15) | extended EKF |", "|---|---|---|"]
    for name in ("roll", "pitch"):
        a, b = thesis_attitude[name], att[name]
        lines.append(f"| {name} RMS / max / mean [deg] | {a['rms']:.3f} / {a['max']:.3f} / {a['mean']:+.3f} | "
                     f"{b['rms']:.3f} / {b['max']:.3f} / {b['mean']:+.3f} |")
    lines.append(f"| yaw RMS (offset removed) [deg] | {thesis_attitude['yaw']['rms']:.3f} | {att['yaw']['rms']:.3f} |")
    if "final_gyro_bias" in att and "final_gyro_bias" in thesis_attitude:
        lines.append("| final gyro bias minus EKF2's, x / y / z [mrad/s] | "
                     f"{_fmt3(thesis_attitude['gyro_bias_error'], 1e3)} | {_fmt3(att['gyro_bias_error'], 1e3)} |")
    ab = ext["accel_bias"]
    sd = np.sqrt(extended.covariance_diagonal[-1, 12:15])
    if ab is not None:
        lines.append(f"| final accel bias [m/s^2] (EKF2: {_fmt3(ab['final_ekf2'])}) | none (no such states) | "
                     f"{_fmt3(ab['final'])} (+- {_fmt3(sd)}) |")
        lines.append(f"| accel bias minus EKF2's in flight, RMS [m/s^2] | | {_fmt3(ab['rms_error'])} |")
    c = extended.counters
    lines += ["", "![accelerometer bias](accel_bias.png)", "",
              f"- Aiding used: velocity {c['velocity_updates_used']} axis updates "
              f"({c['velocity_updates_rejected']} gated out), position {c['position_updates_used']} "
              f"({c['position_updates_rejected']} gated out); unaided IMU steps {c['unaided_steps']}. "
              "The horizontal accelerometer bias is observable only through attitude changes "
              "(yaw above all); its remaining standard deviation at the end of the log, "
              f"{_fmt3(sd)} m/s^2, is what this flight could tell.", ""]
    return "\n".join(lines)
