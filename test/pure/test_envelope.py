"""Envelope analysis against analytic signals: impulse trains, AM tones, pure sines."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import FS, impulse_train

from bearing_monitor.core.diagnosis.analysis import AnalysisConfig, analyze_window
from bearing_monitor.core.dsp.envelope import (
    complex_envelope,
    squared_envelope_spectrum,
)
from bearing_monitor.core.dsp.spectra import interpolate_peak


def peak_near(spec, df, f, half_width_hz=3.0):
    k0, k1 = int((f - half_width_hz) / df), int((f + half_width_hz) / df) + 1
    k = k0 + int(np.argmax(spec[k0:k1]))
    return interpolate_peak(spec, k, df)[0]


def test_impulse_rate_is_found_within_0p2_percent_in_a_fixed_band():
    x = impulse_train(87.9)
    df, ses = squared_envelope_spectrum(x, fs_hz=FS, band_hz=(2000.0, 4000.0),
                                        max_frequency_hz=1000.0)
    assert df == pytest.approx(0.5)
    k = int(np.argmax(ses[int(20 / df):])) + int(20 / df)
    f = interpolate_peak(ses, k, df)[0]
    assert abs(f - 87.9) / 87.9 < 0.002
    for h in (2, 3):
        assert abs(peak_near(ses, df, h * 87.9) - h * 87.9) / (h * 87.9) < 0.002


def test_impulse_rate_is_found_within_0p2_percent_through_analyze_window():
    x = impulse_train(87.9, seconds=1.0, seed=4)
    ch = analyze_window(x[None], fs_hz=FS, channel_names=['s1']).channels[0]
    lo, hi = ch.band_hz
    assert lo < 3000.0 < hi
    ses, df = ch.envelope_spectrum, ch.envelope_df_hz
    assert df == pytest.approx(1.0)
    assert abs(peak_near(ses, df, 87.9) - 87.9) / 87.9 < 0.002
    assert ses.size == int(1000 / df) + 1


def test_am_tone_gives_the_analytic_squared_envelope_lines():
    t = np.arange(20000) / FS
    a, m, fm = 2.0, 0.4, 50.0
    x = a * (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * 3000.0 * t)
    _env_fs, c = complex_envelope(x, fs_hz=FS, band_hz=(2500.0, 3500.0))
    assert_allclose(np.abs(c)[100:-100].max(), a * (1 + m), rtol=1e-3)
    df, ses = squared_envelope_spectrum(x, fs_hz=FS, band_hz=(2500.0, 3500.0))
    # |c|^2 = a^2 (1 + m^2/2) + 2 m a^2 cos(w t) + m^2 a^2 / 2 cos(2 w t)
    assert_allclose(ses[int(fm / df)], 2 * m * a ** 2, rtol=1e-3)
    assert_allclose(ses[int(2 * fm / df)], m ** 2 * a ** 2 / 2, rtol=1e-3)


def test_pure_sine_has_no_envelope_line():
    t = np.arange(10000) / FS
    x = 3.0 * np.sin(2 * np.pi * 3000.0 * t)
    _df, ses = squared_envelope_spectrum(x, fs_hz=FS, band_hz=(2500.0, 3500.0),
                                        max_frequency_hz=500.0)
    assert ses[1:].max() < 1e-9 * 9.0
    ch = analyze_window(x[None] + 1e-3 * np.random.default_rng(0).standard_normal((1, 10000)),
                        fs_hz=FS, channel_names=['s'],
                        config=AnalysisConfig(prewhiten=False, band_selection='fixed',
                                              fixed_band_hz=(2500.0, 3500.0))).channels[0]
    # with a little noise, nothing stands above the noise floor of the envelope
    # spectrum (the tone x noise cross term fills 0 .. 500 Hz evenly)
    e = ch.envelope_spectrum[5:400]
    assert e.max() < 6 * np.median(e)


@pytest.mark.parametrize('band', [(-1.0, 100.0), (300.0, 200.0), (100.0, 6000.0),
                                  (float('nan'), 10.0)])
def test_bad_bands_are_rejected(band):
    with pytest.raises(ValueError, match='band_hz must satisfy'):
        complex_envelope(np.ones(1000), fs_hz=FS, band_hz=band)


def test_band_without_bins_is_rejected():
    with pytest.raises(ValueError, match='holds no FFT bin'):
        complex_envelope(np.ones(100), fs_hz=FS, band_hz=(10.0, 20.0))


def test_all_channels_at_once_equal_channel_by_channel():
    """squared_envelope_spectra (what analyze_window runs): one band per channel, the
    same spectra as squared_envelope_spectrum one channel at a time."""
    import scipy.fft

    from bearing_monitor.core.dsp.envelope import squared_envelope_spectra

    rng = np.random.default_rng(11)
    x = np.vstack([impulse_train(97.0, seed=s) for s in range(3)] +
                  [rng.standard_normal(impulse_train(97.0).size)])
    fs = FS
    spec = scipy.fft.rfft(x, axis=-1)
    bands = [(2000.0, 3500.0), (0.5, fs / 2), (1000.0, 1600.0), (3000.0, 4000.0)]
    rate = 2.0 * max(*(hi - lo for lo, hi in bands), 1000.0)
    df, batch = squared_envelope_spectra(spec, n_samples=x.shape[1], fs_hz=fs, bands_hz=bands,
                                         max_frequency_hz=1000.0, segment_s=1.0,
                                         min_rate_hz=rate)
    for j, band in enumerate(bands):
        df1, one = squared_envelope_spectrum(x[j], fs_hz=fs, band_hz=band,
                                             max_frequency_hz=1000.0, segment_s=1.0,
                                             min_rate_hz=rate, spectrum=spec[j])
        assert df1 == df
        np.testing.assert_allclose(batch[j], one, rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match='bands_hz has 3 bands for 4 channels'):
        squared_envelope_spectra(spec, n_samples=x.shape[1], fs_hz=fs, bands_hz=bands[:3])
