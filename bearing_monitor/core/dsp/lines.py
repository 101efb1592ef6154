"""Spectral lines against their local background.

A line is judged by how far it rises above the running median of the
spectrum around it (Randall & Antoni, MSSP 25, 2011, sec. 3.4): the shaft
speed estimate and the fault-family matching both score lines that way.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.ndimage

__all__ = ['line_ratios', 'local_background']


def local_background(spectrum: npt.ArrayLike, df_hz: float, *,
                     half_width_hz: float = 10.0, min_bins: int = 5) -> npt.NDArray[np.float64]:
    """Running median of an amplitude spectrum (the "floor" lines stand on).

    Parameters
    ----------
    spectrum : array_like, shape (M,)
        Amplitude spectrum.
    df_hz : float
        Bin spacing, Hz.
    half_width_hz : float
        Half width of the median window, Hz.
    min_bins : int
        Minimum half width in bins.

    Returns
    -------
    ndarray, shape (M,)
        Median of the window centred on each bin (windows are truncated at
        the ends); strictly positive.
    """
    s = np.asarray(spectrum, dtype=np.float64)
    half = max(min_bins, int(round(half_width_hz / df_hz)))
    bg = scipy.ndimage.median_filter(s, size=2 * half + 1, mode='nearest')
    floor = max(float(np.median(s[s > 0])) if np.any(s > 0) else 1.0, 1e-300) * 1e-6
    return np.maximum(bg, floor)


def line_ratios(spectrum: npt.NDArray[np.float64], background: npt.NDArray[np.float64], *,
                mask: npt.NDArray[np.bool_] | None = None, max_ratio: float = 100.0
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Each bin's ratio to the background, and its log clipped to [0, ln max_ratio].

    Bins under ``mask`` count at most as background (ratio 1). What
    :func:`bearing_monitor.core.diagnosis.families.match_family`
    scores; see there.
    """
    ratio = spectrum / background
    if mask is not None:
        ratio = np.where(mask, np.minimum(ratio, 1.0), ratio)
    return ratio, np.log(np.clip(ratio, 1.0, max_ratio))
