"""croprow_ros1.nodes._params: node dataclasses from the private parameter dict, named errors."""

from dataclasses import dataclass, fields

import pytest

from croprow_ros1.nodes import _params
from croprow_ros1.nodes.paramdoc import NODES
from croprow_ros1.params import ParamError, default_of, param, sourced, spec


@dataclass(frozen=True)
class P:
    name: str = param('a', 'a name')
    count: int = param(1, 'a count', lo=0)
    gain: float = param(0.5, 'a gain', lo=0.0, hi=1.0, lo_open=True)
    flag: bool = param(False, 'a flag')

    def __post_init__(self):
        _params.validate(self)


def test_from_dict_types_and_defaults():
    p = _params.from_dict(P, {'count': 3, 'gain': 1, 'flag': True, 'unknown': 4})
    assert p == P(count=3, gain=1.0, flag=True) and isinstance(p.gain, float)
    assert _params.from_dict(P, {}) == P()


@pytest.mark.parametrize('values, match', [
    ({'name': 1}, '~name must be a string'),
    ({'count': True}, '~count must be an integer'),
    ({'count': 1.0}, '~count must be an integer'),
    ({'gain': 'x'}, '~gain must be a number'),
    ({'gain': False}, '~gain must be a number'),
    ({'flag': 0}, '~flag must be a bool'),
    ({'gain': 0.0}, r'~gain must be finite and in \(0, 1\]'),
    ({'gain': float('nan')}, '~gain must be finite'),
])
def test_bad_values_name_the_parameter(values, match):
    with pytest.raises(ParamError, match='^' + match) as exc:
        _params.from_dict(P, values)
    assert exc.value.name.startswith('~')


def test_not_a_dict_and_unknown_keys():
    with pytest.raises(ValueError, match='dict'):
        _params.from_dict(P, ['count'])
    assert _params.unknown_keys(P, {'count': 1, 'typo': 2, 'b': 3}) == ['b', 'typo']
    assert _params.unknown_keys(P, 'x') == []


@pytest.mark.parametrize('node', sorted(NODES))
def test_node_defaults_are_the_library_defaults(node):
    """Each derived node field's default is its library field's (scaled), with its spec."""
    cls, _ = NODES[node]
    params = cls()
    for name, (src, lib_name, scale) in sourced(cls).items():
        if name in ('refine_px', 'wide_search', 'anchor_peaks'):
            # the detector's scan defaults are the runtime's (PerceptionConfig): the U-Net refit
            # (measured), the wide search for rows seen at a large heading and the band's
            # second anchor peak (a neighbour that wins the argmax)
            from croprow_ros1.perception.pipeline import PerceptionConfig

            assert getattr(params, name) == getattr(PerceptionConfig().scan, name), name
            continue
        assert getattr(params, name) == pytest.approx(default_of(src, lib_name) * scale
                                                      if scale != 1.0 else
                                                      default_of(src, lib_name)), name
        assert spec(cls, name).doc == spec(src, lib_name).doc


@pytest.mark.parametrize('node', sorted(NODES))
def test_every_node_field_has_a_spec(node):
    cls, _ = NODES[node]
    assert all('spec' in f.metadata for f in fields(cls))
