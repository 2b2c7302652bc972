"""``calibrate_ir``: the thesis 5.2 two-point calibration of the IR range finder.

Interactive (prompts for each step; the robot's sim node or bridge must be running)::

    ros2 run iajr_bringup calibrate_ir --config config/my_robot.yaml

1. robot on a stable, flat surface -> Enter: averages the raw signal for ``--duration`` s;
2. caliper height [cm] (``11.2``, ``11.2 cm``, ``112 mm``, ``0.112 m``);
3. raise the robot by about 10 cm -> Enter: averages again; 4. caliper height;
5. computes ``b``, ``m`` (eq 5.2), writes the curve against the samples (``--plot``, PNG),
   asks before writing ``sensors.ir.b`` / ``sensors.ir.m`` into ``--config`` (comments and
   other keys kept; ``--yes`` writes without asking, ``--dry-run`` never writes).

Scriptable, one step at a time (e.g. when the robot must be moved by another program)::

    calibrate_ir --config C --measure-only --out low.json     # one averaged measurement
    calibrate_ir --config C --measure-only --out high.json
    calibrate_ir --config C --point low.json 11.2 --point high.json 21.4 --yes

Input that cannot calibrate is refused with its reason (exit code 1): too few samples, no
signal, a saturated ADC, a noisy average, heights outside 4-30 cm, heights too close, equal
signals, a signal rising with the height, a fit the robot's parameter loader would refuse.

Where the raw signal comes from (``--source``): ``raw`` -- ``iajr/raw_sensors``
(``iajr_msgs/RawSensors.ir_adc``, the ADC counts as the Due sent them), published by the sim
node and the bridge; ``range`` -- ``iajr/ir_range`` inverted with the calibration in
``--config`` (``signal = m / (range - b)``; exact up to the float32 ``Range.range``, but
samples outside 4-30 cm under the old calibration are lost as +/-inf and refused); ``auto``
(default) -- ``raw`` when it is published.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import sys
import time
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .ir_calibration import (DEFAULT_MAX_NOISE, DEFAULT_MIN_SAMPLES, CalibrationError,
                             CalibrationPoint, IrCalibration, average_signal, parse_length,
                             plot_calibration, signal_from_range, two_point)

EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='calibrate_ir', description='Two-point calibration of the Sharp IR range finder '
        '(thesis 5.2, eqs 5.1-5.2): averages the raw signal at two caliper-measured heights, '
        'fits distance = b + m/signal and writes sensors.ir.b/m into the robot YAML.')
    p.add_argument('--config', required=True,
                   help='robot params file (read: current calibration, range; written: b, m)')
    p.add_argument('--duration', type=float, default=3.0,
                   help='[s] averaging time per measurement (sensor time; default 3)')
    p.add_argument('--source', choices=('auto', 'raw', 'range'), default='auto',
                   help='raw signal from iajr/raw_sensors, or iajr/ir_range inverted with the '
                        'current calibration (default: auto)')
    p.add_argument('--min-samples', type=int, default=DEFAULT_MIN_SAMPLES,
                   help=f'fewest samples per average (default {DEFAULT_MIN_SAMPLES})')
    p.add_argument('--max-noise', type=float, default=DEFAULT_MAX_NOISE,
                   help='largest sample std / mean (default %(default)s)')
    p.add_argument('--settle', type=float, default=0.5,
                   help='[s] readings discarded before each measurement (default 0.5)')
    p.add_argument('--timeout', type=float, default=None,
                   help='[s] wall time to wait for the samples (default 3 x duration + 5)')
    p.add_argument('--height1', help='caliper height of step 1 (e.g. 11.2 = cm, or 112 mm)')
    p.add_argument('--height2', help='caliper height of step 2')
    p.add_argument('--measure-only', action='store_true',
                   help='take one averaged measurement, write it to --out (JSON) and exit')
    p.add_argument('--out', help='--measure-only: the measurement file')
    p.add_argument('--point', nargs=2, action='append', metavar=('MEASUREMENT', 'HEIGHT'),
                   help='fit from saved measurements instead of measuring (give twice)')
    p.add_argument('--plot', default='ir_calibration.png',
                   help='PNG of the fitted curve against the samples (default %(default)s)')
    p.add_argument('--yes', action='store_true', help='write the YAML without asking')
    p.add_argument('--dry-run', action='store_true', help='never write the YAML')
    return p


def _say(*parts):
    print(*parts, flush=True)


def _ask(prompt: str) -> Optional[str]:
    """One line from stdin after a prompt on its own line (None at end of input)."""
    _say(f'> {prompt}')
    line = sys.stdin.readline()
    return None if line == '' else line.strip()


# ------------------------------------------------------------------- measuring (ROS)
class Sampler:
    """Collects raw IR samples from the robot for a given span of sensor time."""

    def __init__(self, session, source: str, cal: IrCalibration):
        from .ros_tools import KNOWN_TOPICS, message_class, qos_for, raw_sensors_class
        self.session = session
        self.cal = cal
        raw_cls = raw_sensors_class()
        if source == 'auto':
            source = self._detect(raw_cls is not None)
        if source == 'raw' and raw_cls is None:
            raise CalibrationError('no_raw_topic', 'this workspace has no iajr_msgs/RawSensors '
                                   'message; use --source range')
        self.source = source
        self.samples: List[float] = []
        self.stamps: List[float] = []
        self.recording = False
        if source == 'raw':
            self.topic = 'iajr/raw_sensors'
            self.sub = session.node.create_subscription(raw_cls, self.topic, self._on_raw,
                                                        qos_for('sensor'))
        else:
            self.topic = 'iajr/ir_range'
            self.sub = session.node.create_subscription(
                message_class(KNOWN_TOPICS[self.topic][0]), self.topic, self._on_range,
                qos_for('sensor'))

    def _detect(self, have_raw: bool) -> str:
        s = self.session
        raw, rng = s.resolve('iajr/raw_sensors'), s.resolve('iajr/ir_range')
        found = {}

        def seen():
            types = s.topic_types()
            found['raw'] = have_raw and raw in types
            found['range'] = rng in types
            return found['raw']
        s.spin_until(seen, 2.0)
        if found.get('raw'):
            return 'raw'
        return 'range'

    def _add(self, stamp, value: float):
        if self.recording:
            from .ros_tools import stamp_seconds
            self.stamps.append(stamp_seconds(stamp))
            self.samples.append(float(value))

    def _on_raw(self, msg):
        self._add(msg.header.stamp, msg.ir_adc)

    def _on_range(self, msg):
        self._add(msg.header.stamp,
                  float(signal_from_range([msg.range], self.cal.b, self.cal.m)[0]))

    def measure(self, duration: float, timeout: float, settle: float = 0.5
                ) -> Tuple[np.ndarray, float]:
        """Samples spanning ``duration`` s of sensor time (header stamps), with progress.
        The first ``settle`` s of wall time are discarded: messages queued while the user was
        moving the robot, and the robot coming to rest."""
        self.recording = False
        end = time.monotonic() + settle
        self.session.spin_until(lambda: time.monotonic() >= end, settle + 1.0)
        self.samples, self.stamps = [], []
        self.recording = True
        start = time.monotonic()
        next_report = [start + 1.0]

        def done():
            now = time.monotonic()
            if now >= next_report[0]:
                next_report[0] = now + 1.0
                span = self.stamps[-1] - self.stamps[0] if self.stamps else 0.0
                x = np.array(self.samples, dtype=float)
                x = x[np.isfinite(x)]
                stats = (f', mean {x.mean():.1f}, std {x.std():.1f} counts' if len(x) > 1
                         else '')
                _say(f'  measuring: {span:.1f}/{duration:g} s, {len(self.samples)} samples'
                     f'{stats}')
            return bool(self.stamps) and self.stamps[-1] - self.stamps[0] >= duration
        ok = self.session.spin_until(done, timeout)
        self.recording = False
        if self.session.stop_requested is not None:
            raise KeyboardInterrupt
        span = self.stamps[-1] - self.stamps[0] if self.stamps else 0.0
        if not ok and not self.samples:
            raise CalibrationError('no_data', f'no samples on {self.session.resolve(self.topic)} '
                                   f'within {timeout:g} s: is the sim node or the bridge running '
                                   '(and the Due connected)?')
        return np.array(self.samples, dtype=float), span


def _load_config(path):
    from iajr_sim.params import load_config
    return load_config(path)


def _measurement_doc(samples, span, source, topic, avg=None) -> dict:
    doc = {'kind': 'iajr_ir_measurement', 'source': source, 'topic': topic,
           'date': _dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds'),
           'duration': span, 'samples': [float(v) for v in samples]}
    if avg is not None:
        doc['average'] = avg.as_dict()
    return doc


def _read_measurement(path: str):
    try:
        with open(path, 'r', encoding='utf-8') as fh:
            doc = json.load(fh)
    except (OSError, ValueError) as exc:
        raise CalibrationError('bad_measurement', f'{path}: cannot read the measurement '
                               f'({exc})') from None
    if not isinstance(doc, dict) or doc.get('kind') != 'iajr_ir_measurement':
        raise CalibrationError('bad_measurement', f'{path}: not a calibrate_ir measurement')
    return np.array(doc.get('samples', []), dtype=float), float(doc.get('duration', math.nan))


def _average(samples, span, args):
    return average_signal(samples, duration=span, min_samples=args.min_samples,
                          max_noise=args.max_noise)


def _finish(points: Sequence[CalibrationPoint], cfg, args) -> int:
    from iajr_sim.params import ParameterError
    from .yaml_params import YamlEditError, set_parameters_file
    ir = cfg.sensors.ir
    cal = two_point(points[0], points[1], min_range=ir.min_range, max_range=ir.max_range,
                    adc_bits=ir.adc_bits)
    old = IrCalibration(ir.b, ir.m)
    _say(f'result (thesis eq 5.2): b = {cal.b:.6f} m, m = {cal.m:.4f} m count   '
         f'(was b = {old.b:.6f}, m = {old.m:.4f})')
    for i, p in enumerate(points, 1):
        _say(f'  point {i}: {p.signal.mean:.2f} counts -> {100 * float(cal.distance(p.signal.mean)):.2f} cm '
             f'(caliper {100 * p.height:.2f} cm; with the old calibration '
             f'{100 * float(old.distance(p.signal.mean)):.2f} cm)')
    if args.plot:
        try:
            _say(f'plot: {plot_calibration(points, cal, args.plot, previous=old)}')
        except OSError as exc:
            _say(f'warning: could not write the plot {args.plot}: {exc}')
    if args.dry_run:
        _say('dry run: the YAML is not written')
        return EXIT_OK
    if not args.yes:
        ans = _ask(f'write b and m into {args.config}? [y/N]')
        if (ans or '').lower() not in ('y', 'yes'):
            _say('not written')
            return EXIT_OK
    try:
        # 6 significant digits: far below the calibration's own uncertainty
        changes = set_parameters_file(args.config, {'sensors.ir.b': float(f'{cal.b:.6g}'),
                                                    'sensors.ir.m': float(f'{cal.m:.6g}')})
        cfg2 = _load_config(args.config)           # the robot loader accepts the result
    except (YamlEditError, ParameterError) as exc:
        _say(f'error: {exc}')
        return EXIT_USAGE
    for c in changes:
        what = f'{c.old} -> {c.new}' if c.old is not None else f'added {c.new}'
        _say(f'wrote {args.config}:{c.line}: {c.section} sensors.ir.{c.name.split(".")[-1]}: '
             f'{what}')
    _say(f'calibrated: restart the sim node / bridge with --params-file {args.config} '
         f'(b = {cfg2.sensors.ir.b:g}, m = {cfg2.sensors.ir.m:g})')
    return EXIT_OK


def _interactive_point(sampler, k: int, args, timeout: float, prompt: str,
                       height_arg: Optional[str]) -> Optional[CalibrationPoint]:
    while True:
        ans = _ask(prompt + ' Then press Enter (q to quit).')
        if ans is None or ans.lower() == 'q':
            return None
        samples, span = sampler.measure(args.duration, timeout, args.settle)
        try:
            avg = _average(samples, span, args)
        except CalibrationError as exc:
            _say(f'refused: {exc.reason}: {exc}')
            continue
        _say(f'step {k}: mean {avg.mean:.2f} counts, std {avg.std:.2f} '
             f'({100 * avg.relative_noise:.2f} %), {avg.n} samples over {span:.2f} s')
        while True:
            text = height_arg if height_arg is not None else _ask(
                f'caliper height {k} [cm, or give a unit: mm, cm, m]:')
            if text is None:
                return None
            try:
                return CalibrationPoint(avg, parse_length(text), samples)
            except CalibrationError as exc:
                _say(f'refused: {exc.reason}: {exc}')
                if height_arg is not None:
                    raise


def main(argv=None) -> int:
    from .ros_tools import RosSession, split_ros_args
    own, full = split_ros_args(argv)
    args = _parser().parse_args(own)
    if args.measure_only and not args.out:
        _parser().error('--measure-only needs --out FILE')
    if args.point is not None and len(args.point) != 2:
        _parser().error('--point must be given exactly twice (two calibration points)')
    if not (args.duration > 0):
        _parser().error('--duration must be > 0')
    from iajr_sim.params import ParameterError
    try:
        cfg = _load_config(args.config)
    except ParameterError as exc:
        _say(f'error: {exc}')
        return EXIT_USAGE
    cur = IrCalibration(cfg.sensors.ir.b, cfg.sensors.ir.m)
    timeout = args.timeout if args.timeout is not None else 3.0 * args.duration + 5.0
    try:
        if args.point is not None:          # fit from saved measurements: no ROS
            points = []
            for path, height in args.point:
                samples, span = _read_measurement(path)
                points.append(CalibrationPoint(_average(samples, span, args),
                                               parse_length(height), samples))
            return _finish(points, cfg, args)
        with RosSession('calibrate_ir', full, handle_signals=False) as session:
            sampler = Sampler(session, args.source, cur)
            _say(f'calibrate_ir: raw IR signal from {session.resolve(sampler.topic)} '
                 f'({sampler.source}); {args.duration:g} s per measurement')
            if args.measure_only:
                samples, span = sampler.measure(args.duration, timeout, args.settle)
                avg = _average(samples, span, args)
                doc = _measurement_doc(samples, span, sampler.source,
                                       session.resolve(sampler.topic), avg)
                from .yaml_params import atomic_write_text
                atomic_write_text(args.out, json.dumps(doc, indent=1) + '\n')
                _say(f'measurement: mean {avg.mean:.2f} counts, std {avg.std:.2f}, '
                     f'{avg.n} samples over {span:.2f} s -> {args.out}')
                return EXIT_OK
            _say('IR calibration, thesis 5.2: two averaged readings at two caliper heights.')
            p1 = _interactive_point(sampler, 1, args, timeout,
                                    'Step 1: place the robot on a stable, flat surface.',
                                    args.height1)
            if p1 is None:
                _say('quit: nothing written')
                return EXIT_OK
            p2 = _interactive_point(sampler, 2, args, timeout,
                                    'Step 2: raise the robot by about 10 cm (keep it level '
                                    'and still).', args.height2)
            if p2 is None:
                _say('quit: nothing written')
                return EXIT_OK
        return _finish([p1, p2], cfg, args)
    except CalibrationError as exc:
        _say(f'refused: {exc.reason}: {exc}')
        return EXIT_REFUSED
    except KeyboardInterrupt:
        _say('interrupted: nothing written')
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    sys.exit(main())
