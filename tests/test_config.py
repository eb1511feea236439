"""Case files: schema, defaults, overrides, and every class of bad input."""
import copy
from pathlib import Path

import pytest

import taichi_dem
from builders import generated_case
from taichi_dem.config import load_case, Material
from taichi_dem.physics import rayleigh_time
from taichi_dem.errors import CaseError

CASES = Path(__file__).resolve().parents[1] / "cases"


def test_study_case_loads_with_the_study_time_step():
    case = load_case(CASES / "mixed_sr2.toml")
    assert case.name == "mixed_sr2"
    assert case.particle_count() == 2247
    # 20% of the Rayleigh time of the 2 mm sphere: the study's 4.0e-4 s.
    assert case.time_step() == pytest.approx(4.06e-4, rel=0.01)
    assert case.species[0].radius_at(20.0) / case.species[0].radius == pytest.approx(2.45, rel=0.01)


def test_rayleigh_time_formula():
    sap = Material(youngs_modulus=5e4, poisson_ratio=0.5, density=1600)
    assert rayleigh_time(2e-4, sap) == pytest.approx(2.03e-4, rel=0.01)


def test_dict_and_file_give_the_same_case(tmp_path):
    import tomli_w

    data = generated_case()
    path = tmp_path / "tiny.toml"
    path.write_text(tomli_w.dumps(data))
    assert load_case(path).to_dict() == load_case(data).to_dict()


def test_resolved_case_round_trips(tmp_path):
    import tomli_w

    case = load_case(CASES / "mixed_sr2.toml")
    path = tmp_path / "resolved.toml"
    path.write_text(tomli_w.dumps(case.to_dict()))
    assert load_case(path).to_dict() == case.to_dict()


def test_overrides_by_dotted_key_and_species_name():
    case = load_case(CASES / "mixed_sr2.toml", overrides=["time.soak=2", "species.fine.count=100",
                                                          "species.1.radius=3e-3", "contact.tangential=increment"])
    assert case.time.soak == 2.0
    assert case.species[0].count == 100
    assert case.species[1].radius == 3e-3
    assert case.contact.tangential == "increment"


def broken(mutate):
    data = generated_case()
    mutate(data)
    return data


BAD = [
    ("unknown top key", lambda d: d.update(colour="red"), "unknown key 'colour'"),
    ("unknown nested key", lambda d: d["time"].update(stepsize=1), "unknown key 'time.stepsize'"),
    ("wrong type", lambda d: d["species"][0].update(radius="big"), "species[0].radius: expected a number"),
    ("negative radius", lambda d: d["species"][0].update(radius=-1e-3), "species[0].radius = -0.001 is not valid"),
    ("zero radius", lambda d: d["species"][0].update(radius=0.0), "species[0].radius = 0.0 is not valid"),
    ("negative count", lambda d: d["species"][1].update(count=-3), "species[1].count = -3"),
    ("zero modulus", lambda d: d["materials"]["sap"].update(youngs_modulus=0), "materials.sap.youngs_modulus"),
    ("poisson", lambda d: d["materials"]["sap"].update(poisson_ratio=0.7), "Poisson ratio in (-1, 0.5]"),
    ("restitution", lambda d: d["materials"]["sap"].update(restitution=0.0), "restitution coefficient in [1e-4, 1]"),
    ("missing material", lambda d: d["species"][0].update(material="steel"), "'steel' is not a material"),
    ("inverted box", lambda d: d["box"].update(upper=[0.03, -0.03, 0.2]), "upper.y must exceed lower.y"),
    ("box list length", lambda d: d["box"].update(upper=[0.03, 0.03]), "box.upper: expected a list of 3 values"),
    ("bad wall", lambda d: d["box"].update(walls=["top"]), "'top' is not one of"),
    ("bed too big", lambda d: d["species"][0].update(count=10 ** 6), "cannot fit"),
    ("sphere too big", lambda d: d["species"][1].update(radius=0.02), "does not fit in the box"),
    ("dt above bound", lambda d: d["time"].update(step=1e-2), "x the Rayleigh time"),
    ("dt negative", lambda d: d["time"].update(step=-1e-4), "time.step"),
    ("dt word", lambda d: d["time"].update(step="fast"), "time.step"),
    ("layer order", lambda d: d["preparation"].update(method="layered", order=["fine"]), "preparation.order"),
    ("preparation", lambda d: d["preparation"].update(method="poured"), "'poured' is not one of mixed, layered, explicit"),
    ("mass rule", lambda d: d["species"][0]["swelling"].update(mass_rule="heavy"), "constant_density"),
    ("duplicate species", lambda d: d["species"][1].update(name="fine"), "names must be unique"),
    ("no species", lambda d: d.update(species=[]), "at least one [[species]]"),
    ("bool as number", lambda d: d["time"].update(soak=True), "time.soak: expected a number"),
]


@pytest.mark.parametrize("label,mutate,message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_the_key_and_what_is_valid(label, mutate, message):
    with pytest.raises(CaseError) as info:
        load_case(broken(mutate))
    assert message in str(info.value)


def test_dt_above_bound_message_suggests_auto():
    with pytest.raises(CaseError, match='use time.step = "auto"'):
        load_case(broken(lambda d: d["time"].update(step=1e-2)))


def test_explicit_particles_from_csv(tmp_path):
    data = generated_case()
    (tmp_path / "bed.csv").write_text("x,y,z,vx,vy,vz,species\n0.01,0.01,0.01,0,0,-1,fine\n0.02,0.02,0.02,0,0,0,coarse\n")
    data["preparation"] = {"method": "explicit", "file": "bed.csv"}
    import tomli_w

    (tmp_path / "c.toml").write_text(tomli_w.dumps(data))
    case = load_case(tmp_path / "c.toml")
    assert len(case.preparation.particles) == 2
    assert case.preparation.particles[0].v == (0.0, 0.0, -1.0)
    assert case.preparation.particles[1].species == "coarse"


def test_csv_missing_column_is_an_error(tmp_path):
    data = generated_case()
    (tmp_path / "bed.csv").write_text("x,y,species\n0,0,fine\n")
    data["preparation"] = {"method": "explicit", "file": str(tmp_path / "bed.csv")}
    with pytest.raises(CaseError, match="lacks column"):
        load_case(data)


def test_explicit_particle_of_unknown_species():
    data = generated_case()
    data["preparation"] = {"method": "explicit", "particles": [{"species": "dust", "x": [0.01, 0.01, 0.01]}]}
    with pytest.raises(CaseError, match="'dust' is not a species"):
        load_case(data)


def test_malformed_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[box\nlower = 1")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_case(path)


def test_set_without_equals_sign():
    with pytest.raises(CaseError, match="expected KEY=VALUE"):
        load_case(generated_case(), overrides=["time.soak"])
