"""What a ParaView user opens in a run folder: the particle series at its output times
(the simulated time kept in each frame), the box geometry, and the optional contact
(force-chain) series, read back with VTK's readers."""
import math

import numpy as np
import pytest

from builders import explicit_case, generated_case, sphere
from taichi_dem.io.box_geometry import read_box
from taichi_dem.io.contact_series import read_contact_frame
from taichi_dem.io.run_folder import read_csv
from taichi_dem.io.vtk_series import read_field_data, read_frame, read_pvd

SOAK, INTERVAL = 0.1, 0.025


@pytest.fixture(scope="module")
def run_with_contacts(tmp_path_factory):
    from taichi_dem.simulation import Simulation

    case = generated_case(counts=(40, 6), soak=SOAK, output=INTERVAL)
    case["output"].update(contacts=True, preparation_frames=False)
    # A step that does not divide the output interval: whole steps land beside 0.025.
    case["time"]["step"] = 3.1e-5
    sim = Simulation(case_from(case))
    out = sim.run(tmp_path_factory.mktemp("paraview") / "run", progress=False)
    sim.close()
    return out


def case_from(data):
    from taichi_dem.config import load_case

    return load_case(data)


def test_series_times_are_the_output_times_and_frames_keep_the_simulated_time(run_with_contacts):
    out = run_with_contacts
    frames = read_pvd(out / "particles.pvd")
    nominal = [k * INTERVAL for k in range(round(SOAK / INTERVAL) + 1)]
    assert [t for t, _ in frames] == pytest.approx(nominal, abs=1e-12)
    simulated = [read_field_data(path)["TIME"] for _, path in frames]
    steps = [read_field_data(path)["STEP"] for _, path in frames]
    assert simulated == pytest.approx([s * 3.1e-5 for s in steps], rel=1e-9)
    assert any(abs(s - t) > 1e-7 for s, t in zip(simulated, nominal))  # off the grid, as whole steps are
    assert all(abs(s - t) <= 3.1e-5 for s, t in zip(simulated, nominal))
    for table in ("diagnostics.csv", "indices.csv"):
        rows = read_csv(out / table)
        assert rows["t"] == pytest.approx(nominal, abs=1e-12), table
        assert rows["t_simulated"] == pytest.approx(simulated, abs=1e-12), table


def test_box_file_holds_the_walls_and_edges_of_the_case_box(run_with_contacts):
    box = read_box(run_with_contacts / "box.vtp")
    assert box["bounds"] == pytest.approx((0.0, 0.03, 0.0, 0.03, 0.0, 0.2))
    assert box["walls"] == ["x-", "x+", "y-", "y+", "z-", "z+"]
    assert box["edge_count"] == 12


def test_contact_series_lines_join_touching_spheres_with_their_overlap(run_with_contacts):
    out = run_with_contacts
    particles = read_pvd(out / "particles.pvd")
    contacts = read_pvd(out / "contacts.pvd")
    assert [t for t, _ in contacts] == [t for t, _ in particles]
    for (_, contact_path), (_, particle_path) in zip(contacts, particles):
        chains = read_contact_frame(contact_path)
        spheres = read_frame(particle_path)
        assert np.array_equal(chains["x"], spheres["x"])
        i, j = chains["pairs"].T
        assert len(i) > 0
        distance = np.linalg.norm(spheres["x"][i] - spheres["x"][j], axis=1)
        expected = spheres["radius"][i] + spheres["radius"][j] - distance
        assert np.all(expected > 0)
        assert chains["overlap"] == pytest.approx(expected, rel=1e-9, abs=1e-15)
        assert np.all(np.isfinite(chains["normal_force"]))
    assert read_field_data(contacts[-1][1])["TIME"] == read_field_data(particles[-1][1])["TIME"]


def test_a_run_without_the_contacts_key_writes_no_contact_series(tmp_path):
    from taichi_dem.simulation import Simulation

    case = explicit_case([sphere((0.0, 0.0, 0.0)), sphere((0.0, 0.0, 0.005))], walls=("z-",),
                         time={"soak": 0.002, "output_interval": 0.001})
    sim = Simulation(case_from(case))
    out = sim.run(tmp_path / "run", progress=False)
    sim.close()
    assert not (out / "contacts.pvd").exists() and not (out / "contacts").exists()
    assert read_box(out / "box.vtp")["walls"] == ["z-"]
    assert not math.isnan(read_csv(out / "diagnostics.csv")["t_simulated"][0])


def paraview_command():
    """pvpython, under xvfb-run when there is no display; None when either is missing."""
    import os
    import shutil

    pvpython = shutil.which("pvpython")
    if pvpython is None:
        return None
    if os.environ.get("DISPLAY"):
        return [pvpython]
    xvfb = shutil.which("xvfb-run")
    return None if xvfb is None else [xvfb, "-a", pvpython]


@pytest.mark.skipif(paraview_command() is None, reason="pvpython (ParaView) or xvfb-run is not installed")
def test_pvpython_opens_the_run_with_spheres_box_and_force_chains(run_with_contacts, tmp_path):
    import subprocess

    from PIL import Image

    import taichi_dem.io.paraview_script as script
    from taichi_dem.render import palette

    out = run_with_contacts
    shot = tmp_path / "paraview.png"
    done = subprocess.run(paraview_command() + [script.__file__, str(out), "--screenshot", str(shot)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    opened = {line.split(":")[0].removeprefix("opened "): line for line in done.stdout.splitlines()
              if line.startswith("opened ")}
    last = read_pvd(out / "particles.pvd")[-1]
    spheres = read_frame(last[1])
    chains = read_contact_frame(read_pvd(out / "contacts.pvd")[-1][1])
    assert f"{len(spheres['x'])} points" in opened["particles"] and f"t = {last[0]:g} s" in opened["particles"]
    assert "8 points, 18 cells" in opened["box"]  # 6 walls and 12 edges
    assert f"{len(chains['pairs'])} cells" in opened["contacts"]
    pixels = np.asarray(Image.open(shot).convert("RGB")).reshape(-1, 3).astype(int)
    for k in range(2):  # each species' colour is in the picture (the legend at least, the spheres shaded)
        colour = np.array([round(c * 255) for c in palette.species_rgb(k)])
        assert (np.abs(pixels - colour).max(axis=1) <= 12).sum() > 200, palette.species_hex(k)
    # The script's copy of the palette (pvpython cannot import taichi_dem) is the palette.
    assert np.array(script.SPECIES_RGB) == pytest.approx(
        np.array([palette.species_rgb(k) for k in range(len(palette.OKABE_ITO_HEX))]), abs=2e-3)
