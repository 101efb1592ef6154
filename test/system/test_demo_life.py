"""``bearing-monitor demo --life``: a simulated bearing from healthy to failure, in a process."""

from __future__ import annotations

import json

import pytest
from support import run_cli

pytestmark = pytest.mark.timeout(240)


def test_demo_life_finds_the_onset_before_failure_and_its_interval_holds(ros_domain) -> None:
    out = run_cli('demo', '--life', '10', '--time-to-failure', '240', '--json', timeout=200)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result) == {'onset_s', 'initiation_s', 'failure_s', 'rows', 'degraded_rows',
                           'coverage_degraded', 'coverage_after_onset', 'final_level',
                           'diagnosis'}
    assert (result['initiation_s'], result['failure_s']) == (60.0, 240.0)
    # the defect appears at 60 s and is too small to see at first: onset well after it,
    # well before the failure
    assert 90.0 < result['onset_s'] < 200.0
    assert result['rows'] >= 150 and result['degraded_rows'] >= 100
    assert result['coverage_degraded'] >= 0.7 and result['coverage_after_onset'] >= 0.6
    assert result['final_level'] == 'ERROR' and result['diagnosis'] == 'outer_race'
    assert 'failure level of the health index calibrated on the simulated bearing' in out.stderr
    assert 'true' in out.stderr and 'degrading' in out.stderr and 'blocks' in out.stderr


def test_demo_life_refuses_a_healthy_bearing(ros_domain) -> None:
    out = run_cli('demo', '--life', '--fault', 'none', timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == ('bearing-monitor demo: --life grows a front defect in the '
                                  'contact model: use a --fault other than none and --model '
                                  'contact')
