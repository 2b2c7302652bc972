"""RC teleop: ``sensor_msgs/Joy`` -> enable, desired spinner speed and gain (ROS-free).

The control node feeds every ``iajr/rc`` message to ``RcTeleop.on_joy`` and asks
``RcTeleop.update`` on every sensor frame what to do.  On hardware the bridge turns the FlySky
FS-R6B receiver's channels into the Joy message; a user can publish the same message with
``ros2 topic pub``.  The defaults follow the bridge's Joy layout (``iajr_hw_bridge.rc_mapping``):
``axes[0]`` speed (FS-T6 throttle stick, channel 3), ``axes[1]`` gain (knob VrB, channel 6),
``buttons[0]`` dead-man (switch SwA, channel 5); the bridge publishes nothing while the receiver
reports a loss.  The mapping (indices and limits) is configuration (``control_node.rc.*``):

* **dead-man**: ``buttons[enable_button]`` must be held (non-zero) in every message; the robot
  is driven only while the latest valid message is younger than ``timeout`` and holds it;
* **speed**: ``axes[speed_axis]`` in [-1, 1] maps linearly onto [``omega_d_min``,
  ``omega_d_max``] (-1 -> min, +1 -> max: the transmitter's non-centring throttle stick);
  ``speed_axis = -1`` leaves the speed to the ``omega_d`` parameter;
* **gain**: ``axes[gain_axis]`` likewise onto [``lambda_min``, ``lambda_max``]; ``-1`` = not
  mapped.  The node checks both ranges against the spinner's limits (the sampled-data bound on
  lambda, the no-load speed) before accepting the configuration, so every value the sticks can
  produce is a valid setting;
* **stop**: when the dead-man is released, or no valid message arrives for ``timeout`` seconds
  (RC loss), the desired speed ramps from its last value linearly to 0 over ``spin_down_time``
  seconds under control, then the output is disabled (0 %).  ``spin_down_time = 0`` disables at
  once;
* **re-arm**: after an RC loss (``rearm_after_loss``) the robot stays disabled until a message
  with the dead-man *released* has been seen: a link that comes back while the switch is still
  on does not restart the spinner by itself.

A message whose indexed axes/buttons are missing or whose axes are not finite is refused (it
does not count as a valid message, so a stream of them ends in an RC loss); ``last_error`` says
why.  Axis values outside [-1, 1] are clipped.

Times are seconds on the caller's clock (the node's ROS clock: simulated time when the node runs
on ``/clock``).  With ``required = False`` RC is not used at all: always enabled, the parameters
rule and Joy messages are ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Optional, Sequence

__all__ = ['TeleopConfig', 'TeleopConfigError', 'TeleopOutput', 'RcTeleop', 'axis_to_range']


class TeleopConfigError(ValueError):
    """Invalid teleop configuration; ``field`` names the offending ``rc.*`` entry."""

    def __init__(self, message: str, field: str):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class TeleopConfig:
    """Configuration of the RC mapping (the node's ``control_node.rc.*`` parameters)."""

    required: bool = True          # RC dead-man required to drive the spinner
    enable_button: int = 0         # Joy.buttons index of the dead-man switch
    speed_axis: int = 0            # Joy.axes index -> omega_d (-1: not mapped)
    gain_axis: int = 1             # Joy.axes index -> lambda (-1: not mapped)
    omega_d_min: float = 0.0       # [rad/s] speed at axis -1
    omega_d_max: float = 30.0      # [rad/s] speed at axis +1
    lambda_min: float = 0.5        # [%/(rad/s)] gain at axis -1
    lambda_max: float = 5.0        # [%/(rad/s)] gain at axis +1
    timeout: float = 0.25          # [s] RC loss after this long without a valid message
    spin_down_time: float = 0.5    # [s] ramp of omega_d to 0 after release / loss
    rearm_after_loss: bool = True  # after a loss, require the dead-man released once

    FIELDS = ('required', 'enable_button', 'speed_axis', 'gain_axis', 'omega_d_min',
              'omega_d_max', 'lambda_min', 'lambda_max', 'timeout', 'spin_down_time',
              'rearm_after_loss')

    def validate(self, lambda_bound: Optional[float] = None,
                 omega_limit: Optional[float] = None) -> 'TeleopConfig':
        """Check types and ranges; ``lambda_bound`` (the sampled-data stability bound) and
        ``omega_limit`` (the spinner's no-load speed) bound the stick ranges.  Raises
        ``TeleopConfigError`` naming the field."""
        def fail(name, msg):
            raise TeleopConfigError(f"parameter 'rc.{name}': {msg}", f'rc.{name}')

        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ('required', 'rearm_after_loss'):
                if not isinstance(v, bool):
                    fail(f.name, f'expected true or false, got {v!r}')
            elif f.name in ('enable_button', 'speed_axis', 'gain_axis'):
                if isinstance(v, bool) or not isinstance(v, int):
                    fail(f.name, f'expected an integer index, got {v!r}')
                lo = 0 if f.name == 'enable_button' else -1
                if not lo <= v <= 63:
                    fail(f.name, f'must be in [{lo}, 63]'
                         + (' (-1 = not mapped)' if lo < 0 else '') + f', got {v}')
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                        not math.isfinite(v):
                    fail(f.name, f'must be a finite number, got {v!r}')
        if self.speed_axis >= 0 and self.speed_axis == self.gain_axis:
            fail('gain_axis', f'axis {self.gain_axis} is already the speed axis')
        if not self.timeout > 0.0:
            fail('timeout', f'must be > 0 s, got {self.timeout!r}')
        if self.spin_down_time < 0.0:
            fail('spin_down_time', f'must be >= 0 s, got {self.spin_down_time!r}')
        if not self.omega_d_max >= self.omega_d_min:
            fail('omega_d_max', f'must be >= omega_d_min = {self.omega_d_min:g}, '
                 f'got {self.omega_d_max:g}')
        if omega_limit is not None:
            for name in ('omega_d_min', 'omega_d_max'):
                v = getattr(self, name)
                if abs(v) >= omega_limit:
                    fail(name, f'|{v:g}| rad/s is not below the spinner\'s no-load speed '
                         f'{omega_limit:.4g} rad/s at 100 % duty: it could never be reached')
        if not self.lambda_max >= self.lambda_min:
            fail('lambda_max', f'must be >= lambda_min = {self.lambda_min:g}, '
                 f'got {self.lambda_max:g}')
        if self.lambda_min < 0.0:
            fail('lambda_min', f'must be >= 0, got {self.lambda_min:g}')
        if lambda_bound is not None and self.gain_axis >= 0 and \
                not self.lambda_max < lambda_bound:
            fail('lambda_max', f'{self.lambda_max:g} %/(rad/s) is beyond the sampled-data '
                 f'stability bound {lambda_bound:.4g} %/(rad/s) at the control rate')
        return self


def axis_to_range(value: float, lo: float, hi: float) -> float:
    """Map an axis value in [-1, 1] (clipped) linearly onto [lo, hi]."""
    a = min(1.0, max(-1.0, float(value)))
    return lo + 0.5 * (a + 1.0) * (hi - lo)


@dataclass(frozen=True)
class TeleopOutput:
    """What the controller should do on this frame."""

    enabled: bool                 # drive the spinner (False: 0 %)
    omega_d: float                # [rad/s] desired speed to use
    lam: float                    # [%/(rad/s)] gain to use
    state: str                    # off | waiting | active | released | lost | spinning_down
    #                               | disarmed
    rc_age: float                 # [s] age of the latest valid RC message (inf: none yet)
    message: str = ''


class RcTeleop:
    """The RC state machine (see the module docstring)."""

    def __init__(self, config: TeleopConfig = TeleopConfig()):
        self.config = config.validate()
        self._t_msg: Optional[float] = None      # receipt time of the latest valid message
        self._held = False
        self._t_release = -math.inf              # receipt time of the releasing message
        self._omega_rc: Optional[float] = None
        self._lam_rc: Optional[float] = None
        self._armed = True
        self._active = False                     # driving on the last update
        self._down_t0: Optional[float] = None    # spin-down start
        self._down_w0 = 0.0
        self._last_omega = 0.0
        self._last_lam = 0.0
        self.last_error = ''
        self.n_valid = 0
        self.n_refused = 0
        self.n_losses = 0

    def reconfigure(self, config: TeleopConfig) -> None:
        self.config = config.validate()

    # ---- input ------------------------------------------------------------------------------
    def on_joy(self, t: float, axes: Sequence[float], buttons: Sequence[int]) -> bool:
        """Take one Joy message received at ``t`` [s]; False (and ``last_error``) if refused."""
        c = self.config
        if not c.required:
            return True
        need_b = c.enable_button
        if len(buttons) <= need_b:
            return self._refuse(f'Joy has {len(buttons)} buttons, the dead-man is '
                                f'buttons[{need_b}]')
        vals = {}
        for name, idx in (('speed', c.speed_axis), ('gain', c.gain_axis)):
            if idx < 0:
                continue
            if len(axes) <= idx:
                return self._refuse(f'Joy has {len(axes)} axes, the {name} axis is '
                                    f'axes[{idx}]')
            v = float(axes[idx])
            if not math.isfinite(v):
                return self._refuse(f'Joy axes[{idx}] ({name}) is not finite: {v!r}')
            vals[name] = v
        if not math.isfinite(t):
            return self._refuse('receipt time is not finite')
        held = int(buttons[need_b]) != 0
        if not held:
            self._armed = True                   # released once: re-armed
            if self._held:
                self._t_release = float(t)
        self._held = held
        self._t_msg = float(t)
        self._omega_rc = (axis_to_range(vals['speed'], c.omega_d_min, c.omega_d_max)
                          if 'speed' in vals else None)
        self._lam_rc = (axis_to_range(vals['gain'], c.lambda_min, c.lambda_max)
                        if 'gain' in vals else None)
        self.n_valid += 1
        self.last_error = ''
        return True

    def _refuse(self, why: str) -> bool:
        self.n_refused += 1
        self.last_error = why
        return False

    # ---- decision ---------------------------------------------------------------------------
    def update(self, t: float, omega_d: float, lam: float, use_axes: bool = True
               ) -> TeleopOutput:
        """Decide for the frame at ``t`` [s]; ``omega_d``/``lam`` are the parameter values used
        where no axis is mapped (or when ``use_axes`` is False: the identification keeps its
        own speed and gain, only the dead-man applies)."""
        c = self.config
        if not c.required:
            return TeleopOutput(True, float(omega_d), float(lam), 'off', math.inf)
        age = math.inf if self._t_msg is None else t - self._t_msg
        fresh = self._t_msg is not None and age <= c.timeout
        if not fresh and self._t_msg is not None and self._armed and \
                c.rearm_after_loss and (self._active or self._down_t0 is not None
                                        or self._held):
            self._armed = False                  # a loss: the dead-man must be released once
            self.n_losses += 1
        elif not fresh and self._t_msg is not None and self._active:
            self.n_losses += 1
        w = self._omega_rc if use_axes and self._omega_rc is not None else float(omega_d)
        g = self._lam_rc if use_axes and self._lam_rc is not None else float(lam)
        if fresh and self._held and self._armed:
            self._active = True
            self._down_t0 = None
            self._last_omega, self._last_lam = w, g
            return TeleopOutput(True, w, g, 'active', age)
        # not driving by RC: spin down from the last driven speed, then disable
        why = ('waiting' if self._t_msg is None else
               'lost' if not fresh else
               'disarmed' if not self._armed else 'released')
        if self._active:
            # the spin-down starts when driving stopped being allowed, even if no frame came
            # in between: at the loss (last message + timeout) or at the release message
            self._active = False
            t_end = (self._t_msg + c.timeout if not fresh else
                     self._t_release if not self._held else t)
            self._down_t0 = min(t, t_end)
            self._down_w0 = self._last_omega
        if self._down_t0 is not None and c.spin_down_time > 0.0:
            frac = 1.0 - (t - self._down_t0) / c.spin_down_time
            if frac > 0.0:
                msg = {'lost': f'RC lost ({age:.2f} s): spinning down',
                       'released': 'dead-man released: spinning down',
                       'disarmed': 'RC lost: spinning down'}.get(why, 'spinning down')
                return TeleopOutput(True, self._down_w0 * frac, self._last_lam,
                                    'spinning_down', age, msg)
        self._down_t0 = None
        msg = {'waiting': 'no RC message yet: hold the dead-man '
                          f'(Joy buttons[{c.enable_button}])',
               'lost': f'RC lost ({age:.2f} s without a valid message)',
               'released': 'dead-man released',
               'disarmed': 'RC back after a loss: release the dead-man once to re-arm'}[why]
        return TeleopOutput(False, w, g, why, age, msg)
