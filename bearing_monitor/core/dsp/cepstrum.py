"""Real cepstrum and cepstral pre-whitening.

Cepstral pre-whitening (Sawalhi & Randall 2011; Borghesani et al., MSSP 36,
2013) sets the magnitude of the whole spectrum to one and keeps the phase:
``y = IFFT(X / |X|)``. That is the same as zeroing the whole real cepstrum
except quefrency 0, so every discrete (shaft-synchronous, gear, electrical)
line and every resonance is flattened at once while impulsive content keeps
its timing. Smith & Randall (MSSP 64-65, 2015) made it the benchmark method
for the CWRU data.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.fft

__all__ = ['prewhiten', 'real_cepstrum', 'whiten_spectrum']


def real_cepstrum(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Real cepstrum ``IFFT(log |FFT(x)|)`` along the last axis (quefrency in samples)."""
    x = np.asarray(x, dtype=np.float64)
    mag = np.abs(scipy.fft.rfft(x, axis=-1))
    floor = np.finfo(np.float64).tiny + 1e-300
    return scipy.fft.irfft(np.log(np.maximum(mag, floor)), n=x.shape[-1], axis=-1)


def whiten_spectrum(spectrum: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    """``X / |X|`` with the DC bin set to 0: the spectrum of the pre-whitened signal.

    Parameters
    ----------
    spectrum : array_like of complex, shape (..., M)
        One-sided FFT (``scipy.fft.rfft``) along the last axis.

    Returns
    -------
    ndarray of complex, shape (..., M)
        Unit magnitude in every bin but DC (0); an exactly zero bin stays 0.

    Notes
    -----
    Zeroing the real cepstrum except quefrency 0 (Sawalhi & Randall 2011).
    """
    spec = np.asarray(spectrum, dtype=np.complex128)
    white = spec / np.maximum(np.abs(spec), 1e-300)
    white[..., 0] = 0.0
    return white


def prewhiten(x: npt.ArrayLike, *, spectrum: npt.NDArray[np.complex128] | None = None
              ) -> npt.NDArray[np.float64]:
    """Cepstral pre-whitening along the last axis: ``irfft(whiten_spectrum(rfft(x)))``.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples (mean is removed with the DC bin).
    spectrum : ndarray, optional
        ``scipy.fft.rfft(x)`` when the caller already has it.

    Returns
    -------
    ndarray, shape (..., N)
        The whitened signal; unit-variance scale is not restored (envelope
        amplitudes become relative, which is what prominence tests need).
    """
    x = np.asarray(x, dtype=np.float64)
    spec = scipy.fft.rfft(x, axis=-1) if spectrum is None else spectrum
    return scipy.fft.irfft(whiten_spectrum(spec), n=x.shape[-1], axis=-1)
