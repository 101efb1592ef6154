"""Fault bands (bearingFaultBands) and band metrics (faultBandMetrics)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.diagnosis.families import (
    band_metrics,
    fault_bands,
    match_family,
)
from bearing_monitor.core.dsp.lines import local_background
from bearing_monitor.core.physics.bearing import bearing_preset

FR = 1750 / 60.0     # CWRU nominal speed, Hz
G6205 = bearing_preset('6205')


def by_label(bands):
    return {b.label: b for b in bands}


def test_bands_sit_on_the_published_cwru_orders():
    b = by_label(fault_bands(G6205, FR, harmonics=2, sidebands=1))
    # CWRU data README: BPFO 3.5848, BPFI 5.4152, BSF 2.3568, FTF 0.3983 x shaft speed
    assert_allclose(b['BPFO x1'].center_hz / FR, 3.5848, rtol=2e-4)
    assert_allclose(b['BPFI x1'].center_hz / FR, 5.4152, rtol=2e-4)
    assert_allclose(b['BSF x1'].center_hz / FR, 2.3568, rtol=2e-4)
    assert_allclose(b['FTF x1'].center_hz / FR, 0.3983, rtol=2e-4)
    assert_allclose(b['2xBSF x2'].center_hz, 4 * b['BSF x1'].center_hz)
    assert_allclose(b['BPFI x2 +1 fr'].center_hz, b['BPFI x2'].center_hz + FR)
    assert_allclose(b['2xBSF x1 -1 FTF'].center_hz,
                    b['2xBSF x1'].center_hz - b['FTF x1'].center_hz)
    assert 'BPFO x1 +1 fr' not in b


def test_band_edges_follow_the_slip_tolerance():
    b = by_label(fault_bands(G6205, FR, harmonics=3, slip_tolerance=0.02, slip_over=0.01))
    c = b['BPFO x3'].center_hz
    assert_allclose(b['BPFO x3'].lo_hz, c * 0.98)
    assert_allclose(b['BPFO x3'].hi_hz, c * 1.01)
    # five families x three harmonics, sidebands +-1 around BPFI and 2xBSF
    assert len(b) == 5 * 3 + 2 * 3 * 2


@pytest.mark.parametrize('kwargs, text', [
    ({'harmonics': 0}, 'harmonics must be an integer >= 1'),
    ({'sidebands': -1}, 'sidebands must be an integer >= 0'),
    ({'slip_tolerance': 0.7}, 'slip_tolerance and slip_over must be in'),
])
def test_bad_band_options(kwargs, text):
    with pytest.raises(ValueError, match=text):
        fault_bands(G6205, FR, **kwargs)


def line_spectrum(lines, df=0.5, size=2001, floor=1.0, seed=0):
    rng = np.random.default_rng(seed)
    s = floor * np.abs(rng.normal(1.0, 0.05, size))
    for f, a in lines:
        k = f / df
        k0 = int(np.floor(k))
        frac = k - k0
        s[k0] += a * (1 - frac)
        s[k0 + 1] += a * frac
    return df, s


def test_metrics_report_peak_power_and_prominence():
    bpfo = G6205.frequencies(FR).bpfo_hz
    df, s = line_spectrum([(bpfo * 0.99, 30.0)])
    bands = fault_bands(G6205, FR, harmonics=1, sidebands=0)
    m = {x.band.label: x for x in band_metrics(s, df, bands)}
    assert abs(m['BPFO x1'].peak_hz - bpfo * 0.99) < df / 2
    assert m['BPFO x1'].prominence_db > 20 * np.log10(10.0)
    assert abs(m['BPFI x1'].prominence_db) < 3.0
    assert m['BPFO x1'].band_power > 100.0


def test_local_background_ignores_isolated_lines():
    s = np.ones(500)
    s[250] = 100.0
    bg = local_background(s, 1.0, half_width_hz=10.0)
    assert_allclose(bg, 1.0)


def test_family_is_found_at_the_slipped_frequency():
    f = G6205.frequencies(FR).bpfo_hz * 0.985
    df, s = line_spectrum([(f, 12.0), (2 * f, 8.0), (3 * f, 5.0)])
    bg = local_background(s, df)
    m = match_family(s, bg, df, kind='outer_race', label='BPFO', nominal_hz=f / 0.985,
                     harmonics=3, slip=0.03, slip_over=0.005, tolerance_bins=1,
                     line_ratio=3.0)
    assert m.n_lines == 3
    assert abs(m.fundamental_hz - f) < 0.05
    assert m.score > np.log(10) + np.log(6) + np.log(3)
    assert [ln.label for ln in m.lines] == ['BPFO x1', 'BPFO x2', 'BPFO x3']


def test_noise_floor_scores_low():
    df, s = line_spectrum([])
    bg = local_background(s, df)
    m = match_family(s, bg, df, kind='inner_race', label='BPFI', nominal_hz=158.0,
                     harmonics=3, slip=0.03, slip_over=0.005, tolerance_bins=1,
                     line_ratio=3.0, sideband_hz=FR, sideband_label='fr')
    assert m.n_lines == 0 and m.score < 1.0
