"""croprow_ros1.nodes._params: typed parameter loading shared by the nodes."""

from dataclasses import dataclass

import pytest

from croprow_ros1.nodes import _params


@dataclass(frozen=True)
class P:
    name: str = 'a'
    count: int = 1
    gain: float = 0.5
    flag: bool = False

    def __post_init__(self):
        _params.in_range('gain', self.gain, 0.0, 1.0, lo_open=True)


def test_from_dict_types_and_defaults():
    p = _params.from_dict(P, {'count': 3, 'gain': 1, 'flag': True})
    assert p == P(count=3, gain=1.0, flag=True) and isinstance(p.gain, float)
    assert _params.from_dict(P, {}) == P()


@pytest.mark.parametrize('values, match', [
    ({'name': 1}, '~name must be a string'),
    ({'count': True}, '~count must be an integer'),
    ({'count': 1.0}, '~count must be an integer'),
    ({'gain': 'x'}, '~gain must be a number'),
    ({'gain': False}, '~gain must be a number'),
    ({'flag': 0}, '~flag must be a bool'),
    ({'gain': 0.0}, r'~gain must be finite and in \(0.0, 1.0\]'),
    ({'gain': float('nan')}, '~gain'),
])
def test_bad_values_name_the_parameter(values, match):
    with pytest.raises(ValueError, match=match):
        _params.from_dict(P, values)


def test_not_a_dict_and_unknown_keys():
    with pytest.raises(ValueError, match='dict'):
        _params.from_dict(P, ['count'])
    assert _params.unknown_keys(P, {'count': 1, 'typo': 2, 'b': 3}) == ['b', 'typo']


def test_load_warns_about_unknown_keys():
    warnings = []

    class FakeRospy:

        @staticmethod
        def get_param(name, default=None):
            assert name == '~'
            return {'count': 2, 'cuont': 3}

        @staticmethod
        def logwarn(fmt, *args):
            warnings.append(fmt % args)

    assert _params.load(P, FakeRospy, 'node') == P(count=2)
    assert len(warnings) == 1 and '~cuont' in warnings[0]


def test_in_range_messages():
    with pytest.raises(ValueError, match='>= 10'):
        _params.in_range('rate', 5.0, 10.0)
    with pytest.raises(ValueError, match='< 3'):
        _params.in_range('x', 3.0, hi=3.0, hi_open=True)
    _params.in_range('x', 3.0, 0.0, 3.0)
