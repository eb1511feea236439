"""io/atomic.py: a whole file or none, a table of whole lines; failures name the file."""
import errno
import os

import pytest

from taichi_dem.io import atomic
from taichi_dem.io.run_folder import CsvLog, read_csv


def disk_full_after(monkeypatch, allowed: int):
    """os.write writes up to ``allowed`` more bytes, then fails as a full disk does."""
    real = os.write
    left = [allowed]

    def write(fd, data):
        if left[0] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        done = real(fd, bytes(data)[:left[0]])
        left[0] -= done
        return done
    monkeypatch.setattr(atomic.os, "write", write)


def test_a_failed_whole_file_write_keeps_the_old_file_and_removes_its_tmp(tmp_path, monkeypatch):
    path = tmp_path / "run.json"
    atomic.write_file(path, '{"status": "running"}')
    disk_full_after(monkeypatch, 5)
    with pytest.raises(OSError) as info:
        atomic.write_file(path, '{"status": "failed", "message": "a long message"}')
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(path)
    assert path.read_text() == '{"status": "running"}'
    assert not atomic.temporary_path(path).exists()


def test_a_row_that_cannot_be_written_whole_is_cut_back(tmp_path, monkeypatch):
    path = tmp_path / "diagnostics.csv"
    table = CsvLog(path, ["t", "kinetic_energy"])
    table.append({"t": 0.0, "kinetic_energy": 1.5})
    before = path.read_bytes()
    disk_full_after(monkeypatch, 4)
    with pytest.raises(OSError) as info:
        table.append({"t": 0.5, "kinetic_energy": 2.25})
    assert info.value.filename == str(path)
    assert path.read_bytes() == before
    table.close()


def test_a_last_line_without_its_newline_is_not_a_row(tmp_path):
    path = tmp_path / "indices.csv"
    path.write_bytes(b"t,S\r\n0.0,0.5\r\n0.5,0.")  # a kill inside the last row's write
    assert read_csv(path)["S"].tolist() == [0.5]
    table = CsvLog(path)
    table.resume(1)
    table.append({"t": 0.5, "S": 0.75})
    table.close()
    assert path.read_bytes() == b"t,S\r\n0.0,0.5\r\n0.5,0.75\r\n"
