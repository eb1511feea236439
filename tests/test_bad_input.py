"""No traceback on any input (issue 12, item 5): every bad case file, particle CSV,
LIGGGHTS dump and run folder is a UserError, never another exception.

Regression cases for each traceback and accepted nonsense the fuzzing of issue 12
found, then property-based tests (hypothesis) that mutate valid inputs: bounded
examples in the default run, a longer fuzz marked ``slow``.  Nothing here builds an
engine: loading and reading need no Taichi.
"""
import copy
import dataclasses
import json
import math

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from builders import explicit_case, generated_case, sphere
from taichi_dem import config
from taichi_dem.config import MAX_OUTPUT_COUNT, estimate_work, load_case
from taichi_dem.errors import CaseError, UserError
from taichi_dem.io.liggghts import read_dump
from taichi_dem.io.run_folder import RunFolder

# ---------------------------------------------------------------- case files


def _refused(data, *fragments):
    with pytest.raises(CaseError) as info:
        load_case(data)
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def _mutated(mutate, base=None):
    data = copy.deepcopy(base or generated_case())
    mutate(data)
    return data


def test_non_utf8_toml_is_refused_with_the_byte(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(tomli_w.dumps(generated_case()).encode() + b'description = "caf\xe9"\n')
    with pytest.raises(CaseError, match=r"latin\.toml is not UTF-8 text \(byte 0xe9"):
        load_case(path)


def test_unreadable_case_file_is_a_case_error(tmp_path):
    folder = tmp_path / "a.toml"
    folder.mkdir()
    with pytest.raises(CaseError, match="does not exist"):
        load_case(folder)


def test_negative_seed_is_refused():
    _refused(_mutated(lambda d: d.update(seed=-1)), "seed = -1 is not valid", "[0, 2^63 - 1]")


EXTREMES = [
    ("youngs huge", lambda d: d["materials"]["sap"].update(youngs_modulus=1e308), "materials.sap.youngs_modulus", "[1e-3, 1e13] Pa"),
    ("youngs tiny", lambda d: d["materials"]["sap"].update(youngs_modulus=1e-308), "materials.sap.youngs_modulus", "[1e-3, 1e13] Pa"),
    ("density huge", lambda d: d["materials"]["sap"].update(density=1e308), "materials.sap.density", "[1e-3, 1e5]"),
    ("density tiny", lambda d: d["materials"]["sap"].update(density=1e-308), "materials.sap.density", "[1e-3, 1e5]"),
    ("restitution tiny", lambda d: d["materials"]["sap"].update(restitution=1e-308), "materials.sap.restitution", "[1e-4, 1]"),
    ("radius huge", lambda d: d["species"][0].update(radius=1e308), "species[0].radius", "[1e-7, 1e3] m"),
    ("radius tiny", lambda d: d["species"][0].update(radius=1e-308), "species[0].radius", "[1e-7, 1e3] m"),
    ("skin huge", lambda d: d.update(contact={"skin_fraction": 1e308}), "contact.skin_fraction", "[1e-3, 10]"),
    ("skin tiny", lambda d: d.update(contact={"skin_fraction": 1e-308}), "contact.skin_fraction", "[1e-3, 10]"),
    ("diameter ratio", lambda d: d["species"][0]["swelling"].update(diameter_ratio=1e308), "diameter_ratio", "[0.1, 100]"),
    ("soak", lambda d: d["time"].update(soak=1e12), "time.soak", "[0, 1e9] s"),
    ("gravity", lambda d: d.update(gravity=[0, 0, -1e308]), "gravity", "1e4 m/s^2"),
    ("friction", lambda d: d["materials"]["sap"].update(friction=1e308), "materials.sap.friction", "[0, 10]"),
    ("box", lambda d: d["box"].update(upper=[1e308, 1e308, 1e308]), "box.upper", "1e6 m"),
    ("steps per launch", lambda d: d.update(execution={"steps_per_launch": 2 ** 40}), "execution.steps_per_launch", "2^31 - 1"),
    ("settling forever", lambda d: d["preparation"].update(max_time=1e300), "preparation.max_time", "(0, 1e9] s"),
]


@pytest.mark.parametrize("label,mutate,key,valid", EXTREMES, ids=[e[0] for e in EXTREMES])
def test_extreme_but_finite_numbers_are_refused_with_their_range(label, mutate, key, valid):
    _refused(_mutated(mutate), key, valid)


def test_fields_beyond_the_machines_memory_are_refused_with_the_estimate(monkeypatch):
    data = _mutated(lambda d: (d["species"][0].update(count=5000), d["box"].update(upper=[0.3, 0.3, 0.5])))
    monkeypatch.setattr(config, "machine_memory", lambda: 2 ** 20)  # a 1 MiB machine
    message = _refused(data, "needs an estimated", "GiB", "5,010 spheres", "more than this machine's")
    assert "reduce species counts" in message and 'execution.precision = "f32"' in message
    monkeypatch.setattr(config, "machine_memory", lambda: 2 ** 40)
    load_case(data)


def test_machine_memory_is_read_from_the_system():
    memory = config.machine_memory()
    assert memory is None or memory > 2 ** 24


@pytest.mark.parametrize("mutate,what", [
    (lambda d: d.update(contact={"neighbour_capacity": 10 ** 8}), "neighbour-list entries"),
    (lambda d: d.update(contact={"grid": "dense"}, box={"lower": [0, 0, 0], "upper": [1e5, 1e5, 1e5]}), "dense grid cells"),
])
def test_fields_beyond_int32_indices_are_refused(mutate, what):
    _refused(_mutated(mutate), what, "2^31 - 1 entries")


def test_estimate_states_spheres_steps_outputs_and_memory():
    case = load_case(_mutated(lambda d: d["time"].update(step=1e-7, soak=2.0, output_interval=0.5)))
    work = estimate_work(case)
    assert work.spheres == 70 and work.output_count == 5
    assert work.soak_steps == pytest.approx(2.0 / 1e-7, rel=1e-6)
    assert work.settling_steps == pytest.approx(10.0 / 1e-7, rel=1e-6)  # preparation.max_time
    assert work.steps == work.settling_steps + work.soak_steps
    line = work.describe()
    assert "70 spheres" in line and "20,000,000 soaking steps" in line and "MiB" in line
    slow = load_case(_mutated(lambda d: d["time"].update(rayleigh_fraction=1e-6)))
    assert estimate_work(slow).soak_steps > 5e7  # accepted, but the run's cost is in plain sight


@pytest.mark.parametrize("data, layout", [(generated_case(), "dense"),
                                          (generated_case(counts=(3000, 10), box=(0.6, 0.6, 0.5)), "hashed")],
                         ids=["dense", "hashed"])
def test_memory_estimate_is_the_engines_allocation_within_a_fifth(data, layout):
    """The estimate counts the fields as allocated (sizing.py: sphere slots, list
    entries, cells), not as the case fills them."""
    from taichi_dem.engine import Engine

    case = load_case(data)
    assert estimate_work(case).grid_layout == layout
    engine = Engine(case, case.particle_count())
    allocated = int(engine.fields.builder.root._cell_size_bytes)
    engine.close()
    assert 0.8 < estimate_work(case).memory_bytes / allocated < 1.25


def test_estimate_follows_the_engines_capacity_and_layout():
    from taichi_dem import grid

    for data in (generated_case(), generated_case(counts=(3000, 10), box=(0.6, 0.6, 0.5)),
                 _mutated(lambda d: d.update(contact={"skin_fraction": 2.0}))):
        case = load_case(data)
        work = estimate_work(case)
        radii = [tuple(s.radius_at(t) for s in case.species) for t in (0.0, case.time.soak)]
        assert work.neighbour_capacity == grid.estimate_capacity(radii, case.contact.skin_fraction)
        cell = grid.smallest_cell_size([s.radius for s in case.species], case.contact.skin_fraction)
        layout = grid.choose_layout("auto", case.particle_count(), case.box.lower, case.box.upper, cell)
        assert work.grid_layout == layout


def test_output_interval_below_the_time_step_is_refused_naming_both():
    _refused(_mutated(lambda d: d["time"].update(step=1e-4, output_interval=5e-5)),
             "time.output_interval = 5e-05 s is shorter than the time step dt = 0.0001 s", "time.step")
    _refused(_mutated(lambda d: d["time"].update(output_interval=1e-9)), "time.output_interval = 1e-09 s",
             'time.step = "auto"')


def test_more_outputs_than_anyone_can_open_are_refused():
    message = _refused(_mutated(lambda d: d["time"].update(step=1e-5, soak=20.0, output_interval=1e-4)),
                       "200,001 frames", f"more than {MAX_OUTPUT_COUNT:,}")
    assert "time.output_interval >= 0.0002 s" in message


@pytest.mark.parametrize("name", ["../../escape", "runs/a", "a\\b", "..", ".", "", "   "])
def test_case_names_that_are_not_one_folder_are_refused(name):
    _refused(_mutated(lambda d: d.update(name=name)), "name = ", "path component")


def test_particles_under_a_generating_method_are_refused():
    particles = [sphere((0.01, 0.01, 0.01), species="fine")]
    for method in ("mixed", "layered"):
        _refused(_mutated(lambda d: d["preparation"].update(method=method, order=["coarse", "fine"], particles=particles)),
                 "preparation.particles is given", f'method = "{method}"', 'method = "explicit"')


def test_csv_under_a_generating_method_is_refused(tmp_path):
    (tmp_path / "bed.csv").write_text("x,y,z,species\n0.01,0.01,0.01,fine\n")
    _refused(_mutated(lambda d: d["preparation"].update(file=str(tmp_path / "bed.csv"))), "preparation.file is given")


def test_preparation_file_that_is_not_a_string():
    _refused(_mutated(lambda d: d.update(preparation={"method": "explicit", "file": 5})), "preparation.file: expected a string")


def test_a_sphere_through_a_wall_is_refused():
    walls = ["x-", "x+", "y-", "y+", "z-", "z+"]
    through = explicit_case([sphere((0.0, 0.0, 0.0)), sphere((0.0, 0.0, -0.0995))], walls=walls, radius=2e-3)
    _refused(through, "preparation.particles[1]", "z = -0.0995 m crosses the z- wall", "[-0.099, 0.099]")
    outside = explicit_case([sphere((0.5, 0.0, 0.0))], walls=(), radius=2e-3)
    _refused(outside, "x = 0.5 m lies outside the box")
    load_case(explicit_case([sphere((0.0, 0.0, -0.098))], walls=walls, radius=2e-3))  # touching is fine
    # pressed into the floor by a tenth of its radius, as a packed bed's spheres are: fine
    load_case(explicit_case([sphere((0.0, 0.0, -0.0982))], walls=walls, radius=2e-3))


def test_min_time_above_max_time_is_refused():
    _refused(_mutated(lambda d: d["preparation"].update(min_time=5.0, max_time=1.0)), "could never finish")


def _csv_case(tmp_path, text, raw=None):
    path = tmp_path / "bed.csv"
    if raw is not None:
        path.write_bytes(raw)
    else:
        path.write_text(text)
    data = generated_case()
    data["preparation"] = {"method": "explicit", "file": str(path)}
    return data


def test_csv_with_an_empty_coordinate_is_refused_not_placed_at_zero(tmp_path):
    data = _csv_case(tmp_path, "x,y,z,species\n0.01,0.01,0.01,fine\n0.02,0.02,,fine\n")
    _refused(data, "bed.csv line 3: z is empty")


@pytest.mark.parametrize("text,message", [
    ("x,y,z,species\n0.01,0.01,nan,fine\n", "z is 'nan', not a finite number"),
    ("x,y,z,species\n0.01,0.01,1e999,fine\n", "z is '1e999', not a finite number"),
    ("x,y,z,species\n0.01,0.01,0.01\n", "line 2: 3 values, the header names 4"),
    ("x,y,z,species\n0.01,0.01,0.01,\n", "species is empty"),
    ("x,y,z,species,colour\n0.01,0.01,0.01,fine,red\n", "unknown column 'colour'"),
    ("x,y,z,x,species\n0.01,0.01,0.01,0.01,fine\n", "a column named twice"),
    ("x,y,z,species\n", "only the header"),
    ("x,y,z,vx,species\n0.01,0.01,0.01,,fine\n", "vx is empty"),
])
def test_bad_csv_rows_name_file_and_line(tmp_path, text, message):
    _refused(_csv_case(tmp_path, text), message)


def test_non_utf8_and_nul_csv_are_refused(tmp_path):
    _refused(_csv_case(tmp_path, None, raw=b"x,y,z,species\n0.01,0.01,0.01,caf\xe9\n"), "bed.csv is not UTF-8")
    _refused(_csv_case(tmp_path, None, raw=b"x,y,z,species\n0.01,0.01,0.01,fi\x00ne\n"), "is not a species")


def test_a_csv_sphere_through_a_wall_names_its_row(tmp_path):
    data = _csv_case(tmp_path, "x,y,z,species\n0.01,0.01,0.01,fine\n0.01,0.01,0.0005,fine\n")
    _refused(data, "row 2 of", "crosses the z- wall")


def test_settling_errors_name_the_settling_time():
    """settle() says when in settling time a check failed (the issue saw "at t = -1 s")."""
    from taichi_dem.errors import StabilityError
    from taichi_dem.packing import settle

    case = load_case(generated_case(counts=(2, 1)))

    class Exploding:
        """Stands in for the engine: three spheres that go non-finite on the first chunk."""
        def __init__(self):
            n = 3
            self.snap = {"x": np.full((n, 3), 0.01), "v": np.zeros((n, 3)), "omega": np.zeros((n, 3)),
                         "radius": np.full(n, 2e-3), "mass": np.full(n, 1e-5), "id": np.arange(n),
                         "species": np.zeros(n, dtype=np.int64)}
            self.state = self

        def snapshot(self):
            return copy.deepcopy(self.snap)

        def advance(self, steps, t, dt, swelling):
            self.snap["x"][1, 2] = np.nan

        def contacts(self, snap):
            return np.zeros((0, 2), dtype=np.int64)

    with pytest.raises(StabilityError) as info:
        settle(Exploding(), case, case.time_step())
    chunk = max(1, round(case.preparation.check_interval / case.time_step())) * case.time_step()
    assert f"at settling time {chunk:.6g} s" in str(info.value)
    assert "t = -1" not in str(info.value)


# ---------------------------------------------------------------- LIGGGHTS dumps

HEADER = "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
ATOMS = "ITEM: ATOMS id type x y z radius\n1 1 0.5 0.5 0.1 0.05\n2 2 0.5 0.5 0.3 0.05\n"
GOOD_DUMP = HEADER.format(step=100, n=2) + ATOMS


def _dump_refused(tmp_path, text, *fragments):
    path = tmp_path / "d.liggghts"
    path.write_text(text)
    with pytest.raises(UserError) as info:
        read_dump(path)
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)


@pytest.mark.parametrize("label,text,message", [
    ("blank timestep", GOOD_DUMP.replace("TIMESTEP\n100\n", "TIMESTEP\n\n"), "line 2: the line after ITEM: TIMESTEP is blank"),
    ("negative timestep", GOOD_DUMP.replace("TIMESTEP\n100\n", "TIMESTEP\n-5\n"), "TIMESTEP -5 is negative"),
    ("negative count", GOOD_DUMP.replace("ATOMS\n2\n", "ATOMS\n-2\n"), "NUMBER OF ATOMS is -2, below 0"),
    ("one-value bounds", GOOD_DUMP.replace("0 1\n0 1\n0 1\n", "0 1\n0\n0 1\n"), "line 7: a BOX BOUNDS line needs a low and a high bound"),
    ("inverted box", GOOD_DUMP.replace("0 1\n0 1\n0 1\n", "0 1\n0 1\n1 0\n"), "BOX BOUNDS z runs from 1.0 to 0.0"),
    ("nan position", GOOD_DUMP.replace("0.5 0.5 0.3", "0.5 nan 0.3"), "line 11: y is nan, not a finite number"),
    ("huge position", GOOD_DUMP.replace("0.5 0.5 0.3", "0.5 0.5 1e308"), "line 11: position x y z = [0.5, 0.5, 1e+308] lies far outside"),
    ("duplicate ids", GOOD_DUMP.replace("2 2 0.5", "1 2 0.5"), "atom id 1 appears twice"),
    ("fractional id", GOOD_DUMP.replace("2 2 0.5", "2.5 2 0.5"), "id 2.5 is not a positive integer"),
    ("zero radius", GOOD_DUMP.replace("0.3 0.05", "0.3 0"), "radius 0.0 is not positive"),
    ("huge radius", GOOD_DUMP.replace("0.3 0.05", "0.3 1e308"), "larger than the box"),
    ("repeated column", GOOD_DUMP.replace("id type x y z radius", "id type x y z x radius"), "names column x twice"),
])
def test_bad_dumps_are_user_errors(tmp_path, label, text, message):
    _dump_refused(tmp_path, text, message)


def test_a_zero_atom_snapshot_reads_but_is_refused_by_the_table(tmp_path):
    from taichi_dem.analysis.table import table_from_liggghts

    path = tmp_path / "d.liggghts"
    path.write_text(GOOD_DUMP + HEADER.format(step=200, n=0) + "ITEM: ATOMS id type x y z radius\n")
    assert [s.count for s in read_dump(path)] == [2, 0]
    with pytest.raises(UserError, match="timestep 200: the snapshot holds no atom"):
        table_from_liggghts(str(path), {1: "fine", 2: "coarse"}, dt=1e-5)


# ---------------------------------------------------------------- run folders

def _run_folder(tmp_path, meta_text):
    folder = tmp_path / "run"
    folder.mkdir(exist_ok=True)
    (folder / "run.json").write_bytes(meta_text if isinstance(meta_text, bytes) else meta_text.encode())
    return folder


def _meta(**changes):
    """A run.json as 'taichi-dem run' writes it, with ``changes``."""
    out = {"format": "taichi_dem-run", "version": 1, "case_name": "c", "status": "complete", "message": "",
           "box": {"lower": [0, 0, 0], "upper": [0.1, 0.1, 1.0]},
           "species": [{"name": "fine", "radius": 0.001}, {"name": "coarse", "radius": 0.002}],
           "analysis": {"fine": "fine", "coarse": "coarse", "cell_size": 0.003}}
    out.update(changes)
    return out


@pytest.mark.parametrize("label,meta_text,message", [
    ("json list", "[1, 2]", "not a taichi_dem run description"),
    ("not utf-8", b'{"format": "caf\xe9"}', "is not valid JSON"),
    ("inverted box", json.dumps(_meta(box={"lower": [0, 0, 1], "upper": [1, 1, 0]})), "an inverted box"),
    ("box of words", json.dumps(_meta(box={"lower": ["a", 0, 0], "upper": [1, 1, 1]})), "box.lower is not a list of three finite numbers"),
    ("species table", json.dumps(_meta(species={"name": "fine"})), "'species' is not a list"),
    ("species without name", json.dumps(_meta(species=[{"radius": 1}])), "species[0] has no string 'name'"),
])
def test_damaged_run_json_is_a_user_error(tmp_path, label, meta_text, message):
    with pytest.raises(UserError, match=None) as info:
        RunFolder(_run_folder(tmp_path, meta_text))
    assert message in str(info.value)


def test_box_from_meta_refuses_an_inverted_box():
    from taichi_dem.analysis.cells import Box

    with pytest.raises(UserError, match="inverted box"):
        Box.from_meta({"lower": [0, 0, 0], "upper": [1, -1, 1]})


# ---------------------------------------------------------------- property-based

EXTREME_VALUES = [0, -1, 1, 2 ** 31, 2 ** 63 - 1, -(2 ** 63), 1e308, -1e308, 1e-308, 5e-324, 0.0, -0.0,
                  float("nan"), float("inf"), 1e12, 1e-12, "", "auto", "x" * 3, "../up", True, False,
                  [], [1], [0, 0, 0], [1e308, 0, 0], {}, {"a": 1}, None]
values = st.one_of(st.sampled_from(EXTREME_VALUES), st.floats(allow_nan=True, allow_infinity=True),
                   st.integers(min_value=-(2 ** 70), max_value=2 ** 70), st.text(max_size=8),
                   st.lists(st.floats(), max_size=4))


def _paths(node, prefix=()):
    """Every (path, value) in nested dicts and lists."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            yield from _paths(v, prefix + (k,))


def _set(data, path, value, drop):
    node = data
    for key in path[:-1]:
        node = node[key]
    if drop:
        del node[path[-1]]
    else:
        node[path[-1]] = value


def _base_cases():
    return [generated_case(), generated_case(method="layered"),
            explicit_case([sphere((0.0, 0.0, 0.0)), sphere((0.01, 0.0, 0.0), v=(0.1, 0.0, 0.0))],
                          walls=["z-"], gravity=(0, 0, -9.81))]


@st.composite
def mutated_cases(draw, max_mutations=3):
    data = copy.deepcopy(draw(st.sampled_from(_base_cases())))
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = [p for p, _ in _paths(data) if p]
        path = draw(st.sampled_from(paths))
        _set(data, path, copy.deepcopy(draw(values)), drop=draw(st.booleans()))
    return data


def _loads_or_refuses(source):
    """Loading either gives a case (whose work can be estimated and whose resolved form
    loads again) or a UserError: never another exception."""
    try:
        case = load_case(source)
    except UserError as exc:
        assert str(exc) and "Traceback" not in str(exc)
        return None
    work = estimate_work(case)
    assert work.spheres == case.particle_count() and work.memory_bytes > 0
    assert math.isfinite(case.time_step()) and case.time_step() > 0
    assert dataclasses.replace(load_case(case.to_dict()), source=case.source) == case
    return case


FAST = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FUZZ = settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _case_dicts(data):
    _loads_or_refuses(data)


def _case_texts(tmp_path_factory, base, edits):
    text = bytearray(tomli_w.dumps(base).encode())
    for position, byte, kind in edits:
        position %= len(text) + 1
        if kind == "insert":
            text[position:position] = bytes([byte])
        elif kind == "delete":
            del text[position:position + 1]
        else:
            text[position:position + 1] = bytes([byte])
    path = tmp_path_factory.mktemp("fuzz") / "case.toml"
    path.write_bytes(bytes(text))
    _loads_or_refuses(path)


byte_edits = st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 255),
                                st.sampled_from(["insert", "delete", "replace"])), min_size=1, max_size=6)
GOOD_CSV = "x,y,z,vx,vy,vz,species\n0.01,0.01,0.01,0,0,-1,fine\n0.02,0.02,0.02,0,0,0,coarse\n"
cell_values = st.one_of(st.sampled_from(["", "nan", "inf", "-1e308", "1e308", "0", "fine", "coarse", "x", " ",
                                         "0.015", "\"", "1,2", "\x00", "é"]), st.text(max_size=6))


def _csv_text(draw):
    rows = [r.split(",") for r in GOOD_CSV.strip().split("\n")]
    for _ in range(draw(st.integers(1, 4))):
        r = draw(st.integers(0, len(rows) - 1))
        action = draw(st.sampled_from(["cell", "drop_cell", "add_cell", "drop_row", "dup_row"]))
        if action == "cell" and rows[r]:
            rows[r][draw(st.integers(0, len(rows[r]) - 1))] = draw(cell_values)
        elif action == "drop_cell" and rows[r]:
            rows[r].pop(draw(st.integers(0, len(rows[r]) - 1)))
        elif action == "add_cell":
            rows[r].append(draw(cell_values))
        elif action == "drop_row" and len(rows) > 1:
            rows.pop(r)
        else:
            rows.append(list(rows[r]))
    return "\n".join(",".join(r) for r in rows) + "\n"


def _csv_case_loads_or_refuses(tmp_path_factory, text: bytes):
    folder = tmp_path_factory.mktemp("csv")
    (folder / "bed.csv").write_bytes(text)
    data = generated_case()
    data["preparation"] = {"method": "explicit", "file": str(folder / "bed.csv")}
    _loads_or_refuses(data)


def _dump_variant(draw):
    lines = (GOOD_DUMP + HEADER.format(step=200, n=2) + ATOMS).split("\n")
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["token", "line", "drop", "dup", "blank"]))
        if action == "token":
            tokens = lines[k].split(" ")
            tokens[draw(st.integers(0, len(tokens) - 1))] = draw(st.one_of(
                st.sampled_from(["", "nan", "inf", "-3", "0", "1e308", "-1e308", "2.5", "x", "ITEM:", "99999999"]),
                st.text(max_size=5)))
            lines[k] = " ".join(tokens)
        elif action == "line":
            lines[k] = draw(st.text(max_size=20))
        elif action == "drop":
            lines.pop(k)
        elif action == "dup":
            lines.insert(k, lines[k])
        else:
            lines[k] = ""
    return "\n".join(lines)


def _dump_reads_or_refuses(tmp_path_factory, text: str):
    path = tmp_path_factory.mktemp("dump") / "d.liggghts"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        snapshots = read_dump(path)
    except UserError:
        return
    for s in snapshots:
        assert np.isfinite(s.x).all() and (s.radius > 0).all()
        assert len(np.unique(s.columns["id"])) == s.count
        assert all(lo < hi for lo, hi in zip(s.box_lower, s.box_upper))


@FAST
@given(mutated_cases())
def test_mutated_case_dicts_load_or_raise_user_error(data):
    _case_dicts(data)


@FAST
@given(st.sampled_from(_base_cases()), byte_edits)
def test_mutated_case_files_load_or_raise_user_error(tmp_path_factory, base, edits):
    _case_texts(tmp_path_factory, base, edits)


@FAST
@given(st.data())
def test_mutated_particle_csvs_load_or_raise_user_error(tmp_path_factory, data):
    text = _csv_text(data.draw)
    raw = text.encode("utf-8")
    if data.draw(st.booleans()):
        raw = raw.replace(b"e", data.draw(st.sampled_from([b"\xe9", b"\xff", b"\x00", b"e"])), 1)
    _csv_case_loads_or_refuses(tmp_path_factory, raw)


@FAST
@given(st.data())
def test_mutated_dumps_read_or_raise_user_error(tmp_path_factory, data):
    _dump_reads_or_refuses(tmp_path_factory, _dump_variant(data.draw))


@pytest.mark.slow
@FUZZ
@given(mutated_cases(max_mutations=8))
def test_fuzz_case_dicts(data):
    _case_dicts(data)


@pytest.mark.slow
@FUZZ
@given(st.sampled_from(_base_cases()), st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 255),
                                                         st.sampled_from(["insert", "delete", "replace"])),
                                               min_size=1, max_size=30))
def test_fuzz_case_files(tmp_path_factory, base, edits):
    _case_texts(tmp_path_factory, base, edits)


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_fuzz_particle_csvs_and_dumps(tmp_path_factory, data):
    _csv_case_loads_or_refuses(tmp_path_factory, _csv_text(data.draw).encode("utf-8"))
    _dump_reads_or_refuses(tmp_path_factory, _dump_variant(data.draw))
