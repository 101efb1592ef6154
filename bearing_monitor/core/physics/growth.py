"""A defect that grows over simulated time: healthy, initiation, growth, failure.

The simulator's ``defect_growth`` setting makes the configured defect length
``L_f`` (``front_defect_length_m``, ``rear_defect_length_m``) the size at
failure, reached at ``time_to_failure_s`` of simulated time. Before
``defect_initiation_s`` the bearing is healthy; from there the notch starts
at ``initial_defect_fraction * L_f`` and grows by one of two laws:

``'exponential'``
    ``L(t) = L_f f0^((T - t) / (T - t_i))``: a constant relative growth rate,
    the solution of the Paris-type spall law ``dL/dt = C L`` used for
    rolling-contact fatigue (Li, Kurfess & Liang, "Stochastic prognostics for
    rolling element bearings", MSSP 14, 2000, Eq. 1 with exponent 1);
``'linear'``
    ``L(t) = L_f (f0 + (1 - f0)(t - t_i) / (T - t_i))``: a constant wear rate.

After ``T`` the defect stays at ``L_f`` (the bearing has failed; the
remaining life is 0). The depth of the notch is the configured one
throughout; how deep a ball drops into it grows with the length (the chord
of a narrow notch, :func:`~bearing_monitor.core.physics.defects.defect_profile`).
"""

from __future__ import annotations

__all__ = ['GROWTH_LAWS', 'defect_length_m', 'remaining_life_s']

#: Growth laws of the simulator's ``defect_growth`` (``'none'``: a fixed defect).
GROWTH_LAWS = ('none', 'linear', 'exponential')


def defect_length_m(t_s: float, *, final_length_m: float, law: str, initiation_s: float,
                    failure_s: float, initial_fraction: float) -> float:
    """Length of a growing defect at simulated time ``t_s``, m (0 before initiation).

    Parameters
    ----------
    t_s : float
        Simulated time, s.
    final_length_m : float
        Length at failure ``L_f``, m.
    law : {'none', 'linear', 'exponential'}
        Growth law (``'none'``: always ``L_f``).
    initiation_s, failure_s : float
        Times of initiation ``t_i`` and failure ``T``, s (``t_i < T``).
    initial_fraction : float
        ``f0``: the length at initiation over ``L_f``, in (0, 1].

    Examples
    --------
    >>> kw = dict(final_length_m=2e-3, initiation_s=100.0, failure_s=300.0,
    ...           initial_fraction=0.25)
    >>> [round(defect_length_m(t, law='exponential', **kw) * 1e3, 3) for t in (50, 100, 200, 300)]
    [0.0, 0.5, 1.0, 2.0]
    >>> round(defect_length_m(200.0, law='linear', **kw) * 1e3, 3)
    1.25
    """
    if law == 'none':
        return final_length_m
    if t_s < initiation_s:
        return 0.0
    if t_s >= failure_s:
        return final_length_m
    u = (t_s - initiation_s) / (failure_s - initiation_s)
    if law == 'linear':
        return final_length_m * (initial_fraction + (1.0 - initial_fraction) * u)
    return float(final_length_m * initial_fraction ** (1.0 - u))


def remaining_life_s(t_s: float, failure_s: float) -> float:
    """True remaining life at simulated time ``t_s``, s (0 once failed)."""
    return max(0.0, failure_s - t_s)
