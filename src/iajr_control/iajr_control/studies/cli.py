"""``iajr-study`` / ``python -m iajr_control.studies``: run the thesis studies.

    iajr-study                      # all studies into out/study/
    iajr-study identification jumping --out /tmp/s --quick

Each study writes PNG plots and CSV files into ``<out>/<study>/``; the run writes
``<out>/summary.md`` (table: thesis number, ours, difference) and ``<out>/summary.json``.
Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .common import Context

STUDIES = ('identification', 'contact', 'resonance', 'jumping', 'response_curve',
           'super_jump', 'tapping', 'search')


def _module(name):
    from . import basketball, identification, response_curve, search, tapping
    return {'identification': identification.run, 'contact': basketball.run_contact,
            'resonance': basketball.run_resonance, 'jumping': basketball.run_jumping,
            'response_curve': response_curve.run, 'super_jump': basketball.run_super_jump,
            'tapping': tapping.run, 'search': search.run}[name]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='iajr-study', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('studies', nargs='*', metavar='STUDY',
                    help=f"studies to run (default: all): {', '.join(STUDIES)}")
    ap.add_argument('--out', default='out/study', help='output folder (default: out/study)')
    ap.add_argument('--quick', action='store_true',
                    help='shorter runs and fewer sweep points (smoke test)')
    ap.add_argument('--quiet', action='store_true', help='no progress output')
    a = ap.parse_args(argv)
    names = a.studies or list(STUDIES)
    bad = [n for n in names if n not in STUDIES]
    if bad:
        ap.error(f"unknown study {', '.join(bad)} (known: {', '.join(STUDIES)})")
    ctx = Context(Path(a.out), quick=a.quick, verbose=not a.quiet)
    t0 = time.time()
    for n in names:
        try:
            _module(n)(ctx)
        except KeyboardInterrupt:
            print('iajr-study: interrupted; writing the summary of what finished',
                  file=sys.stderr)
            break
        ctx.write_summary(names)          # keep the summary current after every study
    ctx.write_summary(names)
    if not a.quiet:
        print(f'iajr-study: {len(names)} studies in {time.time() - t0:.1f} s; summary: '
              f'{ctx.out / "summary.md"}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
