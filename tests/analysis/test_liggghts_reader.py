import numpy as np
import pytest

from analysis_beds import swelling_series, write_dumps
from taichi_dem.errors import UserError
from taichi_dem.io.liggghts import read_dump, read_dumps

HEADER = "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 2\n-1 3\n"


def test_reads_columns_by_header_name_sorted_by_id(tmp_path):
    p = tmp_path / "d.liggghts"
    p.write_text(HEADER.format(step=100, n=2) + "ITEM: ATOMS radius z y x type id\n"
                 "0.5 3.0 2.0 1.0 2 7\n0.25 0.3 0.2 0.1 1 3\n"
                 + "ITEM: TIMESTEP\n200\nITEM: TIME\n0.08\n"
                 + HEADER.format(step=200, n=1)[len("ITEM: TIMESTEP\n200\n"):]
                 + "ITEM: ATOMS id type xs ys zs diameter\n1 1 0.5 0.5 0.5 1.0\n")
    snaps = read_dump(p)
    assert [s.timestep for s in snaps] == [100, 200]
    a, b = snaps
    assert a.columns["id"].tolist() == [3, 7]
    assert a.x.tolist() == [[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]]
    assert a.radius.tolist() == [0.25, 0.5] and a.type.tolist() == [1, 2] and a.mass is None
    assert a.box_lower == (0.0, 0.0, -1.0) and a.box_upper == (1.0, 2.0, 3.0)
    assert b.x.tolist() == [[0.5, 1.0, 1.0]] and b.radius.tolist() == [0.5]  # scaled, diameter


def test_glob_over_files_and_snapshots_sorted_by_timestep(tmp_path):
    series = swelling_series()
    write_dumps(tmp_path / "a", series[:3])
    write_dumps(tmp_path / "b", series[3:], multi=True)
    snaps = read_dumps([str(tmp_path / "a" / "dump*.liggghts"), str(tmp_path / "b" / "*.liggghts")])
    assert [s.timestep for s in snaps] == [48750, 50000, 51250, 52500, 53750]
    np.testing.assert_array_equal(snaps[2].x, series[2][1]["x"])
    np.testing.assert_array_equal(snaps[2].mass, series[2][1]["mass"])


def test_missing_columns_name_file_and_columns(tmp_path):
    p = tmp_path / "bad.liggghts"
    p.write_text(HEADER.format(step=5, n=1) + "ITEM: ATOMS id type x y z\n1 1 0 0 0\n")
    with pytest.raises(UserError, match=r"bad\.liggghts, timestep 5: the dump has no column radius"):
        read_dump(p)


def test_empty_truncated_and_foreign_files(tmp_path):
    empty = tmp_path / "empty.liggghts"
    empty.write_text("\n")
    with pytest.raises(UserError, match=r"empty\.liggghts is empty"):
        read_dump(empty)
    cut = tmp_path / "cut.liggghts"
    cut.write_text(HEADER.format(step=5, n=3) + "ITEM: ATOMS id type x y z radius\n1 1 0 0 0 1\n")
    with pytest.raises(UserError, match=r"cut\.liggghts: the file ends inside the 3 atoms of timestep 5"):
        read_dump(cut)
    short = tmp_path / "short.liggghts"
    short.write_text(HEADER.format(step=5, n=2) + "ITEM: ATOMS id type x y z radius\n1 1 0 0 0 1\n2 1 0 0\n")
    with pytest.raises(UserError, match=r"short\.liggghts, line 11: an atom line has 4 values"):
        read_dump(short)
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    with pytest.raises(UserError, match=r"notes\.txt, line 1: expected an 'ITEM:' line"):
        read_dump(text)
    with pytest.raises(UserError, match="no file matches"):
        read_dumps(str(tmp_path / "nothing*.liggghts"))


def test_duplicate_timesteps_are_an_error(tmp_path):
    series = swelling_series()[:2]
    write_dumps(tmp_path / "a", series)
    write_dumps(tmp_path / "b", series, multi=True)
    with pytest.raises(UserError, match="timestep 48750 appears twice"):
        read_dumps([str(tmp_path / "a" / "*"), str(tmp_path / "b" / "*")])
