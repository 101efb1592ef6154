"""Condition indicators against analytic values (bearing_monitor.core.health.indicators)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bearing_monitor.core.health.indicators import (
    INDICATORS,
    PRONOSTIA_BEARING,
    IndicatorConfig,
    compute_indicators,
    indicator_table,
    window_indicators,
)
from bearing_monitor.errors import ConfigError, InputError

FS = 25600.0
N = 2560
T = np.arange(N) / FS
G = 9.80665


def col(values: np.ndarray, name: str) -> np.ndarray:
    return values[..., INDICATORS.index(name)]


def test_sine_rms_peak_crest_kurtosis_velocity():
    amp, f = 2.0, 160.0  # 16 whole periods in 0.1 s
    v = compute_indicators((amp * np.sin(2 * np.pi * f * T))[None], fs_hz=FS)[0]
    assert_allclose(col(v, 'rms_g'), amp / math.sqrt(2), rtol=1e-9)
    assert_allclose(col(v, 'peak_g'), amp, rtol=1e-3)
    assert_allclose(col(v, 'crest'), math.sqrt(2), rtol=1e-3)
    assert_allclose(col(v, 'kurtosis'), 1.5, rtol=1e-9)
    # velocity of a g sine: a / (2 pi f) RMS, in mm/s
    assert_allclose(col(v, 'velocity_mm_s'), amp * G / (2 * np.pi * f) / math.sqrt(2) * 1e3,
                    rtol=1e-6)


def test_bands_split_a_low_and_a_high_tone():
    x = 1.0 * np.sin(2 * np.pi * 500.0 * T) + 0.5 * np.sin(2 * np.pi * 8000.0 * T)
    v = compute_indicators(x[None], fs_hz=FS)[0]
    assert_allclose(col(v, 'lowband_g'), 1.0 / math.sqrt(2), rtol=1e-9)
    assert_allclose(col(v, 'highband_g'), 0.5 / math.sqrt(2), rtol=1e-9)
    assert_allclose(col(v, 'rms_g'), math.sqrt(0.5 + 0.125), rtol=1e-9)


def test_gaussian_noise_statistics():
    rng = np.random.default_rng(3)
    v = compute_indicators(0.3 * rng.standard_normal((200, 1, N)), fs_hz=FS)[:, 0]
    assert_allclose(np.mean(col(v, 'rms_g')), 0.3, rtol=5e-3)
    assert_allclose(np.mean(col(v, 'kurtosis')), 3.0, atol=0.05)
    # E[max |x|] / sigma for 2560 Gaussian samples is about 3.6
    assert 3.3 < np.mean(col(v, 'crest')) < 3.9
    # white noise: the 10-1000 Hz band holds 990 / 12800 of the power
    assert_allclose(np.mean(col(v, 'lowband_g') ** 2) / 0.09, 990 / 12800, rtol=0.05)


def test_envelope_of_an_amplitude_modulated_carrier():
    amp, depth, fm = 1.0, 0.5, 100.0
    x = amp * (1 + depth * np.cos(2 * np.pi * fm * T)) * np.sin(2 * np.pi * 5000.0 * T)
    v = compute_indicators(x[None], fs_hz=FS)[0]
    # |c| = amp (1 + depth cos): its 10-1000 Hz RMS is amp depth / sqrt(2)
    assert_allclose(col(v, 'envelope_g'), amp * depth / math.sqrt(2), rtol=1e-3)


def impacts(rate_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Decaying 6 kHz bursts at ``rate_hz`` plus noise (an idealised bearing fault)."""
    x = 0.05 * rng.standard_normal(N)
    for t0 in np.arange(0.0, 0.1, 1.0 / rate_hz):
        tt = T - t0
        on = tt >= 0
        x[on] += np.exp(-tt[on] * 2000.0) * np.sin(2 * np.pi * 6000.0 * tt[on])
    return x


def test_line_levels_name_the_family_of_an_impact_train():
    shaft = 30.0
    bpfo = PRONOSTIA_BEARING.frequencies(shaft).bpfo_hz
    rng = np.random.default_rng(5)
    v = compute_indicators(np.stack([impacts(bpfo, rng)[None] for _ in range(5)]),
                           fs_hz=FS, shaft_hz=shaft)[:, 0]
    noise = compute_indicators(0.05 * rng.standard_normal((20, 1, N)), fs_hz=FS,
                               shaft_hz=shaft)[:, 0]
    outer = np.median(col(v, 'line_outer_race'))
    assert outer > 3.0 * max(np.median(col(v, k)) for k in ('line_inner_race', 'line_ball',
                                                            'line_cage'))
    assert outer > 3.0 * np.median(col(noise, 'line_outer_race'))
    assert 1.0 < np.median(col(noise, 'line_outer_race')) < 3.0


def test_line_levels_need_a_shaft_speed():
    v = compute_indicators(np.sin(2 * np.pi * 160.0 * T)[None], fs_hz=FS)[0]
    assert np.all(np.isnan(v[INDICATORS.index('line_outer_race'):]))
    assert np.all(np.isfinite(v[:INDICATORS.index('line_outer_race')]))


def test_batch_equals_one_window_at_a_time():
    rng = np.random.default_rng(8)
    x = rng.standard_normal((70, 2, N))  # more than one internal batch
    batch = compute_indicators(x, fs_hz=FS, shaft_hz=25.0)
    single = np.stack([compute_indicators(w, fs_hz=FS, shaft_hz=25.0) for w in x])
    assert_allclose(batch, single, rtol=1e-12)


def test_named_rows():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((3, 2, N))
    tab = indicator_table(x, t_s=[0.0, 10.0, 20.0], fs_hz=FS, channels=('h', 'v'), shaft_hz=25.0)
    assert tab.names[0] == 'h.rms_g' and tab.names[-1] == 'v.line_cage'
    row = window_indicators(x[1], fs_hz=FS, channels=('h', 'v'), shaft_hz=25.0)
    assert row == tab.row(1)
    assert_allclose(tab.column('v.kurtosis'), compute_indicators(x, fs_hz=FS)[:, 1, 3])
    with pytest.raises(KeyError, match='no indicator'):
        tab.column('x.rms_g')


@pytest.mark.parametrize(('x', 'match'), [
    (np.full((1, N), np.nan), 'NaN or infinite'),
    (np.zeros((1, 10)), r'N >= 64'),
    (np.zeros(N), r'shape \(C, N\)'),
])
def test_bad_windows(x, match):
    with pytest.raises(InputError, match=match):
        compute_indicators(x, fs_hz=FS)


def test_bad_options():
    with pytest.raises(ConfigError, match=r'envelope_max_hz must exceed envelope_min_hz'):
        IndicatorConfig(envelope_min_hz=500.0, envelope_max_hz=100.0)
    with pytest.raises(ConfigError, match=r'lowband_hz must have its high edge above its low '
                       r'edge \(got 100.0, 10.0\)'):
        IndicatorConfig(lowband_hz=(100.0, 10.0))
    with pytest.raises(ConfigError, match=r'lowband_hz must be a sequence of 2 values'):
        IndicatorConfig(lowband_hz=(10.0,))
    with pytest.raises(ConfigError, match=r'harmonics must be an integer in \[1, 20\] \(got 0\)'):
        IndicatorConfig(harmonics=0)
    with pytest.raises(ConfigError, match=r'fs_hz must be a finite number > 0 \(got -1.0\)'):
        compute_indicators(np.zeros((1, N)), fs_hz=-1.0)


def test_a_band_the_stream_cannot_see_is_nan():
    # 10 kHz: the 5-12.8 kHz band starts at the Nyquist frequency, the rest is measurable
    fs = 10000.0
    t = np.arange(10000) / fs
    x = np.sin(2 * np.pi * 200.0 * t) + 0.1 * np.sin(2 * np.pi * 3000.0 * t)
    v = compute_indicators(x[None], fs_hz=fs, shaft_hz=25.0)[0]
    assert np.isnan(col(v, 'highband_g'))
    assert_allclose(col(v, 'lowband_g'), 1.0 / math.sqrt(2), rtol=1e-9)
    assert np.isfinite(col(v, 'envelope_g'))
    low = compute_indicators(x[None, :1600], fs_hz=1600.0, shaft_hz=25.0)[0]  # 800 Hz Nyquist
    assert np.isnan(col(low, 'highband_g')) and np.isnan(col(low, 'envelope_g'))
    assert np.isfinite(col(low, 'lowband_g'))
    assert np.all(np.isnan(low[INDICATORS.index('line_outer_race'):]))
