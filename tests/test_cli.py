"""The CLI end to end on a tiny case: every output file, read back with VTK's reader."""
import json
import os

import numpy as np
import pytest
import tomli_w

from builders import generated_case
from taichi_dem.cli import main
from taichi_dem.io.run_folder import read_csv
from taichi_dem.io.vtk_series import read_pvd


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("cli")
    case = base / "tiny.toml"
    case.write_text(tomli_w.dumps(generated_case(counts=(40, 6))))
    out = base / "run"
    code = main(["run", str(case), "--out", str(out), "--set", "time.soak=0.2", "--set", "time.output_interval=0.05",
                 "--set", "output.renders=true", "--set", "output.plots=true", "--no-progress"])
    return code, out


def test_run_writes_every_output(tiny_run):
    code, out = tiny_run
    assert code == 0
    for name in ["run.json", "case.toml", "particles.pvd", "diagnostics.csv", "indices.csv", "run.log",
                 "preparation.pvd"]:
        assert (out / name).is_file(), name
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["frames"] == 5
    assert "soak = 0.2" in (out / "case.toml").read_text()
    diag = read_csv(out / "diagnostics.csv")
    assert np.allclose(diag["t"], [0, 0.05, 0.1, 0.15, 0.2], atol=1e-3)
    assert np.all(diag["contact_count"] > 0)
    indices = read_csv(out / "indices.csv")
    assert len(indices["S"]) == 5


def test_frames_open_with_vtk_reader(tiny_run):
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import vtk

    _, out = tiny_run
    frames = read_pvd(out / "particles.pvd")
    assert [round(t, 3) for t, _ in frames] == [0.0, 0.05, 0.1, 0.15, 0.2]
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(frames[-1][1]))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPoints() == 46
    assert poly.GetNumberOfVerts() == 46  # one vertex cell per sphere
    names = {poly.GetPointData().GetArrayName(k) for k in range(poly.GetPointData().GetNumberOfArrays())}
    assert {"id", "type", "radius", "v", "omega", "f", "species", "mass"} <= names
    radius = poly.GetPointData().GetArray("radius")
    assert radius.GetRange()[0] > 2e-3  # swollen from the dry 2 mm


def test_bad_case_is_one_clear_message_without_traceback(tmp_path, capsys):
    data = generated_case()
    data["species"][0]["radius"] = -1.0
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "species[0].radius = -1.0 is not valid" in err
    assert "Traceback" not in err


def test_unknown_override_key(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(generated_case()))
    assert main(["run", str(path), "--set", "time.sock=3"]) == 2
    assert "unknown key 'time.sock'" in capsys.readouterr().err


def test_missing_case_file(capsys):
    assert main(["run", "no/such/case.toml"]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.slow  # two whole runs; the refusal itself is tested fast below
def test_a_second_run_into_the_same_folder_leaves_no_stale_frames(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(tomli_w.dumps(generated_case(counts=(20, 3))))
    out = tmp_path / "run"
    common = ["--out", str(out), "--set", "time.output_interval=0.05", "--no-progress"]
    assert main(["run", str(path), "--set", "time.soak=0.2", *common]) == 0
    assert len(list((out / "frames").glob("*.vtp"))) == 5
    assert main(["run", str(path), "--set", "time.soak=0.05", "--overwrite", *common]) == 0
    assert len(list((out / "frames").glob("*.vtp"))) == 2
    assert len(read_pvd(out / "particles.pvd")) == 2


def test_a_run_into_a_folder_holding_a_run_is_refused_without_overwrite(tiny_run, tmp_path, capsys, monkeypatch):
    import taichi_dem.simulation

    _, out = tiny_run
    before = (out / "run.json").read_bytes()
    built = []
    monkeypatch.setattr(taichi_dem.simulation, "Simulation", lambda *a, **k: built.append(a))
    case = tmp_path / "tiny.toml"
    case.write_text(tomli_w.dumps(generated_case(counts=(40, 6))))
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{out} already holds a run (run.json); give --overwrite" in err
    assert not built and (out / "run.json").read_bytes() == before
    monkeypatch.chdir(tmp_path)  # the default folder runs/<case name>/ is checked the same way
    (tmp_path / "runs" / "tiny").mkdir(parents=True)
    (tmp_path / "runs" / "tiny" / "run.json").write_text("{}")
    assert main(["run", str(case)]) == 2
    assert "runs/tiny already holds a run" in capsys.readouterr().err and not built


def test_a_gpu_arch_without_a_gpu_is_one_line_not_a_crash(tmp_path, capsys):
    from taichi_dem.devices import probe_gpu

    if probe_gpu("gpu").available:
        pytest.skip("this machine has a GPU")
    assert main(["run", "demo", "--arch", "gpu", "--out", str(tmp_path / "run"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--arch gpu: no GPU arch here" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_a_run_states_its_work_before_it_starts():
    import taichi_dem
    from taichi_dem.commands.run import describe_work

    case = taichi_dem.load_case("cases/mixed_sr2.toml")
    normal = describe_work(case)
    assert "2,247 spheres" in normal and "49,217 soaking steps" in normal and "MiB" in normal
    tiny_step = describe_work(taichi_dem.load_case("cases/mixed_sr2.toml", overrides=["time.step=1e-7"]))
    assert "200,000,000 soaking steps" in tiny_step and " h on one core" in tiny_step
