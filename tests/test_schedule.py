from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lc_envs.schedule import EnergySchedule


def test_constant_and_steps():
    assert EnergySchedule(0.5)(123.0) == 0.5
    s = EnergySchedule([(0, 1.0), (20, 0.0)])
    assert s(0.0) == 1.0 and s(19.999) == 1.0 and s(20.0) == 0.0 and s(40.0) == 0.0
    assert s.segments(40.0) == [(0.0, 20.0, 1.0), (20.0, 40.0, 0.0)]
    assert s.segments(10.0) == [(0.0, 10.0, 1.0)]


@pytest.mark.parametrize(
    ("spec", "match"),
    [(-1.0, ">= 0"), ([(1.0, 1.0)], "start at time 0"), ([(0, 1.0), (0, 2.0)], "increasing"),
     ("abc", "number"), ([], "at least one"), (float("nan"), "finite")],
)
def test_invalid_schedules(spec, match):
    with pytest.raises(ValueError, match=match):
        EnergySchedule(spec)


@given(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=5), st.floats(0.0, 100.0))
def test_value_is_the_last_step_started(values, t):
    times = [5.0 * i for i in range(len(values))]
    s = EnergySchedule(list(zip(times, values, strict=True)))
    expected = [v for ti, v in zip(times, values, strict=True) if ti <= t][-1]
    assert s(t) == expected
