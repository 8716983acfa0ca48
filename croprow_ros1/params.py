"""One source per parameter: typed, ranged, documented dataclass fields and one range checker.

A library parameter is a dataclass field made with :func:`param`: its default, its type (the
default's, or ``kind``), its range or choices, its unit, a one-line description and whether it is
tuned live in the field (``tunable``, offered by dynamic_reconfigure). :func:`check` validates a
whole dataclass against those specs and raises :class:`ParamError`, which carries the field's name
as an attribute (``exc.name``), so that a caller can map it to its own parameter name with an
explicit table instead of parsing the message.

A node parameter that sets a library field is made with :func:`derived`: default, range, unit and
description are read from the library field (optionally scaled, e.g. rad -> deg), and the field's
metadata records where it came from (``source``), which is the node's explicit name map.
The README node tables, config/*.yaml and the dynamic_reconfigure descriptions are generated
from, or tested against, these specs (``croprow_ros1.nodes.paramdoc``).

ROS-free: no rospy here.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, is_dataclass

KINDS = (bool, int, float, str)


@dataclass(frozen=True)
class Spec:
    """What a parameter may be. Bounds are inclusive unless ``lo_open``/``hi_open``."""

    doc: str                       # one line: what it does (no unit, no range)
    unit: str = ''                 # 'm/s', 'px', 'fraction of H', '-' for dimensionless
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()            # allowed values (strings), instead of a range
    kind: type | None = None       # bool, int, float or str; None: the type of the default
    optional: bool = False         # None is allowed (library only; ROS has no None)
    tunable: bool = False          # changed live with dynamic_reconfigure

    def range_text(self) -> str:
        """The range as the README writes it: '[0, 1)', '>= 0', '< 0', 'a, b' or ''."""
        if self.choices:
            return ', '.join(f'`{c}`' for c in self.choices)
        lo, hi = _num_text(self.lo), _num_text(self.hi)
        if self.lo is not None and self.hi is not None:
            return f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {lo}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {hi}"
        return ''

    def scaled(self, scale: float) -> Spec:
        """The same spec with bounds multiplied by ``scale`` (> 0), e.g. rad -> deg."""
        def mul(x):
            return None if x is None else x * scale
        return Spec(**{**self.__dict__, 'lo': mul(self.lo), 'hi': mul(self.hi)})


def _num_text(x) -> str:
    if x is None:
        return ''
    if float(x).is_integer():
        return str(int(x))
    if abs(x * 3 - round(x * 3)) < 1e-12:
        return f'{round(x * 3)}/3'

    return f'{x:.6g}'


class ParamError(ValueError):
    """A parameter value is wrong; ``name`` is the parameter, ``detail`` what is wrong."""

    def __init__(self, name: str, detail: str):
        super().__init__(f'{name} {detail}')
        self.name = name
        self.detail = detail

    def renamed(self, name: str) -> ParamError:
        return ParamError(name, self.detail)


def param(default=MISSING, doc: str = '', unit: str = '', *, default_factory=MISSING,
          lo=None, hi=None, lo_open=False, hi_open=False, choices=(), kind=None,
          optional=False, tunable=False):
    """A dataclass field carrying its :class:`Spec` in ``metadata['spec']``."""
    spec = Spec(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=tuple(choices), kind=kind, optional=optional, tunable=tunable)
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata={'spec': spec})
    return field(default=default, metadata={'spec': spec})


def spec(cls, name: str) -> Spec:
    """The Spec of field ``name`` of dataclass ``cls``; KeyError when it has none."""
    for f in fields(cls):
        if f.name == name:
            return f.metadata['spec']
    raise KeyError(f'{cls.__name__} has no field {name!r}')


def default_of(cls, name: str):
    for f in fields(cls):
        if f.name == name:
            if f.default is not MISSING:
                return f.default
            if f.default_factory is not MISSING:
                return f.default_factory()
    raise KeyError(f'{cls.__name__} has no default for {name!r}')


def kind_of(f) -> type:
    s = f.metadata.get('spec')
    if s is not None and s.kind is not None:
        return s.kind
    return type(f.default)


def derived(source_cls, name: str, *, scale: float = 1.0, unit: str | None = None,
            doc: str | None = None, default=MISSING, **override):
    """A node field for the library field ``source_cls.name``: same default (times ``scale``),
    range (times ``scale``), unit and description unless overridden; ``metadata['source']`` is
    ``(source_cls, name, scale)``."""
    s = spec(source_cls, name)
    if scale != 1.0:
        s = s.scaled(scale)
    changes = dict(override)
    if unit is not None:
        changes['unit'] = unit
    if doc is not None:
        changes['doc'] = doc
    if changes:
        s = Spec(**{**s.__dict__, **changes})
    if default is MISSING:
        default = default_of(source_cls, name)
        if scale != 1.0:
            default = default * scale
    return field(default=default, metadata={'spec': s, 'source': (source_cls, name, scale)})


def check_range(name: str, value, lo=None, hi=None, lo_open=False, hi_open=False) -> None:
    """Raise ParamError(name) unless ``value`` is finite and within the bounds."""
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value))
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        rng = Spec('', lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open).range_text()
        raise ParamError(name, f"must be finite{' and ' + _range_words(rng) if rng else ''}, "
                               f"got {value!r}")


def _range_words(rng: str) -> str:
    return rng if rng[0] in '<>' else f'in {rng}'


def check_value(name: str, value, s: Spec, kind: type):
    """``value`` type-checked (an int is accepted for a float) and range-checked; returns it
    converted to ``kind``. Raises ParamError(name)."""
    if value is None and s.optional:
        return None
    if kind is bool:
        if not isinstance(value, bool):
            raise ParamError(name, f'must be a bool, got {value!r}')
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(name, f'must be an integer, got {value!r}')
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(name, f'must be a number, got {value!r}')
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ParamError(name, f'must be a string, got {value!r}')
    if s.choices:
        if value not in s.choices:
            raise ParamError(name, f'must be one of {s.choices}, got {value!r}')
    elif kind in (int, float) and (s.lo is not None or s.hi is not None or kind is float):
        check_range(name, value, s.lo, s.hi, s.lo_open, s.hi_open)
    return value


def check(obj) -> None:
    """Validate every spec'd field of dataclass instance ``obj`` (frozen or not); an int given
    for a float field is stored as a float. Raises ParamError naming the field."""
    for f in fields(obj):
        s = f.metadata.get('spec')
        if s is None:
            continue
        value = check_value(f.name, getattr(obj, f.name), s, kind_of(f))
        object.__setattr__(obj, f.name, value)


def sourced(cls) -> dict[str, tuple]:
    """{node field: (library class, library field, scale)} of a node dataclass."""
    return {f.name: f.metadata['source'] for f in fields(cls) if 'source' in f.metadata}


def build(node_params, target_cls, **extra):
    """``target_cls`` built from the node fields derived from it (scaled back), plus ``extra``;
    a ParamError of ``target_cls`` is renamed to the node field it came from."""
    names = {}
    kwargs = {}
    for node_name, (src, lib_name, scale) in sourced(type(node_params)).items():
        if src is target_cls:
            value = getattr(node_params, node_name)
            kwargs[lib_name] = value / scale if scale != 1.0 else value
            names[lib_name] = node_name
    try:
        return target_cls(**kwargs, **extra)
    except ParamError as exc:
        if exc.name in names:
            raise exc.renamed(names[exc.name]) from None
        raise


def iter_specs(cls):
    """(name, kind, default, Spec) of every spec'd field of dataclass ``cls``."""
    assert is_dataclass(cls)
    for f in fields(cls):
        if 'spec' in f.metadata:
            yield f.name, kind_of(f), default_of(cls, f.name), f.metadata['spec']
