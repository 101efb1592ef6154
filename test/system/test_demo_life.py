"""``bearing-monitor demo --life``: a simulated bearing from healthy to failure, in a process."""

from __future__ import annotations

import json
import time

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


@pytest.mark.timeout(120)
@pytest.mark.parametrize('argv', [['demo', '--duration', '60'],
                                  ['demo', '--life', '10', '--time-to-failure', '600']])
def test_ctrl_c_stops_a_demo_with_130_and_no_traceback(ros_domain, argv) -> None:
    """SIGINT while the nodes spin: 'demo: interrupted', exit 130, never an RCLError
    traceback (rclpy's handler shuts the context down between two spin_once calls)."""
    import signal

    from support import Child

    for delay in (0.0, 0.35):   # two moments relative to the progress lines
        child = Child('-m', 'bearing_monitor.cli', *argv)
        assert child.wait_for('t=' if '--life' not in argv else '%', 60.0), child.text()
        time.sleep(delay)
        code = child.stop(signal.SIGINT, 20.0)
        text = child.text()
        assert code == 130, text[-3000:]
        assert 'demo: interrupted' in text and 'Traceback' not in text, text[-3000:]
