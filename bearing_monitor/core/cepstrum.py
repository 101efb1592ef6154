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

__all__ = ['real_cepstrum', 'prewhiten']


def real_cepstrum(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Real cepstrum ``IFFT(log |FFT(x)|)`` along the last axis (quefrency in samples)."""
    x = np.asarray(x, dtype=np.float64)
    mag = np.abs(scipy.fft.rfft(x, axis=-1))
    floor = np.finfo(np.float64).tiny + 1e-300
    return scipy.fft.irfft(np.log(np.maximum(mag, floor)), n=x.shape[-1], axis=-1)


def prewhiten(x: npt.ArrayLike, *, spectrum: npt.NDArray[np.complex128] | None = None
              ) -> npt.NDArray[np.float64]:
    """Cepstral pre-whitening along the last axis.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples (mean is removed with the DC bin).
    spectrum : ndarray, optional
        ``scipy.fft.rfft(x)`` when the caller already has it.

    Returns
    -------
    ndarray, shape (..., N)
        ``irfft(X / |X|)`` with the DC bin set to 0; unit-variance scale is
        not restored (envelope amplitudes become relative, which is what
        prominence tests need).
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[-1]
    spec = scipy.fft.rfft(x, axis=-1) if spectrum is None else spectrum
    mag = np.abs(spec)
    white = spec / np.maximum(mag, 1e-30 * (mag.max(axis=-1, keepdims=True) + 1e-300))
    white[..., 0] = 0.0
    return scipy.fft.irfft(white, n=n, axis=-1)
