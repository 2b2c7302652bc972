"""The study command: outputs (PNG, CSV, summary.md, summary.json with the issue's fields) and
its command line.  Runs one short study (resonance, --quick: two 4 s runs)."""
import json

import pytest

from iajr_control.studies.cli import STUDIES, main


@pytest.fixture(scope='module')
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp('study')
    assert main(['resonance', '--quick', '--quiet', '--out', str(d)]) == 0
    return d


def test_outputs(out):
    assert (out / 'summary.md').is_file()
    assert list((out / 'resonance').glob('*.png'))
    assert list((out / 'resonance').glob('*.csv'))
    md = (out / 'summary.md').read_text()
    assert '| study | thesis | quantity |' in md and 'resonant speed eq 2.28' in md


def test_summary_json_fields(out):
    doc = json.loads((out / 'summary.json').read_text())
    assert doc['studies'] == ['resonance'] and doc['quick'] is True
    sc = {s['name']: s for s in doc['scenarios']}
    s = sc['resonance_attached']
    for key in ('robot', 'omega_d', 'lam', 'compensator', 'saturation', 'duration'):
        assert key in s['inputs']
    for key in ('clearance_last', 'max_compression', 'jump_period', 'mean_spinner_speed'):
        assert key in s['measured']
    assert doc['analysis']['basketball']['resonant_speed'] > 0.0
    rows = [r for r in doc['table'] if r['quantity'].startswith('resonant speed')]
    assert rows and rows[0]['thesis'] == 25.7 and rows[0]['agrees'] in ('yes', 'no')
    # the thesis's number is only ever the 'thesis' column, ours is computed
    assert rows[0]['ours'] != rows[0]['thesis']


def test_unknown_study_is_an_error(capsys):
    with pytest.raises(SystemExit):
        main(['nonsense', '--quiet'])
    assert 'unknown study' in capsys.readouterr().err
    assert 'identification' in STUDIES and 'search' in STUDIES
