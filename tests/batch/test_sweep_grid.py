"""Sweep grids: value splitting, the Cartesian product, folder names, the checks, and
the summary's arithmetic on hand-made run folders (no simulation)."""
import math

import numpy as np
import pytest

from taichi_dem.batch import sweep
from taichi_dem.batch.runs import safe_name
from taichi_dem.errors import UserError

CASE = "cases/demo.toml"


def test_values_split_at_top_level_commas_only():
    assert sweep.split_values("3e-3, 4e-3") == ["3e-3", "4e-3"]
    assert sweep.split_values("[0.1,0.1,1],[0.2,0.2,1]") == ["[0.1,0.1,1]", "[0.2,0.2,1]"]
    assert sweep.split_values('"a,b",c') == ['"a,b"', "c"]
    g = sweep.parse_grid("species.coarse.radius=3e-3,4e-3")
    assert g.key == "species.coarse.radius" and g.values == ("3e-3", "4e-3")


@pytest.mark.parametrize("text, message", [
    ("species.coarse.radius", "KEY=V1,V2"),
    ("=1,2", "KEY=V1,V2"),
    ("time.soak=1,,2", "empty value"),
    ("time.soak=1,1", "given twice"),
    ("seed=1,2", "--seeds"),
])
def test_bad_grids_are_refused(text, message):
    with pytest.raises(UserError, match=message):
        sweep.parse_grid(text)


def test_product_order_and_folder_names():
    grids = [sweep.parse_grid("time.soak=0.5,1"), sweep.parse_grid("box.upper=[0.03,0.03,0.3],[0.04,0.04,0.3]")]
    points = sweep.grid_points(grids)
    assert [p.pairs for p in points] == [
        (("time.soak", "0.5"), ("box.upper", "[0.03,0.03,0.3]")),
        (("time.soak", "0.5"), ("box.upper", "[0.04,0.04,0.3]")),
        (("time.soak", "1"), ("box.upper", "[0.03,0.03,0.3]")),
        (("time.soak", "1"), ("box.upper", "[0.04,0.04,0.3]"))]
    assert points[0].name == "time.soak=0.5__box.upper=_0.03_0.03_0.3_"
    assert all(safe_name(p.name) == p.name for p in points)
    assert points[0].overrides == ("time.soak=0.5", "box.upper=[0.03,0.03,0.3]")
    assert sweep.grid_points([]) [0].name == "base"
    long = sweep.point_name([("description", "x" * 300)])
    assert len(long) == sweep.MAX_NAME and long != sweep.point_name([("description", "x" * 299)])


def test_values_that_differ_only_in_unsafe_characters_clash():
    with pytest.raises(UserError, match="same folder name"):
        sweep.grid_points([sweep.parse_grid('description="a b","a/b"')])


def test_sweep_runs_cover_points_times_seeds(tmp_path):
    runs = sweep.sweep_runs(CASE, [sweep.parse_grid("species.coarse.radius=3e-3,4e-3")], 2, ["time.soak=0.5"],
                            tmp_path)
    assert [r.key for r in runs] == ["species.coarse.radius=3e-3/seed1", "species.coarse.radius=3e-3/seed2",
                                     "species.coarse.radius=4e-3/seed1", "species.coarse.radius=4e-3/seed2"]
    assert runs[3].overrides == ("time.soak=0.5", "species.coarse.radius=4e-3", "seed=2")
    assert runs[3].folder == tmp_path / "species.coarse.radius=4e-3" / "seed2"
    case = runs[3].expected_case()
    assert case["seed"] == 2 and case["time"]["soak"] == 0.5
    assert next(s for s in case["species"] if s["name"] == "coarse")["radius"] == 4e-3


@pytest.mark.parametrize("grids, sets, seeds, message", [
    (["time.soak=1,2", "time.soak=3"], [], 1, "more than once"),
    (["time.soak=1,2"], ["time.soak=3"], 1, "both a --grid and a --set"),
    ([], ["seed=4"], 1, "--seeds"),
    (["time.soak=1"], [], 0, "--seeds must be"),
    (["species.coarse.radius=-1"], [], 1, "grid point species.coarse.radius=-1"),
])
def test_bad_sweeps_stop_before_running(tmp_path, grids, sets, seeds, message):
    with pytest.raises(UserError, match=message):
        sweep.sweep_runs(CASE, [sweep.parse_grid(g) for g in grids], seeds, sets, tmp_path)


def _fake_run(folder, s_values, vbar):
    folder.mkdir(parents=True)
    (folder / "run.json").write_text('{"format": "taichi_dem-run", "version": 1, "status": "complete"}')
    t = [0.0, 1.0, 2.0, 3.0]
    rows = ["t,S,M1,M2,vbar_p,bed_height"]
    for k, tk in enumerate(t):
        rows.append(f"{tk},{s_values[k]},0.9,0.8,{'nan' if k == 0 else vbar},{0.01 + 0.001 * k}")
    (folder / "indices.csv").write_text("\n".join(rows) + "\n")


def test_summary_is_the_mean_and_std_of_each_runs_values(tmp_path):
    grids = [sweep.parse_grid("time.soak=0.5,1")]
    runs = sweep.sweep_runs(CASE, grids, 2, [], tmp_path)
    finals = {}
    for k, run in enumerate(runs):
        s = [0.5, 0.55, 0.6, 0.6 + 0.01 * k]
        _fake_run(run.folder, s, -0.1 * (k + 1))
        finals[run.key] = s[-1]
    complete = {r.key for r in runs[:3]}  # the last run did not finish
    summaries, quantities = sweep.summarise(sweep.grid_points(grids), runs, complete)
    assert quantities[:3] == ["S_0", "S_end", "S_change_pct"] and "bed_height_end" in quantities
    first, second = summaries
    assert first.seeds == [1, 2] and second.seeds == [1]
    ends = [finals["time.soak=0.5/seed1"], finals["time.soak=0.5/seed2"]]
    assert first.mean("S_end") == pytest.approx(np.mean(ends))
    assert first.std("S_end") == pytest.approx(np.std(ends, ddof=1))
    assert first.mean("vbar_p_mean") == pytest.approx(-0.15)
    assert second.mean("bed_height_end") == pytest.approx(0.013) and math.isnan(second.std("S_end"))
    paths = sweep.write_summaries(tmp_path, grids, summaries, quantities)
    per_run, per_point = (p.read_text().splitlines() for p in paths)
    assert len(per_run) == 4 and per_run[0].startswith("point,time.soak,seed,folder,S_0,")
    assert len(per_point) == 3 and per_point[1].startswith("time.soak=0.5,0.5,2,")
    text = sweep.format_summary(summaries, quantities)
    assert "[1] time.soak=0.5: 2 seed(s) complete" in text and "[2] time.soak=1: 1 seed(s) complete" in text
    s_end = next(line for line in text.splitlines() if line.startswith("S_end "))
    assert f"{np.mean(ends):.4g} ± {np.std(ends, ddof=1):.2g}" in s_end
