"""Surgical edits of ROS 2 params files: values change, comments and other keys stay."""
import os
import stat

import pytest
import yaml

import bringup_helpers
from iajr_bringup.yaml_params import (YamlEditError, format_scalar, set_parameters_file,
                                      set_parameters_text)
from iajr_sim.params import load_config


def _flat(doc, prefix=''):
    out = {}
    for k, v in doc.items():
        if isinstance(v, dict):
            out.update(_flat(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


@pytest.mark.parametrize('robot', ['basketball', 'fixed_pivot', 'tapping'])
def test_config_files_keep_every_other_line(robot, tmp_path):
    src = bringup_helpers.CONFIG / f'{robot}.yaml'
    path = tmp_path / f'{robot}.yaml'
    path.write_text(src.read_text())
    old_text = path.read_text()
    changes = set_parameters_file(path, {'sensors.ir.b': -0.00812, 'sensors.ir.m': 149.75})
    new_text = path.read_text()
    old_lines, new_lines = old_text.splitlines(), new_text.splitlines()
    assert len(old_lines) == len(new_lines)
    differing = [i for i, (a, b) in enumerate(zip(old_lines, new_lines)) if a != b]
    assert len(differing) == 2 == len(changes)
    for i in differing:
        a, b = old_lines[i], new_lines[i]
        # same key, same indentation, comment kept at the same column
        assert a.split(':')[0] == b.split(':')[0]
        if '#' in a:
            assert a[a.index('#'):] == b[b.index('#'):]
            assert a.index('#') == b.index('#')
    # every comment of the file is still there
    assert [ln for ln in old_lines if '#' in ln and ln.strip().startswith('#')] == \
        [ln for ln in new_lines if '#' in ln and ln.strip().startswith('#')]
    old_doc, new_doc = yaml.safe_load(old_text), yaml.safe_load(new_text)
    old_flat, new_flat = _flat(old_doc), _flat(new_doc)
    assert set(old_flat) == set(new_flat)
    for k in old_flat:
        if k.endswith('sensors.ir.b'):
            assert new_flat[k] == -0.00812
        elif k.endswith('sensors.ir.m'):
            assert new_flat[k] == 149.75
        else:
            assert new_flat[k] == old_flat[k], k
    cfg = load_config(path)
    assert (cfg.sensors.ir.b, cfg.sensors.ir.m) == (-0.00812, 149.75)


def test_missing_keys_are_added_to_the_shared_section():
    text = ('# my robot\n/**:\n  ros__parameters:\n    robot: basketball   # the model\n'
            '    sensors:\n      encoder:\n        counts_per_rev: 4096\n'
            'sim_node:\n  ros__parameters:\n    rate_hz: 100.0\n')
    new, changes = set_parameters_text(text, {'sensors.ir.b': -0.007, 'sensors.ir.m': 150.0})
    doc = yaml.safe_load(new)
    assert doc['/**']['ros__parameters']['sensors']['ir'] == {'b': -0.007, 'm': 150.0}
    assert doc['sim_node'] == {'ros__parameters': {'rate_hz': 100.0}}
    assert '# my robot' in new and '# the model' in new
    assert [c.old for c in changes] == [None, None]


def test_an_override_in_a_node_section_is_updated_too():
    text = ('/**:\n  ros__parameters:\n    sensors:\n      ir:\n        b: -0.0073\n'
            '        m: 152.5\nbridge_node:\n  ros__parameters:\n    sensors:\n      ir:\n'
            '        m: 140.0  # old bench value\n')
    new, changes = set_parameters_text(text, {'sensors.ir.m': 151.0})
    doc = yaml.safe_load(new)
    assert doc['/**']['ros__parameters']['sensors']['ir']['m'] == 151.0
    assert doc['bridge_node']['ros__parameters']['sensors']['ir']['m'] == 151.0
    assert '# old bench value' in new
    assert {c.section for c in changes} == {'/**', 'bridge_node'}


def test_flow_style_is_refused_not_mangled(tmp_path):
    path = tmp_path / 'flow.yaml'
    text = '/**:\n  ros__parameters:\n    sensors:\n      ir: {b: -0.0073, m: 152.5}\n'
    path.write_text(text)
    with pytest.raises(YamlEditError) as exc:
        set_parameters_file(path, {'sensors.ir.b': -0.008})
    assert 'sensors.ir.b' in str(exc.value) or 'ir' in str(exc.value)
    assert path.read_text() == text          # untouched


def test_not_a_params_file_is_refused():
    with pytest.raises(YamlEditError, match='ros__parameters'):
        set_parameters_text('a: 1\n', {'sensors.ir.b': 0.0})
    with pytest.raises(YamlEditError, match='YAML'):
        set_parameters_text('a: [1\n', {'sensors.ir.b': 0.0})


def test_write_is_atomic_and_keeps_the_mode(tmp_path):
    path = tmp_path / 'r.yaml'
    path.write_text('/**:\n  ros__parameters:\n    sensors:\n      ir:\n        b: -0.0073\n')
    os.chmod(path, 0o640)
    set_parameters_file(path, {'sensors.ir.b': -0.0081})
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    assert os.listdir(tmp_path) == ['r.yaml']           # no temporary file left


@pytest.mark.parametrize('value, text', [(152.5, '152.5'), (-0.0073, '-0.0073'), (0.0, '0.0'),
                                         (1e-05, '0.00001'), (3.0, '3.0'), (4096, '4096'),
                                         (True, 'true')])
def test_format_scalar_reads_back_with_its_type(value, text):
    assert format_scalar(value) == text
    back = yaml.safe_load(text)
    assert back == value and type(back) is type(value)
