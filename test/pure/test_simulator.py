"""The Simulator facade (docs/CONTRACTS.md section 1): streaming, truth, validation."""

import json
import math
import re

import numpy as np
import pytest

from bearing_monitor.core.physics.simulator import Simulator, SimulatorConfig
from bearing_monitor.errors import ConfigError


@pytest.mark.parametrize('model', ['contact', 'paper'])
def test_blocks_equal_one_shot(model):
    cfg = SimulatorConfig(model=model, rear_defect='outer_race', seed=3)
    one = Simulator(cfg).generate(10000)
    sim = Simulator(cfg)
    blocks = [sim.generate(1000) for _ in range(10)]
    np.testing.assert_array_equal(np.concatenate(blocks, axis=1), one)
    sim2 = Simulator(cfg)
    odd = [sim2.generate(n) for n in (1, 4095, 4097, 0, 1807)]
    np.testing.assert_array_equal(np.concatenate(odd, axis=1), one)
    assert sim.samples_generated == 10000
    assert one.shape == (4, 10000) and np.all(np.isfinite(one))


def test_seed_changes_noise_only_slightly_and_reproducibly():
    a = Simulator(SimulatorConfig(seed=1)).generate(2000)
    b = Simulator(SimulatorConfig(seed=1)).generate(2000)
    c = Simulator(SimulatorConfig(seed=2)).generate(2000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_channels_and_ground_truth():
    sim = Simulator(SimulatorConfig())
    assert sim.channel_names == ('s1', 's2', 's3', 's4')
    assert sim.channel_bearings == {'front': ('s1', 's2'), 'rear': ('s3', 's4')}
    assert sim.sample_rate_hz == 10000.0
    gt = sim.ground_truth()
    json.dumps(gt)
    assert gt['model'] == 'contact' and gt['shaft_hz'] == 25.0
    front, rear = gt['bearings']['front'], gt['bearings']['rear']
    assert front['preset'] == '6206' and front['defect'] == 'outer_race'
    assert rear['defect'] == 'none' and rear['fault_hz'] is None
    assert front['slip'] == pytest.approx(0.015)
    np.testing.assert_allclose(front['bpfo_hz'], 89.4435 * 0.985, rtol=1e-4)
    np.testing.assert_allclose(front['ftf_hz'], 9.93817 * 0.985, rtol=1e-4)
    np.testing.assert_allclose(front['bsf_hz'], 58.4298 * 0.985, rtol=1e-4)
    np.testing.assert_allclose(front['bpfi_hz'], 9 * (25 - 9.93817 * 0.985), rtol=1e-4)
    assert front['fault_hz'] == front['bpfo_hz']


def test_paper_mode_streams_four_channels():
    sim = Simulator(SimulatorConfig(model='paper'))
    x = sim.generate(5000)
    assert x.shape == (4, 5000)
    # the defective front bearing vibrates far more than the healthy rear one
    assert x[0].std() > 10 * x[2].std()
    assert sim.last_displacement_m.shape == (4, 5000)


@pytest.mark.parametrize('kwargs, text', [
    ({'radial_clearance_m': -1e-6},
     r'radial_clearance_m must be a finite number in \[0, 0.001\] \(got -1e-06\)'),
    ({'front_defect_length_m': -2e-3},
     r'front_defect_length_m must be a finite number in \[0, 0.05\] \(got -0\.002\)'),
    ({'rear_defect_depth_m': -1e-3},
     r'rear_defect_depth_m must be a finite number in \[0, 0.01\] \(got -0\.001\)'),
    ({'front_defect_length_m': 12e-3}, r'front_defect_width_m .* raceway width .*0\.012'),
    ({'sample_rate_hz': 5000.0}, r'sample_rate_hz too low for the resonator.*got 5000\.0'),
    ({'shaft_speed_hz': math.nan}, r'shaft_speed_hz must be a finite number in .* \(got nan\)'),
    ({'radial_load_n': math.inf}, r'radial_load_n must be a finite number in .* \(got inf\)'),
    ({'noise_std_m_s2': -0.1}, r'noise_std_m_s2 must be a finite number in \[0, 1000\] '
                               r'\(got -0\.1\)'),
    ({'model': 'fem'}, r"model must be one of .* \(got 'fem'\)"),
    ({'bearing': '9999'}, r"bearing: unknown bearing preset '9999'"),
    ({'front_defect': 'crack'}, r"front_defect must be one of .* \(got 'crack'\)"),
    ({'seed': -1}, r'seed must be an integer in \[0, 2147483647\] \(got -1\)'),
    ({'slip_percent': 25.0}, r'slip_percent must be a finite number in \[0, 20\) \(got 25\.0\)'),
    ({'fourier_order': 9}, r'fourier_order must be an integer in \[1, 8\] \(got 9\)'),
])
def test_bad_config_names_field_and_value(kwargs, text):
    with pytest.raises(ConfigError, match=text):
        SimulatorConfig(**kwargs)


def test_config_error_is_a_value_error():
    with pytest.raises(ValueError):
        SimulatorConfig(radial_clearance_m=float('nan'))


def test_bad_block_size():
    sim = Simulator(SimulatorConfig(model='paper'))
    with pytest.raises(ValueError, match=r'n_samples must be an integer >= 0 \(got -5\)'):
        sim.generate(-5)
    assert sim.generate(0).shape == (4, 0)


@pytest.mark.parametrize('kwargs, words', [
    ({'radial_clearance_m': 1e-3}, 'radial_clearance_m must be <= 0.000953'),
    ({'radial_load_n': 1e9}, 'radial_load_n must be a finite number in (0, 100000] (got '
                             '1000000000.0)'),
    ({'preroll_s': 1e6}, 'preroll_s must be a finite number in [0, 10] (got 1000000.0)'),
    ({'shaft_speed_hz': 2e3, 'sample_rate_hz': 1e5},
     'shaft_speed_hz must be a finite number in (0, 1000] (got 2000.0)'),
])
def test_config_rejects_values_outside_the_model(kwargs, words) -> None:
    with pytest.raises(ValueError, match=re.escape(words)):
        SimulatorConfig(**kwargs)
