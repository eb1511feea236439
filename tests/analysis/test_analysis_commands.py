"""analyze and compare through ``taichi_dem.cli.main``, and the round trip between a run
folder and LIGGGHTS dumps of the same synthetic bed."""
import math
import sys
import types

import numpy as np
import pytest

from analysis_beds import BOX, swelling_series, write_dumps, write_run_folder
from taichi_dem.analysis import INDEX_COLUMNS
from taichi_dem.cli import main
from taichi_dem.io.liggghts import write_dump
from taichi_dem.io.run_folder import read_csv


def assert_same_table(a, b):
    assert list(a) == list(b) == INDEX_COLUMNS
    for col in INDEX_COLUMNS:
        np.testing.assert_allclose(a[col], b[col], rtol=1e-9, atol=1e-15, equal_nan=True, err_msg=col)


@pytest.fixture(scope="module")
def series():
    return swelling_series()


def test_run_folder_and_liggghts_dumps_give_the_same_table(tmp_path, series, capsys):
    run = write_run_folder(tmp_path / "run", series)
    assert main(["analyze", str(run)]) == 0
    assert f"wrote 4 rows (t = 0 to 1.5 s) to {run / 'indices.csv'}" in capsys.readouterr().out
    from_run = read_csv(run / "indices.csv")

    write_dumps(tmp_path / "post", series, dt=4e-4, t0_step=50000)
    out = tmp_path / "from_dumps.csv"
    assert main(["analyze", "--format", "liggghts", str(tmp_path / "post" / "dump*.liggghts"),
                 "--species", "1=fine,2=coarse", "--dt", "4e-4", "--t0-step", "50000",
                 "--cell-size", "0.0012", "--out", str(out)]) == 0
    from_dumps = read_csv(out)
    assert_same_table(from_run, from_dumps)

    # the values are the bed's: t, D_p of the known fine shift, positive cell counts
    assert from_run["t"].tolist() == [0.0, 0.5, 1.0, 1.5]
    assert from_run["M1_cells"].min() > 0
    assert math.isnan(from_run["vbar_p"][0]) and np.isfinite(from_run["vbar_p"][1:]).all()
    assert (from_run["D_p"][1:] < 0).all()

    # no mass column: masses from --density and the radius
    write_dumps(tmp_path / "nomass", series, with_mass=False, multi=True)
    out2 = tmp_path / "nomass.csv"
    assert main(["analyze", str(tmp_path / "nomass" / "dump_all.liggghts"), "--species", "1=fine,2=coarse",
                 "--dt", "4e-4", "--t0-step", "50000", "--cell-size", "0.0012", "--density", "1600",
                 "--out", str(out2)]) == 0  # format detected from 'ITEM:'
    assert_same_table(from_run, read_csv(out2))


def test_bare_pvd_needs_species_and_matches_the_run(tmp_path, series):
    run = write_run_folder(tmp_path / "run", series)
    assert main(["analyze", str(run / "particles.pvd"), "--out", str(tmp_path / "a.csv")]) == 0
    assert_same_table(read_csv(tmp_path / "a.csv"), read_csv(write_and_analyze(run)))
    (run / "run.json").unlink()
    assert main(["analyze", str(run / "particles.pvd")]) == 2
    box = ",".join(map(str, BOX[0] + BOX[1]))
    assert main(["analyze", str(run / "particles.pvd"), "--species", "1=fine,2=coarse",
                 "--cell-size", "0.0012", "--box", box, "--out", str(tmp_path / "b.csv")]) == 0
    assert_same_table(read_csv(tmp_path / "a.csv"), read_csv(tmp_path / "b.csv"))


def write_and_analyze(run):
    assert main(["analyze", str(run)]) == 0
    return run / "indices.csv"


def test_cube_cells_option(tmp_path, series):
    run = write_run_folder(tmp_path / "run", series)
    out = tmp_path / "cubes.csv"
    assert main(["analyze", str(run), "--cells", "cube", "--cell-size", "0.006", "--out", str(out)]) == 0
    table = read_csv(out)
    slabs = read_csv(write_and_analyze(run))
    assert (table["M1_cells"] != slabs["M1_cells"]).any()
    np.testing.assert_array_equal(table["S"], slabs["S"])


def errors(capsys, argv):
    assert main(argv) == 2
    return capsys.readouterr().err


def test_user_mistakes_are_clear(tmp_path, series, capsys):
    run = write_run_folder(tmp_path / "run", series)
    write_dumps(tmp_path / "post", series)
    dumps = str(tmp_path / "post" / "dump*.liggghts")
    err = errors(capsys, ["analyze", str(tmp_path)])
    assert f"{tmp_path} is not a taichi_dem run folder: it has no run.json" in err
    err = errors(capsys, ["analyze", "--format", "liggghts", dumps, "--species", "1=fine,3=coarse", "--dt", "4e-4"])
    assert "atom type 2 appears but --species maps only type 1, 3; add e.g. 2=NAME" in err
    assert "dump48750.liggghts, timestep 48750" in err
    err = errors(capsys, ["analyze", "--format", "liggghts", dumps, "--species", "1=fine", "--dt", "4e-4"])
    assert "the coarse species 'coarse' is not one of the species ['fine']" in err
    err = errors(capsys, ["analyze", "--format", "liggghts", dumps, "--species", "1=small,2=big", "--dt", "1"])
    assert "the fine species 'fine' is not one of the species ['small', 'big']" in err
    err = errors(capsys, ["analyze", "--format", "liggghts", dumps, "--species", "1=fine,2=coarse"])
    assert "need --dt" in err
    err = errors(capsys, ["analyze", "--format", "liggghts", dumps, "--species", "one=fine", "--dt", "1"])
    assert "TYPE=NAME" in err
    bad = tmp_path / "bad.liggghts"
    write_dump(bad, [{"timestep": 0, "box": BOX, "columns": {"id": [1], "type": [1], "x": [0.0],
                                                           "y": [0.0], "z": [0.0]}}])
    err = errors(capsys, ["analyze", str(bad), "--species", "1=fine,2=coarse", "--dt", "1"])
    assert f"{bad}, timestep 0: the dump has no column radius" in err
    empty = tmp_path / "empty.liggghts"
    empty.write_text("")
    err = errors(capsys, ["analyze", "--format", "liggghts", str(empty), "--species", "1=fine,2=coarse",
                          "--dt", "1"])
    assert f"{empty} is empty" in err
    err = errors(capsys, ["analyze", str(run), "--cell-size", "-1"])
    assert "argument --cell-size: '-1' is not a finite number above 0" in err
    err = errors(capsys, ["analyze", str(tmp_path / "missing")])
    assert "missing does not exist" in err
    err = errors(capsys, ["compare", str(tmp_path / "post")])
    assert "is not a taichi_dem run folder" in err
    err = errors(capsys, ["compare", str(run)])
    assert f"{run} has no indices.csv; compute it with 'taichi-dem analyze {run}'" in err


def test_compare_prints_changes_and_p_values(tmp_path, capsys):
    runs = []
    for k, seed in enumerate((4, 5, 6)):
        s = swelling_series(times=tuple(np.linspace(0, 4, 9)), seed=seed)
        if k == 2:  # a bed whose fines rise instead of sinking
            for t, snap in s:
                snap["x"][snap["species"] == 0, 2] += 0.0008 * max(t, 0.0)
        run = write_run_folder(tmp_path / f"run{k}", s)
        write_and_analyze(run)
        runs.append(run)
    capsys.readouterr()
    assert main(["compare", *map(str, runs), "--labels", "A,A,B", "--out", str(tmp_path / "cmp.csv")]) == 0
    out = capsys.readouterr().out
    assert "student_p" in out and "welch_p" in out and "Replicates" in out
    table = read_csv(tmp_path / "cmp.csv")
    first = read_csv(runs[0] / "indices.csv")
    assert table["S_0"][0] == pytest.approx(first["S"][0])
    assert table["S_change_pct"][0] == pytest.approx(abs(first["S"][-1] - first["S"][0]) / first["S"][0] * 100)
    half = first["t"] >= 2.0
    assert table["vbar_p_mean"][0] == pytest.approx(np.mean(first["vbar_p"][half]))
    assert table["vbar_p_count"][0] == 5
    assert table["vbar_p_mean"][2] > 0 > table["vbar_p_mean"][0]
    # the pair A (sinking fines) / B (rising fines) differs clearly
    assert table["run"] == ["A#1", "A#2", "B"]
    line = [l for l in out.splitlines() if l.startswith("A#1 ") and " B " in l][0]
    assert float(line.split()[-2]) < 1e-3
    assert "A#2" in out and "vbar_p_mean     2" in out


def test_compare_plot_calls_the_renderer_or_says_it_is_unavailable(tmp_path, series, capsys, monkeypatch):
    run = write_run_folder(tmp_path / "run", series)
    write_and_analyze(run)
    calls = []
    fake = types.ModuleType("taichi_dem.render.plots")

    def plot_comparison(run_folders, labels, out_dir):
        calls.append((run_folders, labels, out_dir))
        return [out_dir / "S.png"]

    fake.plot_comparison = plot_comparison
    monkeypatch.setitem(sys.modules, "taichi_dem.render.plots", fake)
    assert main(["compare", str(run), "--plot", str(tmp_path / "plots")]) == 0
    assert calls == [([run], ["run"], tmp_path / "plots")]
    monkeypatch.setitem(sys.modules, "taichi_dem.render.plots", None)
    err = errors(capsys, ["compare", str(run), "--plot", str(tmp_path / "plots")])
    assert "plotting is unavailable" in err


def test_compare_plot_with_the_real_renderer(tmp_path, series, capsys):
    pytest.importorskip("taichi_dem.render.plots")
    run = write_run_folder(tmp_path / "run", series)
    write_and_analyze(run)
    assert main(["compare", str(run), "--plot", str(tmp_path / "plots")]) == 0
    written = [l.split()[-1] for l in capsys.readouterr().out.splitlines() if l.startswith("wrote ")
               and l.endswith(".png")]
    assert written and all((tmp_path / "plots").joinpath(p.split("/")[-1]).is_file() for p in written)


def test_runs_without_soaking_frames_or_indices_columns(tmp_path, series, capsys):
    prep_only = write_run_folder(tmp_path / "prep", series[:1])
    err = errors(capsys, ["analyze", str(prep_only)])
    assert "lists no frame at t >= 0" in err
    bare = write_run_folder(tmp_path / "bare", series)
    (bare / "particles.pvd").unlink()
    err = errors(capsys, ["analyze", str(bare)])
    assert "has no particles.pvd" in err
    (bare / "indices.csv").write_text("t,S\n0,1\n")
    err = errors(capsys, ["compare", str(bare)])
    assert "indices.csv lacks the column M1, M2, vbar_p" in err


def test_engine_contact_list_gives_the_same_row_as_the_k_d_tree(series):
    from analysis_beds import meta
    from taichi_dem.analysis import IndexTracker, find_contacts

    t, snap = series[2]
    a = IndexTracker.from_meta(meta(cell_size=0.0012)).add(t, snap["x"], snap["radius"], snap["mass"], snap["species"])
    pairs = find_contacts(snap["x"], snap["radius"])[:, ::-1]  # reversed order, as an engine might
    b = IndexTracker.from_meta(meta(cell_size=0.0012)).add(t, snap["x"], snap["radius"], snap["mass"],
                                                           snap["species"], contacts=pairs)
    assert a == b
