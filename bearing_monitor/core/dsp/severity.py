"""Vibration severity after ISO 20816-3: velocity RMS 10-1000 Hz and its zone.

ISO 20816-3:2022 (formerly ISO 10816-3) evaluates industrial machines above
15 kW by the broadband RMS vibration velocity on the bearing housings, in
the 10-1000 Hz band for machines running above 600 rpm, against four zones:
A (newly commissioned), B (unrestricted long-term operation), C (restricted
operation) and D (damage may occur). Zone boundaries (mm/s RMS), Table A.1
(group 1: 300 kW - 50 MW) and Table A.2 (group 2: 15 - 300 kW):

=========  =========  =====  =====  =====
group      support    A/B    B/C    C/D
=========  =========  =====  =====  =====
1          rigid      2.3    4.5    7.1
1          flexible   3.5    7.1    11.0
2          rigid      1.4    2.8    4.5
2          flexible   2.3    4.5    7.1
=========  =========  =====  =====  =====
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import scipy.fft

__all__ = ['ZONE_LIMITS_MM_S', 'G', 'iso_zone', 'velocity_rms_mm_s']

#: Standard gravity, m/s^2 (converts accelerations given in g).
G = 9.80665

#: (group, support) -> (A/B, B/C, C/D) boundaries, mm/s RMS.
ZONE_LIMITS_MM_S: dict[tuple[int, str], tuple[float, float, float]] = {
    (1, 'rigid'): (2.3, 4.5, 7.1),
    (1, 'flexible'): (3.5, 7.1, 11.0),
    (2, 'rigid'): (1.4, 2.8, 4.5),
    (2, 'flexible'): (2.3, 4.5, 7.1),
}

_TO_M_S2 = {'m/s^2': 1.0, 'm/s2': 1.0, 'g': G}


def velocity_rms_mm_s(x: npt.ArrayLike, *, fs_hz: float, units: str = 'm/s^2',
                      band_hz: tuple[float, float] = (10.0, 1000.0),
                      spectrum: npt.NDArray[np.complex128] | None = None
                      ) -> npt.NDArray[np.float64]:
    """Broadband RMS velocity from acceleration, mm/s.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Acceleration samples in ``units``.
    fs_hz : float
        Sample rate, Hz.
    units : str
        ``'m/s^2'`` or ``'g'``; any other unit gives NaN.
    band_hz : (float, float)
        Integration band, Hz (ISO 20816-3: 10-1000 Hz).
    spectrum : ndarray, optional
        ``scipy.fft.rfft(x)`` when the caller already has it.

    Returns
    -------
    ndarray, shape (...)
        RMS velocity, mm/s.

    Notes
    -----
    Integration in the frequency domain, V(f) = A(f) / (j 2 pi f), and
    Parseval over the one-sided spectrum: v_rms^2 = 2 sum_k |V_k|^2 / N^2
    for the bins inside the band (ISO 20816-1 Annex on frequency-domain
    integration).
    """
    x = np.asarray(x, dtype=np.float64)
    scale = _TO_M_S2.get(units)
    if scale is None:
        return np.full(x.shape[:-1], np.nan)
    n = x.shape[-1]
    spec = scipy.fft.rfft(x, axis=-1) if spectrum is None else spectrum
    f = np.arange(spec.shape[-1]) * fs_hz / n
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    if not sel.any():
        return np.full(x.shape[:-1], np.nan)
    v = spec[..., sel] / (2j * np.pi * f[sel])
    ms = 2.0 * np.sum(v.real ** 2 + v.imag ** 2, axis=-1) / n ** 2
    return np.asarray(np.sqrt(ms) * scale * 1e3, dtype=np.float64)


def iso_zone(velocity_mm_s: float, *, group: int = 2, support: str = 'rigid') -> str:
    """ISO 20816-3 zone letter of an RMS velocity (mm/s); '' when it is NaN.

    >>> iso_zone(1.0), iso_zone(2.0), iso_zone(3.0), iso_zone(5.0)
    ('A', 'B', 'C', 'D')
    """
    key = (group, support)
    if key not in ZONE_LIMITS_MM_S:
        msg = (f'ISO 20816-3 group/support must be one of {sorted(ZONE_LIMITS_MM_S)} '
               f'(got {key!r})')
        raise ValueError(msg)
    if velocity_mm_s is None or not math.isfinite(velocity_mm_s):
        return ''
    ab, bc, cd = ZONE_LIMITS_MM_S[key]
    if velocity_mm_s < ab:
        return 'A'
    if velocity_mm_s < bc:
        return 'B'
    if velocity_mm_s < cd:
        return 'C'
    return 'D'
