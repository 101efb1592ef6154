"""Streaming rotor-bearing simulator: the facade of docs/CONTRACTS.md section 1.

Two models share one interface and the same four sensor channels (m/s^2,
sensors 1-2 at +-45 degrees on the front pedestal, 3-4 on the rear one):

* ``'contact'``: direct integration of the nonlinear ball contact forces of
  both bearings with clearance, defects and random slip, pedestals and a
  structural resonator (:mod:`bearing_monitor.core.contact`);
* ``'paper'``: the paper's own time-varying-stiffness model, Eq. 1/17, with
  the stiffness from the quasi-static load distribution (Eq. 9-14) fitted by
  a Fourier series (Eq. 15-16) (:mod:`bearing_monitor.core.rotor`).

Everything that varies with time is a function of the sample index: the
integrator state is carried from block to block, the slip fluctuation and
the sensor noise are drawn from ``numpy.random.default_rng([seed, stream,
chunk])`` for fixed chunks of samples, so ``generate`` in any block sizes
returns exactly the samples of one long call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from bearing_monitor.core import contact as _contact
from bearing_monitor.core.bearing import BearingGeometry, bearing_preset
from bearing_monitor.core.defects import DEFECT_KINDS, Defect, defect_profile
from bearing_monitor.core.hertz import ball_stiffness
from bearing_monitor.core.loads import load_distribution
from bearing_monitor.core.rotor import (GRAVITY, RotorParameters, bearing_stiffness_fits,
                                        coefficient_array, run_paper)
from bearing_monitor.errors import ConfigError, SimulationError

__all__ = ['MODELS', 'SimulatorConfig', 'Simulator']

MODELS = ('contact', 'paper')
_CHUNK = 4096          # samples per noise chunk (index-deterministic draws)
_KNOT_CHUNK = 1024     # slip knots per chunk
_NOISE_STREAM = 202
_SLIP_STREAM = 101
_JITTER_STREAM = 303
_ROUGH_STREAM = 404


@dataclass(frozen=True)
class SimulatorConfig:
    """Validated simulator configuration (SI units).

    Parameters
    ----------
    model : str
        ``'contact'`` (nonlinear ball contacts) or ``'paper'`` (Eq. 17).
    bearing : str
        Preset name used for both bearings (``'6206'`` is the paper's).
    shaft_speed_hz : float
        Shaft speed, Hz (1500 rpm = 25 Hz).
    radial_load_n : float
        External load F at mid-span, N, shared by the two bearings.
    radial_clearance_m : float
        Radial clearance G_r, m (paper silent; 10 um is mid-range of the
        6-20 um normal clearance of a 6206).
    front_defect, rear_defect : str
        ``'none'``, ``'outer_race'``, ``'inner_race'`` or ``'ball'``.
    front_defect_length_m, rear_defect_length_m : float
        Notch length L_b, m.
    front_defect_depth_m, rear_defect_depth_m : float
        Notch depth H_b, m.
    front_defect_angle_rad, rear_defect_angle_rad : float
        Defect centre angle, rad (0 = bottom of the load zone).
    slip_percent : float
        Mean cage slip, percent (real bearings 1-2 %).
    slip_fluctuation_percent : float
        Standard deviation of the random slip fluctuation, percent.
    slip_correlation_s : float
        Knot spacing of the piecewise-linear slip fluctuation, s.
    ball_jitter : float
        Standard deviation of the ball pocket offsets, fraction of the ball spacing.
    noise_std_m_s2 : float
        Sensor noise standard deviation, m/s^2.
    roughness_force_n : float
        Contact mode: standard deviation of a random force between journal and
        pedestal (surface roughness, lubricant film), white up to the Nyquist
        frequency, N. It gives the healthy bearing its random broadband
        background at the resonance, as real ones have.
    seed : int
        Seed of every random draw.
    sample_rate_hz : float
        Output sample rate, Hz.
    internal_rate_hz : float
        Minimum integration rate, Hz; the step is 1 / (n_sub sample_rate_hz)
        with the smallest integer n_sub reaching it. Contact mode raises it
        when needed so that w dt <= 0.6 for the stiffest linearised mode
        (heavy loads stiffen the Hertz contacts).
    resonance_hz, resonance_damping_ratio : float
        Sensor-side structural resonator (contact mode): frequency and damping
        ratio. Must stay below 0.4 sample_rate_hz.
    journal_mass_kg, pedestal_mass_kg, pedestal_stiffness_n_m, pedestal_damping_ratio : float
        Contact-mode journal and pedestal.
    resonator_mass_kg : float
        Resonator mass, kg.
    contact_damping_n_s_m : float
        Linear damping across each bearing's contacts, N s/m.
    rotor_damping_ratio : float
        Damping ratio of the rotor bending mode (contact) or of the rotor on
        its bearings (paper mode, the paper's C).
    balance_grade_mm_s : float
        ISO 1940 balance grade (Table 2: G1).
    preroll_s : float
        Simulated settling time discarded before the first sample, s.
    fourier_order : int
        Paper mode: order of the stiffness Fourier series (1..8).
    """

    model: str = 'contact'
    bearing: str = '6206'
    shaft_speed_hz: float = 25.0
    radial_load_n: float = 600.0
    radial_clearance_m: float = 10.0e-6
    front_defect: str = 'outer_race'
    front_defect_length_m: float = 2.0e-3
    front_defect_depth_m: float = 1.5e-3
    front_defect_angle_rad: float = 0.0
    rear_defect: str = 'none'
    rear_defect_length_m: float = 2.0e-3
    rear_defect_depth_m: float = 1.5e-3
    rear_defect_angle_rad: float = 0.0
    slip_percent: float = 1.5
    noise_std_m_s2: float = 0.1
    roughness_force_n: float = 0.1
    seed: int = 0
    sample_rate_hz: float = 10000.0
    slip_fluctuation_percent: float = 0.3
    slip_correlation_s: float = 0.05
    ball_jitter: float = 0.005
    internal_rate_hz: float = 40000.0
    resonance_hz: float = 3000.0
    resonance_damping_ratio: float = 0.03
    journal_mass_kg: float = 0.25
    pedestal_mass_kg: float = 2.0
    pedestal_stiffness_n_m: float = 2.0e8
    pedestal_damping_ratio: float = 0.05
    resonator_mass_kg: float = 0.05
    contact_damping_n_s_m: float = 300.0
    rotor_damping_ratio: float = 0.02
    balance_grade_mm_s: float = 1.0
    preroll_s: float = 0.1
    fourier_order: int = 8

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            msg = f'model must be one of {MODELS} (got {self.model!r})'
            raise ConfigError(msg)
        try:
            geometry = bearing_preset(self.bearing)
        except ValueError as exc:
            msg = f'bearing: {exc}'
            raise ConfigError(msg) from None
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ('float', float):
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    msg = f'{f.name} must be a number (got {value!r})'
                    raise ConfigError(msg)
                if not math.isfinite(value):
                    msg = f'{f.name} must be finite (got {value!r})'
                    raise ConfigError(msg)
        nonneg = ('radial_clearance_m', 'front_defect_length_m', 'front_defect_depth_m',
                  'rear_defect_length_m', 'rear_defect_depth_m', 'slip_percent',
                  'noise_std_m_s2', 'roughness_force_n', 'slip_fluctuation_percent',
                  'ball_jitter', 'preroll_s')
        for name in nonneg:
            if getattr(self, name) < 0:
                msg = f'{name} must be >= 0 (got {getattr(self, name)!r})'
                raise ConfigError(msg)
        positive = ('shaft_speed_hz', 'radial_load_n', 'sample_rate_hz', 'internal_rate_hz',
                    'resonance_hz', 'resonance_damping_ratio', 'journal_mass_kg',
                    'pedestal_mass_kg', 'pedestal_stiffness_n_m', 'pedestal_damping_ratio',
                    'resonator_mass_kg', 'contact_damping_n_s_m', 'rotor_damping_ratio',
                    'balance_grade_mm_s', 'slip_correlation_s')
        for name in positive:
            if getattr(self, name) <= 0:
                msg = f'{name} must be > 0 (got {getattr(self, name)!r})'
                raise ConfigError(msg)
        for name in ('resonance_damping_ratio', 'pedestal_damping_ratio', 'rotor_damping_ratio'):
            if getattr(self, name) >= 1.0:
                msg = f'{name} must be < 1 (got {getattr(self, name)!r})'
                raise ConfigError(msg)
        if self.slip_percent >= 20.0:
            msg = f'slip_percent must be < 20 (got {self.slip_percent!r})'
            raise ConfigError(msg)
        if self.slip_fluctuation_percent > 0.5 * max(self.slip_percent, 1.0):
            msg = ('slip_fluctuation_percent must not exceed half of slip_percent '
                   f'(or 0.5) (got {self.slip_fluctuation_percent!r})')
            raise ConfigError(msg)
        if self.ball_jitter >= 0.2:
            msg = f'ball_jitter must be < 0.2 of the ball spacing (got {self.ball_jitter!r})'
            raise ConfigError(msg)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            msg = f'seed must be an integer >= 0 (got {self.seed!r})'
            raise ConfigError(msg)
        if isinstance(self.fourier_order, bool) or not isinstance(self.fourier_order, int) \
                or not 1 <= self.fourier_order <= 8:
            msg = f'fourier_order must be an integer in 1..8 (got {self.fourier_order!r})'
            raise ConfigError(msg)
        if self.sample_rate_hz < 4.0 * self.shaft_speed_hz * geometry.n_balls:
            msg = (f'sample_rate_hz too low for shaft_speed_hz={self.shaft_speed_hz!r}: '
                   f'needs >= {4.0 * self.shaft_speed_hz * geometry.n_balls!r} '
                   f'(got {self.sample_rate_hz!r})')
            raise ConfigError(msg)
        if self.model == 'contact' and self.resonance_hz > 0.4 * self.sample_rate_hz:
            msg = (f'sample_rate_hz too low for the resonator: resonance_hz='
                   f'{self.resonance_hz!r} needs sample_rate_hz >= {2.5 * self.resonance_hz!r} '
                   f'(got {self.sample_rate_hz!r})')
            raise ConfigError(msg)
        # Upper bounds where larger values leave the model's validity (or would
        # run for hours): a clearance beyond the ball, a load far beyond the
        # static capacity of these bearings (~1e4 N) that flattens the contacts.
        upper = {
            'radial_clearance_m': (0.1 * geometry.ball_diameter_m, 'a tenth of the ball diameter'),
            'radial_load_n': (1.0e5, '100 kN'),
            'shaft_speed_hz': (1000.0, '60 000 rpm'),
            'sample_rate_hz': (1.0e6, '1 MHz'),
            'preroll_s': (10.0, '10 s'),
        }
        for name, (limit, words) in upper.items():
            if getattr(self, name) > limit:
                msg = f'{name} must be <= {limit!r} ({words}) (got {getattr(self, name)!r})'
                raise ConfigError(msg)
        for side in ('front', 'rear'):
            kind = getattr(self, f'{side}_defect')
            if kind not in DEFECT_KINDS:
                msg = f'{side}_defect must be one of {DEFECT_KINDS} (got {kind!r})'
                raise ConfigError(msg)
            if self.model == 'paper' and kind not in ('none', 'outer_race'):
                msg = (f"{side}_defect: paper mode models 'none' or 'outer_race' only, as "
                       f"the paper does (got {kind!r}); use model='contact'")
                raise ConfigError(msg)
            try:
                self.defect(side).validate_for(geometry, prefix=f'{side}_defect_')
            except ValueError as exc:
                raise ConfigError(str(exc)) from None

    @property
    def geometry(self) -> BearingGeometry:
        """The bearing preset."""
        return bearing_preset(self.bearing)

    def defect(self, side: str) -> Defect:
        """The :class:`Defect` of bearing ``'front'`` or ``'rear'``."""
        return Defect(getattr(self, f'{side}_defect'), getattr(self, f'{side}_defect_length_m'),
                      getattr(self, f'{side}_defect_depth_m'),
                      getattr(self, f'{side}_defect_angle_rad'))


class Simulator:
    """Block-wise generator of the four accelerometer channels.

    Parameters
    ----------
    config : SimulatorConfig

    Attributes
    ----------
    config : SimulatorConfig
    channel_names : tuple of str
        ``('s1', 's2', 's3', 's4')``.
    channel_bearings : dict
        ``{'front': ('s1', 's2'), 'rear': ('s3', 's4')}``.
    sample_rate_hz : float
    samples_generated : int
    last_displacement_m : ndarray or None
        Paper mode: journal displacements (x_front, y_front, x_rear, y_rear),
        m, of the last block; None in contact mode.

    Examples
    --------
    >>> sim = Simulator(SimulatorConfig(model='paper'))
    >>> sim.generate(1000).shape
    (4, 1000)
    """

    channel_names = ('s1', 's2', 's3', 's4')
    channel_bearings = {'front': ('s1', 's2'), 'rear': ('s3', 's4')}

    def __init__(self, config: SimulatorConfig) -> None:
        if not isinstance(config, SimulatorConfig):
            msg = f'config must be a SimulatorConfig (got {type(config).__name__})'
            raise TypeError(msg)
        self.config = config
        self.sample_rate_hz = float(config.sample_rate_hz)
        self.samples_generated = 0
        self.last_displacement_m: npt.NDArray[np.float64] | None = None
        self._geometry = config.geometry
        self._slip = config.slip_percent / 100.0
        self._set_step(config.internal_rate_hz)
        self._rotor = RotorParameters(balance_grade_mm_s=config.balance_grade_mm_s,
                                      damping_ratio=config.rotor_damping_ratio)
        self._noise_cache: dict[tuple[int, int], npt.NDArray[np.float64]] = {}
        self._knot_cache: dict[tuple[int, int], npt.NDArray[np.float64]] = {}
        if config.model == 'contact':
            self._setup_contact()
        else:
            self._setup_paper()

    def _set_step(self, rate_hz: float) -> None:
        fs = self.config.sample_rate_hz
        self._n_sub = max(1, math.ceil(rate_hz / fs - 1e-9))
        self._dt = 1.0 / (fs * self._n_sub)

    # ------------------------------------------------------------------ truth
    def _slipped(self) -> dict[str, float]:
        f = self._geometry.frequencies(self.config.shaft_speed_hz)
        s = self._slip
        ftf = f.ftf_hz * (1.0 - s)
        return {'ftf_hz': ftf, 'bpfo_hz': self._geometry.n_balls * ftf,
                'bpfi_hz': self._geometry.n_balls * (f.shaft_hz - ftf),
                'bsf_hz': f.bsf_hz * (1.0 - s)}

    def ground_truth(self) -> dict:
        """True (slipped) frequencies and defects, JSON-ready (CONTRACTS.md section 1).

        ``fault_hz`` is the slipped BPFO / BPFI for a race defect and twice the
        slipped BSF for a ball defect (it strikes both races once per spin);
        None when healthy.
        """
        freq = self._slipped()
        bearings = {}
        for side in ('front', 'rear'):
            d = self.config.defect(side)
            fault = {'outer_race': freq['bpfo_hz'], 'inner_race': freq['bpfi_hz'],
                     'ball': 2.0 * freq['bsf_hz']}.get(d.kind) if d.active else None
            bearings[side] = {
                'preset': self._geometry.name,
                'defect': d.kind if d.active else 'none',
                'defect_length_m': d.length_m,
                'defect_depth_m': d.depth_m,
                'defect_angle_rad': d.angle_rad,
                'fault_hz': fault,
                'slip': self._slip,
                **freq,
                'two_bsf_hz': 2.0 * freq['bsf_hz'],
                'channels': list(self.channel_bearings[side]),
            }
        return {'model': self.config.model, 'shaft_hz': float(self.config.shaft_speed_hz),
                'sample_rate_hz': self.sample_rate_hz, 'samples_generated': self.samples_generated,
                'bearings': bearings}

    # ------------------------------------------------------------------ setup
    def _bearing_load(self) -> float:
        c = self.config
        return 0.5 * (c.radial_load_n + self._rotor.mass_kg * GRAVITY)

    def _setup_paper(self) -> None:
        c = self.config
        fits = []
        for side in ('front', 'rear'):
            d = c.defect(side)
            fits.append(bearing_stiffness_fits(
                self._geometry, shaft_hz=c.shaft_speed_hz, bearing_load_n=self._bearing_load(),
                clearance_m=c.radial_clearance_m, defect=d if d.active else None,
                slip=self._slip, order=c.fourier_order))
        self.stiffness_fits = tuple(fits)
        self._coef = coefficient_array(self.stiffness_fits)
        m = 0.5 * self._rotor.mass_kg
        k_rotor = 0.5 * self._rotor.bending_stiffness_n_m
        kb = float(self._coef[0, 1, 0])
        k_eq = k_rotor * kb / (k_rotor + kb)
        self._paper = {
            'm': m, 'c': 2.0 * c.rotor_damping_ratio * math.sqrt(k_eq * m), 'k_rotor': k_rotor,
            'load': self._bearing_load(),
            'f0': 0.5 * self._rotor.unbalance_force_n(c.shaft_speed_hz),
            'omega_s': 2.0 * math.pi * c.shaft_speed_hz,
            'omega_f': 2.0 * math.pi * self.stiffness_fits[0][1].fundamental_hz,
        }
        state = np.zeros(8)
        for b in range(2):
            kyb = float(self._coef[b, 1, 0])
            state[4 * b + 1] = self._paper['load'] / (k_rotor * kyb / (k_rotor + kyb))
        self._state = state
        self._step = 0
        n_pre = int(round(c.preroll_s * c.sample_rate_hz))
        if n_pre:
            self._step = -n_pre * self._n_sub
            self._run_paper(n_pre)

    def _run_paper(self, n: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        p = self._paper
        out = np.empty((4, n))
        disp = np.empty((4, n))
        status = run_paper(self._state, self._step, n, self._n_sub, self._dt, p['m'], p['c'],
                           p['k_rotor'], p['load'], p['f0'], p['omega_s'], p['omega_f'],
                           self._coef, out, disp)
        if status:
            where = self.samples_generated + status - 1
            msg = f'paper-mode integrator diverged at sample {where} (non-finite or huge state)'
            raise SimulationError(msg)
        self._step += n * self._n_sub
        return out, disp

    def _setup_contact(self) -> None:
        c = self.config
        g = self._geometry
        f = g.frequencies(c.shaft_speed_hz)
        k_ball = ball_stiffness(g).combined_n_m15
        m_c = max(self._rotor.mass_kg - 2.0 * c.journal_mass_kg, 0.2 * self._rotor.mass_kg)
        k_half = 0.5 * self._rotor.bending_stiffness_n_m
        self._gp = np.array([
            m_c, k_half, 2.0 * c.rotor_damping_ratio * math.sqrt(k_half * 0.5 * m_c),
            c.radial_load_n, GRAVITY, self._rotor.unbalance_force_n(c.shaft_speed_hz),
            2.0 * math.pi * c.shaft_speed_hz])
        bp = np.zeros((2, len(_contact.B_PARAMS)))
        alpha = np.zeros((2, g.n_balls))
        k_r = c.resonator_mass_kg * (2.0 * math.pi * c.resonance_hz) ** 2
        for b, side in enumerate(('front', 'rear')):
            d = c.defect(side)
            prof = defect_profile(g, d)
            kind = _contact.KIND_CODE[d.kind] if d.active else 0
            bp[b] = [k_ball, 0.5 * c.radial_clearance_m, kind, prof.theta_b_rad,
                     max(prof.theta_in_rad, 1e-12), prof.effective_depth_m, d.angle_rad,
                     c.journal_mass_kg, c.pedestal_mass_kg, c.pedestal_stiffness_n_m,
                     2.0 * c.pedestal_damping_ratio * math.sqrt(c.pedestal_stiffness_n_m
                                                                * c.pedestal_mass_kg),
                     c.resonator_mass_kg, k_r,
                     2.0 * c.resonance_damping_ratio * math.sqrt(k_r * c.resonator_mass_kg),
                     c.contact_damping_n_s_m, 2.0 * math.pi * f.ftf_hz, 2.0 * math.pi * f.bsf_hz]
            jitter = np.random.default_rng([c.seed, _JITTER_STREAM, b]).standard_normal(
                g.n_balls) * c.ball_jitter
            alpha[b] = 2.0 * math.pi * (np.arange(g.n_balls) + jitter) / g.n_balls
        self._bp = bp
        self._alpha = alpha
        # start from the quasi-static equilibrium so that the pre-roll only settles details
        state = np.zeros(_contact.n_state(2))
        w_bearing = 0.5 * (c.radial_load_n + m_c * GRAVITY) + c.journal_mass_kg * GRAVITY
        ld = load_distribution(g, radial_load_n=w_bearing, clearance_m=c.radial_clearance_m,
                               stiffness_n_m15=k_ball)
        y_ped = w_bearing / c.pedestal_stiffness_n_m
        # Step: keep w dt <= 0.6 (stability limit 2) for the stiffest linearised mode, so
        # heavy loads (stiffer Hertz contacts) get a finer step automatically.
        m_rel = 1.0 / c.journal_mass_kg + 1.0 / c.pedestal_mass_kg
        omega_max = max(math.sqrt(ld.stiffness_y_n_m * m_rel),
                        2.0 * math.pi * c.resonance_hz
                        * math.sqrt(1.0 + c.resonator_mass_kg / c.pedestal_mass_kg),
                        math.sqrt(c.pedestal_stiffness_n_m / c.pedestal_mass_kg))
        self._set_step(max(c.internal_rate_hz, omega_max / 0.6))
        for b in range(2):
            o = 4 + 12 * b
            state[o + 1] = y_ped + ld.displacement_y_m
            state[o + 5] = y_ped
            state[o + 9] = y_ped
        state[1] = y_ped + ld.displacement_y_m + 0.5 * (c.radial_load_n + m_c * GRAVITY) / k_half
        self._state = state
        n_pre = int(round(c.preroll_s * c.sample_rate_hz))
        if n_pre:
            slip = np.full((2, n_pre), self._slip)
            out = np.empty((4, n_pre))
            self._call_contact(n_pre, slip, np.zeros((4, n_pre)), out, pre=True)

    def _call_contact(self, n: int, slip: npt.NDArray[np.float64],
                      rough: npt.NDArray[np.float64], out: npt.NDArray[np.float64], *,
                      pre: bool = False) -> None:
        status = _contact.run_contact(self._state, n, self._n_sub, self._dt, self._gp, self._bp,
                                      self._alpha, slip, rough, out)
        if status:
            where = 'pre-roll' if pre else f'sample {self.samples_generated + status - 1}'
            msg = (f'contact-mode integrator diverged at {where} (non-finite or exploding '
                   f'state; internal step {self._dt:.3g} s)')
            raise SimulationError(msg)

    # ------------------------------------------------------------------ random streams
    def _noise(self, i0: int, n: int, stream: int = _NOISE_STREAM,
               scale: float | None = None) -> npt.NDArray[np.float64]:
        """Gaussian draws for samples i0..i0+n-1 of one stream, shape (4, n)."""
        scale = self.config.noise_std_m_s2 if scale is None else scale
        out = np.empty((4, n))
        i = i0
        while i < i0 + n:
            chunk, off = divmod(i, _CHUNK)
            block = self._noise_cache.get((stream, chunk))
            if block is None:
                rng = np.random.default_rng([self.config.seed, stream, chunk])
                block = rng.standard_normal((4, _CHUNK)) * scale
                self._noise_cache = {k: v for k, v in self._noise_cache.items()
                                     if k[0] != stream}
                self._noise_cache[(stream, chunk)] = block
            take = min(_CHUNK - off, i0 + n - i)
            out[:, i - i0:i - i0 + take] = block[:, off:off + take]
            i += take
        return out

    def _knots(self, b: int, k: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        vals = np.empty(k.size)
        chunks = k // _KNOT_CHUNK
        for ch in np.unique(chunks):
            key = (b, int(ch))
            block = self._knot_cache.get(key)
            if block is None:
                rng = np.random.default_rng([self.config.seed, _SLIP_STREAM, b, int(ch)])
                block = rng.standard_normal(_KNOT_CHUNK)
                if len(self._knot_cache) > 8:
                    self._knot_cache.clear()
                self._knot_cache[key] = block
            sel = chunks == ch
            vals[sel] = block[k[sel] % _KNOT_CHUNK]
        return vals

    def _slip_series(self, i0: int, n: int) -> npt.NDArray[np.float64]:
        c = self.config
        t = (i0 + np.arange(n)) / c.sample_rate_hz / c.slip_correlation_s
        k = np.floor(t).astype(np.int64)
        w = t - k
        out = np.empty((2, n))
        sigma = c.slip_fluctuation_percent / 100.0
        for b in range(2):
            knots = (1.0 - w) * self._knots(b, k) + w * self._knots(b, k + 1)
            out[b] = self._slip + sigma * knots
        return out

    # ------------------------------------------------------------------ public
    def generate(self, n_samples: int) -> npt.NDArray[np.float64]:
        """Generate the next ``n_samples`` samples of s1..s4.

        Parameters
        ----------
        n_samples : int
            Number of samples (>= 0).

        Returns
        -------
        ndarray, shape (4, n_samples)
            Accelerations, m/s^2. Consecutive calls continue seamlessly.

        Raises
        ------
        ValueError
            ``n_samples`` not a non-negative integer.
        SimulationError
            The integrator diverged (never returns non-finite samples).
        """
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
                or n_samples < 0:
            msg = f'n_samples must be an integer >= 0 (got {n_samples!r})'
            raise ValueError(msg)
        n = int(n_samples)
        i0 = self.samples_generated
        if self.config.model == 'contact':
            out = np.empty((4, n))
            rough = self._noise(i0, n, _ROUGH_STREAM, self.config.roughness_force_n)
            self._call_contact(n, self._slip_series(i0, n), rough, out)
        else:
            out, disp = self._run_paper(n)
            self.last_displacement_m = disp
        out += self._noise(i0, n)
        if not np.all(np.isfinite(out)):
            msg = f'non-finite samples after sample {i0}'
            raise SimulationError(msg)
        self.samples_generated = i0 + n
        return out
