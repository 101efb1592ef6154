"""``bearing-monitor health --db PATH``: print and plot the trend history a health node kept.

Reads the SQLite trend database (:mod:`bearing_monitor.history.db`; nothing is
written) and prints, per rig and bearing, the rows stored, their time span and
the last state. With ``--json`` the last stdout line is::

    {"db": str, "schema_version": int,
     "bearings": {"<rig>/<bearing>": {"rows": int, "span_s": float,
                                      "onset_s": float|null, "health": float|null,
                                      "rul_s": float|null, "rul_low_s": float|null,
                                      "rul_high_s": float|null,
                                      "level": "OK"|"WARN"|"ERROR"}}}

times from the bearing's first row. ``--report DIR`` writes the figures of
``trend --report`` for every bearing. A locked, corrupt, foreign or newer
database is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
from typing import Any

from bearing_monitor.core.jsonable import json_float
from bearing_monitor.history.db import SCHEMA_VERSION, HistoryRow, TrendHistory
from bearing_monitor.offline.trend_report import series_from_rows, write_trend_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bearing-monitor health``."""
    parser.add_argument('--db', required=True, metavar='PATH',
                        help='the trend database of a health node (its db_path parameter)')
    parser.add_argument('--json', action='store_true',
                        help='last stdout line: one JSON object (see the module docstring)')
    parser.add_argument('--report', default=None, metavar='DIR',
                        help='write health index, indicator and RUL figures (PNG)')


def _summary(rows: tuple[HistoryRow, ...]) -> dict[str, Any]:
    first, last = rows[0], rows[-1]
    return {'rows': len(rows), 'span_s': last.t_s - first.t_s,
            'onset_s': None if last.onset_s is None else last.onset_s - first.t_s,
            'health': json_float(last.health_index), 'rul_s': json_float(last.rul_s),
            'rul_low_s': json_float(last.rul_low_s), 'rul_high_s': json_float(last.rul_high_s),
            'level': last.level}


def _levels(history: TrendHistory, rig: str, bearing: str) -> dict[str, float]:
    stored = history.state(rig, bearing)
    if stored is None:
        return {}
    cfg, prior = stored.config, stored.prior
    failure = float(cfg.get('failure_level') or prior.get('failure_level') or math.nan)
    return {'warn': float(cfg.get('warn_level', math.nan)),
            'error': float(cfg.get('error_level', math.nan)), 'failure': failure}


def _fmt_s(v: float | None) -> str:
    if v is None:
        return '-'
    return f'{v / 3600.0:.2f} h' if v >= 3600.0 else f'{v / 60.0:.1f} min'


def run(args: argparse.Namespace) -> int:
    """Run ``bearing-monitor health`` (bad input raises HistoryError: exit 2)."""
    with TrendHistory(args.db, create=False) as history:
        found = {f'{b.rig}/{b.bearing}': (b, history.rows(b.rig, b.bearing))
                 for b in history.bearings()}
        found = {k: v for k, v in found.items() if v[1]}
        levels = {k: _levels(history, b.rig, b.bearing) for k, (b, _) in found.items()}
    summary = {k: _summary(rows) for k, (_, rows) in found.items()}
    if args.report:
        series = [series_from_rows(k, rows, levels[k]) for k, (_, rows) in found.items()]
        write_trend_report(pathlib.Path(args.report), series)
    if args.json:
        print(json.dumps({'db': args.db, 'schema_version': SCHEMA_VERSION,
                          'bearings': summary}))
        return 0
    print(f'{args.db}: {len(summary)} bearing(s), schema version {SCHEMA_VERSION}')
    for key, s in summary.items():
        rows = found[key][1]
        last = rows[-1]
        print(f'  {key}: {s["rows"]} rows over {_fmt_s(s["span_s"])}, {last.level}, health '
              f'index {last.health_index:.2f}, onset {_fmt_s(s["onset_s"])}'
              + (f' ({last.moved} moved)' if last.moved else '')
              + f', RUL {_fmt_s(s["rul_s"])} [{_fmt_s(s["rul_low_s"])}, '
                f'{_fmt_s(s["rul_high_s"])}]')
    return 0
