"""The case files of cases/ against the study's table (SPEC.md section 2) and against
what taichi_dem/study/matrix.py derives."""
import math
import tomllib
from pathlib import Path

import pytest

import taichi_dem
from taichi_dem.study import matrix

CASES = Path(__file__).resolve().parents[2] / "cases"

# The study's table (SPEC.md section 2, group 3), typed in as the study gives it.
STUDY_TABLE = {  # SR: (r_c, fine, coarse, total)
    1.5: (3.0e-3, 1997, 592, 2589),
    2.0: (4.0e-3, 1997, 250, 2247),
    3.0: (6.0e-3, 1997, 74, 2071),
    4.0: (8.0e-3, 1997, 32, 2029),
}
EXPECTED_NAMES = {
    "scale_small_n500", "scale_small_n1000", "scale_small_n3000",
    "scale_scaled_n500", "scale_scaled_n1000", "scale_scaled_n3000",
    "cross_n1000", "cross_n2000", "cross_n3000",
    "mixed_sr1.5", "mixed_sr2", "mixed_sr2.5", "mixed_sr3", "mixed_sr3.5", "mixed_sr4",
    "kinetics_k0.001", "kinetics_k0.003", "kinetics_k0.006",
    "layered_sr2", "layered_sr3", "layered_sr4",
}


def by_name():
    return {s.name: s for s in matrix.study_cases()}


def test_matrix_has_every_case_of_the_study_in_its_group():
    specs = by_name()
    assert set(specs) == EXPECTED_NAMES
    groups = matrix.cases_by_group()
    assert [len(groups[g]) for g in matrix.GROUP_NAMES] == [6, 3, 6, 3, 3]


@pytest.mark.parametrize("sr", sorted(STUDY_TABLE))
def test_size_ratio_counts_equal_the_study_table(sr):
    r_c, n_f, n_c, total = STUDY_TABLE[sr]
    specs = by_name()
    name = f"{sr:g}"
    for case_name in [f"mixed_sr{name}"] + ([f"layered_sr{name}"] if sr in (2.0, 3.0, 4.0) else []):
        case = taichi_dem.load_case(CASES / f"{case_name}.toml")
        fine, coarse = case.species[case.species_index("fine")], case.species[case.species_index("coarse")]
        assert (fine.count, coarse.count, case.particle_count()) == (n_f, n_c, total), case_name
        assert fine.radius == pytest.approx(2.0e-3) and coarse.radius == pytest.approx(r_c)
        assert case.box.upper == (0.1, 0.1, 1.0)
        assert specs[case_name].counts == {"fine": n_f, "coarse": n_c}


def test_coarse_count_rule_is_ceil_and_round_misses_sr4():
    # round(1997 / 64) = 31, the study's table says 32: the table follows ceil.
    assert round(1997 / 4.0 ** 3) == 31
    assert [matrix.coarse_count_equal_volume(1997, sr) for sr in (1.5, 2, 2.5, 3, 3.5, 4)] == [592, 250, 128, 74, 47, 32]


def test_fine_count_gives_the_study_bed_height():
    h0 = matrix.bed_height([(1997, 2e-3), (250, 4e-3)], 0.1 * 0.1)
    assert h0 == pytest.approx(2.23e-2, rel=0.005)


def test_scale_and_cross_section_geometry():
    specs = by_name()
    for system, box, r_f, dt in (("small", (0.01, 0.01, 0.1), 2e-4, 4e-5), ("scaled", (0.1, 0.1, 1.0), 2e-3, 4e-4)):
        for total in (500, 1000, 3000):
            case = taichi_dem.load_case(CASES / f"scale_{system}_n{total}.toml")
            assert case.particle_count() == total
            assert case.box.upper == box
            fine, coarse = case.species
            assert (fine.radius, coarse.radius) == pytest.approx((r_f, 1.5 * r_f))
            assert case.time.step == pytest.approx(dt)
            # 50/50 by solid volume within one coarse sphere
            assert abs(fine.count * fine.radius ** 3 - coarse.count * coarse.radius ** 3) <= coarse.radius ** 3
    for total in (1000, 2000, 3000):
        case = taichi_dem.load_case(CASES / f"cross_n{total}.toml")
        fine, coarse = case.species
        solid = sum(s.count * 4 / 3 * math.pi * s.radius ** 3 for s in case.species)
        side_x, side_y, height = case.box.size
        assert side_x == side_y
        assert solid / (0.6 * side_x * side_y) == pytest.approx(0.02, rel=0.005)  # H0 = 0.02 m
        assert case.particle_count() == total and height == 1.0
    assert [by_name()[f"cross_n{n}"].box_upper[0] for n in (1000, 2000, 3000)] == [0.0657, 0.0928, 0.1137]


def test_kinetics_and_layered_settings():
    for k in (0.001, 0.003, 0.006):
        case = taichi_dem.load_case(CASES / f"kinetics_k{k:g}.toml")
        assert all(s.swelling.rate == k for s in case.species)
        assert [s.count for s in case.species] == [1997, 250]
    for sr in (2, 3, 4):
        case = taichi_dem.load_case(CASES / f"layered_sr{sr}.toml")
        assert case.preparation.method == "layered" and case.preparation.order == ("coarse", "fine")


def test_boxes_hold_the_swollen_beds():
    matrix.check_box_heights()
    k6 = by_name()["kinetics_k0.006"]
    assert matrix.swollen_bed_height(k6) < k6.box_upper[2]


@pytest.mark.parametrize("spec", matrix.study_cases(), ids=lambda s: s.name)
def test_case_file_loads_and_equals_the_derived_case(spec):
    path = CASES / spec.file_name
    from_file = taichi_dem.load_case(path).to_dict()
    assert from_file == taichi_dem.load_case(spec.data).to_dict()
    if spec.file_name not in matrix.REFERENCE_FILES:
        assert path.read_text() == matrix.to_toml(spec), f"regenerate: python -m taichi_dem.study.matrix --write cases/"
        assert path.read_text().startswith("# "), "a comment header says what the case is"


def test_reference_case_materials_are_the_matrix_materials():
    data = tomllib.loads((CASES / "mixed_sr2.toml").read_text())
    assert data["materials"] == matrix.MATERIALS


def test_quick_overrides_keep_the_bed_height(tmp_path):
    spec = by_name()["mixed_sr2"]
    quick = matrix.QuickSettings(count_divisor=4, soak=5)
    case = taichi_dem.load_case(CASES / spec.file_name, overrides=quick.overrides(spec))
    assert [s.count for s in case.species] == [499, 62]
    assert case.box.upper == pytest.approx((0.05, 0.05, 1.0))
    assert case.time.soak == 5
    h = matrix.bed_height([(s.count, s.radius) for s in case.species], 0.05 * 0.05)
    assert h == pytest.approx(spec.derived["bed_height"], rel=0.01)


def test_write_cases_leaves_the_reference_file_alone(tmp_path):
    (tmp_path / "mixed_sr2.toml").write_text("# hand-written\n")
    written = matrix.write_cases(tmp_path)
    assert (tmp_path / "mixed_sr2.toml").read_text() == "# hand-written\n"
    assert len(written) == len(EXPECTED_NAMES) - 1


def test_a_case_that_shares_another_case_s_runs_is_the_same_simulation():
    """A study runs kinetics_k0.003 as mixed_sr2 (CaseSpec.same_run_as): their files
    give the same case in everything but name and description."""
    import dataclasses

    shared = [s for s in matrix.study_cases() if s.same_run_as]
    assert [(s.name, s.same_run_as) for s in shared] == [("kinetics_k0.003", "mixed_sr2")]
    # the rate is the one thing the kinetics group varies; the shared case has the default
    rates = {s.name: s.parameter for s in matrix.cases_by_group()["kinetics"]}
    for spec in shared:
        case = taichi_dem.load_case(CASES / spec.file_name)
        target = taichi_dem.load_case(CASES / f"{spec.same_run_as}.toml")
        assert case != target
        assert dataclasses.replace(case, name=target.name, description=target.description, source=target.source) == target
        assert rates[spec.name] == matrix.DEFAULT_RATE
