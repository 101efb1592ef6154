"""A bearing's condition over its life: baseline, health index, onset and RUL.

:class:`HealthTracker` takes one row of indicators at a time
(``update(t_s, indicators) -> HealthState``). Everything it keeps is a small
explicit state (:meth:`HealthTracker.state_dict`, JSON-ready), so a restarted
node either reloads that state or replays its stored rows: both give the
same state, bit for bit.

Method (docs/prognostics.md gives the evidence):

1. **Baseline**: the first ``baseline_s`` seconds of rows. Their log values
   are averaged in ``baseline_bin_s`` bins and the median over the bins is
   each indicator's baseline (a few bins of run-in or a burst do not move
   it, and the bins make it independent of the row rate).
2. **Health index**: per indicator ``z = ln(value / baseline)``; per channel
   the mean over ``hi_indicators``; the bearing's raw index is the worst
   channel. Each ``z`` is smoothed by an EWMA of time constant
   ``smoothing_s`` (weight ``1 - exp(-dt / smoothing_s)``, the same in time
   whatever the row rate), and the smoothed index fuses the smoothed ``z``.
3. **Onset** (WARN): the smoothed index stays at or above ``warn_level`` for
   ``persist_s`` seconds; the indicator that moved is the constituent with
   the largest smoothed ``z`` then. WARN latches (damage does not heal).
   ERROR latches when, after onset, the smoothed index reaches ``error_level``.
4. **RUL**: before onset, the prior's condition-blind estimate from elapsed
   time (``blind_rul_*``); from onset on, the Bayesian degradation model of
   :func:`~bearing_monitor.core.health.rul.degradation_rul` (``rul_*``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bearing_monitor.core.config import param, validate
from bearing_monitor.core.health.indicators import INDICATORS, check_names
from bearing_monitor.core.health.prior import PrognosticsPrior
from bearing_monitor.core.health.rul import RulEstimate, degradation_rul, elapsed_rul
from bearing_monitor.errors import ConfigError, InputError

__all__ = ['LEVELS', 'HealthState', 'HealthTracker', 'TrackerConfig']

LEVELS = ('OK', 'WARN', 'ERROR')
_STATE_VERSION = 1


@dataclass(frozen=True)
class TrackerConfig:
    """Options of :class:`HealthTracker` (every duration in seconds).

    Parameters
    ----------
    hi_indicators : tuple of str
        Indicators (names of :data:`~bearing_monitor.core.health.indicators.
        INDICATORS`) fused in the health index.
    channels : tuple of str
        Channels of the bearing; empty takes every channel of the first row.
    baseline_s : float
        Duration of the baseline learned from the first rows, s.
    baseline_bin_s : float
        Bin over which baseline rows are averaged before the median, s.
    smoothing_s : float
        EWMA time constant of the index, s.
    warn_level : float
        Smoothed index (ln of the ratio to baseline) that starts an onset.
    persist_s : float
        How long the index must stay at or above ``warn_level``, s.
    error_level : float
        Smoothed index that raises ERROR.
    failure_level : float
        Index that counts as failure for the RUL (a fixed threshold); 0
        takes the prior's distribution of failure levels.
    """

    hi_indicators: tuple[str, ...] = param(('lowband_g',), length=0)
    channels: tuple[str, ...] = param((), kind=str, length=0)
    baseline_s: float = param(1200.0, lo=0.0, lo_open=True, hi=1.0e8)
    baseline_bin_s: float = param(10.0, lo=0.0, lo_open=True, hi=1.0e7)
    smoothing_s: float = param(120.0, lo=0.0, lo_open=True, hi=1.0e7)
    warn_level: float = param(0.6, lo=0.0, lo_open=True, hi=100.0)
    persist_s: float = param(60.0, lo=0.0, hi=1.0e7)
    error_level: float = param(1.2, lo=0.0, lo_open=True, hi=100.0)
    failure_level: float = param(0.0, lo=0.0, hi=100.0)

    def __post_init__(self) -> None:
        validate(self)
        check_names('hi_indicators', self.hi_indicators, INDICATORS)
        if self.channels:
            check_names('channels', self.channels)
        if self.error_level <= self.warn_level:
            msg = (f'error_level must exceed warn_level (got {self.error_level!r} <= '
                   f'{self.warn_level!r})')
            raise ConfigError(msg)
        if self.failure_level and self.failure_level <= self.warn_level:
            msg = (f'failure_level must exceed warn_level or be 0 (got {self.failure_level!r} '
                   f'<= {self.warn_level!r})')
            raise ConfigError(msg)
        if self.baseline_bin_s > self.baseline_s:
            msg = (f'baseline_bin_s must not exceed baseline_s (got {self.baseline_bin_s!r} > '
                   f'{self.baseline_s!r})')
            raise ConfigError(msg)


@dataclass(frozen=True)
class HealthState:
    """Condition of one bearing after a row.

    Attributes
    ----------
    t_s : float
        Time of the row, s.
    health_index : float
        Smoothed index, ln of the ratio to baseline (0 while learning).
    level : str
        ``'OK'``, ``'WARN'`` (onset found) or ``'ERROR'``.
    onset_s : float or None
        Time the onset was confirmed, s.
    moved : str or None
        Indicator that moved at onset (``'<channel>.<indicator>'``).
    rul_s, rul_low_s, rul_high_s : float or None
        Degradation-model RUL and 90 % interval, s (None before onset).
    blind_rul_s, blind_rul_low_s, blind_rul_high_s : float or None
        Condition-blind RUL from elapsed time and its 90 % interval, s
        (None while learning the baseline).
    message : str
        One line for an operator.
    baseline_ready : bool
        The baseline is learned.
    raw_index : float
        Unsmoothed index of this row.
    """

    t_s: float
    health_index: float
    level: str
    onset_s: float | None
    moved: str | None
    rul_s: float | None
    rul_low_s: float | None
    rul_high_s: float | None
    message: str
    baseline_ready: bool = True
    raw_index: float = 0.0
    blind_rul_s: float | None = None
    blind_rul_low_s: float | None = None
    blind_rul_high_s: float | None = None

    def best_rul(self) -> tuple[float, float, float] | None:
        """(RUL, low, high) of the degradation model after onset, else the blind one, s."""
        if self.rul_s is not None and self.rul_low_s is not None \
                and self.rul_high_s is not None:
            return self.rul_s, self.rul_low_s, self.rul_high_s
        if self.blind_rul_s is not None and self.blind_rul_low_s is not None \
                and self.blind_rul_high_s is not None:
            return self.blind_rul_s, self.blind_rul_low_s, self.blind_rul_high_s
        return None


@dataclass
class _State:
    """Everything :class:`HealthTracker` keeps (JSON-ready via ``state_dict``)."""

    keys: list[str] = field(default_factory=list)
    t0: float | None = None
    t_last: float | None = None
    bins: dict[int, list[Any]] = field(default_factory=dict)
    baseline: list[float] | None = None
    ewma: list[float] = field(default_factory=list)
    above_since: float | None = None
    onset_s: float | None = None
    onset_index: float | None = None
    moved: str | None = None
    error: bool = False


def _hours(s: float) -> str:
    return f'{s / 3600.0:.2f} h' if s >= 3600.0 else f'{s / 60.0:.1f} min'


class HealthTracker:
    """Condition of one bearing over its life; see the module docstring.

    Parameters
    ----------
    config : TrackerConfig
        Options.
    prior : PrognosticsPrior
        RUL prior (:func:`~bearing_monitor.core.health.prior.load_prior`).

    Raises
    ------
    ConfigError
        The prior was fitted for another health index.
    """

    def __init__(self, config: TrackerConfig, prior: PrognosticsPrior) -> None:
        if not isinstance(config, TrackerConfig):
            msg = f'config must be a TrackerConfig (got {type(config).__name__})'
            raise ConfigError(msg)
        if not isinstance(prior, PrognosticsPrior):
            msg = f'prior must be a PrognosticsPrior (got {type(prior).__name__})'
            raise ConfigError(msg)
        if tuple(prior.hi_indicators) != tuple(config.hi_indicators):
            msg = (f'the prior was fitted for hi_indicators {prior.hi_indicators}, the tracker '
                   f'uses {config.hi_indicators}: refit the prior (fit_prior)')
            raise ConfigError(msg)
        self.config = config
        self.prior = prior
        if not config.failure_level:
            self.failure_level, self.failure_level_sd = prior.failure_level, \
                prior.failure_level_sd
        else:
            self.failure_level, self.failure_level_sd = config.failure_level, 0.0
        self._s = _State()

    # ------------------------------------------------------------------ state
    @property
    def start_s(self) -> float | None:
        """Time of the first row, s (None before any): the start of the tracked life."""
        return self._s.t0

    @property
    def last_s(self) -> float | None:
        """Time of the last row, s (None before any)."""
        return self._s.t_last

    def state_dict(self) -> dict[str, Any]:
        """The whole state as a JSON-ready dict."""
        s = self._s
        return {'version': _STATE_VERSION, 'keys': list(s.keys), 't0': s.t0,
                't_last': s.t_last, 'bins': {str(k): v for k, v in s.bins.items()},
                'baseline': s.baseline, 'ewma': list(s.ewma), 'above_since': s.above_since,
                'onset_s': s.onset_s, 'onset_index': s.onset_index, 'moved': s.moved,
                'error': s.error}

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any], config: TrackerConfig,
                        prior: PrognosticsPrior) -> HealthTracker:
        """A tracker continuing from :meth:`state_dict` output (InputError if malformed)."""
        tracker = cls(config, prior)
        try:
            if state['version'] != _STATE_VERSION:
                msg = f'state version must be {_STATE_VERSION} (got {state["version"]!r})'
                raise InputError(msg)
            tracker._s = _State(
                keys=[str(k) for k in state['keys']], t0=_opt(state['t0']),
                t_last=_opt(state['t_last']),
                bins={int(k): [int(v[0]), [float(x) for x in v[1]]]
                      for k, v in dict(state['bins']).items()},
                baseline=None if state['baseline'] is None
                else [float(v) for v in state['baseline']],
                ewma=[float(v) for v in state['ewma']], above_since=_opt(state['above_since']),
                onset_s=_opt(state['onset_s']), onset_index=_opt(state['onset_index']),
                moved=None if state['moved'] is None else str(state['moved']),
                error=bool(state['error']))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, InputError):
                raise
            msg = f'malformed tracker state ({type(exc).__name__}: {exc})'
            raise InputError(msg) from None
        return tracker

    @classmethod
    def replay(cls, rows: Iterable[tuple[float, Mapping[str, float]]], config: TrackerConfig,
               prior: PrognosticsPrior) -> tuple[HealthTracker, list[HealthState]]:
        """A tracker fed ``rows`` of (t_s, indicators) in order, and its states."""
        tracker = cls(config, prior)
        return tracker, [tracker.update(t, row) for t, row in rows]

    # ----------------------------------------------------------------- update
    def _select_keys(self, indicators: Mapping[str, float]) -> list[str]:
        cfg = self.config
        keys = []
        for name in indicators:
            channel, _, ind = str(name).rpartition('.')
            if ind in cfg.hi_indicators and (not cfg.channels or channel in cfg.channels):
                keys.append(str(name))
        if not keys:
            msg = (f'indicators hold none of hi_indicators {cfg.hi_indicators} '
                   f'(got {sorted(indicators)[:8]})')
            raise InputError(msg)
        return sorted(keys)

    def _logs(self, indicators: Mapping[str, float]) -> list[float]:
        out = []
        for k in self._s.keys:
            v = indicators.get(k, math.nan)
            try:
                v = float(v)
            except (TypeError, ValueError):
                msg = f'indicator {k} must be a number (got {v!r})'
                raise InputError(msg) from None
            out.append(math.log(v) if math.isfinite(v) and v > 0 else math.nan)
        return out

    def _close_baseline(self) -> None:
        s = self._s
        means = np.array([np.array(v[1]) / v[0] for v in s.bins.values()])
        with np.errstate(all='ignore'):
            med = np.nanmedian(means, axis=0) if means.size else np.full(len(s.keys), np.nan)
        if not np.any(np.isfinite(med)):
            msg = 'the baseline rows hold no usable value of the health-index indicators'
            raise InputError(msg)
        s.baseline = [float(v) for v in med]
        s.ewma = [0.0] * len(s.keys)
        s.bins = {}

    def _fuse(self, z: list[float]) -> float:
        """Worst channel's mean over its constituents (NaN ignored)."""
        per: dict[str, list[float]] = {}
        for k, v in zip(self._s.keys, z, strict=True):
            if math.isfinite(v):
                per.setdefault(k.rpartition('.')[0], []).append(v)
        return max((sum(v) / len(v) for v in per.values()), default=math.nan)

    def update(self, t_s: float, indicators: Mapping[str, float]) -> HealthState:
        """Feed one row; the bearing's state after it.

        Parameters
        ----------
        t_s : float
            Time of the row, s (strictly increasing from row to row).
        indicators : mapping
            ``{'<channel>.<indicator>': value}`` (as
            :func:`~bearing_monitor.core.health.indicators.window_indicators`
            gives); missing or non-positive values are skipped.

        Raises
        ------
        InputError
            A non-finite or non-increasing time, a non-numeric value, or rows
            that hold none of the health-index indicators.
        """
        try:
            t = float(t_s)
        except (TypeError, ValueError):
            msg = f't_s must be a number (got {t_s!r})'
            raise InputError(msg) from None
        s, cfg = self._s, self.config
        if not math.isfinite(t) or (s.t_last is not None and t <= s.t_last):
            msg = f't_s must be finite and increase (got {t!r} after {s.t_last!r})'
            raise InputError(msg)
        if s.t0 is None:
            s.keys = self._select_keys(indicators)
            s.t0 = t
        logs = self._logs(indicators)
        dt = 0.0 if s.t_last is None else t - s.t_last
        s.t_last = t
        if s.baseline is None:
            if t - s.t0 < cfg.baseline_s:
                self._add_to_baseline(t, logs)
                left = cfg.baseline_s - (t - s.t0)
                return HealthState(t, 0.0, 'OK', None, None, None, None, None,
                                   f'OK: learning the baseline ({_hours(left)} left)',
                                   baseline_ready=False)
            self._close_baseline()
        z = [v - b for v, b in zip(logs, s.baseline, strict=True)]  # type: ignore[arg-type]
        alpha = 1.0 - math.exp(-dt / cfg.smoothing_s)
        s.ewma = [e + alpha * (v - e) if math.isfinite(v) else e
                  for e, v in zip(s.ewma, z, strict=True)]
        raw = self._fuse(z)
        hi = self._fuse(s.ewma)
        self._onset(t, hi)
        if s.onset_s is not None and hi >= cfg.error_level:
            s.error = True
        return self._state(t, hi, raw)

    def _add_to_baseline(self, t: float, logs: list[float]) -> None:
        s = self._s
        k = int((t - s.t0) // self.config.baseline_bin_s)  # type: ignore[operator]
        if any(not math.isfinite(v) for v in logs):
            return  # a row missing a constituent would bias that bin's mean
        count, sums = s.bins.get(k, [0, [0.0] * len(logs)])
        s.bins[k] = [count + 1, [a + b for a, b in zip(sums, logs, strict=True)]]

    def _onset(self, t: float, hi: float) -> None:
        s, cfg = self._s, self.config
        if s.onset_s is not None:
            return
        if not hi >= cfg.warn_level:
            s.above_since = None
            return
        if s.above_since is None:
            s.above_since = t
        if t - s.above_since >= cfg.persist_s:
            s.onset_s = t
            s.onset_index = hi
            best = int(np.nanargmax(s.ewma))
            s.moved = s.keys[best]

    def _state(self, t: float, hi: float, raw: float) -> HealthState:
        s, p = self._s, self.prior
        level = 'ERROR' if s.error else ('WARN' if s.onset_s is not None else 'OK')
        blind = elapsed_rul(t - s.t0, ratio=p.elapsed_ratio,  # type: ignore[operator]
                            ratio_low=p.elapsed_ratio_low, ratio_high=p.elapsed_ratio_high)
        rul: RulEstimate | None = None
        if s.onset_s is not None:
            rul = degradation_rul(hi, s.onset_index, t - s.onset_s,  # type: ignore[arg-type]
                                  failure_level=self.failure_level,
                                  failure_level_sd=self.failure_level_sd,
                                  log_rate_mean=p.log_rate_mean, log_rate_sd=p.log_rate_sd,
                                  diffusion=p.diffusion, noise_sd=p.noise_sd,
                                  point_quantile=p.point_quantile, estimate=p.estimate)
            msg = (f'{level}: health index {hi:.2f} (onset at {_hours(s.onset_s)}, {s.moved} '
                   f'moved); RUL {_hours(rul.rul_s)} [{_hours(rul.low_s)}, '
                   f'{_hours(rul.high_s)}]')
        else:
            above = ('' if s.above_since is None else
                     f', above {self.config.warn_level:g} for {t - s.above_since:.0f} s')
            msg = (f'{level}: health index {hi:.2f}{above}, no onset; life-based RUL '
                   f'{_hours(blind.rul_s)} [{_hours(blind.low_s)}, {_hours(blind.high_s)}]')
        return HealthState(
            t, hi, level, s.onset_s, s.moved, None if rul is None else rul.rul_s,
            None if rul is None else rul.low_s, None if rul is None else rul.high_s, msg,
            baseline_ready=True, raw_index=raw, blind_rul_s=blind.rul_s,
            blind_rul_low_s=blind.low_s, blind_rul_high_s=blind.high_s)


def _opt(v: Any) -> float | None:
    return None if v is None else float(v)

