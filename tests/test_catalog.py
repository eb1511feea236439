"""The packaged case files: shipped by a build, listed, and runnable by name."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from taichi_dem.catalog import case_description, cases_dir, packaged_cases, resolve_case
from taichi_dem.cli import main
from taichi_dem.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]


def test_the_checkout_cases_folder_is_the_packaged_one():
    assert (ROOT / "cases").resolve() == cases_dir().resolve() == (ROOT / "taichi_dem" / "cases").resolve()
    names = sorted(p.stem for p in (ROOT / "cases").glob("*.toml"))
    assert sorted(packaged_cases()) == names and {"demo", "mixed_sr2"} <= set(names)


def test_a_build_of_the_package_ships_every_case_file(tmp_path):
    """setuptools' build_py (what a wheel holds) run on a copy of the sources."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "taichi_dem", src / "taichi_dem", ignore=shutil.ignore_patterns("__pycache__"))
    build = tmp_path / "build"
    done = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
                           "--build-lib", str(build)], cwd=src, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    shipped = sorted(p.name for p in (build / "taichi_dem" / "cases").glob("*.toml"))
    assert shipped == sorted(p.name for p in (ROOT / "taichi_dem" / "cases").glob("*.toml"))
    for name in shipped:
        assert (build / "taichi_dem" / "cases" / name).read_bytes() == (ROOT / "cases" / name).read_bytes()


def test_a_case_resolves_by_name_with_or_without_suffix_and_a_file_wins(tmp_path, monkeypatch):
    assert resolve_case("mixed_sr2") == cases_dir() / "mixed_sr2.toml"
    assert resolve_case("mixed_sr1.5") == cases_dir() / "mixed_sr1.5.toml"
    assert resolve_case("demo.toml") == cases_dir() / "demo.toml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demo.toml").write_text('name = "mine"\n')
    assert resolve_case("demo.toml") == Path("demo.toml")  # a file in the working folder comes first
    assert resolve_case("demo") == cases_dir() / "demo.toml"


@pytest.mark.parametrize("text, says", [
    ("mixed_sr9", "no case file or packaged case is named 'mixed_sr9'"),
    ("no/such/case.toml", "case file no/such/case.toml does not exist"),
    ("sub/mixed_sr2", "case file sub/mixed_sr2 does not exist"),
])
def test_an_unknown_case_lists_the_known_names(text, says):
    with pytest.raises(CaseError) as err:
        resolve_case(text)
    message = str(err.value)
    assert says in message
    assert "packaged cases, runnable by name: " in message and "mixed_sr2" in message and "demo" in message


def test_cases_command_lists_names_and_descriptions(capsys):
    assert main(["cases"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(packaged_cases())
    demo = next(line for line in lines if line.split()[0] == "demo")
    assert demo.split(None, 1)[1] == case_description(cases_dir() / "demo.toml") != ""
    assert main(["cases", "--path"]) == 0
    assert capsys.readouterr().out.strip() == str(cases_dir())


def test_run_by_name_loads_the_packaged_case(monkeypatch):
    """``taichi-dem run mixed_sr2`` reaches load_case with the packaged file."""
    import taichi_dem.config

    seen = []

    def load_case(source, overrides=None):
        seen.append(Path(source))
        raise CaseError("stop here")

    monkeypatch.setattr(taichi_dem.config, "load_case", load_case)
    assert main(["run", "mixed_sr2"]) == 2
    assert seen == [cases_dir() / "mixed_sr2.toml"]
