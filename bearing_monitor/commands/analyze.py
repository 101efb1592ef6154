"""``bearing-monitor analyze PATH``: diagnose a recording offline.

A file is loaded (:func:`bearing_monitor.recording.load_recording`), every
channel analysed as one window with :func:`analyze_window`, and each bearing
of the recording diagnosed from its own channels with :func:`diagnose`. The
printed result is the bearing with the most confident fault call (or, when
none is called, the most confident abstention); every channel's own result
is under ``channels``.

The shaft speed (``--rpm`` or the file's) is first refined from the shaft
harmonics of the record's spectrum (:mod:`bearing_monitor.core.speed`) when
they are clear, unless ``--fixed-speed``: a nominal speed a few per cent off
would move every fault comb out of its slip range. Each channel entry shows
the given and the estimated speed under ``shaft_speed``.

A bag is run through the node chain's offline twin
(:func:`bearing_monitor.core.streaming.run_stream`: the envelope node's
windows, the diagnosis node's per-window diagnosis and hysteresis, with the
nodes' default parameters), so the answer is the one the nodes publish when
the bag is replayed into them. Each channel entry of its JSON carries its
bearing's final ``decision``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib

import numpy as np

from bearing_monitor.core.analysis import (AnalysisConfig, Diagnosis, DiagnosisConfig,
                                           WindowAnalysis, analyze_window, diagnose)
from bearing_monitor.core.bearing import PRESETS, bearing_preset
from bearing_monitor.core.spectra import amplitude_spectrum
from bearing_monitor.core.speed import SpeedEstimate, estimate_shaft_speed
from bearing_monitor.errors import InputError
from bearing_monitor.recording import UNITS, Recording, load_recording


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bearing-monitor analyze``."""
    parser.add_argument('path', metavar='PATH',
                        help='.mat (CWRU), .csv/.txt/no extension (delimited text), .wav, '
                             '.npy/.npz, or a bag directory')
    parser.add_argument('--fs', type=float, default=None, metavar='HZ',
                        help='sample rate, Hz (required where the file does not say)')
    parser.add_argument('--rpm', type=float, default=None, metavar='RPM',
                        help='shaft speed, rev/min (overrides the file)')
    parser.add_argument('--bearing', default=None, metavar='PRESET',
                        help=f'bearing preset ({", ".join(PRESETS)}); overrides the file')
    parser.add_argument('--channel', default=None, metavar='NAME',
                        help='DE|FE|BA for .mat, a column index for text, a name otherwise')
    parser.add_argument('--units', choices=UNITS, default=None,
                        help="units of the samples, replacing the file's: .mat and "
                             'delimited text are read as g (as the CWRU and IMS files are), '
                             'a .wav or bare array has none; with units, ISO velocity is '
                             'computed')
    parser.add_argument('--fixed-speed', action='store_true',
                        help='use the shaft speed as given (by --rpm or the file); by default '
                             'a file (not a bag) has it refined within 5 %% from the shaft '
                             'harmonics of its spectrum when 1x and at least 5 of 1x-8x '
                             'stand out')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--report', default=None, metavar='DIR',
                        help='write PNGs (signal, spectrum, kurtogram, envelope spectrum)')


#: Highest shaft speed accepted, rev/min.
MAX_RPM = 100000.0
#: The Nyquist frequency must exceed this many times the highest fault frequency.
NYQUIST_MARGIN = 3.0


def _check_speed(source: str, shaft_hz: float | None, missing: str) -> None:
    """Raise InputError when the shaft speed is absent (``missing`` says how) or absurd."""
    if shaft_hz is None:
        msg = f'{source}: {missing}: pass --rpm RPM'
        raise InputError(msg)
    if not 0 < shaft_hz * 60.0 <= MAX_RPM:
        msg = (f'{source}: shaft speed {shaft_hz * 60.0:g} rpm is outside '
               f'(0, {MAX_RPM:g}] rpm: pass a real --rpm RPM')
        raise InputError(msg)


def _check_resolvable(source: str, fs_hz: float, shaft_hz: float, geom) -> None:
    """Raise InputError when ``fs_hz`` cannot resolve ``geom``'s fault frequencies.

    The envelope spectrum must show a fault line and its harmonics, so fs/2
    has to be above ``NYQUIST_MARGIN`` times the highest of BPFO, BPFI and
    2xBSF at the shaft speed ``shaft_hz``.
    """
    ff = geom.frequencies(shaft_hz)
    top = max(ff.bpfo_hz, ff.bpfi_hz, ff.two_bsf_hz)
    need = 2.0 * NYQUIST_MARGIN * top
    if fs_hz <= need:
        msg = (f'{source}: sample rate {fs_hz:g} Hz cannot resolve bearing '
               f'{geom.name} at {shaft_hz * 60.0:g} rpm (highest fault frequency '
               f'{top:.1f} Hz; need fs > {need:.0f} Hz, i.e. fs/2 above '
               f'{NYQUIST_MARGIN:g}x it): check the sample rate and --rpm')
        raise InputError(msg)
    # The diagnosis gives a family no evidence when its slip range is narrower
    # than one envelope bin: below that every answer would be a silent 'none'.
    df = 1.0 / AnalysisConfig().envelope_segment_s
    low_name, low = min((('BPFO', ff.bpfo_hz), ('BPFI', ff.bpfi_hz),
                         ('2xBSF', ff.two_bsf_hz)), key=lambda item: item[1])
    floor = df / (2.0 * DiagnosisConfig().slip)
    if low < floor:
        msg = (f'{source}: at {shaft_hz * 60.0:g} rpm the {low_name} of bearing {geom.name} '
               f'is {low:.3g} Hz, below the {floor:g} Hz that {df:g} Hz envelope bins can '
               f'tell within the slip range: check --rpm')
        raise InputError(msg)


def _subset(analysis: WindowAnalysis, names: list[str]) -> WindowAnalysis:
    return WindowAnalysis(channels=tuple(c for c in analysis.channels if c.name in names))


def refine_speed(rec: Recording, analysis: WindowAnalysis) -> SpeedEstimate:
    """The recording's shaft speed refined from the shaft harmonics of its channels.

    Each channel that passed the sensor checks gets a whole-record amplitude
    spectrum (0.1 Hz bins for 10 s) and :func:`estimate_shaft_speed` around
    ``rec.shaft_hz``; the channel whose comb has the most significant
    harmonics wins. Without a qualifying comb the given speed stands.
    """
    best = SpeedEstimate(float(rec.shaft_hz), None, 0, 0)
    for i, ch in enumerate(analysis.channels):
        if ch.sensor_status != 'ok':
            continue
        df, amp = amplitude_spectrum(rec.data[i, :ch.n_samples], fs_hz=rec.fs_hz)
        est = estimate_shaft_speed(amp, df, float(rec.shaft_hz))
        # an estimate beats none; then the comb with more significant harmonics
        if ((est.estimated_hz is not None, est.harmonics)
                > (best.estimated_hz is not None, best.harmonics)) or best.searched == 0:
            best = est
    return best


def analyze_recording(rec: Recording, *, config: AnalysisConfig = AnalysisConfig(),
                      fixed_speed: bool = False
                      ) -> tuple[Diagnosis, WindowAnalysis, dict[str, Diagnosis], SpeedEstimate]:
    """Analyse a whole recording and diagnose each of its bearings.

    Parameters
    ----------
    rec : Recording
    config : AnalysisConfig
    fixed_speed : bool
        Diagnose at ``rec.shaft_hz`` as given; by default it is refined by
        :func:`refine_speed` first (a nominal speed a few per cent off
        moves every fault comb out of its slip range).

    Returns
    -------
    best : Diagnosis
        The bearing with the most confident fault call (or abstention), its
        ``channels`` holding every channel of the recording, each with a
        ``shaft_speed`` entry (:meth:`SpeedEstimate.as_dict`).
    analysis : WindowAnalysis
        All channels.
    per_bearing : dict
        Diagnosis of each bearing group.
    speed : SpeedEstimate
        The speed used is ``speed.shaft_hz``.

    Raises
    ------
    InputError
        No shaft speed, or a bearing group without a preset.
    """
    _check_speed(rec.source, rec.shaft_hz, 'missing shaft speed (the file has none)')
    groups = rec.bearings or {'bearing': {'preset': None, 'channels': list(rec.channel_names)}}
    geoms = {}
    for name, spec in groups.items():
        if not spec.get('preset'):
            msg = f'{rec.source}: no bearing given for {name!r}: pass --bearing PRESET ' \
                  f'(known: {", ".join(PRESETS)})'
            raise InputError(msg)
        try:
            geoms[name] = bearing_preset(spec['preset'])
        except ValueError as exc:
            raise InputError(str(exc)) from None
        _check_resolvable(rec.source, rec.fs_hz, rec.shaft_hz, geoms[name])
    analysis = analyze_window(rec.data, fs_hz=rec.fs_hz, channel_names=rec.channel_names,
                              config=config, units=rec.units)
    speed = (SpeedEstimate(float(rec.shaft_hz), None, 0, 0) if fixed_speed
             else refine_speed(rec, analysis))
    per: dict[str, Diagnosis] = {}
    for name, spec in groups.items():
        chans = [c for c in spec['channels'] if c in rec.channel_names]
        if chans:
            per[name] = diagnose(_subset(analysis, chans), bearing=geoms[name],
                                 shaft_hz=speed.shaft_hz)
    if not per:
        msg = f'{rec.source}: no channel belongs to a bearing ({groups})'
        raise InputError(msg)

    def rank(item: tuple[str, Diagnosis]) -> tuple[int, float]:
        return (item[1].fault != 'none', item[1].confidence)

    best_name, best = max(per.items(), key=rank)
    channels = {}
    for name, diag in per.items():
        for ch, entry in diag.channels.items():
            channels[ch] = dict(entry, bearing=name, preset=geoms[name].name,
                                shaft_speed=speed.as_dict())
    best = Diagnosis(best.fault, best.frequency_hz, best.confidence, best.shaft_hz,
                     best.band_hz, dict(best.severity, bearing=best_name), best.sensor_status,
                     best.evidence, channels)
    return best, analysis, per, speed


def _write_report(out: pathlib.Path, rec: Recording, analysis: WindowAnalysis,
                  per: dict[str, Diagnosis]) -> list[pathlib.Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from bearing_monitor.core.bands import fault_bands

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f'--report {out}: cannot create the directory ({exc})'
        raise InputError(msg) from None
    chans = analysis.channels[:8]
    n = len(chans)
    paths = []
    preset_of = {c: bearing_preset(spec['preset']) for spec in rec.bearings.values()
                 if spec.get('preset') for c in spec['channels']}

    def figure(name: str):
        fig, axes = plt.subplots(n, 1, figsize=(10, 2.4 * n + 0.6), squeeze=False)
        return fig, axes[:, 0], out / name

    fig, axes, path = figure('signal.png')
    t = np.arange(rec.data.shape[1]) / rec.fs_hz
    for ax, ch in zip(axes, chans):
        row = rec.data[rec.channel_names.index(ch.name)]
        ax.plot(t, row, lw=0.4)
        ax.set_ylabel(f'{ch.name} [{rec.units}]')
        ax.set_title(f'{ch.name}: sensor {ch.sensor_status}, kurtosis {ch.kurtosis:.2f}',
                     fontsize=9)
    axes[-1].set_xlabel('time [s]')
    paths.append(path)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)

    fig, axes, path = figure('spectrum.png')
    for ax, ch in zip(axes, chans):
        if ch.spectrum.size == 0:
            _rejected(ax, ch, 'spectrum')
            continue
        f = np.arange(ch.spectrum.size) * ch.spectrum_df_hz
        ax.semilogy(f, np.maximum(ch.spectrum, 1e-12), lw=0.5)
        ax.set_ylabel(f'{ch.name} [{rec.units}]')
    axes[-1].set_xlabel('frequency [Hz]')
    paths.append(path)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)

    fig, axes, path = figure('kurtogram.png')
    for ax, ch in zip(axes, chans):
        kg = ch.kurtogram
        if kg is None:
            _rejected(ax, ch, 'kurtogram')
            continue
        grid = kg.negentropy if kg.criterion == 'negentropy' and kg.negentropy else kg.kurtosis
        img = _grid_image(grid)
        im = ax.imshow(img, aspect='auto', origin='upper', interpolation='nearest',
                       extent=(0, kg.fs_hz / 2, len(kg.levels) - 0.5, -0.5))
        ax.set_yticks(range(len(kg.levels)), [f'{lv:.1f}' for lv in kg.levels], fontsize=7)
        row = kg.levels.index(kg.level)
        lo, hi = kg.band_hz
        ax.add_patch(Rectangle((lo, row - 0.5), hi - lo, 1.0, fill=False, ec='r', lw=2))
        ax.set_title(f'{ch.name}: {kg.criterion}, band {kg.band_hz[0]:.0f}-'
                     f'{kg.band_hz[1]:.0f} Hz (level {kg.level:.1f})', fontsize=9)
        ax.set_ylabel('level')
        fig.colorbar(im, ax=ax)
    axes[-1].set_xlabel('frequency [Hz]')
    paths.append(path)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)

    fig, axes, path = figure('envelope_spectrum.png')
    colours = {'outer_race': 'tab:red', 'inner_race': 'tab:green', 'ball': 'tab:purple',
               'cage': 'tab:orange'}
    for ax, ch in zip(axes, chans):
        if ch.envelope_spectrum.size == 0:
            _rejected(ax, ch, 'envelope spectrum')
            continue
        f = np.arange(ch.envelope_spectrum.size) * ch.envelope_df_hz
        ax.plot(f, ch.envelope_spectrum, lw=0.6, color='k')
        geom = preset_of.get(ch.name)
        if geom is not None and rec.shaft_hz:
            for b in fault_bands(geom, rec.shaft_hz, harmonics=3, sidebands=0):
                if b.hi_hz < f[-1]:
                    ax.axvspan(b.lo_hz, b.hi_hz, color=colours[b.kind], alpha=0.25, lw=0)
        ax.set_ylabel(ch.name)
        ax.set_xlim(0, f[-1] if f.size else 1)
        ax.set_title(f'{ch.name}: squared envelope spectrum, band {ch.band_hz[0]:.0f}-'
                     f'{ch.band_hz[1]:.0f} Hz (red BPFO, green BPFI, purple 2xBSF, '
                     'orange FTF)', fontsize=9)
    axes[-1].set_xlabel('frequency [Hz]')
    paths.append(path)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return paths


def _rejected(ax, ch, what: str) -> None:
    """Say on ``ax`` that channel ``ch`` has no ``what`` because its sensor check failed."""
    why = f'sensor {ch.sensor_status}' + (f': {ch.sensor_detail}' if ch.sensor_detail else '')
    ax.text(0.5, 0.5, f'{ch.name}: no {what}, channel rejected\n({why})', ha='center',
            va='center', transform=ax.transAxes, fontsize=9, wrap=True)
    ax.set_ylabel(ch.name)
    ax.set_xticks([])
    ax.set_yticks([])


def _grid_image(grid: tuple[np.ndarray, ...]) -> np.ndarray:
    """Rows of a kurtogram grid stretched to a common width (NaN where excluded)."""
    cols = max(len(g) for g in grid)
    return np.vstack([g[np.minimum((np.arange(cols) * len(g)) // cols, len(g) - 1)]
                      for g in grid])


def _bearing_label(name: str) -> str:
    """'bearing front'; the one unnamed group of a plain file is just 'bearing'."""
    return 'bearing' if name == 'bearing' else f'bearing {name}'


def _fmt(v: float | None, spec: str) -> str:
    return '-' if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        format(v, spec)


def is_bag(path: str | pathlib.Path) -> bool:
    """True for a rosbag2 folder (metadata.yaml or .mcap files) or an ``.mcap`` file."""
    p = pathlib.Path(path)
    if p.is_dir():
        return (p / 'metadata.yaml').is_file() or any(p.glob('*.mcap'))
    return p.suffix == '.mcap'


_LEVEL_RANK = {'OK': 0, 'WARN': 1, 'ERROR': 2}


def analyze_bag(path: str | pathlib.Path, *, rpm: float | None = None,
                bearing: str | None = None, channel: str | None = None):
    """Diagnose a bag as the nodes do on its replay.

    Parameters
    ----------
    path
        Bag folder (or ``.mcap`` file).
    rpm : float, optional
        Shaft speed, rev/min, replacing the recorded one.
    bearing : str, optional
        Bearing preset replacing the recorded one(s).
    channel : str, optional
        Diagnose only this channel (each bearing keeps the channels it has of it).

    Returns
    -------
    verdict : dict
        The ``analyze --json`` object (same keys as for a file): fault,
        frequency and confidence are the declared decision (hysteresis) of the
        bearing in the worst state; evidence and channels come from the last
        window, each channel entry with its bearing's ``decision`` (level,
        fault, message).
    result : StreamResult
        Every window's decision per bearing.

    Raises
    ------
    InputError
        A damaged or empty bag, no rig metadata, an unknown channel or preset.
    """
    from bearing_monitor.bag.reader import read_stream
    from bearing_monitor.core.streaming import RigInfo, TrackerConfig, run_stream

    stream = read_stream(path, require_rig=False)
    if stream.rig is None:
        if rpm is None or bearing is None:
            msg = (f'{path}: no rig metadata (no /bearing/rig message): pass --rpm RPM and '
                   '--bearing PRESET to analyse its accel blocks')
            raise InputError(msg)
        first = stream.blocks[0]
        names = list(first.channel_names)
        rig = {'shaft_hz': None, 'sample_rate_hz': first.fs_hz, 'channels': names,
               'units': 'm/s^2', 'bearings': {'bearing': {'preset': None, 'channels': names}},
               'source': f'{path} (no /bearing/rig: --rpm and --bearing)'}
    else:
        rig = stream.rig.to_dict()
    if rpm is not None:
        if not math.isfinite(rpm) or not 0 < rpm <= MAX_RPM:
            msg = f'--rpm must be a finite speed in (0, {MAX_RPM:g}] rev/min (got {rpm!r})'
            raise InputError(msg)
        rig['shaft_hz'] = rpm / 60.0
    if bearing is not None:
        for spec in rig['bearings'].values():
            spec['preset'] = bearing
    if channel is not None:
        if channel not in rig['channels']:
            msg = f'{path}: --channel {channel!r} not in the bag (channels: {rig["channels"]})'
            raise InputError(msg)
        rig['bearings'] = {b: dict(spec, channels=[channel])
                           for b, spec in rig['bearings'].items() if channel in spec['channels']}
    info = RigInfo.from_dict(rig)
    _check_speed(str(path), info.shaft_hz, 'the bag records no shaft speed')
    if info.sample_rate_hz:
        for spec in info.bearings.values():
            try:
                geom = bearing_preset(spec['preset'])
            except (ValueError, TypeError, KeyError):
                continue  # run_stream reports an unknown preset
            _check_resolvable(str(path), info.sample_rate_hz, info.shaft_hz, geom)
    result = run_stream(stream.blocks, info)
    if not result.final:
        msg = (f'{path}: too short for one analysis window ({result.counters.blocks} '
               f'block(s))')
        raise InputError(msg)

    def rank(item):
        dec = item[1]
        return (_LEVEL_RANK.get(dec.level, 0), dec.fault != 'none', dec.confidence)

    name, dec = max(result.final.items(), key=rank)
    last = result.last_diagnosis[name].to_json_dict()
    channels = {}
    for b, diag in result.last_diagnosis.items():
        d = result.final[b]
        for ch, entry in diag.to_json_dict()['channels'].items():
            channels[ch] = dict(entry, bearing=b, preset=info.bearings[b]['preset'],
                                decision={'level': d.level, 'fault': d.fault,
                                          'message': d.message})
    verdict = dict(last)
    verdict.update({
        'fault': dec.fault,
        'frequency_hz': dec.frequency_hz,
        'confidence': dec.confidence,
        'shaft_hz': info.shaft_hz,
        'band_hz': list(dec.band_hz),
        'severity': dict(last['severity'], bearing=name),
        'sensor_status': dec.sensor_status,
        'channels': channels,
    })
    if last['fault'] != dec.fault:
        # The last window's lines are evidence only for the fault it shows.
        verdict['evidence'] = []
    if dec.fault == 'none' and result.counters.windows < TrackerConfig().declare_windows:
        # Fewer windows than the hysteresis needs: 'none' here is not a finding.
        verdict['sensor_status'] = 'too_short'
    return _json_ready(verdict), result


def _json_ready(obj):
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _print_bag(verdict: dict, result, path: str) -> None:
    from bearing_monitor.core.streaming import TrackerConfig

    c = result.counters
    print(f'{path}: {c.windows} window(s) through the node chain, {c.lost_blocks} lost '
          f'block(s), shaft {verdict["shaft_hz"]:.3f} Hz')
    for b, d in result.final.items():
        print(f'  {_bearing_label(b)}: {d.level}, {d.message}')
    if verdict['sensor_status'] == 'too_short':
        print(f'  only {c.windows} window(s): the nodes declare a fault after '
              f'{TrackerConfig().declare_windows} consecutive windows, so none could be '
              'declared (sensor_status too_short)')
    freq = verdict['frequency_hz']
    print(f'result: {verdict["fault"]}' + (f' at {freq:.2f} Hz' if freq else '')
          + f', confidence {verdict["confidence"]:.2f}')


def run(args: argparse.Namespace) -> int:
    """Run ``bearing-monitor analyze``; 0 on success (bad input raises InputError)."""
    if is_bag(args.path):
        if args.fs is not None or args.units is not None:
            msg = ('--fs and --units do not apply to a bag: every block carries its sample '
                   'rate, in m/s^2')
            raise InputError(msg)
        verdict, result = analyze_bag(args.path, rpm=args.rpm, bearing=args.bearing,
                                      channel=args.channel)
        if args.report:
            rec = load_recording(args.path, rpm=args.rpm, bearing=args.bearing,
                                 channel=args.channel)
            # the report shows the bag's chain, at the bag's speed
            _, analysis, per, _ = analyze_recording(rec, fixed_speed=True)
            _write_report(pathlib.Path(args.report), rec, analysis, per)
        if args.json:
            print(json.dumps(verdict))
        else:
            _print_bag(verdict, result, args.path)
        return 0
    rec = load_recording(args.path, fs_hz=args.fs, rpm=args.rpm, bearing=args.bearing,
                         channel=args.channel, units=args.units)
    best, analysis, per, speed = analyze_recording(rec, fixed_speed=args.fixed_speed)
    rec = dataclasses.replace(rec, shaft_hz=speed.shaft_hz)
    if args.report:
        _write_report(pathlib.Path(args.report), rec, analysis, per)
    if args.json:
        print(json.dumps(best.to_json_dict()))
        return 0
    print(f'{rec.source}: {rec.data.shape[0]} channel(s), {rec.data.shape[1]} samples at '
          f'{rec.fs_hz:g} Hz in {rec.units}, shaft {rec.shaft_hz:.3f} Hz' + (
              f' (from {speed.harmonics} of {speed.searched} shaft harmonics; given '
              f'{speed.given_hz:.3f} Hz)' if speed.estimated_hz is not None else ''))
    for name, diag in per.items():
        print(f'  {_bearing_label(name)}: {diag.fault} at {_fmt(diag.frequency_hz, ".2f")} Hz, '
              f'confidence {diag.confidence:.2f}')
    for ch, e in best.channels.items():
        print(f'  channel {ch}: sensor {e["sensor_status"]}, {e["fault"]} '
              f'({_fmt(e["frequency_hz"], ".2f")} Hz, confidence {e["confidence"]:.2f}), band '
              f'{e["band_hz"][0]:.0f}-{e["band_hz"][1]:.0f} Hz, velocity '
              f'{_fmt(e["velocity_rms_mm_s"], ".3f")} mm/s zone {e["iso_zone"] or "-"}')
    print(f'result: {best.fault}' + (f' at {best.frequency_hz:.2f} Hz' if best.frequency_hz
                                     else '') + f', confidence {best.confidence:.2f}')
    return 0
