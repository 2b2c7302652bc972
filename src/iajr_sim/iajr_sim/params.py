"""Robot parameters: frozen dataclasses, the YAML/ROS-parameter loader and its validation.

Values and symbols follow the thesis, Appendix A (SI units throughout):

* ``SpinnerParams``  -- the eccentric mass ("spinner"): ``m_p`` [kg], ``l_p`` [m] (pivot to the
  spinner's centre of mass), ``I_p`` [kg m^2] (about the spinner's own centre of mass; the thesis
  uses ``I_p* = I_p + l_p^2 m_p`` about the pivot, eq 3.6), ``delta_theta`` [rad] (encoder
  mounting offset, ``theta = theta_hat + delta_theta``, eq 3.2).
* ``MotorParams``    -- the geared DC motor of eq 2.1 / 3.6: efficiency ``eta`` [-], speed constant
  ``K_v`` [rad/(s V)], gear ratio ``R_g`` [-], speed-torque gradient ``T_s`` [rad/(s N m)] (the
  Appendix prints "rad/(m N sec)"; the dimensions of eq 2.1 need rad/(s N m)), battery voltage
  ``V_b`` [V].  Derived: ``C1 = eta R_g / T_s`` [N m s/rad], ``C2 = V_b K_v / 100`` [rad/(s %)].
* ``BasketballParams`` -- main mass ``m_m`` [kg] on a vertical guide, spring rate ``k`` [N/m],
  damping ``b`` [N s/m], spring free length ``S_f`` [m] (Appendix A.1).
* ``TappingParams``  -- body mass ``m_m`` [kg] and inertia ``I_m`` [kg m^2] (about its centre of
  mass), geometry ``l_m``, ``l_s``, ``h_m``, ``h_p`` [m], springs ``k``, ``b``, ``S_f``, Coulomb
  friction ``mu_s``, ``mu_k`` at the back pivot (Appendix A.2).  See docs/physics.md for the
  geometry.
* sensor parameters: ``EncoderParams``, ``IrParams``, ``ContactParams``.

Parameter files are ROS 2 params files (``config/*.yaml``)::

    /**:
      ros__parameters:
        robot: basketball
        g: 9.81
        spinner: {m_p: 0.4, ...}
        motor: {...}
        body: {...}
        sensors: {encoder: {...}, ir: {...}, contact: {...}}

``load_config(path)`` reads them; ``config_from_parameters(flat)`` builds the same config from the
flat dotted form a ROS node gets from its declared parameters (``spinner.m_p`` ...);
``parameter_specs(robot)`` lists the dotted names, types, defaults and descriptions a node should
declare.  Every validation failure raises ``ParameterError`` (a ``ValueError``) whose message names
the offending field.  Sections the core does not own (``sim_node``, ``control_node`` ...) are
ignored.

Parameter variants (``apply_variant``): where a thesis number does not follow from the Appendix
values, the values the thesis author evidently used are offered as a named variant; the Appendix
stays the default.  See ``VARIANTS`` and docs/errata.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional

__all__ = [
    'ParameterError', 'SpinnerParams', 'MotorParams', 'BasketballParams', 'TappingParams',
    'EncoderParams', 'IrParams', 'ContactParams', 'SensorParams', 'RobotConfig', 'ParameterSpec',
    'ROBOTS', 'VARIANTS', 'load_config', 'config_from_parameters', 'config_to_parameters',
    'parameter_specs', 'apply_variant', 'default_config',
]

ROBOTS = ('fixed_pivot', 'basketball', 'tapping')


class ParameterError(ValueError):
    """A parameter is missing, of the wrong type, not finite or out of range.

    ``field`` holds the dotted parameter name (e.g. ``'spinner.m_p'``) when there is one.
    """

    def __init__(self, message: str, field: Optional[str] = None):
        super().__init__(message)
        self.field = field


# --------------------------------------------------------------------------------------------
# field checks


def _fail(name: str, msg: str):
    raise ParameterError(f"parameter '{name}': {msg}", name)


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(name, f'expected a number, got {type(value).__name__} {value!r}')
    v = float(value)
    if not math.isfinite(v):
        _fail(name, f'must be finite, got {v!r}')
    return v


def _positive(name: str, value: Any) -> float:
    v = _real(name, value)
    if not v > 0.0:
        _fail(name, f'must be > 0, got {v!r}')
    return v


def _nonneg(name: str, value: Any) -> float:
    v = _real(name, value)
    if v < 0.0:
        _fail(name, f'must be >= 0, got {v!r}')
    return v


def _integer(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            _fail(name, f'expected an integer, got {type(value).__name__} {value!r}')
    if not lo <= value <= hi:
        _fail(name, f'must be in [{lo}, {hi}], got {value!r}')
    return int(value)


def _string(name: str, value: Any, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if not isinstance(value, str):
        _fail(name, f'expected a string, got {type(value).__name__} {value!r}')
    if value not in choices:
        _fail(name, f"must be one of {', '.join(choices)}; got {value!r}")
    return value


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        _fail(name, f'expected true or false, got {type(value).__name__} {value!r}')
    return value


# per-field validators, keyed by field name inside each dataclass
_CHECKS: Dict[str, Dict[str, Any]] = {}


def _checked(prefix_checks: Dict[str, Any]):
    def deco(cls):
        _CHECKS[cls.__name__] = prefix_checks

        def __post_init__(self):
            prefix = getattr(self, '_prefix', cls.__name__)
            for f in dataclasses.fields(self):
                chk = prefix_checks.get(f.name)
                if chk is None:
                    continue
                object.__setattr__(self, f.name, chk(f'{prefix}.{f.name}', getattr(self, f.name)))
            extra = getattr(self, '_validate', None)
            if extra is not None:
                extra(prefix)

        cls.__post_init__ = __post_init__
        return cls
    return deco


# --------------------------------------------------------------------------------------------
# physical parameters


@dataclass(frozen=True)
@_checked({'m_p': _positive, 'l_p': _positive, 'I_p': _nonneg, 'delta_theta': _real})
class SpinnerParams:
    """Spinner: point-like eccentric mass ``m_p`` at ``l_p`` from its pivot (thesis Appendix A)."""

    m_p: float      # [kg] spinner mass
    l_p: float      # [m] pivot to spinner centre of mass
    I_p: float      # [kg m^2] spinner inertia about its own centre of mass
    delta_theta: float = 0.0   # [rad] encoder offset: theta = theta_hat + delta_theta (eq 3.2)
    _prefix = 'spinner'

    @property
    def I_star(self) -> float:
        """[kg m^2] inertia about the pivot, ``I_p* = I_p + l_p^2 m_p`` (thesis eq 3.6)."""
        return self.I_p + self.l_p ** 2 * self.m_p


def _check_eta(name, v):
    v = _positive(name, v)
    if v > 1.0:
        _fail(name, f'efficiency must be in (0, 1], got {v!r}')
    return v


@dataclass(frozen=True)
@_checked({'eta': _check_eta, 'K_v': _positive, 'R_g': _positive, 'T_s': _positive,
           'V_b': _positive})
class MotorParams:
    """Geared DC motor of thesis eq 2.1: ``tau = eta R_g (u/100 V_b K_v - R_g theta') / T_s``."""

    eta: float      # [-] gearbox x motor efficiency
    K_v: float      # [rad/(s V)] motor speed constant
    R_g: float      # [-] gear ratio (motor turns per spinner turn)
    T_s: float      # [rad/(s N m)] motor speed/torque gradient
    V_b: float      # [V] supply (battery) voltage
    _prefix = 'motor'

    @property
    def C1(self) -> float:
        """[N m s/rad] ``C1 = eta R_g / T_s`` (thesis eq 3.6)."""
        return self.eta * self.R_g / self.T_s

    @property
    def C2(self) -> float:
        """[rad/(s %)] ``C2 = V_b K_v / 100`` (thesis eq 3.6): motor no-load speed per % duty."""
        return self.V_b * self.K_v / 100.0

    @property
    def a2(self) -> float:
        """[%/(rad/s)] the velocity term of phi (eq 3.4 with the ERRATA fix): ``R_g / C2``."""
        return self.R_g / self.C2

    @property
    def stall_torque(self) -> float:
        """[N m] spinner torque at 100 % duty and zero speed, ``C1 C2 100``."""
        return self.C1 * self.C2 * 100.0

    @property
    def no_load_speed(self) -> float:
        """[rad/s] spinner speed at 100 % duty and zero load, ``100 C2 / R_g``."""
        return 100.0 * self.C2 / self.R_g

    @property
    def damping(self) -> float:
        """[N m s/rad] back-EMF damping on the spinner, ``C1 R_g``."""
        return self.C1 * self.R_g


@dataclass(frozen=True)
@_checked({'m_m': _positive, 'k': _positive, 'b': _nonneg, 'S_f': _positive,
           'spring_tension': lambda n, v: _string(n, v, ('allow', 'clamp'))})
class BasketballParams:
    """Basketball robot body (thesis Appendix A.1): main mass on springs along a vertical guide.

    ``spring_tension``: ``'allow'`` (thesis eq 2.4: the spring-damper force ``k (S_f - y_m) -
    b y_m'`` acts whenever the spring is compressed, even when the damper makes it pull) or
    ``'clamp'`` (the ground can only push: the force is limited to >= 0).
    """

    m_m: float      # [kg] main mass (without spinner)
    k: float        # [N/m] spring rate
    b: float        # [N s/m] spring damping
    S_f: float      # [m] spring free length = body height y_m at touch-down
    spring_tension: str = 'allow'
    _prefix = 'body'


def _check_tapping(self, prefix):
    if self.mu_k > self.mu_s:
        _fail(f'{prefix}.mu_k',
              f'kinetic friction mu_k={self.mu_k} exceeds static mu_s={self.mu_s}')


@dataclass(frozen=True)
@_checked({'m_m': _positive, 'I_m': _nonneg, 'l_m': _positive, 'l_s': _real, 'h_m': _real,
           'h_p': _real, 'k': _positive, 'b': _nonneg, 'S_f': _positive, 'mu_s': _nonneg,
           'mu_k': _nonneg,
           'friction_load': lambda n, v: _string(n, v, ('pivot_and_spring', 'pivot')),
           'spring_tension': lambda n, v: _string(n, v, ('allow', 'clamp'))})
class TappingParams:
    """Tapping robot body (thesis Appendix A.2, eqs 2.5-2.10).

    Body frame: origin at the back pivot (on the ground), x forward along the frame, z up.  The
    body's centre of mass and the spinner pivot sit at ``(l_m, h_p + h_m)``; the springs hang
    from ``(l_m + l_s, h_m)``.  ``friction_load``: ``'pivot_and_spring'`` (thesis eq 2.10,
    ``F_f = -(F_N + F_s cos psi) mu_k sgn X'``: the Coulomb law sees the whole vertical ground
    load) or ``'pivot'`` (friction at the back pivot only, frictionless spring feet).
    """

    m_m: float      # [kg] body mass (without spinner)
    I_m: float      # [kg m^2] body inertia about its centre of mass
    l_m: float      # [m] back pivot to centre of mass / spinner pivot, along the frame
    l_s: float      # [m] centre of mass to springs, along the frame
    h_m: float      # [m] frame height above the back pivot (spring attachment height at psi=0)
    h_p: float      # [m] spinner pivot above the frame
    k: float        # [N/m] spring rate (both springs together)
    b: float        # [N s/m] spring damping
    S_f: float      # [m] spring free length
    mu_s: float     # [-] static friction coefficient at the back pivot
    mu_k: float     # [-] kinetic friction coefficient
    friction_load: str = 'pivot_and_spring'
    spring_tension: str = 'allow'
    _prefix = 'body'
    _validate = _check_tapping


# --------------------------------------------------------------------------------------------
# sensors


@dataclass(frozen=True)
@_checked({'counts_per_rev': lambda n, v: _integer(n, v, 4, 1 << 24)})
class EncoderParams:
    """Quadrature encoder on the spinner shaft (thesis 5.1: 1024 lines -> 4096 counts/rev, index).

    The encoder reads ``theta_hat = theta - delta_theta`` (``delta_theta`` lives in
    ``SpinnerParams``); the index pulse marks ``theta_hat = 0``.  Until the first index pulse its
    counter is relative to the angle at power-up (the simulator's start).
    """

    counts_per_rev: int = 4096
    _prefix = 'sensors.encoder'


def _check_ir(self, prefix):
    if not self.max_range > self.min_range:
        _fail(f'{prefix}.max_range',
              f'must exceed min_range={self.min_range}, got {self.max_range}')
    if not self.b < self.min_range:
        _fail(f'{prefix}.b',
              f'calibration offset b={self.b} must be below min_range={self.min_range}'
              ' (signal = m/(distance - b) must stay finite and positive in range)')
    full = (1 << self.adc_bits) - 1
    if self.m / (self.min_range - self.b) > full:
        _fail(f'{prefix}.m', f'signal at min_range ({self.m / (self.min_range - self.b):.0f}) '
              f'exceeds the {self.adc_bits}-bit ADC full scale {full}')


@dataclass(frozen=True)
@_checked({'b': _real, 'm': _positive, 'min_range': _positive, 'max_range': _positive,
           'refresh_hz': _positive, 'adc_bits': lambda n, v: _integer(n, v, 1, 24),
           'noise_std': _nonneg, 'adc_noise_std': _nonneg, 'mount_dx': _real, 'mount_dz': _real,
           'refresh_phase': _nonneg})
class IrParams:
    """Sharp GP2Y0A41SK0F-class IR range finder read by the Due's ADC (thesis 5.2, eq 5.1).

    The sensor's output in ADC counts is ``signal = m / (distance - b)`` (the exact inverse of the
    thesis calibration ``distance = b + m / signal``), saturating outside ``[min_range,
    max_range]``; it refreshes at ``refresh_hz`` and holds its output in between; ``noise_std``
    [counts] is drawn once per refresh, ``adc_noise_std`` [counts] once per ADC read.  The
    defaults are a fit to the datasheet curve (about 2.6 V at 4 cm and 0.4 V at 30 cm, 3.3 V
    reference).  Mount: the beam points along the body's down axis from ``mount_dx`` forward of
    and ``mount_dz`` above the spring attachment point (basketball: ``y_m``).
    """

    b: float = -0.0073          # [m] calibration offset of eq 5.1
    m: float = 152.5            # [count m] calibration gain of eq 5.1
    min_range: float = 0.04     # [m]
    max_range: float = 0.30     # [m]
    refresh_hz: float = 60.0    # [Hz] internal refresh, output held in between
    adc_bits: int = 12
    noise_std: float = 2.0      # [counts] per refresh
    adc_noise_std: float = 1.0  # [counts] per ADC read
    mount_dx: float = 0.0       # [m]
    mount_dz: float = 0.0       # [m]
    refresh_phase: float = 0.0  # [s] time of the first refresh after start
    _prefix = 'sensors.ir'
    _validate = _check_ir


@dataclass(frozen=True)
@_checked({'threshold': _nonneg, 'hysteresis': _nonneg})
class ContactParams:
    """Spring contact switch ``S_c``: closes once the spring is compressed by ``threshold`` [m],
    opens again when the compression falls below ``threshold - hysteresis``."""

    threshold: float = 0.0
    hysteresis: float = 0.0
    _prefix = 'sensors.contact'


@dataclass(frozen=True)
class SensorParams:
    encoder: EncoderParams = field(default_factory=EncoderParams)
    ir: IrParams = field(default_factory=IrParams)
    contact: ContactParams = field(default_factory=ContactParams)


@dataclass(frozen=True)
class RobotConfig:
    """Everything the physics core needs for one robot."""

    robot: str                       # 'fixed_pivot' | 'basketball' | 'tapping'
    g: float                         # [m/s^2]
    spinner: SpinnerParams
    motor: MotorParams
    body: Any = None                 # BasketballParams | TappingParams | None (fixed pivot)
    sensors: SensorParams = field(default_factory=SensorParams)
    seed: int = 0                    # seed of the sensor-noise generator
    variant: str = ''                # name of the applied parameter variant ('' = Appendix A)

    def __post_init__(self):
        _string('robot', self.robot, ROBOTS)
        object.__setattr__(self, 'g', _nonneg('g', self.g))
        object.__setattr__(self, 'seed', _integer('seed', self.seed, 0, 2 ** 63 - 1))
        want = {'fixed_pivot': type(None), 'basketball': BasketballParams,
                'tapping': TappingParams}[self.robot]
        if not isinstance(self.body, want):
            _fail('body', f'robot {self.robot!r} needs body of type {want.__name__}, '
                  f'got {type(self.body).__name__}')

    def replace(self, **changes) -> 'RobotConfig':
        """Copy with dotted-name changes, e.g. ``cfg.replace(**{'body.b': 0.0})``."""
        flat = config_to_parameters(self)
        for k, v in changes.items():
            key = k.replace('__', '.')
            if key not in flat:
                _fail(key, 'unknown parameter')
            flat[key] = v
        return config_from_parameters(flat)


# --------------------------------------------------------------------------------------------
# defaults (thesis Appendix A) and parameter specs

_SECTIONS = {
    'spinner': SpinnerParams, 'motor': MotorParams,
    'sensors.encoder': EncoderParams, 'sensors.ir': IrParams, 'sensors.contact': ContactParams,
}
_BODY = {'basketball': BasketballParams, 'tapping': TappingParams, 'fixed_pivot': None}

# Appendix A.1 (basketball) and A.2 (tapping); the fixed pivot is the tapping robot's spinner on
# its motor, clamped to a table (thesis 4.1 and 6.1).
_APPENDIX: Dict[str, Dict[str, Any]] = {
    'basketball': {
        'g': 9.81,
        'spinner.m_p': 0.4, 'spinner.l_p': 0.08, 'spinner.I_p': 0.0, 'spinner.delta_theta': 0.0,
        'motor.eta': 0.625, 'motor.K_v': 93.2, 'motor.R_g': 35.0, 'motor.T_s': 2104.9,
        'motor.V_b': 12.6,
        'body.m_m': 1.4, 'body.k': 1182.0, 'body.b': 5.0, 'body.S_f': 0.125,
        'body.spring_tension': 'allow',
    },
    'tapping': {
        'g': 9.81,
        'spinner.m_p': 0.165934, 'spinner.l_p': 0.042, 'spinner.I_p': 0.000461,
        'spinner.delta_theta': 0.448571429,
        'motor.eta': 0.8, 'motor.K_v': 41.46902303, 'motor.R_g': 5.8, 'motor.T_s': 4921.828491,
        'motor.V_b': 11.6,
        'body.m_m': 1.62, 'body.I_m': 0.015, 'body.l_m': 0.3048, 'body.l_s': 0.0635,
        'body.h_m': 0.00296, 'body.h_p': 0.10759, 'body.k': 3600.0, 'body.b': 5.0,
        'body.S_f': 0.087, 'body.mu_s': 0.3, 'body.mu_k': 0.25,
        'body.friction_load': 'pivot_and_spring', 'body.spring_tension': 'allow',
    },
}
_APPENDIX['fixed_pivot'] = {k: v for k, v in _APPENDIX['tapping'].items()
                            if not k.startswith('body.')}

# Named parameter variants: dotted-name overrides applied on top of a config.
VARIANTS: Dict[str, Dict[str, Dict[str, Any]]] = {
    'tapping': {
        # Thesis sec 2.3 quotes a transition speed of 35.3 rad/s; with Appendix A.2 eq 2.33 gives
        # 34.3 rad/s.  Eq 3.39's constant tan(psi) + 0.0560 = tan(psi) + (h_m - S_f)/(l_m + l_s)
        # needs h_m - S_f = +0.0206 m, i.e. h_m = 0.10759 m: the Appendix has h_m and h_p swapped
        # relative to the values the author's chapter-2/3 computations used (h_p + h_m, and so the
        # constants 2.76 and 132 of eq 3.39, are unchanged).  With the swap eq 2.33 gives 35.25.
        'thesis_ch2': {'body.h_m': 0.10759, 'body.h_p': 0.00296},
    },
}


@dataclass(frozen=True)
class ParameterSpec:
    """One declarable parameter: dotted ``name``, ``type`` ('double'|'integer'|'string'|'bool'),
    ``default`` and a one-line ``description`` with units."""

    name: str
    type: str
    default: Any
    description: str


_DESCRIPTIONS = {
    'robot': 'robot model: fixed_pivot | basketball | tapping',
    'g': '[m/s^2] gravity (Appendix A)',
    'seed': 'seed of the sensor-noise random generator',
    'variant': "named parameter variant applied on load ('' = Appendix A values)",
    'spinner.m_p': '[kg] spinner mass m_p', 'spinner.l_p': '[m] spinner arm l_p',
    'spinner.I_p': '[kg m^2] spinner inertia about its centre of mass I_p',
    'spinner.delta_theta': '[rad] encoder offset, theta = theta_hat + delta_theta (eq 3.2)',
    'motor.eta': '[-] efficiency eta', 'motor.K_v': '[rad/(s V)] speed constant K_v',
    'motor.R_g': '[-] gear ratio R_g', 'motor.T_s': '[rad/(s N m)] speed/torque gradient T_s',
    'motor.V_b': '[V] supply voltage V_b',
    'body.m_m': '[kg] main/body mass m_m', 'body.k': '[N/m] spring rate k',
    'body.b': '[N s/m] spring damping b', 'body.S_f': '[m] spring free length S_f',
    'body.I_m': '[kg m^2] body inertia about its centre of mass I_m',
    'body.l_m': '[m] back pivot to centre of mass along the frame l_m',
    'body.l_s': '[m] centre of mass to springs along the frame l_s',
    'body.h_m': '[m] frame height h_m', 'body.h_p': '[m] spinner pivot above the frame h_p',
    'body.mu_s': '[-] static friction mu_s', 'body.mu_k': '[-] kinetic friction mu_k',
    'body.friction_load': 'Coulomb normal load: pivot_and_spring (eq 2.10) | pivot',
    'body.spring_tension': 'spring-damper force sign: allow (eq 2.4) | clamp (>= 0)',
    'sensors.encoder.counts_per_rev': 'quadrature counts per revolution (4 x lines)',
    'sensors.ir.b': '[m] IR calibration offset b (eq 5.1)',
    'sensors.ir.m': '[count m] IR calibration gain m (eq 5.1)',
    'sensors.ir.min_range': '[m] IR minimum range', 'sensors.ir.max_range': '[m] IR maximum range',
    'sensors.ir.refresh_hz': '[Hz] IR internal refresh rate',
    'sensors.ir.adc_bits': 'ADC resolution [bits]',
    'sensors.ir.noise_std': '[counts] IR output noise per refresh',
    'sensors.ir.adc_noise_std': '[counts] ADC noise per read',
    'sensors.ir.mount_dx': '[m] IR mount forward of the spring attachment',
    'sensors.ir.mount_dz': '[m] IR mount above the spring attachment',
    'sensors.ir.refresh_phase': '[s] time of the first IR refresh',
    'sensors.contact.threshold': '[m] spring compression that closes the contact switch',
    'sensors.contact.hysteresis': '[m] contact switch hysteresis',
}


def _ros_type(v: Any) -> str:
    if isinstance(v, bool):
        return 'bool'
    if isinstance(v, int):
        return 'integer'
    if isinstance(v, float):
        return 'double'
    return 'string'


def _section_defaults(cls) -> Dict[str, Any]:
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
    return out


def default_parameters(robot: str) -> Dict[str, Any]:
    """The flat dotted parameter set of ``robot`` with Appendix A values."""
    _string('robot', robot, ROBOTS)
    flat: Dict[str, Any] = {'robot': robot, 'seed': 0, 'variant': ''}
    flat.update(_APPENDIX[robot])
    for sec in ('sensors.encoder', 'sensors.ir', 'sensors.contact'):
        for k, v in _section_defaults(_SECTIONS[sec]).items():
            flat[f'{sec}.{k}'] = v
    return flat


def default_config(robot: str, variant: str = '') -> RobotConfig:
    """Config of ``robot`` with the Appendix A values (optionally a named variant)."""
    cfg = config_from_parameters(default_parameters(robot))
    return apply_variant(cfg, variant) if variant else cfg


def parameter_specs(robot: str) -> List[ParameterSpec]:
    """Dotted parameter names a node declares for ``robot``, with ROS types and defaults."""
    flat = default_parameters(robot)
    return [ParameterSpec(k, _ros_type(v), v, _DESCRIPTIONS.get(k, '')) for k, v in flat.items()]


# --------------------------------------------------------------------------------------------
# building configs

_OWN_TOP = ('robot', 'g', 'seed', 'variant')
_OWN_PREFIXES = ('spinner.', 'motor.', 'body.', 'sensors.encoder.', 'sensors.ir.',
                 'sensors.contact.')


def _build(cls, prefix: str, flat: Mapping[str, Any], required: bool):
    names = [f.name for f in dataclasses.fields(cls)]
    known = set(names)
    kwargs = {}
    for key in flat:
        if key.startswith(prefix + '.'):
            sub = key[len(prefix) + 1:]
            if sub not in known:
                _fail(key, f"unknown parameter (known in '{prefix}': {', '.join(names)})")
            kwargs[sub] = flat[key]
    for f in dataclasses.fields(cls):
        if f.name not in kwargs and f.default is dataclasses.MISSING:
            _fail(f'{prefix}.{f.name}', 'missing' if required else 'missing')
    return cls(**kwargs)


def config_from_parameters(flat: Mapping[str, Any]) -> RobotConfig:
    """Build and validate a ``RobotConfig`` from flat dotted parameters (``spinner.m_p`` ...).

    Keys outside the core's sections (e.g. ``sim_node.rate_hz``) are ignored; unknown keys inside
    them are errors (typos).  ``ParameterError`` names the offending field.
    """
    if not isinstance(flat, Mapping):
        raise ParameterError(f'parameters must be a mapping, got {type(flat).__name__}')
    if 'robot' not in flat:
        _fail('robot', 'missing (fixed_pivot | basketball | tapping)')
    robot = _string('robot', flat['robot'], ROBOTS)
    if 'g' not in flat:
        _fail('g', 'missing')
    own = {k: v for k, v in flat.items()
           if k in _OWN_TOP or any(k.startswith(p) for p in _OWN_PREFIXES)}
    for k in flat:
        if k.startswith('sensors.') and k not in own:
            _fail(k, 'unknown sensor parameter (sections: encoder, ir, contact)')
    spinner = _build(SpinnerParams, 'spinner', own, True)
    motor = _build(MotorParams, 'motor', own, True)
    body_cls = _BODY[robot]
    if body_cls is None:
        if any(k.startswith('body.') for k in own):
            bad = sorted(k for k in own if k.startswith('body.'))[0]
            _fail(bad, 'the fixed pivot has no body section')
        body = None
    else:
        body = _build(body_cls, 'body', own, True)
    sensors = SensorParams(
        encoder=_build(EncoderParams, 'sensors.encoder', own, False),
        ir=_build(IrParams, 'sensors.ir', own, False),
        contact=_build(ContactParams, 'sensors.contact', own, False))
    variant = own.get('variant', '')
    if not isinstance(variant, str):
        _fail('variant', f'expected a string, got {variant!r}')
    cfg = RobotConfig(robot=robot, g=own['g'], spinner=spinner, motor=motor, body=body,
                      sensors=sensors, seed=own.get('seed', 0), variant='')
    if variant:
        cfg = apply_variant(cfg, variant)
    return cfg


def config_to_parameters(cfg: RobotConfig) -> Dict[str, Any]:
    """Flat dotted parameters of ``cfg`` (inverse of ``config_from_parameters``; the variant is
    already applied to the values, so ``variant`` is reported but not re-applied)."""
    flat: Dict[str, Any] = {'robot': cfg.robot, 'g': cfg.g, 'seed': cfg.seed}
    parts = [('spinner', cfg.spinner), ('motor', cfg.motor), ('body', cfg.body),
             ('sensors.encoder', cfg.sensors.encoder), ('sensors.ir', cfg.sensors.ir),
             ('sensors.contact', cfg.sensors.contact)]
    for prefix, obj in parts:
        if obj is None:
            continue
        for f in dataclasses.fields(obj):
            flat[f'{prefix}.{f.name}'] = getattr(obj, f.name)
    return flat


def apply_variant(cfg: RobotConfig, name: str) -> RobotConfig:
    """Return ``cfg`` with the named parameter variant of ``VARIANTS`` applied."""
    table = VARIANTS.get(cfg.robot, {})
    if name not in table:
        _fail('variant', f"unknown variant {name!r} for robot {cfg.robot!r} "
              f"(known: {', '.join(table) or 'none'})")
    flat = config_to_parameters(cfg)
    flat.update(table[name])
    out = config_from_parameters(flat)
    return dataclasses.replace(out, variant=name)


# --------------------------------------------------------------------------------------------
# YAML files


def _flatten(prefix: str, node: Any, out: Dict[str, Any]):
    if isinstance(node, Mapping):
        for k, v in node.items():
            if not isinstance(k, str):
                _fail(f'{prefix}{k}', 'parameter names must be strings')
            _flatten(f'{prefix}{k}.', v, out)
    else:
        out[prefix[:-1]] = node


def parameters_from_yaml(text: str, node: Optional[str] = None, source: str = '<yaml>'
                         ) -> Dict[str, Any]:
    """Flat parameters from a ROS 2 params file's text: the ``/**`` section, then the section of
    ``node`` (if given; later wins), else the only node section present."""
    import yaml
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f'{source}: not valid YAML: {exc}') from None
    if not isinstance(doc, Mapping):
        raise ParameterError(f'{source}: expected a mapping of node names to ros__parameters')
    sections = {}
    for key, val in doc.items():
        if isinstance(val, Mapping) and 'ros__parameters' in val:
            sections[str(key)] = val['ros__parameters'] or {}
    if not sections:
        raise ParameterError(f"{source}: no '<node>: ros__parameters:' section found")
    chosen: List[str] = []
    if '/**' in sections:
        chosen.append('/**')
    if node is not None:
        names = [k for k in sections if k.lstrip('/') == node.lstrip('/')]
        chosen += names
    elif not chosen:
        chosen = list(sections)[:1]
    flat: Dict[str, Any] = {}
    for name in chosen:
        if not isinstance(sections[name], Mapping):
            raise ParameterError(f'{source}: ros__parameters of {name!r} must be a mapping')
        _flatten('', sections[name], flat)
    return flat


def load_config(path, node: Optional[str] = None) -> RobotConfig:
    """Load and validate a ROS 2 params file (``config/*.yaml``) into a ``RobotConfig``."""
    try:
        with open(path, 'r', encoding='utf-8') as fh:
            text = fh.read()
    except OSError as exc:
        raise ParameterError(f'{path}: cannot read parameter file: {exc.strerror}') from None
    flat = parameters_from_yaml(text, node=node, source=str(path))
    try:
        return config_from_parameters(flat)
    except ParameterError as exc:
        raise ParameterError(f'{path}: {exc}', exc.field) from None
