"""Spectra, Welch PSD, sub-bin peaks and cepstral pre-whitening against analytic values."""

import numpy as np
import pytest
import scipy.fft
from numpy.testing import assert_allclose

from bearing_monitor.core.dsp.cepstrum import prewhiten, real_cepstrum
from bearing_monitor.core.dsp.spectra import (
    amplitude_spectrum,
    interpolate_peak,
    welch_psd,
)

FS = 10000.0


def test_sine_at_bin_centre_has_its_amplitude():
    t = np.arange(10000) / FS
    x = 2.5 * np.sin(2 * np.pi * 120.0 * t) + 0.7
    df, amp = amplitude_spectrum(x, fs_hz=FS)
    assert df == pytest.approx(1.0)
    assert amp.shape == (5001,)
    assert_allclose(amp[120], 2.5, rtol=1e-9)
    assert amp[0] < 1e-9          # mean removed
    assert amp[300] < 1e-9


def test_welch_segments_keep_the_amplitude_and_channels_are_batched():
    t = np.arange(40000) / FS
    x = np.vstack([1.5 * np.sin(2 * np.pi * 250.0 * t), 0.2 * np.cos(2 * np.pi * 40.0 * t)])
    df, amp = amplitude_spectrum(x, fs_hz=FS, segment_s=0.5)
    assert df == pytest.approx(2.0)
    assert amp.shape == (2, 2501)
    assert_allclose(amp[0, 125], 1.5, rtol=1e-6)
    assert_allclose(amp[1, 20], 0.2, rtol=1e-6)


def test_welch_psd_integrates_to_the_variance():
    rng = np.random.default_rng(1)
    x = rng.normal(0.0, 3.0, 200000)
    f, p = welch_psd(x, fs_hz=FS, segment_s=0.2)
    assert_allclose(np.sum(p) * (f[1] - f[0]), 9.0, rtol=0.03)


def test_interpolated_peak_is_finer_than_a_bin():
    t = np.arange(10000) / FS
    x = 0.8 * np.sin(2 * np.pi * 123.37 * t)
    df, amp = amplitude_spectrum(x, fs_hz=FS)
    k = int(np.argmax(amp))
    f, a = interpolate_peak(amp, k, df)
    assert abs(f - 123.37) < 0.02
    assert_allclose(a, 0.8, rtol=0.03)   # Gaussian fit of a Hann peak: amplitude bias < 3 %


def test_interpolate_peak_at_the_edge_returns_the_bin():
    f, a = interpolate_peak(np.array([3.0, 1.0, 0.5]), 0, 2.0)
    assert (f, a) == (0.0, 3.0)


@pytest.mark.parametrize('fs', [0.0, -1.0, float('nan'), float('inf')])
def test_bad_sample_rate_is_rejected(fs):
    with pytest.raises(ValueError, match='fs_hz must be a finite number > 0'):
        amplitude_spectrum(np.ones(16), fs_hz=fs)


def test_bad_overlap_and_too_few_samples_are_rejected():
    with pytest.raises(ValueError, match='overlap must be in'):
        amplitude_spectrum(np.ones(64), fs_hz=FS, overlap=1.0)
    with pytest.raises(ValueError, match='at least 2 samples'):
        amplitude_spectrum(np.ones(1), fs_hz=FS)


def test_prewhitening_flattens_the_spectrum_and_keeps_impulse_timing():
    rng = np.random.default_rng(2)
    n = 8192
    t = np.arange(n) / FS
    x = 5 * np.sin(2 * np.pi * 25 * t) + 2 * np.sin(2 * np.pi * 50 * t) + rng.normal(0, 0.1, n)
    x[4000] += 30.0
    y = prewhiten(x)
    mag = np.abs(scipy.fft.rfft(y))
    assert_allclose(mag[1:-1], 1.0, rtol=1e-9)
    assert int(np.argmax(np.abs(y))) == 4000


def test_real_cepstrum_of_an_echo_peaks_at_its_delay():
    rng = np.random.default_rng(3)
    s = rng.normal(size=4096)
    x = s + 0.5 * np.roll(s, 100)
    c = real_cepstrum(x)
    assert int(np.argmax(c[20:2000])) + 20 == 100
