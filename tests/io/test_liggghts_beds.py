"""LIGGGHTS beds in and out: ``preparation.file`` reads a LIGGGHTS data file and a
``dump custom`` frame; ``taichi-dem export-liggghts`` writes a data file that reads back
as the same spheres, here and (when the ``liggghts`` binary is on PATH) in LIGGGHTS."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

import taichi_dem
from taichi_dem.cli import main
from taichi_dem.commands.export_liggghts import export_frame
from taichi_dem.io.liggghts import write_dump
from taichi_dem.io.liggghts_data import read_data_file
from taichi_dem.io.run_folder import RunFolder

SAP = {"youngs_modulus": 5e4, "poisson_ratio": 0.5, "density": 1600.0, "friction": 0.096, "restitution": 0.5}
WALL = {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096, "restitution": 0.5}
TYPES = {"1": "fine", "2": "coarse"}


def bed_case(particles=None, **preparation):
    """Two species that do not swell, in a walled 4 x 4 x 8 cm box."""
    return {
        "name": "bed", "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.04, 0.04, 0.08]},
        "materials": {"sap": dict(SAP), "wall": dict(WALL)},
        "species": [{"name": "fine", "material": "sap", "radius": 2e-3},
                    {"name": "coarse", "material": "sap", "radius": 4e-3}],
        "preparation": {"method": "explicit", **({"particles": particles} if particles else {}), **preparation},
        "time": {"soak": 0.01, "output_interval": 0.005},
        "output": {"renders": False, "plots": False, "preparation_frames": False},
    }


def lattice_bed() -> list[dict]:
    """Fines (radii 2 to 2.6 mm: a file's own radii) and coarse spheres on a lattice,
    moving and spinning."""
    rng = np.random.default_rng(4)
    out = []
    for k, (i, j, l) in enumerate(np.ndindex(4, 4, 4)):
        coarse = k % 5 == 0
        out.append({"species": "coarse" if coarse else "fine",
                    "x": [0.005 + 0.01 * i, 0.005 + 0.01 * j, 0.006 + 0.011 * l],
                    "v": rng.uniform(-0.05, 0.05, 3).tolist(), "omega": rng.uniform(-1, 1, 3).tolist(),
                    "radius": 4e-3 if coarse else float(rng.uniform(2e-3, 2.6e-3))})
    return out


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A short soak of the lattice bed: a real run folder to export from."""
    out = tmp_path_factory.mktemp("run") / "bed"
    sim = taichi_dem.Simulation(taichi_dem.load_case(bed_case(lattice_bed())))
    try:
        sim.run(out, progress=False)
    finally:
        sim.close()
    return out


def loaded(path, **preparation):
    """The spheres a case with ``preparation.file = path`` starts from, as the engine holds them."""
    case = taichi_dem.load_case(bed_case(file=str(path), **preparation))
    sim = taichi_dem.Simulation(case)
    try:
        return sim.particles()
    finally:
        sim.close()


def read(path, **preparation):
    """The explicit particles a case with ``preparation.file = path`` holds, as arrays
    (no engine: the case file's side only)."""
    parts = taichi_dem.load_case(bed_case(file=str(path), **preparation)).preparation.particles
    names = ["fine", "coarse"]
    return {"species": np.array([names.index(p.species) for p in parts]), "x": np.array([p.x for p in parts]),
            "v": np.array([p.v for p in parts]), "omega": np.array([p.omega for p in parts]),
            "radius": np.array([p.radius for p in parts])}


def assert_same_spheres(p, frame, rtol=0.0):
    order = np.argsort(frame["id"])
    for key in ("species", "x", "v", "omega", "radius"):
        np.testing.assert_allclose(p[key], frame[key][order], rtol=rtol, atol=0, err_msg=key)
    if "mass" in p:
        np.testing.assert_allclose(p["mass"], frame["mass"][order], rtol=1e-12, err_msg="mass")


def test_an_exported_frame_reads_back_through_preparation_file_as_the_same_spheres(run_folder, tmp_path):
    data = export_frame(run_folder, out=tmp_path / "bed.data")
    frame = RunFolder(run_folder).load_frame(-1)
    assert not np.allclose(frame["v"], 0) and len(np.unique(frame["radius"])) > 2  # moving, polydisperse
    assert_same_spheres(loaded(data, types=TYPES), frame)


def test_the_default_export_is_the_last_frame_and_the_title_names_the_types(run_folder, capsys):
    assert main(["export-liggghts", str(run_folder)]) == 0
    path = capsys.readouterr().out.strip()
    frames = RunFolder(run_folder).frames()
    assert path.endswith(f"liggghts_{len(frames) - 1:06d}.data")
    text = open(path).read()
    assert "type 1 = fine, type 2 = coarse" in text.splitlines()[0] and "\n2 atom types\n" in text
    first = RunFolder(run_folder).load_frame(0)
    bed = read_data_file(export_frame(run_folder, frame=0, out=path, atom_types=3))
    np.testing.assert_array_equal(bed.x, first["x"][np.argsort(first["id"])])
    assert "\n3 atom types\n" in open(path).read()


def test_a_dump_frame_with_columns_in_any_order_is_read_last_by_default_or_by_timestep(run_folder, tmp_path):
    frame = RunFolder(run_folder).load_frame(-1)
    n = len(frame["x"])
    columns = {"radius": frame["radius"], "z": frame["x"][:, 2], "type": frame["species"] + 1,
               "id": frame["id"] + 1, "vx": frame["v"][:, 0], "vy": frame["v"][:, 1], "vz": frame["v"][:, 2],
               "y": frame["x"][:, 1], "x": frame["x"][:, 0], "omegax": frame["omega"][:, 0],
               "omegay": frame["omega"][:, 1], "omegaz": frame["omega"][:, 2], "mass": frame["mass"]}
    earlier = dict(columns, z=columns["z"] + 0.001, vx=np.zeros(n))
    box = ((0.0, 0.0, 0.0), (0.04, 0.04, 0.08))
    write_dump(tmp_path / "dump.liggghts", [{"timestep": 100, "box": box, "columns": earlier},
                                             {"timestep": 200, "box": box, "columns": columns}])
    last = read(tmp_path / "dump.liggghts", types=TYPES)
    assert_same_spheres(last, frame)
    first = read(tmp_path / "dump.liggghts", types=TYPES, dump_timestep=100)
    np.testing.assert_array_equal(first["x"][:, 2], frame["x"][np.argsort(frame["id"]), 2] + 0.001)
    assert np.all(first["v"][:, 0] == 0)


def test_a_dump_without_velocities_starts_at_rest(tmp_path):
    box = ((0.0, 0.0, 0.0), (0.04, 0.04, 0.08))
    write_dump(tmp_path / "d.dump", [{"timestep": 0, "box": box, "columns": {
        "id": np.array([2, 1]), "type": np.array([2, 1]), "x": np.array([0.01, 0.03]), "y": np.array([0.02, 0.02]),
        "z": np.array([0.01, 0.004]), "radius": np.array([0.004, 0.002])}}])
    p = read(tmp_path / "d.dump", types=TYPES)
    np.testing.assert_array_equal(p["species"], [0, 1])  # sorted by atom id
    np.testing.assert_array_equal(p["radius"], [0.002, 0.004])
    assert np.all(p["v"] == 0) and np.all(p["omega"] == 0)


# ------------------------------------------------------------------ refusals
DATA = """LIGGGHTS data file

2 atoms
2 atom types

0 0.04 xlo xhi
0 0.04 ylo yhi
0 0.08 zlo zhi

Atoms

1 1 0.004 1600 0.01 0.01 0.01 0 0 0
2 2 0.008 1600 0.03 0.03 0.01 0 0 0
"""


def refusal(capsys, tmp_path, text, says, **preparation):
    """``taichi-dem run`` of a case whose bed file holds ``text``: exit 2, one line, no traceback."""
    import tomli_w

    (tmp_path / "bed.data").write_text(text)
    case = tmp_path / "case.toml"
    case.write_text(tomli_w.dumps(bed_case(file="bed.data", **preparation)))
    code = main(["run", str(case), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert says in err, err
    return err


@pytest.mark.parametrize("text, preparation, says", [
    (DATA, {}, 'preparation.types is missing: '),
    (DATA, {"types": {"1": "fine"}}, "has 1 atom(s) of type 2; add 2 = \"NAME\""),
    (DATA, {"types": {"1": "fine", "2": "big"}}, "preparation.types.2: 'big' is not a species"),
    (DATA, {"types": {"one": "fine", "2": "coarse"}}, "preparation.types: key 'one' is not an atom type"),
    (DATA.replace("1600 0.03", "2500 0.03"), {"types": TYPES},
     "atom 2 (type 2, species coarse) has density 2500 kg/m^3, material 'sap' has 1600"),
    (DATA.replace("0.004 1600", "0.0036 1600"), {"types": TYPES},
     "below species[0].radius = 0.002 m"),
    (DATA.replace("0.008 1600", "0.02 1600"), {"types": TYPES}, "more than 2 x species[1].radius"),
    (DATA.replace("2 atoms", "3 atoms"), {"types": TYPES}, "the Atoms section has 2 lines, the header declares 3"),
    (DATA.replace("0.01 0 0 0", "0.01 0 0"), {"types": TYPES}, "an Atoms line has 9 values"),
    (DATA.replace("0.03 0.03", "0.03 junk"), {"types": TYPES}, "a value is not a number"),
    (DATA + "\nVelocities\n\n1 0 0 0 0 0 0\n3 0 0 0 0 0 0\n", {"types": TYPES}, "Velocities lists atom id 3"),
    (DATA.replace("2 2 0.008", "1 2 0.008"), {"types": TYPES}, "atom id 1 appears twice"),
    (DATA.split("Atoms")[0], {"types": TYPES}, "no Atoms section"),
    (DATA, {"types": TYPES, "dump_timestep": 5}, "preparation.dump_timestep is given but"),
    ("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 0.04\n0 0.04\n0 0.08\n"
     "ITEM: ATOMS id type x y z radius\n1 1 0.01 0.01 0.01 0.002\n", {"types": TYPES, "dump_timestep": 5},
     "preparation.dump_timestep = 5: "),
    ("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 0.04\n0 0.04\n0 0.08\n"
     "ITEM: ATOMS id type x y z radius\n1 1 0.01 0.01 0.01 0.002\n", {"types": TYPES},
     "preparation.file: "),
    (DATA.replace("0.03 0.03 0.01", "0.03 0.03 0.5"), {"types": TYPES}, "in atom-id order): the sphere at z = 0.5 m"),
    ("just some words\nand more\n", {}, "is none of the bed formats"),
    ("x,y,z,species\n0.01,0.01,0.01,fine\n", {"types": TYPES}, "preparation.types is given but"),
], ids=["no map", "unmapped type", "unknown species", "bad key", "density", "radius below", "radius above",
        "truncated", "ragged", "not a number", "velocities of another atom", "id twice", "no atoms", "timestep of data",
        "no such timestep", "truncated dump", "outside the box", "not a bed", "types for csv"])
def test_a_bad_bed_file_is_one_line_exit_2(capsys, tmp_path, text, preparation, says):
    err = refusal(capsys, tmp_path, text, says, **preparation)
    assert err.startswith("taichi-dem run: error: preparation."), err


def test_a_bad_bed_file_in_a_process_is_one_line_without_a_traceback(tmp_path):
    import tomli_w

    (tmp_path / "bed.data").write_text(DATA.replace("2 atoms", "3 atoms"))
    (tmp_path / "case.toml").write_text(tomli_w.dumps(bed_case(file="bed.data", types=TYPES)))
    done = subprocess.run([sys.executable, "-m", "taichi_dem", "run", str(tmp_path / "case.toml")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "header declares 3 atoms" in done.stderr


def test_types_without_a_file_are_refused():
    with pytest.raises(taichi_dem.UserError, match="preparation.types is given without preparation.file"):
        taichi_dem.load_case(bed_case([{"species": "fine", "x": [0.01, 0.01, 0.01]}], types=TYPES))


# ------------------------------------------------------------------ LIGGGHTS itself
READ_BACK_IN = """atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data {data}
soft_particles yes
fix m1 all property/global youngsModulus peratomtype 5.0e4 5.0e4 2.5e7
fix m2 all property/global poissonsRatio peratomtype 0.5 0.5 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 3 0.5 0.5 0.5 0.5 0.5 0.5 0.5 0.5 0.5
fix m4 all property/global coefficientFriction peratomtypepair 3 0.1 0.1 0.1 0.1 0.1 0.1 0.1 0.1 0.1
pair_style gran model hertz tangential history
pair_coeff * *
neighbor 0.0008 bin
neigh_modify delay 0
timestep 1e-5
fix integr all nve/sphere
run 0
write_data {back}
dump frame all custom 1 {dump} id type x y z vx vy vz omegax omegay omegaz radius mass
run 0
"""


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="the liggghts binary is not on PATH")
def test_liggghts_reads_an_exported_bed_and_writes_back_the_same_atoms(run_folder, tmp_path):
    ours = export_frame(run_folder, out=tmp_path / "ours.data", atom_types=3)
    (tmp_path / "in.read").write_text(READ_BACK_IN.format(data=ours, back=tmp_path / "back.data",
                                                          dump=tmp_path / "dump.liggghts"))
    done = subprocess.run(["liggghts", "-in", "in.read", "-log", "none", "-nocite"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "ERROR" not in done.stdout, done.stdout[-2000:] + done.stderr[-2000:]
    a, b = read_data_file(ours), read_data_file(tmp_path / "back.data")
    assert b.count == a.count == 64
    np.testing.assert_array_equal(b.id, a.id)
    np.testing.assert_array_equal(b.type, a.type)
    for key in ("radius", "density", "x", "v", "omega"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=1e-14, atol=1e-300, err_msg=key)
    # and LIGGGHTS' own write_data file is a bed here, the same spheres again
    frame = RunFolder(run_folder).load_frame(-1)
    assert_same_spheres(loaded(tmp_path / "back.data", types=TYPES), frame, rtol=1e-14)
    # and so is its dump custom frame, to the 6 digits a dump prints
    dumped = read(tmp_path / "dump.liggghts", types=TYPES)
    order = np.argsort(frame["id"])
    for key in ("x", "v", "omega", "radius"):
        np.testing.assert_allclose(dumped[key], frame[key][order], rtol=1e-5, atol=1e-9, err_msg=key)
    np.testing.assert_array_equal(dumped["species"], frame["species"][order])
