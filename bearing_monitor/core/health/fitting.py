"""Fitting the prognostics prior on run-to-failure data (:func:`fit_prior`).

A run is the life of one bearing, from new to the end of its record (the
failure time, as the IEEE PHM 2012 challenge counts RUL). Each run is traced
through :class:`~bearing_monitor.core.health.tracker.HealthTracker` with
the given configuration (baseline, index, onset), and the prior is fitted
on what the traces show:

``failure_level``, ``failure_level_sd``
    median and spread over runs of the smoothed index at the run's last row
    (unless the user fixes the level: then the spread is 0);
``elapsed_ratio``
    the k of ``RUL = k * elapsed`` that maximises the mean PHM 2012 score
    over the runs' pre-onset points at ``truncation_fractions`` of life
    remaining (all pre-onset rows when none falls there); its interval is
    the 5 % / 95 % time-weighted quantiles of RUL / elapsed over the
    pre-onset rows after the baseline;
``log_rate_*``
    mean and spread over the runs with an onset of ln beta_i, beta_i =
    (end level - level at onset) / (life - onset time);
``diffusion``
    sum over those runs of the squared increments of the smoothed index about
    beta_i dt after onset, over the sum of their rises (variance per unit of
    index climbed);
``noise_sd``
    robust spread of the smoothed index before onset, after the baseline.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from bearing_monitor.core.health.indicators import IndicatorTable, indicator_table
from bearing_monitor.core.health.prior import PrognosticsPrior
from bearing_monitor.core.health.rul import score_phm
from bearing_monitor.core.health.snapshots import Snapshots
from bearing_monitor.core.health.tracker import HealthState, HealthTracker, TrackerConfig
from bearing_monitor.errors import ConfigError, InputError

__all__ = ['RunTrace', 'as_rows', 'fit_prior', 'trace_run']

#: Remaining-life fractions at which the blind estimate is scored by default.
TRUNCATION_FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5)
#: Floor of the spread of ln(rate): the scatter of ln(life) of a Weibull population
#: with the ISO 281 slope e = 10/9 of ball bearings, pi / (sqrt(6) e). A few runs
#: of similar pace must not convince the prior that every bearing keeps that pace.
MIN_LOG_RATE_SD = math.pi / (math.sqrt(6.0) * 10.0 / 9.0)
_K_GRID = np.exp(np.linspace(math.log(0.01), math.log(10.0), 701))
#: Placeholder prior for tracing runs (only the index and onset are used).
_TRACE_PRIOR: dict[str, Any] = {
    'failure_level': 2.0, 'failure_level_sd': 0.0, 'elapsed_ratio': 1.0,
    'elapsed_ratio_low': 0.1, 'elapsed_ratio_high': 10.0, 'log_rate_mean': -8.0,
    'log_rate_sd': 2.0, 'diffusion': 0.1, 'noise_sd': 0.1}
_DEFAULT_CONFIG = TrackerConfig()


@dataclass(frozen=True)
class RunTrace:
    """Index and onset of one run as the tracker saw it.

    Attributes
    ----------
    t_s : ndarray
        Row times from the run's first row, s.
    health_index, raw_index : ndarray
        Smoothed and raw index per row (0 while learning the baseline).
    baseline_ready : ndarray of bool
        Rows after the baseline.
    onset_s : float or None
        Confirmed onset, s from the first row.
    states : tuple of HealthState
        Every state.
    """

    t_s: npt.NDArray[np.float64]
    health_index: npt.NDArray[np.float64]
    raw_index: npt.NDArray[np.float64]
    baseline_ready: npt.NDArray[np.bool_]
    onset_s: float | None
    states: tuple[HealthState, ...]

    @property
    def life_s(self) -> float:
        """Time of the last row, s (the failure time of a run to failure)."""
        return float(self.t_s[-1])


def as_rows(run: Any, **options: Any) -> tuple[npt.NDArray[np.float64],
                                               list[Mapping[str, float]]]:
    """(t_s, indicator rows) of one run in any accepted form.

    A run is an :class:`~bearing_monitor.core.health.indicators.IndicatorTable`,
    a :class:`~bearing_monitor.core.health.snapshots.Snapshots`, or a pair
    ``(t_s, rows)`` where rows is a sequence of ``{name: value}`` mappings or
    an (n, C, N) array of snapshots in g (then ``options`` must give
    ``fs_hz`` and ``channels``, and may give ``shaft_hz``, ``bearing``,
    ``config`` for :func:`~bearing_monitor.core.health.indicators.indicator_table`).
    """
    if isinstance(run, Snapshots):
        opts = {'shaft_hz': run.shaft_hz, **options}
        run = indicator_table(run.x, t_s=run.t_s, fs_hz=run.fs_hz, channels=run.channels,
                              **opts)
    if isinstance(run, IndicatorTable):
        return np.asarray(run.t_s, dtype=np.float64), [run.row(i) for i in range(len(run))]
    try:
        t_s, rows = run
    except (TypeError, ValueError):
        msg = ('a run must be an IndicatorTable, Snapshots or a pair (t_s, rows) '
               f'(got {type(run).__name__})')
        raise InputError(msg) from None
    t = np.asarray(t_s, dtype=np.float64)
    if isinstance(rows, np.ndarray) and rows.ndim == 3:
        missing = [k for k in ('fs_hz', 'channels') if k not in options]
        if missing:
            msg = f'snapshot runs need {missing} to compute their indicators'
            raise InputError(msg)
        table = indicator_table(rows, t_s=t, **options)
        return table.t_s, [table.row(i) for i in range(len(table))]
    rows = list(rows)
    if t.ndim != 1 or t.size != len(rows) or t.size == 0:
        msg = f'a run needs one time per row (got {t.size} times for {len(rows)} rows)'
        raise InputError(msg)
    return t, rows


def trace_run(t_s: npt.ArrayLike, rows: Sequence[Mapping[str, float]],
              config: TrackerConfig = _DEFAULT_CONFIG,
              prior: PrognosticsPrior | None = None) -> RunTrace:
    """Feed one run to a fresh tracker; its index, onset and states."""
    prior = prior if prior is not None else PrognosticsPrior(
        hi_indicators=config.hi_indicators, **_TRACE_PRIOR)
    t = np.asarray(t_s, dtype=np.float64)
    _, states = HealthTracker.replay(zip(t, rows, strict=True), config, prior)
    rel = t - t[0]
    onset = states[-1].onset_s if states else None
    return RunTrace(rel, np.array([s.health_index for s in states]),
                    np.array([s.raw_index for s in states]),
                    np.array([s.baseline_ready for s in states]),
                    None if onset is None else float(onset - t[0]), tuple(states))


def _blind_ratio(traces: list[RunTrace], fractions: Sequence[float]) -> float:
    """k maximising the mean PHM score of k * elapsed over pre-onset truncation points."""
    actual, elapsed = [], []
    for tr in traces:
        life = tr.life_s
        for p in fractions:
            tc = (1.0 - p) * life
            if tr.onset_s is None or tc < tr.onset_s:
                actual.append(p * life)
                elapsed.append(tc)
    if not actual:
        for tr in traces:
            sel = tr.baseline_ready & ((tr.t_s < tr.onset_s) if tr.onset_s is not None
                                       else np.ones(tr.t_s.size, bool)) & (tr.t_s > 0)
            actual.extend(tr.life_s - tr.t_s[sel])
            elapsed.extend(tr.t_s[sel])
    a, e = np.asarray(actual), np.asarray(elapsed)
    scores = score_phm(a[None, :], _K_GRID[:, None] * e[None, :]).mean(axis=1)
    return float(_K_GRID[int(np.argmax(scores))])


def _ratio_interval(traces: list[RunTrace]) -> tuple[float, float]:
    values, weights = [], []
    for tr in traces:
        pre = tr.baseline_ready & (tr.t_s > 0)
        if tr.onset_s is not None:
            pre &= tr.t_s < tr.onset_s
        idx = np.flatnonzero(pre)
        if idx.size == 0:
            continue
        dt = np.diff(tr.t_s)[idx - 1]
        values.append((tr.life_s - tr.t_s[idx]) / tr.t_s[idx])
        weights.append(dt / dt.sum())
    if not values:
        msg = 'no run has pre-onset rows after its baseline: cannot fit the blind interval'
        raise InputError(msg)
    v, w = np.concatenate(values), np.concatenate(weights)
    order = np.argsort(v)
    c = np.cumsum(w[order]) / w.sum()
    lo = float(v[order][min(int(np.searchsorted(c, 0.05)), v.size - 1)])
    hi = float(v[order][min(int(np.searchsorted(c, 0.95)), v.size - 1)])
    return lo, hi


def _degradation(traces: list[RunTrace], level: float,
                 min_rise: float) -> tuple[list[float], float]:
    """ln beta of every run with an onset, and the pooled diffusion."""
    log_rates, sq, rises = [], 0.0, 0.0
    for tr in traces:
        if tr.onset_s is None or tr.onset_s >= tr.life_s:
            continue
        i = int(np.searchsorted(tr.t_s, tr.onset_s))
        y, t = tr.health_index[i:], tr.t_s[i:]
        rise = max(float(y[-1]), level) - float(y[0])
        rise = max(rise, min_rise)
        beta = rise / (tr.life_s - tr.onset_s)
        log_rates.append(math.log(beta))
        sq += float(np.sum((np.diff(y) - beta * np.diff(t)) ** 2))
        rises += rise
    return log_rates, (sq / rises if rises > 0 else math.nan)


def fit_prior(runs: Sequence[Any], *, config: TrackerConfig = _DEFAULT_CONFIG,
              failure_level: float | None = None,
              truncation_fractions: Sequence[float] = TRUNCATION_FRACTIONS,
              point_quantile: float = 0.5, estimate: str = 'quantile',
              names: Sequence[str] = (),
              **options: Any) -> PrognosticsPrior:
    """Fit the prognostics prior on run-to-failure runs.

    Parameters
    ----------
    runs : sequence
        Runs from new to failure, each in a form :func:`as_rows` accepts,
        e.g. ``(t_s, rows)`` with rows of ``{'<channel>.<indicator>': value}``.
    config : TrackerConfig
        Baseline, index and onset settings the prior is fitted for.
    failure_level : float, optional
        Index that counts as failure; default: calibrated on the runs.
    truncation_fractions : sequence of float
        Remaining-life fractions at which the blind ratio is scored.
    point_quantile, estimate
        How the RUL estimate is read from the posterior (see
        :class:`~bearing_monitor.core.health.prior.PrognosticsPrior`).
    names : sequence of str
        Run names recorded in ``fitted_on``.
    **options
        Passed to :func:`as_rows` (snapshot runs).

    Returns
    -------
    PrognosticsPrior

    Raises
    ------
    InputError
        Fewer than two runs, a malformed run, or runs without any onset.
    """
    if len(runs) < 2:
        msg = f'fit_prior needs at least 2 runs to failure (got {len(runs)})'
        raise InputError(msg)
    for p in truncation_fractions:
        if not 0.0 < float(p) < 1.0:
            msg = f'truncation_fractions must lie in (0, 1) (got {p!r})'
            raise ConfigError(msg)
    traces = [trace_run(*as_rows(run, **options), config) for run in runs]
    ends = np.array([tr.health_index[-1] for tr in traces])
    level = float(np.median(ends)) if failure_level is None else float(failure_level)
    if not math.isfinite(level) or level <= config.warn_level:
        msg = (f'failure_level must exceed warn_level {config.warn_level!r} '
               f'(got {level!r}): do the runs end in failure?')
        raise InputError(msg)
    log_rates, diffusion = _degradation(traces, level, 0.1 * config.warn_level)
    if not log_rates:
        msg = 'no run shows an onset: lower warn_level or check that the runs reach failure'
        raise InputError(msg)
    pre = []
    for tr in traces:
        sel = tr.baseline_ready & ((tr.t_s < tr.onset_s) if tr.onset_s is not None else True)
        pre.append(tr.health_index[sel] - np.median(tr.health_index[sel]))
    pre_all = np.concatenate(pre)
    noise = 1.4826 * float(np.median(np.abs(pre_all))) if pre_all.size else 0.0
    k = _blind_ratio(traces, truncation_fractions)
    lo, hi = _ratio_interval(traces)
    return PrognosticsPrior(
        hi_indicators=config.hi_indicators, failure_level=level,
        failure_level_sd=(max(float(np.std(ends, ddof=1)), 0.1) if failure_level is None
                          else 0.0),
        elapsed_ratio=k,
        elapsed_ratio_low=min(lo, k), elapsed_ratio_high=max(hi, k),
        log_rate_mean=float(np.mean(log_rates)),
        log_rate_sd=max(float(np.std(log_rates, ddof=1)) if len(log_rates) > 1 else 0.0,
                        MIN_LOG_RATE_SD),
        diffusion=max(diffusion, 0.01) if math.isfinite(diffusion) else 0.1,
        noise_sd=max(noise, 0.02),
        point_quantile=point_quantile, estimate=estimate, fitted_on=tuple(str(n) for n in names),
        notes=(f'fit_prior on {len(runs)} runs; {len(log_rates)} with onset; '
               f'baseline_s={config.baseline_s:g}, smoothing_s={config.smoothing_s:g}, '
               f'warn_level={config.warn_level:g}, persist_s={config.persist_s:g}'))
