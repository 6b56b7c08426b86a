"""Typed config values: a value that reaches the runner or a built part is checked against what it needs.

Runner keys have their expected types here; a registered part's arguments are checked against its
constructor's annotations (``int``, ``float``, ``bool``, ``str``, ``Optional`` / ``Union`` of them, a
sequence, a dict, another class). An annotation this module does not understand accepts any value, so a
check can only refuse what the part could never use. ``int`` refuses floats (``batch_size=2.5``) and bools,
``float`` accepts ints, ``bool`` accepts only ``True`` / ``False``.
"""
from __future__ import annotations

import collections.abc
import inspect
import types
import typing
from typing import Any, Dict, Optional

from .config_error import ConfigError

_SEQUENCES = (list, tuple, collections.abc.Sequence, collections.abc.Iterable, collections.abc.Collection)
_MAPPINGS = (dict, collections.abc.Mapping, collections.abc.MutableMapping)
_UNIONS = (typing.Union, types.UnionType)   # Optional[X], Union[X, Y] and X | Y


def matches(value: Any, hint: Any) -> bool:
    """Whether ``value`` can be the value of a parameter annotated ``hint`` (True when unsure)."""
    if hint is Any or hint is inspect.Parameter.empty or hint is None and value is None:
        return True
    origin = typing.get_origin(hint)
    if origin in _UNIONS:
        return any(matches(value, a) for a in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if hint in _SEQUENCES or origin in _SEQUENCES:
        return isinstance(value, (list, tuple)) or hasattr(value, "__array__") or hasattr(value, "__len__")
    if hint in _MAPPINGS or origin in _MAPPINGS:
        return isinstance(value, dict)
    if isinstance(hint, type):   # another class (a tensor, a module): a scalar or string cannot be one,
        return isinstance(value, (hint, dict, list, tuple))   # a dict / list may be its sub-config
    return True


def describe(hint: Any) -> str:
    if hint is type(None):
        return "None"
    if typing.get_origin(hint) in _UNIONS:
        return " or ".join(describe(a) for a in typing.get_args(hint))
    if isinstance(hint, type):
        return hint.__name__
    return str(hint).replace("typing.", "")


def check_value(where: str, value: Any, hint: Any) -> None:
    """Raise ``ConfigError`` naming ``where``, the value and the expected type when they do not fit."""
    if not matches(value, hint):
        raise ConfigError(f"{where} = {value!r} is a {type(value).__name__}, expected {describe(hint)}")


def check_keys_types(cfg: Dict[str, Any], schema: Dict[str, Any], where: str) -> None:
    """Check every key of ``cfg`` that ``schema`` types (``{key: hint}``)."""
    for k, hint in schema.items():
        if k in cfg:
            check_value(f"{where}.{k}" if where else k, cfg[k], hint)


def _hints(part: Any) -> Optional[Dict[str, Any]]:
    target = part.__init__ if inspect.isclass(part) else part
    try:
        return typing.get_type_hints(target)
    except Exception:  # annotations naming what the module cannot resolve: no check
        return None


def check_arguments(part: Any, args: Dict[str, Any], where: str) -> None:
    """Check config-given ``args`` of a registered ``part`` against its annotations."""
    hints = _hints(part)
    if not hints:
        return
    for k, v in args.items():
        if k in hints:
            check_value(f"{where}.{k}", v, hints[k])
