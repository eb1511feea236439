import math

import numpy as np
import pytest

from analysis_beds import lattice, meta, sphere_mass
from taichi_dem.analysis import INDEX_COLUMNS, IndexTracker
from taichi_dem.errors import UserError
from taichi_dem.io.run_folder import CsvLog, read_csv


def mixed_bed(seed=1):
    rng = np.random.default_rng(seed)
    x = lattice(10, 10, 12, 0.0019)
    r = np.full(len(x), 0.001)
    s = rng.integers(0, 2, len(x))
    return x, r, sphere_mass(r), s


def test_columns_reference_and_preparation_frames():
    tracker = IndexTracker.from_meta(meta(cell_size=0.0019, box=((0, 0, 0), (0.019, 0.019, 1.0))))
    x, r, m, s = mixed_bed()
    assert tracker.add(-1.0, x + 5, r, m, s) is None  # preparation: skipped
    row0 = tracker.add(0.0, x, r, m, s)
    assert list(row0) == INDEX_COLUMNS == tracker.columns
    assert row0["t"] == 0.0 and row0["D_p"] == 0.0 and math.isnan(row0["vbar_p"])
    assert row0["M1_cells"] == row0["M2_cells"] == 12
    assert row0["sphere_count"] == 1200
    assert row0["S"] == pytest.approx(2 / 3, abs=0.05)
    assert row0["C_ff"] + row0["C_fc"] + row0["C_cc"] == 9 * 10 * 12 * 2 + 10 * 10 * 11  # lattice neighbours
    # the bed rises 0.004 m, fines sink 0.001 m more
    x1 = x.copy()
    x1[:, 2] += 0.004
    x1[s == 0, 2] -= 0.001
    row = tracker.add(2.0, x1, r, m, s)
    assert row["D_p"] == pytest.approx(-0.001, abs=1e-15)
    assert row["v_p"] == pytest.approx(-0.0005, abs=1e-14)
    assert row["bed_height"] - row0["bed_height"] == pytest.approx(0.004, abs=1e-12)
    assert row["vbar_p"] == pytest.approx(-0.25)


def test_contact_list_from_the_engine_is_used():
    tracker = IndexTracker.from_meta(meta(cell_size=0.0019))
    x, r, m, s = mixed_bed()
    row = tracker.add(0.0, x, r, m, s, contacts=np.array([[0, 1], [1, 2]]))
    assert row["C_ff"] + row["C_fc"] + row["C_cc"] == 2


def test_three_species_add_centre_columns_and_csv_round_trip(tmp_path):
    tracker = IndexTracker.from_meta(meta(species_names=("small", "large", "inert"), fine="small",
                                          coarse="large", cell_size=0.0019))
    assert tracker.columns == INDEX_COLUMNS + ["cm_small", "cm_large", "cm_inert"]
    tracker = IndexTracker.from_meta(meta(species_names=("fine", "coarse", "inert"), cell_size=0.0019))
    assert tracker.columns == INDEX_COLUMNS + ["cm_inert"]  # cm_fine, cm_coarse already there
    x, r, m, _ = mixed_bed()
    s = np.arange(len(x)) % 3
    s[x[:, 2] > 0.015] = 2
    log = CsvLog(tmp_path / "indices.csv", columns=tracker.columns)
    row = tracker.add(0.0, x, r, m, s)
    log.append(row)
    log.close()
    assert row["cm_inert"] == pytest.approx(np.average(x[s == 2, 2], weights=m[s == 2]))
    table = read_csv(tmp_path / "indices.csv")
    assert list(table) == tracker.columns
    assert table["M2"][0] == pytest.approx(row["M2"])


def test_bad_meta_is_a_user_error():
    with pytest.raises(UserError, match="fine species 'sand'"):
        IndexTracker.from_meta(meta(fine="sand"))
    bad = meta()
    del bad["species"]
    with pytest.raises(UserError, match="run.json lacks 'species'"):
        IndexTracker.from_meta(bad)
    with pytest.raises(UserError, match="positive length"):
        IndexTracker.from_meta(meta(cell_size=-1.0))
