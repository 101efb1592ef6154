"""Fast kurtogram: tree layout, SK of noise, and selection of the resonance band."""

import math

import numpy as np
import pytest
import scipy.fft
from support import impulse_train

from bearing_monitor.core.dsp.cepstrum import prewhiten
from bearing_monitor.core.dsp.kurtogram import (
    band_statistics,
    fast_kurtogram,
    kurtogram_levels,
)

FS = 12000.0


def test_tree_levels_follow_antoni_1_3_binary_layout():
    lv = kurtogram_levels(3)
    assert [n for _, n in lv] == [1, 2, 3, 4, 6, 8, 12]
    assert lv[2][0] == pytest.approx(1 + math.log2(3) - 1)
    with pytest.raises(ValueError, match='max_level must be an integer >= 0'):
        kurtogram_levels(-1)


def test_spectral_kurtosis_of_gaussian_noise_is_zero():
    x = np.random.default_rng(5).standard_normal(1 << 16)
    sk, neg, nb = band_statistics(scipy.fft.rfft(x), 8, df_hz=1.0, ses_range_hz=(1, 1000))
    assert nb == (len(x) // 2) // 8
    assert np.all(np.abs(sk) < 0.1)
    # a flat SES is chi-square with 2 dof: E[q ln q] = 1 - Euler's gamma
    np.testing.assert_allclose(neg, 1 - np.euler_gamma, atol=0.05)


@pytest.mark.parametrize('criterion', ['kurtosis', 'negentropy'])
@pytest.mark.parametrize('resonance', [2200.0, 4700.0])
def test_selected_band_contains_the_resonance(criterion, resonance):
    x = impulse_train(105.0, fs=FS, seconds=2.0, resonance_hz=resonance, noise=0.6, seed=7)
    # the infogram is meant for the whitened signal (as analyze_window uses it):
    # shaft harmonics beat in the envelope and are periodic too
    spec = scipy.fft.rfft(prewhiten(x)) if criterion == 'negentropy' else None
    kg = fast_kurtogram(x, fs_hz=FS, max_level=4, min_bandwidth_hz=500.0,
                        criterion=criterion, spectrum=spec)[0]
    lo, hi = kg.band_hz
    assert lo <= resonance <= hi
    assert hi - lo >= 500.0
    assert kg.max_kurtosis > 0.5      # Gaussian noise: 0
    assert len(kg.kurtosis) == len(kg.levels) == len(kg.negentropy)
    assert kg.image().shape[0] == len(kg.levels)


def test_no_band_meets_the_constraints():
    with pytest.raises(ValueError, match='no kurtogram band satisfies'):
        fast_kurtogram(np.random.default_rng(0).standard_normal(4096), fs_hz=FS,
                       min_bandwidth_hz=7000.0)


def test_unknown_criterion_is_rejected():
    with pytest.raises(ValueError, match="criterion must be 'kurtosis' or 'negentropy'"):
        fast_kurtogram(np.ones(1024), fs_hz=FS, criterion='entropy')


def test_whole_band_qualifies_when_the_minimum_bandwidth_is_half_the_rate():
    kg = fast_kurtogram(np.random.default_rng(1).standard_normal(2000), fs_hz=1000.0,
                        min_bandwidth_hz=500.0)[0]
    assert kg.level == 0.0
    assert kg.band_hz[0] < 1.0 and kg.band_hz[1] == 500.0
