"""Typed node parameters: one frozen dataclass per node, filled from ``rospy.get_param('~')``.

Each field's default fixes its type (bool, int, float or str); ``from_dict`` type-checks every
value (an int is accepted for a float) and the dataclass's ``__post_init__`` checks ranges, so a
mistyped launch-file parameter stops the node at start with a message that names it.
No rospy import here: the node classes pass their ``rospy`` module in.
"""

from __future__ import annotations

import math
import sys
from dataclasses import fields


def check_type(name: str, value, kind: type):
    """``value`` converted to ``kind`` (bool, int, float, str); ValueError naming ``~name``."""
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"~{name} must be a bool, got {value!r}")
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"~{name} must be an integer, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"~{name} must be a number, got {value!r}")
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ValueError(f"~{name} must be a string, got {value!r}")
    return value


def from_dict(cls, values: dict):
    """Build the parameter dataclass ``cls`` from a {name: value} dict, type-checked."""
    if not isinstance(values, dict):
        raise ValueError(f"private parameters must be a dict, got {values!r}")
    kwargs = {}
    for f in fields(cls):
        if f.name in values:
            kwargs[f.name] = check_type(f.name, values[f.name], type(f.default))
    return cls(**kwargs)


def unknown_keys(cls, values: dict) -> list[str]:
    known = {f.name for f in fields(cls)}
    return sorted(set(values) - known) if isinstance(values, dict) else []


def require(cond: bool, message: str) -> None:
    if not cond:
        raise ValueError(message)


def in_range(name: str, value: float, lo: float | None = None, hi: float | None = None,
             lo_open: bool = False, hi_open: bool = False) -> None:
    """Fail with a message naming ``~name`` unless lo <= value <= hi (open ends optional)."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        lo_s = '' if lo is None else f"{'(' if lo_open else '['}{lo}"
        hi_s = '' if hi is None else f"{hi}{')' if hi_open else ']'}"
        if lo is None:
            rng = f"<{'' if hi_open else '='} {hi}"
        elif hi is None:
            rng = f">{'' if lo_open else '='} {lo}"
        else:
            rng = f"in {lo_s}, {hi_s}"
        raise ValueError(f"~{name} must be finite and {rng}, got {value!r}")


def load(cls, rospy, node: str):
    """Read ``~`` with rospy, warn about unknown keys, return the validated ``cls``."""
    values = rospy.get_param('~', {})
    for name in unknown_keys(cls, values):
        rospy.logwarn('%s: unknown parameter ~%s ignored (known: %s)', node, name,
                      ', '.join(f.name for f in fields(cls)))
    return from_dict(cls, values)


def describe(params) -> str:
    """One line 'a=1, b=x' of a parameter dataclass, for the start-up log."""
    return ', '.join(f'{f.name}={getattr(params, f.name)!r}' for f in fields(params))


def run_node(name: str, make_node, argv=None) -> None:
    """init_node, build the node and spin; a bad parameter or a missing model or module is fatal
    with its message (fail fast) instead of a traceback."""
    import rospy

    rospy.init_node(name, argv=argv)
    try:
        make_node()
    except (ValueError, ImportError, OSError) as exc:  # OSError covers FileNotFoundError
        rospy.logfatal('%s: %s', name, exc)
        sys.exit(1)
    rospy.spin()
