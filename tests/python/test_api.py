"""The public Python surface: every public name of quadrobust._core has a docstring."""

import inspect

import quadrobust
from quadrobust import _core


def _public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def test_every_public_core_name_has_a_docstring():
    missing = []
    for name in _public(_core):
        obj = getattr(_core, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            own = set()
            for cls in obj.__mro__:
                if cls.__module__.startswith("quadrobust"):
                    own.update(vars(cls))
            for attr in _public(obj):
                if attr not in own:  # inherited from Python builtins
                    continue
                member = inspect.getattr_static(obj, attr)
                doc = getattr(member, "__doc__", None)
                if isinstance(member, property):
                    doc = member.__doc__ or (member.fget.__doc__ if member.fget else None)
                if not (doc or "").strip():
                    missing.append(f"{name}.{attr}")
    assert not missing, f"public names without a docstring: {missing}"


def test_package_reexports_core():
    for name in _public(_core):
        assert getattr(quadrobust, name) is getattr(_core, name)
