"""``bearing-monitor paper --out DIR``: reproduce the paper's figures and numbers.

Writes PNG figures (time-varying stiffness with its Fourier fits, R^2 per
order against the paper's Table 3, the paper-mode vertical response and its
spectrum with the 25 / 89.4 / 178.9 / 268.3 Hz lines marked, a contact-mode
envelope spectrum) and ``DIR/summary.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
from typing import Any

import numpy as np
from scipy import signal

from bearing_monitor.core.physics.bearing import bearing_preset
from bearing_monitor.core.physics.defects import defect_profile
from bearing_monitor.core.physics.fourier import fit_fourier, r2_by_order
from bearing_monitor.core.physics.hertz import ball_stiffness
from bearing_monitor.core.physics.loads import time_varying_stiffness
from bearing_monitor.core.physics.rotor import GRAVITY, RotorParameters
from bearing_monitor.core.physics.simulator import Simulator, SimulatorConfig
from bearing_monitor.errors import InputError

#: The paper's Table 3 (R^2 of the 1st..8th order fits).
PAPER_R2 = {
    'horizontal': [0.6462, 0.8902, 0.9154, 0.9524, 0.9587, 0.9715, 0.9801, 0.9907],
    'vertical': [0.9674, 0.9740, 0.9744, 0.9849, 0.9849, 0.9849, 0.9926, 0.9926],
}
ENVELOPE_BAND_HZ = (2000.0, 4500.0)


#: Longest simulated response, s (the responses are held in memory).
MAX_DURATION_S = 60.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bearing-monitor paper``."""
    parser.add_argument('--out', required=True, type=pathlib.Path,
                        help='output directory (created if missing)')
    parser.add_argument('--duration-s', type=float, default=2.0,
                        help='simulated duration of each response, s (default 2.0, 0.5 to '
                             f'{MAX_DURATION_S:g})')
    parser.add_argument('--seed', type=int, default=0, help='noise seed of the contact run')


def _peaks(f: np.ndarray, spec: np.ndarray, lo: float, hi: float, n: int) -> list[float]:
    idx, _ = signal.find_peaks(spec)
    idx = idx[(f[idx] > lo) & (f[idx] < hi)]
    idx = idx[np.argsort(spec[idx])[::-1][:n]]
    return [float(round(f[i], 3)) for i in idx]


def envelope_spectrum(x: np.ndarray, *, fs_hz: float,
                      band_hz: tuple[float, float] = ENVELOPE_BAND_HZ
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Squared-envelope spectrum in a fixed band (Randall & Antoni 2011), for the figure."""
    sos = signal.butter(4, band_hz, 'bandpass', fs=fs_hz, output='sos')
    env = np.abs(signal.hilbert(signal.sosfiltfilt(sos, x))) ** 2
    env -= env.mean()
    spec = 2.0 * np.abs(np.fft.rfft(env * np.hanning(env.size))) / (0.5 * env.size)
    return np.fft.rfftfreq(env.size, 1.0 / fs_hz), spec


def _save(fig: Any, path: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _stiffness_figures(out: pathlib.Path, tv: Any, cfg: SimulatorConfig, load: float,
                       r2: dict[str, list[float]]) -> None:
    """Fig. 6-7 and Table 3: stiffness over one ball passage, its fits, R^2 by order."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, key, k in zip(axes, ('horizontal', 'vertical'),
                          (tv.stiffness_x_n_m, tv.stiffness_y_n_m), strict=True):
        ax.plot(tv.time_s * 1e3, k, 'k.', ms=2, label='quasi-static (Eq. 14)')
        for order in (1, 4, 8):
            fit = fit_fourier(tv.time_s, k, fundamental_hz=tv.fundamental_hz, order=order)
            ax.plot(tv.time_s * 1e3, fit(tv.time_s), label=f'order {order}, R²={fit.r2:.4f}')
        ax.set_ylabel(f'K_{key[0]} [N/m]')
        ax.set_title(f'{key} stiffness, 6206, {load:.0f} N, G_r = '
                     f'{cfg.radial_clearance_m * 1e6:.0f} µm, 2 x 1.5 mm outer defect')
        ax.legend(fontsize=7)
    axes[-1].set_xlabel('time [ms] (one ball passage = 1/BPFO)')
    _save(fig, out / 'stiffness_fourier.png')
    fig, ax = plt.subplots(figsize=(6, 4))
    orders = np.arange(1, 9)
    for key, style in (('horizontal', 'o-'), ('vertical', 's-')):
        ax.plot(orders, r2[key], style, label=f'{key} (this model)')
        ax.plot(orders, PAPER_R2[key], style, mfc='none', alpha=0.5, label=f'{key} (Table 3)')
    ax.set_xlabel('Fourier order')
    ax.set_ylabel('R²')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, out / 'r2_by_order.png')


def _response_figures(out: pathlib.Path, cfg: SimulatorConfig, n: int, shaft_hz: float,
                      bpfo_hz: float) -> list[float]:
    """Fig. 8-9: the paper-mode vertical response and its spectrum; the spectrum's peaks, Hz."""
    import matplotlib.pyplot as plt

    sim = Simulator(cfg)
    sim.generate(n)
    if sim.last_displacement_m is None:
        msg = 'paper mode gave no journal displacement'
        raise InputError(msg)
    y = sim.last_displacement_m[1]
    t = np.arange(n) / cfg.sample_rate_hz
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5))
    zoom = t < 0.05
    axes[0].plot(t, y * 1e6, lw=0.4)
    axes[0].set_title('paper mode (Eq. 17): front journal, vertical')
    axes[1].plot(t[zoom] * 1e3, y[zoom] * 1e6, lw=0.8)
    for i in range(int(0.05 * bpfo_hz) + 1):
        axes[1].axvline(1e3 * i / bpfo_hz, color='r', ls=':', lw=0.5)
    axes[0].set_xlabel('time [s]')
    axes[1].set_xlabel('time [ms] (dotted: one ball passage, Eq. 18)')
    for ax in axes:
        ax.set_ylabel('displacement [µm]')
    _save(fig, out / 'vertical_response.png')
    yd = y - y.mean()
    spec = 2.0 * np.abs(np.fft.rfft(yd * np.hanning(n))) / (0.5 * n)
    f = np.fft.rfftfreq(n, 1.0 / cfg.sample_rate_hz)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    sel = f <= 400
    ax.semilogy(f[sel], spec[sel] * 1e6, lw=0.7)
    for hz in (shaft_hz, bpfo_hz, 2 * bpfo_hz, 3 * bpfo_hz):
        ax.axvline(hz, color='r', ls='--', lw=0.6)
        ax.text(hz, ax.get_ylim()[1], f'{hz:.1f}', color='r', fontsize=7, ha='center',
                va='top')
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('amplitude [µm]')
    ax.set_title('vertical spectrum, paper mode (25 Hz, BPFO and harmonics marked)')
    _save(fig, out / 'vertical_spectrum.png')
    return _peaks(f, spec, 5.0, 300.0, 6)


def _envelope_figure(out: pathlib.Path, n: int, seed: int) -> tuple[float, dict[str, Any]]:
    """Fig. 13: the contact-mode envelope spectrum of sensor 1; its peak (Hz) and the truth."""
    import matplotlib.pyplot as plt

    csim = Simulator(SimulatorConfig(seed=seed))
    x = csim.generate(n)
    fe, env = envelope_spectrum(x[0], fs_hz=csim.sample_rate_hz)
    selp = (fe >= 5.0) & (fe <= 500.0)
    env_peak = float(fe[selp][np.argmax(env[selp])])
    truth: dict[str, Any] = csim.ground_truth()['bearings']['front']
    fig, ax = plt.subplots(figsize=(8, 3.5))
    sel = fe <= 500
    ax.plot(fe[sel], env[sel], lw=0.7)
    for h in (1, 2, 3, 4):
        ax.axvline(h * truth['bpfo_hz'], color='r', ls='--', lw=0.6)
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('squared envelope [(m/s²)²]')
    ax.set_title(f'contact mode, sensor 1, band {ENVELOPE_BAND_HZ[0]:.0f}-'
                 f'{ENVELOPE_BAND_HZ[1]:.0f} Hz: peak {env_peak:.1f} Hz '
                 f'(slipped BPFO {truth["bpfo_hz"]:.2f} Hz)')
    _save(fig, out / 'envelope_spectrum.png')
    return env_peak, truth


def _check(args: argparse.Namespace) -> pathlib.Path:
    out: pathlib.Path = args.out
    if out.exists() and not out.is_dir():
        msg = f'--out {str(out)!r} exists and is not a directory'
        raise InputError(msg)
    if not math.isfinite(args.duration_s) or not 0.5 <= args.duration_s <= MAX_DURATION_S:
        msg = (f'--duration-s must be in [0.5, {MAX_DURATION_S:g}] s '
               f'(got {args.duration_s!r})')
        raise InputError(msg)
    return out


def run(args: argparse.Namespace) -> int:
    """Compute everything, write the figures and summary.json; returns 0."""
    out = _check(args)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib
    matplotlib.use('Agg')

    shaft_hz = 25.0
    cfg = SimulatorConfig(model='paper', slip_percent=0.0, slip_fluctuation_percent=0.0,
                          noise_std_m_s2=0.0)
    geom = bearing_preset(cfg.bearing)
    freqs = geom.frequencies(shaft_hz)
    rotor = RotorParameters()
    load = 0.5 * (cfg.radial_load_n + rotor.mass_kg * GRAVITY)
    defect = cfg.defect('front')
    tv = time_varying_stiffness(geom, shaft_hz=shaft_hz, radial_load_n=load,
                                clearance_m=cfg.radial_clearance_m, defect=defect)
    r2 = {'horizontal': r2_by_order(tv.time_s, tv.stiffness_x_n_m,
                                    fundamental_hz=tv.fundamental_hz),
          'vertical': r2_by_order(tv.time_s, tv.stiffness_y_n_m,
                                  fundamental_hz=tv.fundamental_hz)}
    _stiffness_figures(out, tv, cfg, load, r2)
    n = round(args.duration_s * cfg.sample_rate_hz)
    peaks = _response_figures(out, cfg, n, shaft_hz, freqs.bpfo_hz)
    env_peak, truth = _envelope_figure(out, n, args.seed)
    summary = {
        'bearing': geom.name, 'shaft_hz': shaft_hz, 'bpfo_hz': freqs.bpfo_hz,
        'bpfi_hz': freqs.bpfi_hz, 'bsf_hz': freqs.bsf_hz, 'ftf_hz': freqs.ftf_hz,
        'stiffness_period_s': geom.stiffness_period_s(shaft_hz),
        'r2_by_order': r2, 'r2_by_order_paper_table3': PAPER_R2,
        'spectrum_peaks_hz': peaks, 'spectrum_range_hz': [5.0, 300.0],
        'envelope_peak_hz': env_peak, 'envelope_band_hz': list(ENVELOPE_BAND_HZ),
        'slipped_bpfo_hz': truth['bpfo_hz'], 'slip': truth['slip'],
        'ball_stiffness_n_m15': ball_stiffness(geom).combined_n_m15,
        'effective_defect_depth_m': defect_profile(geom, defect).effective_depth_m,
        'rotor_bending_stiffness_n_m': rotor.bending_stiffness_n_m,
        'unbalance_force_n': rotor.unbalance_force_n(shaft_hz),
        'bearing_load_n': load, 'radial_clearance_m': cfg.radial_clearance_m,
        'mean_stiffness_n_m': {'horizontal': float(tv.stiffness_x_n_m.mean()),
                               'vertical': float(tv.stiffness_y_n_m.mean())},
        'figures': sorted(p.name for p in out.glob('*.png')),
    }
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print(f'wrote {len(summary["figures"])} figures and summary.json to {out}')
    print(f'BPFO {freqs.bpfo_hz:.2f} Hz, spectrum peaks {peaks[:4]} Hz, envelope peak '
          f'{env_peak:.1f} Hz (slipped BPFO {truth["bpfo_hz"]:.2f} Hz)')
    return 0
