"""plot_run on a synthetic recording (ROS-free: fake messages through the CSV writer)."""
import math
import os

import pytest

import bringup_helpers  # noqa: F401
from iajr_bringup import plot_run
from iajr_bringup.csv_record import TopicCsv
from iajr_bringup.run_plots import RecordingError, plot_recording
from test_csv_record import FakeMsg


def _stamp(t):
    return FakeMsg(stamp=FakeMsg(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id='')


def write_recording(folder, apex=0.17, n_jumps=6, period=1.0, rate=100.0):
    """A basketball-like run: body height y = S_f + parabolic flights reaching ``apex``."""
    S_f = 0.125
    ws = {t: TopicCsv(str(folder), t) for t in ('/iajr/ground_truth', '/iajr/controller_state',
                                                '/iajr/encoder', '/iajr/ir_range',
                                                '/iajr/contact', '/iajr/pwm_cmd')}
    n = int(n_jumps * period * rate)
    for k in range(n):
        t = 50.0 + k / rate
        ph = (k / rate) % period
        flight = 0.2 <= ph < 0.8
        if flight:
            s = (ph - 0.5) / 0.3
            y = S_f + (apex - S_f) * (1 - s * s)
        else:
            y = S_f - 0.01 * math.sin(math.pi * (ph if ph < 0.2 else ph - 0.8) / 0.4)
        w = 20.0 + math.sin(k / 10)
        ws['/iajr/ground_truth'].write(t, FakeMsg(
            header=_stamp(t), robot='basketball', mode='flight' if flight else 'contact',
            spinner_velocity=w, body_height=y, com_height=y - 0.11, body_tilt=0.0,
            in_contact=not flight))
        ws['/iajr/controller_state'].write(t, FakeMsg(
            header=_stamp(t), mode=2, omega_d=20.0, tracking_error=w - 20.0,
            spinner_velocity=w, a2=1.2, a3=35.0, a4=0.5, u_feedforward=30.0,
            u_feedback=1.0, u_spring_compensator=0.0, duty=31.0))
        ws['/iajr/encoder'].write(t, FakeMsg(header=_stamp(t), angle=w * t,
                                             angular_velocity=w))
        ws['/iajr/ir_range'].write(t, FakeMsg(header=_stamp(t), range=y if y <= 0.3 else math.inf))
        ws['/iajr/contact'].write(t, FakeMsg(header=_stamp(t), in_contact=not flight))
        ws['/iajr/pwm_cmd'].write(t, FakeMsg(header=_stamp(t), duty=31.0))
    for w in ws.values():
        w.close()


def test_figures_and_apex_summary(tmp_path):
    write_recording(tmp_path, apex=0.17)
    res = plot_recording(str(tmp_path))
    names = sorted(os.path.basename(f) for f in res['figures'])
    assert names == ['estimates.png', 'height.png', 'jump_apexes.png', 'pwm.png',
                     'spinner_speed.png']
    for f in res['figures']:
        assert open(f, 'rb').read(4) == b'\x89PNG' and os.path.getsize(f) > 5000
    s = res['summary']
    assert s['jumps'] == 6                 # every flight is complete (start in contact)
    assert s['apex_last5_mean'] == pytest.approx(0.17, abs=2e-4)
    assert s['a3'] == 35.0


def test_ir_range_apexes_without_ground_truth(tmp_path):
    write_recording(tmp_path, apex=0.16)
    os.remove(tmp_path / 'iajr.ground_truth.csv')
    res = plot_recording(str(tmp_path), out_dir=str(tmp_path / 'figs'))
    assert res['summary']['apex_last5_mean'] == pytest.approx(0.16, abs=2e-4)
    assert all(f.startswith(str(tmp_path / 'figs')) for f in res['figures'])


def test_empty_folder_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(RecordingError, match='no CSV'):
        plot_recording(str(tmp_path))
    assert plot_run.main([str(tmp_path)]) == 1
    assert 'no CSV files' in capsys.readouterr().err
    assert plot_run.main([str(tmp_path / 'missing')]) == 1


def test_command_line(tmp_path, capsys):
    write_recording(tmp_path)
    assert plot_run.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'jump_apexes.png' in out and 'apex_last5_mean' in out
