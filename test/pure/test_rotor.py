"""Rotor of Table 2 and the paper-mode response (Eq. 1/17, Fig. 9)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from bearing_monitor.core.physics.bearing import bearing_preset
from bearing_monitor.core.physics.defects import Defect
from bearing_monitor.core.physics.rotor import RotorParameters, bearing_stiffness_fits
from bearing_monitor.core.physics.simulator import Simulator, SimulatorConfig


def test_rotor_constants_match_the_physics_notes():
    r = RotorParameters()
    assert_allclose(r.bending_stiffness_n_m, 4.33e7, rtol=5e-3)
    assert_allclose(r.unbalance_force_n(25.0), 0.31, rtol=0.01)


def test_bad_rotor_parameters():
    with pytest.raises(ValueError,
                       match=r'damping_ratio must be a finite number in \(0, 1\) \(got 1\.5\)'):
        RotorParameters(damping_ratio=1.5)
    with pytest.raises(ValueError, match='span_m .* nan'):
        RotorParameters(span_m=float('nan'))


def test_paper_fits_use_bpfo_as_fundamental():
    fx, fy = bearing_stiffness_fits(bearing_preset('6206'), shaft_hz=25.0, bearing_load_n=309.6,
                                    clearance_m=10e-6,
                                    defect=Defect('outer_race', 2e-3, 1.5e-3, 0.0))
    assert_allclose(fy.fundamental_hz, 89.4435, rtol=1e-5)
    assert fx.order == fy.order == 8
    assert 0.85 < fy.r2 <= 1.0 and 0.85 < fx.r2 <= 1.0
    # the defect lowers the mean vertical stiffness below the healthy one
    _, healthy = bearing_stiffness_fits(bearing_preset('6206'), shaft_hz=25.0,
                                        bearing_load_n=309.6, clearance_m=10e-6, defect=None)
    assert fy.a0 < healthy.a0


def test_paper_mode_vertical_spectrum_has_the_papers_lines():
    sim = Simulator(SimulatorConfig(model='paper', slip_percent=0.0,
                                    slip_fluctuation_percent=0.0, noise_std_m_s2=0.0))
    sim.generate(20000)
    y = sim.last_displacement_m[1]  # front journal, vertical, m
    assert_allclose(y.mean(), 1.86e-5, rtol=0.1)  # static sag on the bearing + rotor springs
    y = y - y.mean()
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, 1 / sim.sample_rate_hz)
    df = f[1]
    peaks, _ = signal.find_peaks(spec)
    peaks = peaks[(f[peaks] > 5) & (f[peaks] < 300)]  # the range of the paper's Fig. 9
    top = np.sort(f[peaks[np.argsort(spec[peaks])[::-1][:4]]])
    assert_allclose(top, [25.0, 89.44, 178.89, 268.33], atol=df)


def test_paper_mode_rejects_non_outer_defects():
    with pytest.raises(ValueError, match="front_defect: paper mode .* 'inner_race'"):
        SimulatorConfig(model='paper', front_defect='inner_race')


def test_paper_command_writes_figures_and_summary(tmp_path):
    from bearing_monitor.cli import main

    out = tmp_path / 'paper'
    assert main(['paper', '--out', str(out), '--duration-s', '1.0']) == 0
    summary = __import__('json').loads((out / 'summary.json').read_text())
    assert_allclose([summary[k] for k in ('bpfo_hz', 'bpfi_hz', 'bsf_hz', 'ftf_hz')],
                    [89.44, 135.56, 58.43, 9.94], atol=0.01)
    assert_allclose(summary['stiffness_period_s'], 0.01118, atol=5e-6)
    for key in ('horizontal', 'vertical'):
        r2 = summary['r2_by_order'][key]
        assert len(r2) == 8 and np.all(np.diff(r2) >= -1e-12)
    assert_allclose(sorted(summary['spectrum_peaks_hz'][:4]), [25.0, 89.44, 178.89, 268.33],
                    atol=1.0)
    assert abs(summary['envelope_peak_hz'] - summary['slipped_bpfo_hz']) \
        <= 0.01 * summary['slipped_bpfo_hz']
    assert {p.name for p in out.glob('*.png')} == {
        'stiffness_fourier.png', 'r2_by_order.png', 'vertical_response.png',
        'vertical_spectrum.png', 'envelope_spectrum.png'}


def test_paper_command_rejects_bad_duration(tmp_path, capsys):
    from bearing_monitor.cli import main

    assert main(['paper', '--out', str(tmp_path), '--duration-s', 'nan']) == 2
    assert capsys.readouterr().err.strip() == \
        'bearing-monitor paper: --duration-s must be in [0.5, 60] s (got nan)'
