"""Shaft speed from the shaft-harmonic comb of a spectrum (tacholess speed refinement).

Every fault frequency is a multiple of the shaft speed, and the diagnosis
searches only 2 % below to 0.5 % above each kinematic value. A speed known
only to a few per cent (a motor's nominal speed, an induction motor's slip
under a different load) moves every comb out of that range. Rotating
machines show their shaft harmonics 1x .. 8x clearly in the raw spectrum,
so a whole recording (0.1 Hz bins for 10 s) gives the speed to about 0.1 %.
The estimate is used only when the comb is unmistakable; otherwise the given
speed stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from bearing_monitor.core.dsp.lines import line_ratios, local_background
from bearing_monitor.core.dsp.spectra import interpolate_peak

__all__ = ['SpeedEstimate', 'estimate_shaft_speed']


@dataclass(frozen=True)
class SpeedEstimate:
    """Result of :func:`estimate_shaft_speed`.

    Attributes
    ----------
    given_hz : float
        The speed the search was centred on, Hz.
    estimated_hz : float or None
        The comb's fundamental, Hz; None when no comb qualified.
    harmonics : int
        Significant harmonics of the best comb (of ``searched``).
    searched : int
        Harmonics in the comb.
    """

    given_hz: float
    estimated_hz: float | None
    harmonics: int
    searched: int

    @property
    def shaft_hz(self) -> float:
        """The speed to use: the estimate when there is one, else the given speed, Hz."""
        return self.estimated_hz if self.estimated_hz is not None else self.given_hz

    def as_dict(self) -> dict[str, float | int | None]:
        """JSON-ready form."""
        return {'given_hz': self.given_hz, 'estimated_hz': self.estimated_hz,
                'harmonics': self.harmonics, 'searched': self.searched}


def estimate_shaft_speed(spectrum: npt.ArrayLike, df_hz: float, given_hz: float, *,
                         search: float = 0.05, harmonics: int = 8, min_harmonics: int = 5,
                         line_ratio: float = 3.0, background_hz: float = 5.0
                         ) -> SpeedEstimate:
    """Find the shaft speed within ``search`` of ``given_hz`` from its harmonics.

    Parameters
    ----------
    spectrum : array_like, shape (M,)
        One-sided amplitude spectrum, bin k at ``k * df_hz``.
    df_hz : float
        Bin spacing, Hz (> 0). Finer than ``given_hz * search / harmonics``
        for a useful estimate (a whole record, not a 1 s window).
    given_hz : float
        Nominal shaft speed, Hz (> 0).
    search : float
        Fractional half-width of the search, in (0, 0.2].
    harmonics : int
        Harmonics 1x .. ``harmonics`` x in the comb (>= 2).
    min_harmonics : int
        Significant harmonics needed, the fundamental among them (1 ..
        ``harmonics``).
    line_ratio : float
        A harmonic is significant at amplitude / local median >= this.
    background_hz : float
        Half width of the running-median background, Hz.

    Returns
    -------
    SpeedEstimate
        ``estimated_hz`` is None when the comb is weak, the fundamental is
        not significant (a mains comb at 2x, 4x .. is not a shaft), the
        bins are too coarse, or the comb does not fit in the spectrum.

    Raises
    ------
    ValueError
        A non-finite or non-positive ``df_hz`` / ``given_hz``, or options
        out of range.

    Notes
    -----
    The comb score is the sum over harmonics of ln(ratio) (ratio clipped to
    [1, 100]) at the best bin within one bin of h f, slid over the search
    range in steps of df / (2 harmonics); the winning fundamental is then
    the least-squares fit f = sum(h f_h) / sum(h^2) of the significant
    harmonics' interpolated peaks f_h.

    >>> import numpy as np
    >>> df = 0.1
    >>> s = np.full(20_000, 1e-3)
    >>> for h in range(1, 9):
    ...     s[int(round(h * 29.2 / df))] = 1.0
    >>> round(estimate_shaft_speed(s, df, 1750 / 60).estimated_hz, 1)
    29.2
    """
    for name, v in (('df_hz', df_hz), ('given_hz', given_hz)):
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            msg = f'{name} must be a finite number > 0 (got {v!r})'
            raise ValueError(msg)
    if not 0 < search <= 0.2:
        msg = f'search must be in (0, 0.2] (got {search!r})'
        raise ValueError(msg)
    if not isinstance(harmonics, int) or harmonics < 2:
        msg = f'harmonics must be an integer >= 2 (got {harmonics!r})'
        raise ValueError(msg)
    if not isinstance(min_harmonics, int) or not 1 <= min_harmonics <= harmonics:
        msg = f'min_harmonics must be an integer in [1, {harmonics}] (got {min_harmonics!r})'
        raise ValueError(msg)
    s = np.asarray(spectrum, dtype=np.float64).ravel()
    none = SpeedEstimate(float(given_hz), None, 0, harmonics)
    m = s.size
    top = harmonics * given_hz * (1.0 + search)
    if top / df_hz + 2 >= m or given_hz * search < 2.0 * df_hz or not np.all(np.isfinite(s)):
        return none
    # Only the comb's span matters: the running median of the whole spectrum
    # (60 000 bins for a CWRU record) would cost ten times the search.
    s = s[:min(m, int(math.ceil((top + 2.0 * background_hz) / df_hz)) + 2)]
    m = s.size
    bg = local_background(s, df_hz, half_width_hz=background_hz)
    ratio, log_r = line_ratios(s, bg)
    step = df_hz / (2.0 * harmonics)
    f0s = np.arange(given_hz * (1.0 - search), given_hz * (1.0 + search) + step, step)
    offs = np.arange(-1, 2)
    total = np.zeros(f0s.size)
    for h in range(1, harmonics + 1):
        idx = np.rint(h * f0s / df_hz).astype(int)[:, None] + offs[None, :]
        total += log_r[np.clip(idx, 0, m - 1)].max(axis=1)
    best = np.flatnonzero(total == total.max())
    f0 = float(f0s[best[best.size // 2]])  # the middle of a plateau of equal scores
    hs, fs = [], []
    for h in range(1, harmonics + 1):
        k = int(round(h * f0 / df_hz))
        win = np.clip(k + offs, 1, m - 2)
        kk = int(win[np.argmax(log_r[win])])
        if ratio[kk] >= line_ratio:
            hs.append(h)
            fs.append(interpolate_peak(s, kk, df_hz)[0])
    if len(hs) < min_harmonics or hs[0] != 1:
        return SpeedEstimate(float(given_hz), None, len(hs), harmonics)
    hh = np.asarray(hs, dtype=float)
    est = float(np.dot(hh, fs) / np.dot(hh, hh))
    if abs(est / given_hz - 1.0) > search:
        return SpeedEstimate(float(given_hz), None, len(hs), harmonics)
    return SpeedEstimate(float(given_hz), est, len(hs), harmonics)
