"""Figures of a bearing's life (``trend --report DIR``, ``health --report DIR``).

Per bearing, three PNGs (matplotlib, Agg):

* ``health_<bearing>.png``: the health index against time, with the warn,
  error and failure levels and the onset;
* ``indicators_<bearing>.png``: every broadband indicator of every channel as
  ln(value / its median over the first rows), and the fault-line levels;
* ``rul_<bearing>.png``: the RUL and its 90 % interval against time (the
  life-based estimate before onset dashed), with the time left to the end of
  the record (the true RUL when the record ends at failure, as a run to
  failure does).
"""

from __future__ import annotations

import math
import pathlib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from bearing_monitor.core.health.indicators import INDICATORS
from bearing_monitor.core.health.tracker import HealthState
from bearing_monitor.history.db import HistoryRow
from bearing_monitor.offline.report import make_dir, save_figure

__all__ = ['LifeSeries', 'series_from_rows', 'series_from_states', 'write_trend_report']

_BROADBAND = INDICATORS[:8]
_LINES = INDICATORS[8:]
#: Rows whose median is the reference of the indicator figure (the first ones).
_REFERENCE_ROWS = 10


@dataclass(frozen=True)
class LifeSeries:
    """What the figures draw for one bearing (times from the first row, s).

    Attributes
    ----------
    name : str
    t_s, health_index, rul_s, rul_low_s, rul_high_s : ndarray
        One value per row (NaN where none).
    degradation : ndarray of bool
        The RUL is the degradation model's (after onset).
    onset_s : float or None
    moved : str or None
    indicators : dict
        ``{'<channel>.<indicator>': values}``.
    levels : dict
        ``{'warn': ..., 'error': ..., 'failure': ...}`` index levels drawn.
    """

    name: str
    t_s: npt.NDArray[np.float64]
    health_index: npt.NDArray[np.float64]
    rul_s: npt.NDArray[np.float64]
    rul_low_s: npt.NDArray[np.float64]
    rul_high_s: npt.NDArray[np.float64]
    degradation: npt.NDArray[np.bool_]
    onset_s: float | None
    moved: str | None
    indicators: dict[str, npt.NDArray[np.float64]]
    levels: dict[str, float]


def _rul(states: Sequence[HealthState]) -> npt.NDArray[np.float64]:
    out = np.full((len(states), 3), np.nan)
    for i, s in enumerate(states):
        best = s.best_rul()
        if best is not None:
            out[i] = best
    return out


def series_from_states(name: str, t_s: npt.ArrayLike, states: Sequence[HealthState],
                       indicators: Mapping[str, npt.ArrayLike],
                       levels: Mapping[str, float]) -> LifeSeries:
    """The series of a trend (tracker states with times from the first snapshot)."""
    t = np.asarray(t_s, dtype=np.float64)
    rul = _rul(states)
    last = states[-1]
    return LifeSeries(name, t - t[0], np.array([s.health_index for s in states]), rul[:, 0],
                      rul[:, 1], rul[:, 2], np.array([s.rul_s is not None for s in states]),
                      None if last.onset_s is None else float(last.onset_s - t[0]), last.moved,
                      {k: np.asarray(v, dtype=np.float64) for k, v in indicators.items()},
                      dict(levels))


def series_from_rows(name: str, rows: Sequence[HistoryRow],
                     levels: Mapping[str, float]) -> LifeSeries:
    """The series of a bearing's stored history."""
    t = np.array([r.t_s for r in rows])
    keys = sorted({k for r in rows for k in r.indicators})
    ind = {k: np.array([r.indicators.get(k, math.nan) for r in rows]) for k in keys}
    last = rows[-1]

    def col(attr: str) -> npt.NDArray[np.float64]:
        return np.array([math.nan if getattr(r, attr) is None else getattr(r, attr)
                         for r in rows], dtype=np.float64)

    return LifeSeries(name, t - t[0], col('health_index'), col('rul_s'), col('rul_low_s'),
                      col('rul_high_s'), np.array([r.rul_model == 'degradation' for r in rows]),
                      None if last.onset_s is None else float(last.onset_s - t[0]), last.moved,
                      ind, dict(levels))


def _unit(span_s: float) -> tuple[float, str]:
    if span_s >= 7200.0:
        return 3600.0, 'h'
    return (60.0, 'min') if span_s >= 120.0 else (1.0, 's')


def _pyplot() -> Any:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _span(s: LifeSeries) -> float:
    """Time of the last row, s (0 without rows)."""
    return float(s.t_s[-1]) if s.t_s.size else 0.0


def _label(ax: Any, unit: str, ylabel: str, title: str, legend_loc: str) -> None:
    """Axis labels, title and legend of a one-axes figure against time."""
    ax.set_xlabel(f'time [{unit}]')
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc=legend_loc)


def _safe(name: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name) or 'bearing'


def _health_figure(path: pathlib.Path, s: LifeSeries, title: str) -> pathlib.Path:
    plt = _pyplot()
    k, unit = _unit(_span(s))
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(s.t_s / k, s.health_index, lw=1.0, label='health index (smoothed)')
    for key, colour in (('warn', 'tab:orange'), ('error', 'tab:red'), ('failure', 'black')):
        if key in s.levels and math.isfinite(s.levels[key]):
            ax.axhline(s.levels[key], color=colour, ls='--', lw=0.8, label=f'{key} level')
    if s.onset_s is not None:
        ax.axvline(s.onset_s / k, color='tab:orange', lw=1.2,
                   label=f'onset {s.onset_s / k:.2f} {unit}' + (f' ({s.moved})' if s.moved
                                                                 else ''))
    _label(ax, unit, 'ln(value / baseline)', f'{title}: health index', 'upper left')
    return save_figure(fig, path)


def _indicator_figure(path: pathlib.Path, s: LifeSeries, title: str) -> pathlib.Path:
    plt = _pyplot()
    k, unit = _unit(_span(s))
    channels = sorted({name.rpartition('.')[0] for name in s.indicators})
    fig, axes = plt.subplots(len(channels) + 1, 1, figsize=(10, 2.6 * (len(channels) + 1)),
                             squeeze=False)
    for ax, ch in zip(axes[:-1, 0], channels, strict=True):
        for ind in _BROADBAND:
            v = s.indicators.get(f'{ch}.{ind}')
            if v is None or not np.any(np.isfinite(v)):
                continue
            with np.errstate(divide='ignore', invalid='ignore'):
                ref = np.nanmedian(v[:_REFERENCE_ROWS])
                ax.plot(s.t_s / k, np.log(v / ref), lw=0.8, label=ind)
        ax.set_ylabel(f'{ch}: ln(v / v0)')
        ax.legend(fontsize=7, ncol=4, loc='upper left')
    ax = axes[-1, 0]
    for ch in channels:
        for ind in _LINES:
            v = s.indicators.get(f'{ch}.{ind}')
            if v is not None and np.any(np.isfinite(v)):
                ax.plot(s.t_s / k, v, lw=0.7, label=f'{ch}.{ind}')
    ax.set_ylabel('line level')
    if ax.lines:
        ax.legend(fontsize=7, ncol=4, loc='upper left')
    else:
        ax.text(0.5, 0.5, 'no fault-line levels (shaft speed or bearing geometry unknown)',
                ha='center', va='center', transform=ax.transAxes, fontsize=9)
    axes[0, 0].set_title(f'{title}: indicators (v0: median of the first {_REFERENCE_ROWS} '
                         'rows)', fontsize=10)
    axes[-1, 0].set_xlabel(f'time [{unit}]')
    return save_figure(fig, path)


def _rul_figure(path: pathlib.Path, s: LifeSeries, title: str) -> pathlib.Path:
    plt = _pyplot()
    span = _span(s)
    k, unit = _unit(span)
    fig, ax = plt.subplots(figsize=(10, 4))
    t = s.t_s / k
    for mask, style, label in ((~s.degradation, '--', 'life-based (before onset)'),
                               (s.degradation, '-', 'degradation model (after onset)')):
        if not np.any(mask & np.isfinite(s.rul_s)):
            continue
        ax.fill_between(t, np.where(mask, s.rul_low_s, np.nan) / k,
                        np.where(mask, s.rul_high_s, np.nan) / k, alpha=0.2, lw=0)
        ax.plot(t, np.where(mask, s.rul_s, np.nan) / k, style, lw=1.0,
                label=f'RUL, {label}, 90 % interval')
    ax.plot(t, (span - s.t_s) / k, ':', color='black', lw=0.8,
            label='time to the end of the record')
    if s.onset_s is not None:
        ax.axvline(s.onset_s / k, color='tab:orange', lw=1.0, label='onset')
    if np.any(np.isfinite(s.rul_high_s) & (s.rul_high_s > 0)):
        ax.set_yscale('log')
    _label(ax, unit, f'remaining useful life [{unit}]', f'{title}: remaining useful life',
           'upper right')
    return save_figure(fig, path)


def write_trend_report(out: pathlib.Path, series: Sequence[LifeSeries], *,
                       title: str = '') -> list[pathlib.Path]:
    """The three PNGs of each bearing in ``out`` (created); the files written.

    Raises
    ------
    InputError
        The folder cannot be created.
    """
    make_dir(out)
    files = []
    for s in series:
        if s.t_s.size == 0:
            continue
        head = f'{title} {s.name}'.strip()
        tag = _safe(s.name)
        files += [_health_figure(out / f'health_{tag}.png', s, head),
                  _indicator_figure(out / f'indicators_{tag}.png', s, head),
                  _rul_figure(out / f'rul_{tag}.png', s, head)]
    return files
