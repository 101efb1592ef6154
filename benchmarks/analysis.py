"""Benchmark of the analysis core (issue 3): streaming window and whole record.

Run: ``python benchmarks/analysis.py`` (``taskset -c 0`` pins it to one core).
Prints the figures, then one JSON line ``{"window_ms": ..., "record_ms": ...}``:
the median time of ``analyze_window`` + ``diagnose`` for one 1 s window of four
channels at 10 kHz (kurtogram included), and of that plus the shaft-speed
refinement for a whole 10 s, 12 kHz CWRU
record (drive-end channel of record 132 from ../shared/data, or a synthetic
record of the same size when the data folder is absent).
"""

from __future__ import annotations

import json
import pathlib
import statistics
import sys
import time

import numpy as np

from bearing_monitor.core.diagnosis.analysis import analyze_window
from bearing_monitor.core.diagnosis.diagnose import diagnose
from bearing_monitor.core.dsp.spectra import amplitude_spectrum
from bearing_monitor.core.dsp.speed import estimate_shaft_speed
from bearing_monitor.core.physics.bearing import bearing_preset

DATA = pathlib.Path(__file__).resolve().parents[1] / '..' / 'shared' / 'data'


def synthetic(n: int, fs: float, rate: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    pulses = np.zeros(n)
    # 1 % random jitter of the impact spacing (slip): a strictly periodic train
    # would be pure discrete lines, which pre-whitening flattens by design
    times = np.cumsum((1 + 0.01 * rng.standard_normal(int(n / fs * rate) + 2)) / rate)
    times = times[times < n / fs]
    pulses[np.rint(times * fs).astype(int) % n] = 1.0
    th = np.arange(int(0.02 * fs)) / fs
    w = 2 * np.pi * 3300.0
    h = np.exp(-0.03 * w * th) * np.sin(w * th)
    return 3 * np.convolve(pulses, h)[:n] + np.sin(2 * np.pi * 25 * t) \
        + 0.4 * rng.standard_normal(n)


def timed(fn, repeat: int) -> tuple[float, object]:
    fn()
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), out


def main() -> int:
    g6206 = bearing_preset('6206')
    x = np.vstack([synthetic(10000, 10000.0, 88.1, s) for s in range(4)])
    names = ['s1', 's2', 's3', 's4']

    def window():
        wa = analyze_window(x, fs_hz=10000.0, channel_names=names)
        return diagnose(wa, bearing=g6206, shaft_hz=25.0)

    window_ms, d = timed(window, 50)
    print(f'window: 4 ch x 10000 samples @ 10 kHz: {window_ms:.2f} ms median of 50 '
          f'(result {d.fault} at {d.frequency_hz or float("nan"):.2f} Hz)')

    source = 'synthetic 121,200 samples @ 12 kHz'
    try:
        import scipy.io
        rec = scipy.io.loadmat(str(DATA / 'cwru' / '132.mat'))['X132_DE_time'].ravel()
        source = f'CWRU 132 drive end, {rec.size} samples @ 12 kHz'
        shaft = 1750 / 60.0
    except (OSError, KeyError):
        rec = synthetic(121200, 12000.0, 104.6, 9)
        shaft = 29.17
    g6205 = bearing_preset('6205')

    def record():
        # what `bearing-monitor analyze` does with a file: analysis, speed refinement
        # from the whole-record spectrum, diagnosis
        wa = analyze_window(rec[None], fs_hz=12000.0, channel_names=['DE'], units='g')
        df, amp = amplitude_spectrum(rec[:wa.channels[0].n_samples], fs_hz=12000.0)
        speed = estimate_shaft_speed(amp, df, shaft)
        return diagnose(wa, bearing=g6205, shaft_hz=speed.shaft_hz)

    record_ms, d = timed(record, 15)
    print(f'record: {source}: {record_ms:.2f} ms median of 15 (result {d.fault})')
    print(json.dumps({'window_ms': round(window_ms, 2), 'record_ms': round(record_ms, 2)}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
