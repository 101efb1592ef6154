"""Envelope analysis of a window of samples, and the bearing diagnosis.

Two steps, so that the envelope node and the diagnosis node can run them
in different processes (docs/CONTRACTS.md, section 2):

:func:`analyze_window`
    per channel: sensor validation, spectrum, cepstral pre-whitening,
    band selection over the fast-kurtogram tree, squared envelope
    spectrum, kurtosis, ISO 20816-3 velocity RMS and zone.
:func:`diagnose`
    from the *transported* fields of each channel only (spectra, their
    bin spacing, band, kurtosis, sensor status, velocity, zone): harmonic
    families of BPFO, BPFI (+ shaft sidebands), 2xBSF (+ cage sidebands)
    and FTF are matched in the envelope spectrum, and at low frequency in
    the raw spectrum, with a slip tolerance; the strongest family above
    the detection score names the fault, otherwise the answer is ``none``.

The method is the benchmark chain of Randall & Antoni (MSSP 25, 2011) and
Smith & Randall (MSSP 64-65, 2015) for the CWRU data; docs/analysis.md
explains each choice and shows the results on the real recordings.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt
import scipy.fft
import scipy.signal

from bearing_monitor.core.bands import (FAULT_KINDS, FamilyMatch, line_ratios,
                                        local_background, match_family)
from bearing_monitor.core.bearing import BearingGeometry
from bearing_monitor.core.envelope import squared_envelope_spectra
from bearing_monitor.core.kurtogram import Kurtogram, fast_kurtogram
from bearing_monitor.core.sensor import SensorCheckConfig, check_sensors
from bearing_monitor.core.severity import ZONE_LIMITS_MM_S, iso_zone, velocity_rms_mm_s
from bearing_monitor.core.spectra import amplitude_spectrum

__all__ = [
    'AnalysisConfig',
    'ChannelAnalysis',
    'WindowAnalysis',
    'analyze_window',
    'DiagnosisConfig',
    'Diagnosis',
    'diagnose',
]

BAND_SELECTIONS = ('negentropy', 'kurtosis', 'fixed')


def _positive(name: str, value: Any, *, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = '>= 0' if allow_zero else '> 0'
        msg = f'{name} must be a finite number {bound} (got {value!r})'
        raise ValueError(msg)


def _check_bools(config: Any, names: Sequence[str]) -> None:
    # A string such as 'no' is truthy: refuse anything but a real boolean.
    for name in names:
        value = getattr(config, name)
        if not isinstance(value, (bool, np.bool_)):
            msg = f'{name} must be True or False (got {value!r})'
            raise ValueError(msg)


@dataclass(frozen=True)
class AnalysisConfig:
    """Options of :func:`analyze_window`.

    Parameters
    ----------
    band_selection : {'negentropy', 'kurtosis', 'fixed'}
        How the demodulation band is chosen over the fast-kurtogram tree:
        largest spectral negentropy of the squared envelope spectrum
        (Antoni 2016, default; robust to isolated shocks), largest spectral
        kurtosis (Antoni 2007), or ``fixed_band_hz``.
    fixed_band_hz : (float, float) or None
        Band used when ``band_selection == 'fixed'``, Hz.
    prewhiten : bool
        Cepstral pre-whitening before band selection and demodulation
        (removes shaft harmonics and other discrete lines).
    kurtogram_max_level : int
        Deepest level of the 1/3-binary tree.
    min_bandwidth_hz : float
        Narrowest band the selection may pick, Hz. The envelope spectrum
        of a band of width B only holds modulation frequencies below B, so
        this must exceed the highest fault line of interest (3 x BPFI).
    envelope_max_hz : float
        Squared envelope spectrum kept up to this frequency, Hz (every
        channel of a window gets the same length and bin spacing).
    envelope_segment_s : float
        Welch segment length of the squared envelope spectrum, s (1 s gives
        1 Hz bins; averaging more segments steadies the background).
    spectrum_segment_s : float
        Welch segment length of the raw amplitude spectrum, s.
    taper_fraction : float
        Tukey taper (total fraction of the window) applied before the FFT
        that feeds whitening and demodulation; without it the wrap-around
        jump of a finite record becomes one large impulse after whitening.
    iso_group : int
        ISO 20816-3 machine group (1 or 2).
    iso_support : {'rigid', 'flexible'}
        ISO 20816-3 support class.
    sensor : SensorCheckConfig
        Sensor-validation thresholds.
    """

    band_selection: str = 'negentropy'
    fixed_band_hz: tuple[float, float] | None = None
    prewhiten: bool = True
    kurtogram_max_level: int = 4
    min_bandwidth_hz: float = 500.0
    envelope_max_hz: float = 1000.0
    envelope_segment_s: float = 1.0
    spectrum_segment_s: float = 1.0
    taper_fraction: float = 0.02
    iso_group: int = 2
    iso_support: str = 'rigid'
    sensor: SensorCheckConfig = field(default_factory=SensorCheckConfig)

    def __post_init__(self) -> None:
        _check_bools(self, ('prewhiten',))
        if self.band_selection not in BAND_SELECTIONS:
            msg = f'band_selection must be one of {BAND_SELECTIONS} (got {self.band_selection!r})'
            raise ValueError(msg)
        if self.fixed_band_hz is not None:
            try:
                lo, hi = (float(v) for v in self.fixed_band_hz)
            except (TypeError, ValueError):
                msg = f'fixed_band_hz must be a pair (lo, hi) in Hz (got {self.fixed_band_hz!r})'
                raise ValueError(msg) from None
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or hi <= lo:
                msg = f'fixed_band_hz must satisfy 0 <= lo < hi (got {self.fixed_band_hz!r})'
                raise ValueError(msg)
            object.__setattr__(self, 'fixed_band_hz', (lo, hi))
        elif self.band_selection == 'fixed':
            msg = "band_selection='fixed' needs fixed_band_hz (got None)"
            raise ValueError(msg)
        level = self.kurtogram_max_level
        if not isinstance(level, int) or isinstance(level, bool) or not 0 <= level <= 10:
            msg = f'kurtogram_max_level must be an integer in [0, 10] (got {level!r})'
            raise ValueError(msg)
        _positive('min_bandwidth_hz', self.min_bandwidth_hz, allow_zero=True)
        for name in ('envelope_max_hz', 'envelope_segment_s', 'spectrum_segment_s'):
            _positive(name, getattr(self, name))
        if not isinstance(self.taper_fraction, (int, float)) or not 0 <= self.taper_fraction < 1:
            msg = f'taper_fraction must be in [0, 1) (got {self.taper_fraction!r})'
            raise ValueError(msg)
        if (self.iso_group, self.iso_support) not in ZONE_LIMITS_MM_S:
            msg = (f'iso_group/iso_support must be one of {sorted(ZONE_LIMITS_MM_S)} (got '
                   f'{(self.iso_group, self.iso_support)!r})')
            raise ValueError(msg)
        if not isinstance(self.sensor, SensorCheckConfig):
            msg = f'sensor must be a SensorCheckConfig (got {type(self.sensor).__name__})'
            raise TypeError(msg)


@dataclass(frozen=True)
class ChannelAnalysis:
    """Analysis of one channel of one window (docs/CONTRACTS.md section 2).

    Attributes
    ----------
    name : str
        Channel name.
    fs_hz : float
        Sample rate, Hz.
    n_samples : int
        Samples analysed: the window cut to the largest FFT-friendly length
        (at most 1 % shorter; 10000 stays 10000).
    sensor_status : str
        ``'ok'`` or the failed check (see :mod:`bearing_monitor.core.sensor`).
    sensor_detail : str
        Human sentence, '' when ok.
    spectrum_df_hz : float
        Bin spacing of ``spectrum``, Hz.
    spectrum : ndarray
        One-sided amplitude spectrum, input units, bin k at k * spectrum_df_hz.
    envelope_df_hz : float
        Bin spacing of ``envelope_spectrum``, Hz.
    envelope_spectrum : ndarray
        Squared-envelope amplitude spectrum (relative units when pre-whitened).
    band_hz : (float, float)
        Demodulation band, Hz ((0, 0) for a rejected channel).
    kurtosis : float
        Kurtosis of the raw window (Pearson: 3 for Gaussian noise).
    velocity_rms_mm_s : float
        ISO 20816-3 velocity RMS, 10-1000 Hz, mm/s (NaN for unknown units).
    iso_zone : str
        'A' .. 'D', '' when unknown.
    kurtogram : Kurtogram or None
        Full kurtogram (not transported over topics).
    """

    name: str
    fs_hz: float
    n_samples: int
    sensor_status: str
    sensor_detail: str
    spectrum_df_hz: float
    spectrum: npt.NDArray[np.float64]
    envelope_df_hz: float
    envelope_spectrum: npt.NDArray[np.float64]
    band_hz: tuple[float, float]
    kurtosis: float
    velocity_rms_mm_s: float
    iso_zone: str
    kurtogram: Kurtogram | None = None


@dataclass(frozen=True)
class WindowAnalysis:
    """All channels of one analysed window."""

    channels: tuple[ChannelAnalysis, ...]

    def channel(self, name: str) -> ChannelAnalysis:
        """The channel called ``name``."""
        for ch in self.channels:
            if ch.name == name:
                return ch
        msg = f'no channel {name!r} (have {[c.name for c in self.channels]})'
        raise KeyError(msg)


@functools.lru_cache(maxsize=16)
def _tukey(n: int, fraction: float) -> npt.NDArray[np.float64]:
    """Tukey taper of ``n`` samples (cached, read-only; ones when fraction is 0)."""
    w = scipy.signal.windows.tukey(n, fraction) if fraction > 0 else np.ones(n)
    w.flags.writeable = False
    return w


def _rejected(name: str, fs_hz: float, n: int, status: str, detail: str, df: float,
              n_spec: int, env_df: float, n_env: int) -> ChannelAnalysis:
    return ChannelAnalysis(
        name=name, fs_hz=fs_hz, n_samples=n, sensor_status=status, sensor_detail=detail,
        spectrum_df_hz=df, spectrum=np.zeros(n_spec), envelope_df_hz=env_df,
        envelope_spectrum=np.zeros(n_env), band_hz=(0.0, 0.0), kurtosis=float('nan'),
        velocity_rms_mm_s=float('nan'), iso_zone='', kurtogram=None)


def analyze_window(x: npt.ArrayLike, *, fs_hz: float, channel_names: Sequence[str],
                   config: AnalysisConfig = AnalysisConfig(),
                   units: str = 'm/s^2') -> WindowAnalysis:
    """Analyse one window of every channel.

    Parameters
    ----------
    x : array_like, shape (C, N) or (N,)
        Acceleration samples, channel-major, in ``units``.
    fs_hz : float
        Sample rate, Hz.
    channel_names : sequence of str
        C names.
    config : AnalysisConfig
        Options.
    units : str
        ``'m/s^2'`` or ``'g'`` (velocity RMS converts), anything else gives
        NaN velocity and an empty zone.

    Returns
    -------
    WindowAnalysis
        One :class:`ChannelAnalysis` per channel, in input order. A channel
        that fails sensor validation carries its status and all-zero
        spectra of the common length; it never reaches the FFT chain.

    Raises
    ------
    ValueError
        A bad ``fs_hz``, an array that is not 1-D or 2-D, or a name count
        that does not match the channel count.
    """
    _positive('fs_hz', fs_hz)
    fs_hz = float(fs_hz)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2:
        msg = f'x must have shape (channels, samples) (got shape {x.shape})'
        raise ValueError(msg)
    names = tuple(str(c) for c in channel_names)
    if len(names) != x.shape[0]:
        msg = f'channel_names has {len(names)} names for {x.shape[0]} channels'
        raise ValueError(msg)
    # A record of awkward length (CWRU files have large prime factors) costs
    # several times more per FFT; dropping < 1 % of the tail avoids that.
    n = scipy.fft.prev_fast_len(x.shape[1], real=True) if x.shape[1] > 64 else x.shape[1]
    x = x[:, :n]
    checks = check_sensors(x, fs_hz=fs_hz, config=config.sensor)
    ok = [i for i, c in enumerate(checks) if c.ok]
    seg = int(min(n, max(2, round(config.spectrum_segment_s * fs_hz))))
    df = fs_hz / seg if n >= 2 else fs_hz
    n_spec = seg // 2 + 1 if n >= 2 else 0
    results: dict[int, ChannelAnalysis] = {}
    env_df, n_env = 0.0, 0
    if ok:
        xo = x[ok] - x[ok].mean(axis=1, keepdims=True)
        df, spec_amp = amplitude_spectrum(xo, fs_hz=fs_hz, segment_s=config.spectrum_segment_s)
        taper = _tukey(n, config.taper_fraction)
        spec = scipy.fft.rfft(xo * taper, axis=-1)
        gain = math.sqrt(float(np.mean(taper ** 2)))
        vel = velocity_rms_mm_s(xo, fs_hz=fs_hz, units=units, spectrum=spec) / gain
        sq = xo * xo  # xo ** 4 would take numpy's general pow path, 20x slower
        m2 = np.mean(sq, axis=1)
        kurt = np.mean(sq * sq, axis=1) / (m2 * m2)
        if config.prewhiten:
            mag = np.abs(spec)
            demod = spec / np.maximum(mag, 1e-300)
            demod[:, 0] = 0.0
        else:
            demod = spec
        kgs: list[Kurtogram | None]
        if config.band_selection == 'fixed':
            lo, hi = config.fixed_band_hz
            bands = [(lo, min(hi, fs_hz / 2.0))] * len(ok)
            kgs = [None] * len(ok)
        else:
            kgs = list(fast_kurtogram(
                xo, fs_hz=fs_hz, max_level=config.kurtogram_max_level,
                min_bandwidth_hz=min(config.min_bandwidth_hz, fs_hz / 2.0),
                criterion=config.band_selection, ses_range_hz=(1.0, config.envelope_max_hz),
                spectrum=demod))
            bands = [k.band_hz for k in kgs]
        widest = max(hi - lo for lo, hi in bands)
        rate = 2.0 * max(widest, config.envelope_max_hz)
        env_df, ses_all = squared_envelope_spectra(
            demod, n_samples=n, fs_hz=fs_hz, bands_hz=bands,
            max_frequency_hz=config.envelope_max_hz, segment_s=config.envelope_segment_s,
            min_rate_hz=rate)
        n_env = ses_all.shape[1]
        for j, i in enumerate(ok):
            ses = ses_all[j]
            v = float(vel[j])
            results[i] = ChannelAnalysis(
                name=names[i], fs_hz=fs_hz, n_samples=n, sensor_status='ok', sensor_detail='',
                spectrum_df_hz=float(df), spectrum=spec_amp[j], envelope_df_hz=float(env_df),
                envelope_spectrum=ses, band_hz=(float(bands[j][0]), float(bands[j][1])),
                kurtosis=float(kurt[j]), velocity_rms_mm_s=v,
                iso_zone=iso_zone(v, group=config.iso_group, support=config.iso_support),
                kurtogram=kgs[j])
    for i, c in enumerate(checks):
        if i not in results:
            results[i] = _rejected(names[i], fs_hz, n, c.status, c.detail, float(df),
                                   n_spec if ok else 0, env_df, n_env)
    return WindowAnalysis(channels=tuple(results[i] for i in range(x.shape[0])))


# --------------------------------------------------------------------------- diagnosis

@dataclass(frozen=True)
class DiagnosisConfig:
    """Options of :func:`diagnose`.

    Parameters
    ----------
    harmonics : int
        Harmonics per family in the envelope spectrum.
    slip : float
        Fractional slip below the kinematic frequency searched (rolling
        elements lag by 1-2 %; 3 % leaves room for a speed error).
    slip_over : float
        Fractional allowance above the kinematic frequency.
    tolerance_bins : int
        A harmonic may sit this many bins off the comb.
    line_ratio : float
        A line is significant at amplitude / local median >= this (3 = 9.5 dB).
    max_ratio : float
        Cap of one line's ratio in a score.
    background_hz : float
        Half width of the running-median background, Hz.
    min_lines : int
        Significant harmonics a family needs (one line alone is not a family).
    detect_score : float
        Family score at which a fault is called (confidence 0.5). On the
        real recordings the healthy IMS channels and the wrong kinds of the
        CWRU records score at most 2.6 and the diagnosable CWRU records at
        least 4.2; 3.5 sits in that gap.
    confidence_scale : float
        Logistic width of the confidence around ``detect_score``.
    raw_spectrum : bool
        Also match the families in the raw amplitude spectrum below
        ``raw_max_hz`` (a defect that modulates the bearing stiffness, as in
        the paper's model, shows BPFO lines there rather than in the
        envelope). Off by default: on the real CWRU rig every record, healthy
        side included, carries a 157 Hz line with shaft sidebands that looks
        exactly like a BPFI family, so raw-spectrum lines are not specific
        to a bearing fault on real machines.
    raw_max_hz : float
        Upper frequency of the raw-spectrum search, Hz.
    raw_weight : float
        Factor on raw-spectrum family scores. Raw lines are less specific
        than envelope lines: a healthy bearing already vibrates at BPFO
        through its varying compliance. The paper's stiffness model does so
        without a defect, with raw scores about half those of its defect
        case; 0.4 keeps the healthy case (weighted 2.6-2.9) below and the
        defect (5.1) above ``detect_score``.
    mask_shaft : bool
        Shaft harmonics cannot count as fault lines.
    prior_margin : float
        Score by which a rarer fault kind must beat a more common one whose
        lines (with shaft sidebands) explain all of its own.
    ambiguity_margin : float
        When two kinds pass ``detect_score``, neither explaining the other's
        lines, and they score within this margin, the answer is ``none``
        with confidence below 0.5 (an ambiguous window is not a call).
    sideband_weight : float
        Weight of a significant sideband's ln(ratio) in a family score.
    """

    harmonics: int = 3
    slip: float = 0.02
    slip_over: float = 0.005
    tolerance_bins: int = 1
    line_ratio: float = 3.0
    max_ratio: float = 100.0
    background_hz: float = 10.0
    min_lines: int = 2
    detect_score: float = 3.2
    confidence_scale: float = 0.5
    raw_spectrum: bool = False
    raw_max_hz: float = 500.0
    raw_weight: float = 0.4
    sideband_weight: float = 0.5
    mask_shaft: bool = True
    prior_margin: float = 1.0
    ambiguity_margin: float = 0.5

    def __post_init__(self) -> None:
        _check_bools(self, ('raw_spectrum', 'mask_shaft'))
        for name in ('harmonics', 'min_lines'):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                msg = f'{name} must be an integer >= 1 (got {v!r})'
                raise ValueError(msg)
        if self.min_lines > self.harmonics:
            msg = (f'min_lines must not exceed harmonics (got {self.min_lines!r} > '
                   f'{self.harmonics!r})')
            raise ValueError(msg)
        if not isinstance(self.tolerance_bins, int) or self.tolerance_bins < 0:
            msg = f'tolerance_bins must be an integer >= 0 (got {self.tolerance_bins!r})'
            raise ValueError(msg)
        for name in ('slip', 'slip_over'):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not 0 <= v < 0.5:
                msg = f'{name} must be in [0, 0.5) (got {v!r})'
                raise ValueError(msg)
        for name in ('background_hz', 'detect_score', 'confidence_scale', 'raw_max_hz',
                     'prior_margin', 'raw_weight', 'ambiguity_margin'):
            _positive(name, getattr(self, name))
        _positive('sideband_weight', self.sideband_weight, allow_zero=True)
        if not isinstance(self.line_ratio, (int, float)) or not self.line_ratio > 1:
            msg = f'line_ratio must be > 1 (got {self.line_ratio!r})'
            raise ValueError(msg)
        if not isinstance(self.max_ratio, (int, float)) or not self.max_ratio > self.line_ratio:
            msg = f'max_ratio must exceed line_ratio (got {self.max_ratio!r})'
            raise ValueError(msg)


@dataclass(frozen=True)
class Diagnosis:
    """Result of :func:`diagnose` (docs/CONTRACTS.md section 2).

    Attributes
    ----------
    fault : str
        ``'outer_race'``, ``'inner_race'``, ``'ball'``, ``'cage'`` or ``'none'``.
    frequency_hz : float or None
        Fault frequency found (fundamental fitted to the lines), Hz.
    confidence : float
        In [0, 1]; below 0.5 when the answer is ``none``.
    shaft_hz : float
        Shaft speed used, Hz.
    band_hz : (float, float)
        Demodulation band of the deciding channel, Hz.
    severity : dict
        ``velocity_rms_mm_s``, ``iso_zone`` (largest over valid channels)
        and ``channel``.
    sensor_status : str
        ``'ok'`` when every channel passed validation, otherwise the first
        failed status.
    evidence : tuple of dict
        Lines of the deciding family: channel, source ('envelope' or
        'spectrum'), label, expected_hz, found_hz, amplitude, background,
        prominence_db.
    channels : dict
        Per channel: sensor_status, fault, frequency_hz, confidence,
        band_hz, kurtosis, velocity_rms_mm_s, iso_zone, scores per kind.
    """

    fault: str
    frequency_hz: float | None
    confidence: float
    shaft_hz: float
    band_hz: tuple[float, float]
    severity: dict
    sensor_status: str
    evidence: tuple[dict, ...]
    channels: dict[str, dict]

    def to_json_dict(self) -> dict:
        """The ``bearing-monitor analyze --json`` object (NaN becomes null)."""
        return _clean({
            'fault': self.fault,
            'frequency_hz': self.frequency_hz,
            'confidence': self.confidence,
            'shaft_hz': self.shaft_hz,
            'band_hz': list(self.band_hz),
            'severity': self.severity,
            'sensor_status': self.sensor_status,
            'evidence': list(self.evidence),
            'channels': self.channels,
        })


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _shaft_mask(size: int, df_hz: float, shaft_hz: float) -> npt.NDArray[np.bool_]:
    mask = np.zeros(size, dtype=bool)
    k = np.rint(np.arange(1, int(size * df_hz / shaft_hz) + 1) * shaft_hz / df_hz).astype(int)
    mask[k[k < size]] = True
    return mask


def _families(bearing: BearingGeometry, shaft_hz: float) -> list[tuple[str, str, float, float,
                                                                         str]]:
    f = bearing.frequencies(shaft_hz)
    return [('outer_race', 'BPFO', f.bpfo_hz, 0.0, ''),
            ('inner_race', 'BPFI', f.bpfi_hz, f.shaft_hz, 'fr'),
            ('ball', '2xBSF', f.two_bsf_hz, f.ftf_hz, 'FTF'),
            ('cage', 'FTF', f.ftf_hz, 0.0, '')]


def _match_spectrum(spec: npt.NDArray[np.float64], df: float, bearing: BearingGeometry,
                    shaft_hz: float, cfg: DiagnosisConfig) -> dict[str, FamilyMatch]:
    bg = local_background(spec, df, half_width_hz=cfg.background_hz)
    mask = _shaft_mask(spec.size, df, shaft_hz) if cfg.mask_shaft else None
    ratios = line_ratios(spec, bg, mask=mask, max_ratio=cfg.max_ratio)
    out = {}
    for kind, label, f0, sb, sb_label in _families(bearing, shaft_hz):
        if f0 * 2.0 * cfg.slip < df:
            # Coarser bins than the slip range: a line cannot be told from its
            # neighbourhood (the cage line at 1 Hz resolution), so no evidence.
            out[kind] = FamilyMatch(kind, label, f0, f0, 0.0, 0)
            continue
        out[kind] = match_family(
            spec, bg, df, kind=kind, label=label, nominal_hz=f0, harmonics=cfg.harmonics,
            slip=cfg.slip, slip_over=cfg.slip_over, tolerance_bins=cfg.tolerance_bins,
            line_ratio=cfg.line_ratio, max_ratio=cfg.max_ratio, sideband_hz=sb,
            sideband_label=sb_label, sideband_weight=cfg.sideband_weight, mask=mask,
            ratios=ratios)
    return out


def _effective(m: FamilyMatch, cfg: DiagnosisConfig) -> float:
    return m.score if m.n_lines >= cfg.min_lines else 0.0


def _confidence(score: float, cfg: DiagnosisConfig) -> float:
    return float(1.0 / (1.0 + math.exp(-(score - cfg.detect_score) / cfg.confidence_scale)))


def _explains(a: FamilyMatch, b: FamilyMatch, shaft_hz: float, df: float,
              cfg: DiagnosisConfig) -> bool:
    """True when every significant harmonic of ``b`` sits on a line of ``a`` or a sideband.

    The lines of ``a`` are h f_a + k f_r for h = 1 .. harmonics + 1 and
    |k| <= harmonics (a modulated family carries sidebands of several
    orders), each within one bin plus the comb tolerance.
    """
    lines = [ln.found_hz for ln in b.lines[:cfg.harmonics] if ln.ratio >= cfg.line_ratio]
    if not lines:
        return False
    h = np.arange(1, cfg.harmonics + 2)[:, None]
    k = np.arange(-cfg.harmonics, cfg.harmonics + 1)[None, :]
    grid = (h * a.fundamental_hz + k * shaft_hz).ravel()
    tol = (cfg.tolerance_bins + 1) * df
    return all(np.min(np.abs(grid - f)) <= tol for f in lines)


def _decide(matches: dict[str, tuple[str, FamilyMatch, float]], scores: dict[str, float],
            shaft_hz: float, cfg: DiagnosisConfig) -> tuple[str, float]:
    """Kind with the best score, and how far it leads its nearest real rival.

    FAULT_KINDS is ordered by how often the faults occur (outer race, inner
    race, ball, cage). When the winning family's harmonics all coincide with
    a more common family's lines or their shaft-rate sidebands (for a 6205,
    2xBSF = 4.71 fr lies within 3 % of BPFO + fr = 4.58 fr), and that family
    scores within ``prior_margin``, the more common explanation is taken.
    A rival is another kind above ``detect_score`` whose harmonics the
    winner does not explain; the lead is ``inf`` when there is none.
    """
    kind = max(FAULT_KINDS, key=lambda k: scores[k])
    for other in FAULT_KINDS[:FAULT_KINDS.index(kind)]:
        if scores[other] >= cfg.detect_score and scores[kind] - scores[other] < cfg.prior_margin:
            _, m_kind, df = matches[kind]
            if _explains(matches[other][1], m_kind, shaft_hz, df, cfg):
                kind = other
                break
    lead = math.inf
    _, m_kind, df = matches[kind]
    for other in FAULT_KINDS:
        if other == kind or scores[other] < cfg.detect_score:
            continue
        if not _explains(m_kind, matches[other][1], shaft_hz, df, cfg):
            lead = min(lead, scores[kind] - scores[other])
    return kind, lead


def diagnose(analysis: WindowAnalysis, *, bearing: BearingGeometry, shaft_hz: float,
             config: DiagnosisConfig = DiagnosisConfig()) -> Diagnosis:
    """Name the bearing fault a window shows, or abstain.

    Parameters
    ----------
    analysis : WindowAnalysis
        From :func:`analyze_window` (or rebuilt from topics: only
        ``spectrum``, ``envelope_spectrum``, their ``*_df_hz``, ``band_hz``,
        ``kurtosis``, ``sensor_status``, ``velocity_rms_mm_s`` and
        ``iso_zone`` of each channel are read).
    bearing : BearingGeometry
        Geometry of the bearing the channels look at.
    shaft_hz : float
        Shaft speed, Hz.
    config : DiagnosisConfig
        Detection options.

    Returns
    -------
    Diagnosis
        Channels are combined by taking, for every fault kind, its best
        channel; the kind with the highest score wins if it reaches
        ``config.detect_score``, otherwise ``fault == 'none'``.

    Raises
    ------
    ValueError
        A non-positive shaft speed; TypeError when ``bearing`` is not a
        :class:`BearingGeometry`.

    Notes
    -----
    Family score = sum over the harmonics of ln(line / local median),
    ratios clipped to [1, max_ratio], plus half of that over significant
    sidebands (shaft rate for
    BPFI, cage rate for 2xBSF); a family needs ``min_lines`` significant
    harmonics. Confidence = 1 / (1 + exp(-(score - detect_score) / scale)).
    """
    if not isinstance(bearing, BearingGeometry):
        msg = f'bearing must be a BearingGeometry (got {type(bearing).__name__})'
        raise TypeError(msg)
    _positive('shaft_hz', shaft_hz)
    shaft_hz = float(shaft_hz)
    channels: dict[str, dict] = {}
    best: dict[str, tuple[float, str, str, FamilyMatch, float]] = {}
    statuses = []
    for ch in analysis.channels:
        statuses.append(ch.sensor_status)
        entry: dict[str, Any] = {
            'sensor_status': ch.sensor_status, 'fault': 'none', 'frequency_hz': None,
            'confidence': 0.0, 'band_hz': [float(ch.band_hz[0]), float(ch.band_hz[1])],
            'kurtosis': float(ch.kurtosis), 'velocity_rms_mm_s': float(ch.velocity_rms_mm_s),
            'iso_zone': ch.iso_zone, 'scores': {}}
        channels[ch.name] = entry
        env = np.asarray(ch.envelope_spectrum, dtype=np.float64)
        if ch.sensor_status != 'ok' or env.size < 8 or not np.any(env > 0):
            continue
        matches = {k: ('envelope', m, ch.envelope_df_hz) for k, m in
                   _match_spectrum(env, ch.envelope_df_hz, bearing, shaft_hz, config).items()}
        raw = np.asarray(ch.spectrum, dtype=np.float64)
        if config.raw_spectrum and raw.size > 8 and ch.spectrum_df_hz > 0:
            top = min(raw.size, int(config.raw_max_hz / ch.spectrum_df_hz) + 1)
            for k, m in _match_spectrum(raw[:top], ch.spectrum_df_hz, bearing, shaft_hz,
                                        config).items():
                m = dataclasses.replace(m, score=m.score * config.raw_weight)
                if _effective(m, config) > _effective(matches[k][1], config):
                    matches[k] = ('spectrum', m, ch.spectrum_df_hz)
        scores = {k: _effective(m, config) for k, (_, m, _) in matches.items()}
        entry['scores'] = {k: round(v, 3) for k, v in scores.items()}
        kind, lead = _decide(matches, scores, shaft_hz, config)
        conf = _confidence(scores[kind], config)
        if lead < config.ambiguity_margin:
            conf = 0.5 * max(lead, 0.0) / config.ambiguity_margin
        elif scores[kind] >= config.detect_score:
            entry['fault'] = kind
            entry['frequency_hz'] = matches[kind][1].fundamental_hz
        entry['confidence'] = conf
        for k, (src, m, df_k) in matches.items():
            if k not in best or scores[k] > best[k][0]:
                best[k] = (scores[k], ch.name, src, m, df_k)
    valid = [ch for ch in analysis.channels if ch.sensor_status == 'ok']
    sensor_status = next((s for s in statuses if s != 'ok'), 'ok')
    if valid:
        worst = max(valid, key=lambda c: (np.nan_to_num(c.velocity_rms_mm_s, nan=-1.0)))
        severity = {'velocity_rms_mm_s': float(worst.velocity_rms_mm_s),
                    'iso_zone': worst.iso_zone, 'channel': worst.name}
    else:
        severity = {'velocity_rms_mm_s': float('nan'), 'iso_zone': '', 'channel': None}
    if not best:
        band = tuple(valid[0].band_hz) if valid else (0.0, 0.0)
        return Diagnosis('none', None, 0.0, shaft_hz, band, severity, sensor_status, (),
                         channels)
    kind, lead = _decide({k: (v[2], v[3], v[4]) for k, v in best.items()},
                         {k: v[0] for k, v in best.items()}, shaft_hz, config)
    score, ch_name, src, match, _ = best[kind]
    band_ch = analysis.channel(ch_name)
    evidence = tuple({
        'channel': ch_name, 'source': src, 'kind': kind, 'line': ln.label,
        'expected_hz': ln.expected_hz, 'found_hz': ln.found_hz, 'amplitude': ln.amplitude,
        'background': ln.background, 'prominence_db': ln.prominence_db}
        for ln in match.lines)
    conf = _confidence(score, config)
    if lead < config.ambiguity_margin:
        # Two unrelated families both pass: naming one would be a guess.
        conf = 0.5 * max(lead, 0.0) / config.ambiguity_margin
    if score < config.detect_score or lead < config.ambiguity_margin:
        return Diagnosis('none', None, conf, shaft_hz, tuple(band_ch.band_hz), severity,
                         sensor_status, evidence, channels)
    return Diagnosis(kind, match.fundamental_hz, conf, shaft_hz, tuple(band_ch.band_hz),
                     severity, sensor_status, evidence, channels)
