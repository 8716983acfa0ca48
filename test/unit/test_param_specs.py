"""croprow_ros1.params: the one checker, the specs, derived node fields and the name map."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from croprow_ros1 import params as P
from croprow_ros1.params import ParamError, derived, param


@dataclass(frozen=True)
class Lib:
    gain: float = param(0.5, 'a gain', '1/s', lo=0.0, hi=1.0, lo_open=True, tunable=True)
    count: int = param(2, 'a count', 'frames', lo=1)
    mode: str = param('a', 'a mode', choices=('a', 'b'))
    flag: bool = param(False, 'a flag')
    tilt: float = param(math.radians(30.0), 'an angle', 'rad', lo=0.0, hi=math.pi / 2,
                        hi_open=True)
    limit: float | None = param(None, 'optional', 'px', lo=0.0, kind=float, optional=True)

    def __post_init__(self):
        P.check(self)
        if self.count > 5 and self.gain > 0.9:
            raise ParamError('gain', 'must be <= 0.9 when count > 5')


@dataclass(frozen=True)
class Node:
    node_gain: float = derived(Lib, 'gain')
    count: int = derived(Lib, 'count', default=3)
    tilt_deg: float = derived(Lib, 'tilt', scale=180.0 / math.pi, unit='deg')
    own: int = param(1, 'a node-only value', lo=0)

    def __post_init__(self):
        P.check(self)


@pytest.mark.parametrize('kwargs, name, detail', [
    ({'gain': 0.0}, 'gain', 'must be finite and in (0, 1], got 0.0'),
    ({'gain': 1.5}, 'gain', 'must be finite and in (0, 1], got 1.5'),
    ({'gain': math.nan}, 'gain', 'must be finite and in (0, 1], got nan'),
    ({'gain': math.inf}, 'gain', 'must be finite'),
    ({'gain': 'x'}, 'gain', 'must be a number'),
    ({'gain': True}, 'gain', 'must be a number'),
    ({'count': 0}, 'count', 'must be finite and >= 1, got 0'),
    ({'count': 1.0}, 'count', 'must be an integer'),
    ({'count': False}, 'count', 'must be an integer'),
    ({'mode': 'c'}, 'mode', "must be one of ('a', 'b'), got 'c'"),
    ({'mode': 1}, 'mode', 'must be a string'),
    ({'flag': 0}, 'flag', 'must be a bool'),
    ({'tilt': math.pi / 2}, 'tilt', 'must be finite and in [0, 1.5708)'),
    ({'limit': -1.0}, 'limit', 'must be finite and >= 0'),
    ({'count': 6, 'gain': 1.0}, 'gain', 'must be <= 0.9 when count > 5'),
])
def test_bad_values_name_the_field(kwargs, name, detail):
    with pytest.raises(ParamError) as exc:
        Lib(**kwargs)
    assert exc.value.name == name
    assert str(exc.value).startswith(f'{name} {detail}')


def test_good_values_and_bounds():
    lib = Lib(gain=1, count=1, mode='b', flag=True, tilt=0.0, limit=3)
    assert lib.gain == 1.0 and isinstance(lib.gain, float)      # int accepted for a float
    assert isinstance(lib.limit, float) and Lib(limit=None).limit is None
    Lib(gain=1e-9)                                              # open bound: just above is fine


def test_check_range_bounds():
    P.check_range('x', 3.0, 0.0, 3.0)
    P.check_range('x', 0.0, 0.0, 3.0)
    for value, kw in ((3.0, {'hi': 3.0, 'hi_open': True}), (0.0, {'lo': 0.0, 'lo_open': True}),
                      (-0.1, {'lo': 0.0}), (3.1, {'hi': 3.0})):
        with pytest.raises(ParamError):
            P.check_range('x', value, **kw)


@pytest.mark.parametrize('spec, text', [
    (P.Spec('', lo=0.0, hi=1.0), '[0, 1]'),
    (P.Spec('', lo=0.0, hi=1.0, lo_open=True, hi_open=True), '(0, 1)'),
    (P.Spec('', lo=0.0, hi=1.0 / 3.0, lo_open=True), '(0, 1/3]'),
    (P.Spec('', lo=10.0), '>= 10'),
    (P.Spec('', lo=0.5, lo_open=True), '> 0.5'),
    (P.Spec('', hi=0.0, hi_open=True), '< 0'),
    (P.Spec('', hi=2.0), '<= 2'),
    (P.Spec('', choices=('a', 'b')), '`a`, `b`'),
    (P.Spec(''), ''),
])
def test_range_text(spec, text):
    assert spec.range_text() == text


def test_derived_fields_take_default_range_unit_and_doc_from_the_library():
    node = Node()
    assert node.node_gain == 0.5 and node.count == 3
    assert node.tilt_deg == pytest.approx(30.0)
    tilt = P.spec(Node, 'tilt_deg')
    assert (tilt.lo, tilt.hi, tilt.unit, tilt.doc) == (0.0, pytest.approx(90.0), 'deg', 'an angle')
    assert P.spec(Node, 'node_gain') == P.spec(Lib, 'gain')
    with pytest.raises(ParamError) as exc:
        Node(tilt_deg=90.0)
    assert exc.value.name == 'tilt_deg'
    assert P.sourced(Node) == {'node_gain': (Lib, 'gain', 1.0), 'count': (Lib, 'count', 1.0),
                               'tilt_deg': (Lib, 'tilt', 180.0 / math.pi)}


def test_build_scales_back_and_renames_library_errors():
    lib = P.build(Node(node_gain=0.25, count=4, tilt_deg=45.0), Lib, mode='b')
    assert (lib.gain, lib.count, lib.mode) == (0.25, 4, 'b')
    assert lib.tilt == pytest.approx(math.pi / 4)
    with pytest.raises(ParamError) as exc:     # a cross-field check of the library ...
        P.build(Node(node_gain=1.0, count=6), Lib)
    assert exc.value.name == 'node_gain'       # ... names the node's field (explicit map)


def test_iter_specs_lists_every_spec_field_in_order():
    names = [name for name, *_ in P.iter_specs(Lib)]
    assert names == ['gain', 'count', 'mode', 'flag', 'tilt', 'limit']
    kinds = {name: kind for name, kind, _, _ in P.iter_specs(Lib)}
    assert kinds == {'gain': float, 'count': int, 'mode': str, 'flag': bool, 'tilt': float,
                     'limit': float}
