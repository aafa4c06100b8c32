"""Scenarios as plain data: JSON files that load back to an equal :class:`Scenario`.

Importing :mod:`quadrobust` attaches these functions to the C++ classes (the way
:mod:`quadrobust.design` attaches ``QFilter.to_control``):

- ``Scenario.to_dict()`` / ``Scenario.from_dict(d)``: nested dicts of JSON values;
- ``Scenario.to_json()`` / ``Scenario.from_json(text)``: a versioned JSON document;
- ``PeriodicDisturbance.to_dict()`` / ``PeriodicDisturbance.from_dict(d)``.

Why Python rather than the bindings: the walk is generic over each class's
``field_names`` (declared once in the bindings), so a field added to any params
struct is stored and loaded without touching this module, and the error messages
can name the dotted path of the field (``scenario.position_dob.q.kind``) wherever
the bad value sits.

The format
----------
``to_dict`` gives one key per field, in declaration order (``field_names``): nested
params as dicts, enums as their names (``"observer"``), vectors and matrices as
(nested) lists of floats, and the periodic disturbance as
``{"series": [{"fundamental", "amplitudes", "phases", "schedule"}, ...], "gains": 6 rows of one
gain per series, "offset": 6 floats}`` (the arguments of its constructor), and the
scheduled events (``Scenario.events``) as a list of ScenarioEvent field dicts.
``to_json`` wraps that dict as ``{"format": "quadrobust-scenario", "version": 1,
"scenario": {...}}``; a later version of the format is refused with a message rather
than misread.

``from_dict`` starts from a default :class:`Scenario` (or ``base``): a key left out
keeps that value, so files written before a field existed still load. Unknown keys,
values of the wrong type, enum names that do not exist and values the C++
``validate()`` rejects raise ValueError naming the dotted path of the field.
"""

from __future__ import annotations

import copy
import json
import math
import numbers
import re

import numpy as np

from . import _core

__all__ = ["FORMAT", "VERSION", "scenario_to_dict", "scenario_from_dict", "scenario_to_json",
           "scenario_from_json", "scenario_from_document", "periodic_to_dict", "periodic_from_dict",
           "params_to_dict", "params_from_dict"]

#: The ``format`` entry of a scenario document (:func:`scenario_to_json`).
FORMAT = "quadrobust-scenario"
#: The version of the document layout this module writes and the newest it reads.
VERSION = 1

_PERIODIC_KEYS = ("series", "gains", "offset")


# ------------------------------------------------------------------ writing


def _is_params(value) -> bool:
    return hasattr(type(value), "field_names")


def _is_enum(value) -> bool:
    return hasattr(type(value), "__members__") and hasattr(value, "name")


#: What :func:`plain_scalar` returns for a value that is not a JSON scalar.
NOT_PLAIN = object()


def plain_scalar(value):
    """``value`` as a JSON scalar (bool, int, float, None or str; NumPy scalars made plain),
    or :data:`NOT_PLAIN`. Shared with the run files (:mod:`quadrobust.results`)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if value is None or isinstance(value, str):
        return value
    return NOT_PLAIN


def _plain(value, path: str):
    """``value`` as JSON data (dict, list, str, int, float, bool, None)."""
    if isinstance(value, _core.PeriodicDisturbance):
        return periodic_to_dict(value)
    if _is_params(value):
        return params_to_dict(value, path)
    if _is_enum(value):
        return value.name
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{path}[{i}]") for i, v in enumerate(value)]
    scalar = plain_scalar(value)
    if scalar is not NOT_PLAIN:
        return scalar
    raise TypeError(f"{path}: a {type(value).__name__} has no plain-data form "
                    "(quadrobust.scenario_io knows params classes, enums, vectors and "
                    "PeriodicDisturbance)")


def params_to_dict(params, path: str | None = None) -> dict:
    """Any params object (a class with ``field_names``) as nested JSON data.

    Parameters
    ----------
    params
        A Scenario, QuadrotorParams, DobSettings, ... (any class with ``field_names``).
    path : str, optional
        How to name it in error messages; default the class name.

    Returns
    -------
    dict
        One entry per field in ``field_names`` order (see the module docstring).
    """
    path = path or type(params).__name__
    return {name: _plain(getattr(params, name), f"{path}.{name}")
            for name in type(params).field_names}


def periodic_to_dict(periodic: _core.PeriodicDisturbance) -> dict:
    """A PeriodicDisturbance as ``{"series", "gains", "offset"}`` (its constructor's arguments).

    ``series`` is a list of ``{"fundamental", "amplitudes", "phases", "schedule"}`` dicts, ``gains``
    six rows (channels X, Y, Z, phi, theta, psi) of one gain per series, ``offset`` six
    floats. :func:`periodic_from_dict` inverts it exactly.
    """
    return {
        "series": [params_to_dict(s, f"PeriodicDisturbance.series[{i}]")
                   for i, s in enumerate(periodic.series)],
        "gains": np.asarray(periodic.gains).tolist(),
        "offset": np.asarray(periodic.offset).tolist(),
    }


def scenario_to_dict(scenario: _core.Scenario) -> dict:
    """The scenario as nested JSON data, one key per field in declaration order.

    Enums are their names, vectors lists, nested params dicts, the periodic
    disturbance a structured dict (:func:`periodic_to_dict`). ``json.dumps`` takes it
    as is, and :func:`scenario_from_dict` gives back an equal scenario.
    """
    return params_to_dict(scenario, "scenario")


def scenario_to_json(scenario: _core.Scenario, indent: int | None = 1) -> str:
    """The scenario as a versioned JSON document.

    Parameters
    ----------
    scenario : Scenario
    indent : int or None
        Passed to :func:`json.dumps` (None: one line).

    Returns
    -------
    str
        ``{"format": "quadrobust-scenario", "version": 1, "scenario": {...}}`` with
        the fields of :func:`scenario_to_dict` in declaration order.

    Raises
    ------
    ValueError
        If a field holds NaN or an infinity (JSON has no such numbers).
    """
    document = {"format": FORMAT, "version": VERSION, "scenario": scenario_to_dict(scenario)}
    try:
        return json.dumps(document, indent=indent, allow_nan=False)
    except ValueError:
        raise ValueError("Scenario.to_json: " + _first_non_finite(document["scenario"], "scenario") +
                         " is not finite; JSON has no NaN or infinity") from None


def _first_non_finite(data, path: str) -> str:
    if isinstance(data, dict):
        for k, v in data.items():
            found = _first_non_finite(v, f"{path}.{k}")
            if found:
                return found
    elif isinstance(data, list):
        for i, v in enumerate(data):
            found = _first_non_finite(v, f"{path}[{i}]")
            if found:
                return found
    elif isinstance(data, float) and not math.isfinite(data):
        return f"{path} ({data!r})"
    return ""


# ------------------------------------------------------------------ reading


def _describe(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _integer(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _number_array(value, ndim: int, path: str) -> np.ndarray:
    """A float array of ``ndim`` dimensions from nested lists of real numbers."""
    def check(v, depth, where):
        if depth == 0:
            if not _real(v):
                raise ValueError(f"{where} ({_describe(v)}) must be a number")
            return
        if not isinstance(v, (list, tuple)):
            raise ValueError(f"{where} ({_describe(v)}) must be a list "
                             f"({ndim}-dimensional array of numbers)")
        for i, item in enumerate(v):
            check(item, depth - 1, f"{where}[{i}]")

    check(value, ndim, path)
    array = np.array(value, dtype=float)
    if array.ndim != ndim:
        raise ValueError(f"{path} (shape {array.shape}) must be a {ndim}-dimensional array "
                         "with rows of equal length")
    return array


def _convert(current, value, path: str):
    """``value`` (JSON data) as what the field now holding ``current`` takes."""
    if isinstance(current, _core.PeriodicDisturbance):
        return periodic_from_dict(value, path)
    if _is_params(current):
        return params_from_dict(type(current), value, path, base=current)
    if _is_enum(current):
        members = type(current).__members__
        if not isinstance(value, str) or value not in members:
            raise ValueError(f"{path} ({_describe(value)}) must be one of "
                             + ", ".join(repr(n) for n in members))
        return members[value]
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{path} ({_describe(value)}) must be true or false")
        return value
    if isinstance(current, numbers.Integral):
        if not _integer(value):
            raise ValueError(f"{path} ({_describe(value)}) must be an integer")
        return int(value)
    if isinstance(current, numbers.Real):
        if not _real(value):
            raise ValueError(f"{path} ({_describe(value)}) must be a number")
        return float(value)
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ValueError(f"{path} ({_describe(value)}) must be a string")
        return value
    if isinstance(current, np.ndarray):
        return _number_array(value, current.ndim, path)
    if isinstance(current, list):  # std::vector<double>
        return _number_array(value, 1, path).tolist()
    raise TypeError(f"{path}: quadrobust.scenario_io cannot load a field holding a "
                    f"{type(current).__name__}")


def _assign(obj, name: str, value, path: str) -> None:
    """obj.name = value, turning the binding's refusal into a ValueError naming path."""
    before = getattr(obj, name)
    try:
        setattr(obj, name, value)
    except TypeError:  # pybind11: the value does not fit the field's C++ type
        if isinstance(value, np.ndarray):
            raise ValueError(f"{path} (shape {value.shape}) must have shape "
                             f"{np.shape(before)}") from None
        if _integer(value):
            raise ValueError(f"{path} ({value}) is out of the range of the field's C++ integer "
                             "type") from None
        raise ValueError(f"{path} ({_describe(value)}) does not fit the field's C++ type") from None
    except ValueError as exc:
        raise ValueError(f"{path} ({_describe(value)}): {exc}") from None
    if isinstance(value, np.ndarray) and np.shape(getattr(obj, name)) != value.shape:
        raise ValueError(f"{path} (shape {value.shape}) must have shape {np.shape(before)}")


def params_from_dict(cls, data, path: str | None = None, base=None):
    """A ``cls`` (any params class with ``field_names``) from :func:`params_to_dict` data.

    Parameters
    ----------
    cls : type
        The params class to build.
    data : dict
        Field name -> JSON value; a field left out keeps ``base``'s value.
    path : str, optional
        How to name the object in error messages (default the class name).
    base : cls, optional
        Where the fields not in ``data`` come from (default ``cls()``); not modified.

    Returns
    -------
    cls
        Not validated as a whole (a Scenario is, by :func:`scenario_from_dict`).

    Raises
    ------
    ValueError
        Naming the dotted path of an unknown key or a value of the wrong type.
    """
    path = path or cls.__name__
    if not isinstance(data, dict):
        raise ValueError(f"{path} ({_describe(data)}) must be a dict of {cls.__name__} fields")
    obj = copy.deepcopy(base) if base is not None else cls()
    names = cls.field_names
    for key, value in data.items():
        if key not in names:
            raise ValueError(f"{path}.{key}: {cls.__name__} has no field {key!r}; its fields: "
                             + ", ".join(names))
        where = f"{path}.{key}"
        element = _SEQUENCE_FIELDS.get((cls.__name__, key))
        if element is not None:
            converted = _params_list(getattr(_core, element), value, where)
        else:
            converted = _convert(getattr(obj, key), value, where)
        _assign(obj, key, converted, where)
    return obj


#: Fields holding a sequence of params objects: (class, field) -> element class. The
#: element class cannot be read off an empty sequence, so it is named here.
_SEQUENCE_FIELDS = {("Scenario", "events"): "ScenarioEvent"}


def _params_list(cls, data, path: str) -> list:
    """A list of ``cls`` from a list of field dicts, each validated, errors naming path[i]."""
    if not isinstance(data, list):
        raise ValueError(f"{path} ({_describe(data)}) must be a list of {cls.__name__} dicts")
    items = []
    for i, entry in enumerate(data):
        where = f"{path}[{i}]"
        item = params_from_dict(cls, entry, where)
        try:
            item.validate()
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        items.append(item)
    return items


def periodic_from_dict(data, path: str = "PeriodicDisturbance") -> _core.PeriodicDisturbance:
    """The PeriodicDisturbance of :func:`periodic_to_dict` data.

    Parameters
    ----------
    data : dict
        ``{"series": [...], "gains": 6 rows, "offset": 6 floats}``; every key is
        required except that ``gains`` and ``offset`` may be left out for no series and
        a zero offset.
    path : str
        How to name it in error messages.

    Raises
    ------
    ValueError
        Naming the dotted path of an unknown key, a missing one, a value of the wrong
        type or shape, or a harmonic series the C++ validation refuses.
    """
    if not isinstance(data, dict):
        raise ValueError(f"{path} ({_describe(data)}) must be a dict with keys "
                         + ", ".join(_PERIODIC_KEYS))
    for key in data:
        if key not in _PERIODIC_KEYS:
            raise ValueError(f"{path}.{key}: PeriodicDisturbance has no entry {key!r}; its "
                             "entries: " + ", ".join(_PERIODIC_KEYS))
    raw_series = data.get("series", [])
    if not isinstance(raw_series, list):
        raise ValueError(f"{path}.series ({_describe(raw_series)}) must be a list of dicts "
                         "with fundamental, amplitudes, phases (and optionally schedule)")
    series = []
    for i, entry in enumerate(raw_series):
        where = f"{path}.series[{i}]"
        s = params_from_dict(_core.HarmonicSeries, entry, where)
        _validated(s, where)
        series.append(s)
    count = len(series)
    if "gains" in data:
        gains = _number_array(data["gains"], 2, f"{path}.gains")
        if gains.shape != (6, count) and not (count == 0 and gains.size == 0 and len(gains) == 6):
            raise ValueError(f"{path}.gains (shape {gains.shape}) must have 6 rows (channels X, "
                             f"Y, Z, phi, theta, psi) of {count} gain(s), one per series")
        gains = gains.reshape(6, count)
    elif count:
        raise ValueError(f"{path}.gains is missing: {count} series need a (6, {count}) gain matrix")
    else:
        gains = np.zeros((6, 0))
    offset = _number_array(data.get("offset", [0.0] * 6), 1, f"{path}.offset")
    if offset.shape != (6,):
        raise ValueError(f"{path}.offset (shape {offset.shape}) must have 6 entries")
    try:
        return _core.PeriodicDisturbance(series=series, gains=gains, offset=offset)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


# "Type.field.sub[0]" at the start of a C++ validation message.
_LEADING_NAME = re.compile(r"(?P<type>[A-Za-z_]\w*)(?P<fields>(?:\.[A-Za-z_]\w*(?:\[\d+\])?)*)")


def _raises(obj, message: str) -> bool:
    try:
        obj.validate()
    except ValueError as exc:
        return str(exc) == message
    return False


def _children(obj):
    """(name, value) of the fields of obj that are params objects themselves."""
    for name in type(obj).field_names:
        child = getattr(obj, name)
        if _is_params(child):
            yield name, child


def _error_path(obj, path: str, message: str) -> str:
    """The dotted path of the field a validation ``message`` about ``obj`` names.

    A nested object whose own validate() raises this very message owns it (so
    "QuadrotorParams.mass (-1) ..." from a Scenario is ``scenario.nominal.mass``);
    otherwise a message that starts with obj's class name names the fields after it
    ("Scenario.cascade.ekf.gravity ..."), and a message that continues with
    ": Type.field ..." (a component's own message, prefixed) is followed into that field.
    """
    for name, child in _children(obj):
        if hasattr(child, "validate") and _raises(child, message):
            return _error_path(child, f"{path}.{name}", message)
    lead = _LEADING_NAME.match(message)
    if not lead:
        return path
    if lead.group("type") != type(obj).__name__:
        for name, child in _children(obj):  # e.g. QFilterParams inside DobSettings
            found = _error_path(child, f"{path}.{name}", message)
            if found != f"{path}.{name}" or lead.group("type") == type(child).__name__:
                return found
        return path
    fields = lead.group("fields")
    rest = message[lead.end():]
    if rest.startswith(": ") and fields and "[" not in fields:
        target = obj
        for name in fields.lstrip(".").split("."):
            target = getattr(target, name, None)
        if _is_params(target):
            return _error_path(target, path + fields, rest[2:])
    return path + fields


def _validated(obj, path: str):
    """obj after obj.validate(); a refusal is re-raised naming the dotted path."""
    try:
        obj.validate()
    except ValueError as exc:
        raise ValueError(f"{_error_path(obj, path, str(exc))}: {exc}") from None
    return obj


def scenario_from_dict(data, base: _core.Scenario | None = None) -> _core.Scenario:
    """The scenario of :func:`scenario_to_dict` data, validated.

    Parameters
    ----------
    data : dict
        Field name -> JSON value, nested as :func:`scenario_to_dict` writes it.
    base : Scenario, optional
        Where the fields left out of ``data`` come from (default ``Scenario()``, the
        C++ defaults); not modified.

    Returns
    -------
    Scenario
        Equal to the scenario ``data`` was made from.

    Raises
    ------
    ValueError
        For an unknown key, a value of the wrong type, an unknown enum name or a value
        ``Scenario.validate()`` refuses, naming the dotted path of the field
        (``scenario.position_dob.q.kind``).
    """
    s = params_from_dict(_core.Scenario, data, "scenario",
                         base=base if base is not None else _core.Scenario())
    return _validated(s, "scenario")


def scenario_from_json(text, base: _core.Scenario | None = None) -> _core.Scenario:
    """The scenario of a :func:`scenario_to_json` document (or of a bare field dict).

    Parameters
    ----------
    text : str or bytes
        ``{"format": "quadrobust-scenario", "version": 1, "scenario": {...}}``, or the
        field dict alone (as :func:`scenario_to_dict` gives it).
    base : Scenario, optional
        See :func:`scenario_from_dict`.

    Raises
    ------
    ValueError
        If the text is not JSON (NaN and infinities included), the document is of
        another format or a later version, or :func:`scenario_from_dict` refuses it.
    """
    def refuse_constant(name):
        raise ValueError(f"Scenario.from_json: {name} is not a JSON number")

    try:
        document = json.loads(text, parse_constant=refuse_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"Scenario.from_json: not JSON ({exc})") from None
    return scenario_from_document(document, base)


def scenario_from_document(document, base: _core.Scenario | None = None) -> _core.Scenario:
    """The scenario of an already parsed :func:`scenario_to_json` document (see there)."""
    if isinstance(document, dict) and "format" in document:
        if document["format"] != FORMAT:
            raise ValueError(f"format ({_describe(document['format'])}) must be {FORMAT!r}")
        version = document.get("version")
        if not _integer(version) or version < 1:
            raise ValueError(f"version ({_describe(version)}) must be an integer >= 1")
        if version > VERSION:
            raise ValueError(f"version ({version}): written by a later quadrobust; this one reads "
                             f"{FORMAT} up to version {VERSION} (upgrade quadrobust)")
        extra = set(document) - {"format", "version", "scenario"}
        if extra:
            raise ValueError(f"{sorted(extra)[0]}: unknown entry of a {FORMAT} document "
                             "(entries: format, version, scenario)")
        if "scenario" not in document:
            raise ValueError(f"scenario: missing from the {FORMAT} document")
        document = document["scenario"]
    return scenario_from_dict(document, base)


# ------------------------------------------------------------------ attach to the classes


def _to_dict(self) -> dict:
    """The fields as nested JSON data: enums as names, vectors as lists, nested params as
    dicts, the periodic disturbance structured (:func:`quadrobust.scenario_io.scenario_to_dict`)."""
    return scenario_to_dict(self)


def _to_json(self, indent: int | None = 1) -> str:
    """This scenario as a versioned JSON document (:func:`quadrobust.scenario_io.scenario_to_json`)."""
    return scenario_to_json(self, indent)


def _from_dict(data, base=None):
    """A validated Scenario from :meth:`to_dict` data; ValueError names the dotted path of a
    bad field (:func:`quadrobust.scenario_io.scenario_from_dict`)."""
    return scenario_from_dict(data, base)


def _from_json(text, base=None):
    """A validated Scenario from :meth:`to_json` text
    (:func:`quadrobust.scenario_io.scenario_from_json`)."""
    return scenario_from_json(text, base)


def _periodic_to_dict(self) -> dict:
    """``{"series", "gains", "offset"}`` as JSON data
    (:func:`quadrobust.scenario_io.periodic_to_dict`)."""
    return periodic_to_dict(self)


def _periodic_from_dict(data):
    """The PeriodicDisturbance of :meth:`to_dict` data
    (:func:`quadrobust.scenario_io.periodic_from_dict`)."""
    return periodic_from_dict(data)


_core.Scenario.to_dict = _to_dict
_core.Scenario.to_json = _to_json
_core.Scenario.from_dict = staticmethod(_from_dict)
_core.Scenario.from_json = staticmethod(_from_json)
_core.PeriodicDisturbance.to_dict = _periodic_to_dict
_core.PeriodicDisturbance.from_dict = staticmethod(_periodic_from_dict)
