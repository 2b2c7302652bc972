#!/usr/bin/env python3
"""Benchmark of the recorder's CSV core (issue 7): rows per second per topic message type, and
memory over a long recording (it must stay flat: rows stream to the file).

    source env.sh && python bench/bench_recorder.py [--rows 200000] [--json out.json]

Writes the messages of a 100 Hz run (EncoderReading, Range, ControllerState, a 2-status
DiagnosticArray) through ``iajr_bringup.csv_record.TopicCsv`` into a temporary folder and
reports the time per row, the files' size, and the peak of traced Python memory after 10 %
and after 100 % of the rows (tracemalloc). No ROS graph (messages only).
"""
import argparse
import json
import os
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'iajr_bringup'))

from iajr_bringup.csv_record import TopicCsv  # noqa: E402


def messages():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from iajr_msgs.msg import ControllerState, EncoderReading
    from sensor_msgs.msg import Range
    diag = DiagnosticArray(status=[DiagnosticStatus(name=f's{i}', values=[
        KeyValue(key=f'k{j}', value=str(j)) for j in range(10)]) for i in range(2)])
    return {'/iajr/encoder': EncoderReading(count=17, angle=1.2345, angular_velocity=5.0),
            '/iajr/ir_range': Range(range=0.1234, min_range=0.04, max_range=0.3),
            '/iajr/controller_state': ControllerState(a2=1.2, a3=35.0, duty=12.5),
            '/diagnostics': diag}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--rows', type=int, default=200_000, help='rows per topic')
    ap.add_argument('--json')
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for topic, msg in messages().items():
            w = TopicCsv(d, topic, flush_period=1.0)
            tracemalloc.start()
            t0 = time.perf_counter()
            peak_10 = None
            for k in range(args.rows):
                w.write(k * 0.01, msg)
                if k == args.rows // 10:
                    peak_10 = tracemalloc.get_traced_memory()[1]
            dt = time.perf_counter() - t0
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            w.close()
            size = sum(os.path.getsize(f) for f in w.files)
            out[topic] = {'us_per_row': 1e6 * dt / args.rows, 'rows_per_s': args.rows / dt,
                          'file_MB': size / 1e6, 'peak_kB_at_10pct': peak_10 / 1e3,
                          'peak_kB_at_100pct': peak / 1e3}
            r = out[topic]
            print(f'{topic:24s} {r["us_per_row"]:7.1f} us/row ({r["rows_per_s"]:9.0f} rows/s), '
                  f'{r["file_MB"]:6.1f} MB, traced peak {r["peak_kB_at_10pct"]:.0f} kB at 10 % '
                  f'-> {r["peak_kB_at_100pct"]:.0f} kB at 100 %')
    rates = {'/iajr/encoder': 100.0, '/iajr/ir_range': 100.0, '/iajr/controller_state': 100.0,
             '/diagnostics': 1.0}
    load = sum(rates[t] * r['us_per_row'] for t, r in out.items()) / 1e4
    print(f'these four topics at their rates (100, 100, 100, 1 Hz) cost ~{load:.1f} % of one '
          'core in the CSV core (timed under tracemalloc, which slows Python ~2x)')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
