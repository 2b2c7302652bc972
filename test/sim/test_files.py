"""iajr_sim.files.atomic_write_text: all or nothing, permissions kept."""
import os
import stat

import pytest

from iajr_sim.files import atomic_write_text


def test_writes_creates_folders_and_keeps_the_mode(tmp_path):
    p = tmp_path / 'a' / 'b.yaml'
    assert atomic_write_text(p, 'x: 1\n') == str(p)
    assert p.read_text() == 'x: 1\n'
    os.chmod(p, 0o640)
    atomic_write_text(p, 'x: 2\n')
    assert p.read_text() == 'x: 2\n' and stat.S_IMODE(os.stat(p).st_mode) == 0o640


def test_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    p = tmp_path / 'c.yaml'
    atomic_write_text(p, 'old\n')

    def interrupted(src, dst):
        raise KeyboardInterrupt
    monkeypatch.setattr(os, 'replace', interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(p, 'new\n')
    monkeypatch.undo()
    assert p.read_text() == 'old\n' and os.listdir(tmp_path) == ['c.yaml']
