"""A defect that grows over simulated time: the laws, the simulator, the truth's life."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from bearing_monitor.core.health.indicators import INDICATORS, compute_indicators
from bearing_monitor.core.physics.growth import defect_length_m, remaining_life_s
from bearing_monitor.core.physics.simulator import Simulator, SimulatorConfig
from bearing_monitor.errors import ConfigError, InputError
from bearing_monitor.wire.payloads import LifeTruth, decode_truth, life_truth

LIFE = {'defect_growth': 'exponential', 'defect_initiation_s': 1.0, 'time_to_failure_s': 4.0,
        'initial_defect_fraction': 0.1, 'front_defect_length_m': 1e-3}


def test_growth_laws():
    kw = {'final_length_m': 1e-3, 'initiation_s': 100.0, 'failure_s': 400.0,
          'initial_fraction': 0.1}
    exp = [defect_length_m(t, law='exponential', **kw) for t in (0.0, 99.9, 100.0, 250.0, 400.0,
                                                                  1e4)]
    assert exp == pytest.approx([0.0, 0.0, 1e-4, math.sqrt(0.1) * 1e-3, 1e-3, 1e-3])
    # a constant relative rate: equal steps in time multiply the length by equal factors
    a, b, c = (defect_length_m(t, law='exponential', **kw) for t in (150.0, 250.0, 350.0))
    assert b / a == pytest.approx(c / b)
    assert defect_length_m(250.0, law='linear', **kw) == pytest.approx(0.55e-3)
    assert defect_length_m(50.0, law='none', **kw) == 1e-3
    assert remaining_life_s(150.0, 400.0) == 250.0 and remaining_life_s(500.0, 400.0) == 0.0


def test_no_growth_keeps_the_fixed_defect_bit_for_bit():
    fixed = Simulator(SimulatorConfig()).generate(20000)
    same = Simulator(SimulatorConfig(defect_growth='exponential', defect_initiation_s=0.0,
                                     initial_defect_fraction=1.0)).generate(20000)
    assert_array_equal(same, fixed)
    truth = Simulator(SimulatorConfig()).ground_truth()
    assert 'remaining_life_s' not in truth
    assert truth['bearings']['front']['defect_length_m'] == 2e-3


def test_growing_defect_is_block_size_independent_and_grows():
    cfg = SimulatorConfig(**LIFE)
    one = Simulator(cfg).generate(45000)
    sim = Simulator(cfg)
    parts = [sim.generate(n) for n in (1, 4095, 4097, 9999, 26808)]
    assert_array_equal(np.concatenate(parts, axis=1), one)
    # healthy before initiation at 1 s, then the 10-1000 Hz vibration rises with the defect
    x = one[:2].reshape(2, -1, 5000).transpose(1, 0, 2) / 9.80665
    low = compute_indicators(x, fs_hz=10000.0)[:, :, INDICATORS.index('lowband_g')].mean(axis=1)
    healthy = compute_indicators(Simulator(SimulatorConfig(front_defect='none')).generate(
        10000)[:2].reshape(2, 2, 5000).transpose(1, 0, 2) / 9.80665, fs_hz=10000.0)
    h = healthy[:, :, INDICATORS.index('lowband_g')].mean()
    assert low[0] == pytest.approx(h, rel=0.3)                 # 0-0.5 s: no defect yet
    assert low[-1] > 20.0 * low[2]                             # 4-4.5 s vs 1-1.5 s
    assert np.all(np.diff(low[2:8]) > 0)                       # rising from 1 s to 4 s


def test_truth_carries_the_remaining_life():
    sim = Simulator(SimulatorConfig(**LIFE))
    sim.generate(25000)
    truth = sim.ground_truth()
    json.dumps(truth)
    assert truth['simulated_s'] == 2.5 and truth['remaining_life_s'] == 1.5
    assert (truth['time_to_failure_s'], truth['defect_initiation_s']) == (4.0, 1.0)
    assert truth['defect_growth'] == 'exponential'
    # the defect at 2.5 s (resized every 4096 samples: the step that holds 24576)
    want = 1e-3 * 0.1 ** (1.0 - (24576 / 10000.0 - 1.0) / 3.0)
    assert truth['bearings']['front']['defect_length_m'] == pytest.approx(want)
    assert truth['bearings']['front']['defect'] == 'outer_race'
    early = Simulator(SimulatorConfig(**LIFE)).ground_truth()
    assert early['bearings']['front']['defect'] == 'none' and early['remaining_life_s'] == 4.0
    life = life_truth({**truth, 'stamp_ns': 10_000_000_000})
    assert life == LifeTruth(2.5, 1.5, 4.0, 1.0, 10_000_000_000)
    assert life.remaining_at(10_500_000_000) == pytest.approx(1.0)
    assert life.remaining_at(20_000_000_000) == 0.0


class _Msg:
    def __init__(self, payload: dict) -> None:
        self.data = json.dumps(payload)


def test_truth_life_fields_are_checked():
    truth = Simulator(SimulatorConfig(**LIFE)).ground_truth()
    assert life_truth(decode_truth(_Msg(truth))).remaining_life_s == 4.0
    assert life_truth(Simulator(SimulatorConfig()).ground_truth()) is None
    with pytest.raises(InputError, match=r"bearing/truth: life fields \['simulated_s'"):
        decode_truth(_Msg({**truth, 'simulated_s': 'soon'}))
    with pytest.raises(InputError, match='life fields must be finite and >= 0'):
        decode_truth(_Msg({**truth, 'remaining_life_s': -1.0}))
    with pytest.raises(InputError, match='has no stamp_ns'):
        life_truth(truth).remaining_at(0)


@pytest.mark.parametrize(('kwargs', 'text'), [
    ({'defect_growth': 'quadratic'}, "defect_growth must be one of ('none', 'linear', "
                                     "'exponential') (got 'quadratic')"),
    ({**LIFE, 'model': 'paper'}, "defect_growth 'exponential' needs model='contact'"),
    ({**LIFE, 'defect_initiation_s': 5.0}, 'defect_initiation_s must be before '
                                           'time_to_failure_s (got 5.0 >= 4.0)'),
    ({**LIFE, 'front_defect': 'none'}, 'needs a front or rear defect to grow'),
    ({**LIFE, 'initial_defect_fraction': 0.0}, 'initial_defect_fraction must be a finite '
                                               'number in (0, 1] (got 0.0)'),
])
def test_bad_growth_settings(kwargs, text):
    with pytest.raises(ConfigError) as exc:
        SimulatorConfig(**kwargs)
    assert text in str(exc.value)
