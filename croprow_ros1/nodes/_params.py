"""Typed node parameters: one frozen dataclass per node, filled from ``rospy.get_param('~')``.

Every field is a :func:`croprow_ros1.params.param` (node-only parameters) or a
:func:`croprow_ros1.params.derived` field (default, range, unit and description read from the
library dataclass it sets), so each parameter has one source. ``validate`` type- and range-checks
a node dataclass with the one checker (``croprow_ros1.params.check``), ``build`` makes the library
dataclasses from it and names the node parameter (``~name``) when a cross-field check of the
library fails: the mapping is the fields' ``source`` metadata, never the text of an exception.
"""

from __future__ import annotations

import sys
from dataclasses import fields

import rospy

from croprow_ros1 import params as P
from croprow_ros1.params import ParamError


def queue_size(default: int):
    return P.param(default, 'input subscriber queue (1 keeps only the newest message)',
                   'messages', lo=1)


def warn_period():
    return P.param(5.0, 'minimum period of repeated warnings', 's', lo=0.0, lo_open=True)


def validate(node_params) -> None:
    """Check every field of a node dataclass; ParamError names ``~field``."""
    try:
        P.check(node_params)
    except ParamError as exc:
        raise exc.renamed(f'~{exc.name}') from None


def build(node_params, target_cls, **extra):
    """The library dataclass ``target_cls`` from the node fields derived from it; a ParamError
    names the node parameter (``~field``) or, for a nested library class, the library field."""
    try:
        return P.build(node_params, target_cls, **extra)
    except ParamError as exc:
        own = {f.name for f in fields(node_params)}
        name = f'~{exc.name}' if exc.name in own else f'{target_cls.__name__}.{exc.name}'
        raise exc.renamed(name) from None


def from_dict(cls, values: dict):
    """Build the node dataclass ``cls`` from a {name: value} dict (unknown keys ignored)."""
    if not isinstance(values, dict):
        raise ValueError(f'private parameters must be a dict, got {values!r}')
    known = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in values.items() if k in known})


def unknown_keys(cls, values: dict) -> list[str]:
    known = {f.name for f in fields(cls)}
    return sorted(set(values) - known) if isinstance(values, dict) else []


def load(cls, node: str):
    """Read ``~`` with rospy, warn about unknown keys, return the validated ``cls``."""
    values = rospy.get_param('~', {})
    for name in unknown_keys(cls, values):
        rospy.logwarn('%s: unknown parameter ~%s ignored (known: %s)', node, name,
                      ', '.join(f.name for f in fields(cls)))
    return from_dict(cls, values)


def run_node(name: str, make_node, argv=None) -> None:
    """init_node, build the node and spin; a bad parameter or a missing model or module is fatal
    with its message (fail fast) instead of a traceback."""
    rospy.init_node(name, argv=argv)
    try:
        make_node()
    except (ValueError, ImportError, OSError) as exc:  # OSError covers FileNotFoundError
        rospy.logfatal('%s: %s', name, exc)
        sys.exit(1)
    rospy.spin()
