"""``plot_run``: a recording folder (``recorder``) to PNG figures (``run_plots``).

    ros2 run iajr_bringup plot_run runs/hop1                 # -> runs/hop1/plots/*.png
    ros2 run iajr_bringup plot_run runs/hop1 --out figs --namespace /robot1/iajr

Prints the figures written and a short summary (steady apex, last estimates, speed error).
Exit code 1 when the folder holds no recording.
"""

from __future__ import annotations

import argparse
import sys

from .run_plots import RecordingError, plot_recording


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog='plot_run', description='Figures of a recorded run: '
                                'spinner speed vs omega_d, height or tilt, PWM, estimates, '
                                'jump apexes.')
    p.add_argument('folder', help='recording folder written by the recorder')
    p.add_argument('--out', default=None, help='folder for the PNGs (default <folder>/plots)')
    p.add_argument('--namespace', default='/iajr',
                   help='topic prefix of the recorded iajr topics (default /iajr)')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        res = plot_recording(args.folder, args.out, args.namespace)
    except RecordingError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    for f in res['figures']:
        print(f)
    summ = res['summary']
    if summ:
        print('summary: ' + ', '.join(f'{k} = {v:.5g}' if isinstance(v, float) else f'{k} = {v}'
                                      for k, v in summ.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
