"""Taichi's initialisation: the kernel cache folder and its order of choice."""
import os
from pathlib import Path

import pytest

import taichi_dem.runtime as runtime

ROOT = Path(__file__).resolve().parents[1]


def test_the_process_caches_kernels_in_the_folder_kernel_cache_dir_names():
    import taichi as ti

    cfg = ti.lang.impl.current_cfg()
    assert cfg.offline_cache
    assert Path(cfg.offline_cache_file_path) == runtime.kernel_cache_dir()


def test_the_environment_variable_comes_first(monkeypatch, tmp_path):
    monkeypatch.setenv("TAICHI_DEM_CACHE", str(tmp_path / "kernels"))
    assert runtime.kernel_cache_dir() == tmp_path / "kernels"


def test_a_checkout_with_its_venv_caches_in_the_checkout(monkeypatch, tmp_path):
    monkeypatch.delenv("TAICHI_DEM_CACHE", raising=False)
    checkout = tmp_path / "checkout"
    (checkout / "taichi_dem").mkdir(parents=True)
    (checkout / "pyproject.toml").write_text("")
    monkeypatch.setattr(runtime, "__file__", str(checkout / "taichi_dem" / "runtime.py"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert runtime.kernel_cache_dir() == tmp_path / "xdg" / "taichi_dem"  # no .venv beside it
    (checkout / ".venv").mkdir()
    assert runtime.kernel_cache_dir() == checkout / ".cache" / "taichi"


def test_an_installed_package_caches_in_the_user_cache(monkeypatch, tmp_path):
    monkeypatch.delenv("TAICHI_DEM_CACHE", raising=False)
    site = tmp_path / "lib" / "python3" / "site-packages"
    (site / "taichi_dem").mkdir(parents=True)
    monkeypatch.setattr(runtime, "__file__", str(site / "taichi_dem" / "runtime.py"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert runtime.kernel_cache_dir() == tmp_path / "xdg" / "taichi_dem"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert runtime.kernel_cache_dir() == tmp_path / "home" / ".cache" / "taichi_dem"
    assert os.path.expanduser("~") == str(tmp_path / "home")


def test_the_compile_mode_is_optimised_unless_the_environment_says_quick(monkeypatch):
    from taichi_dem.errors import UserError

    monkeypatch.delenv(runtime.COMPILE_ENV, raising=False)
    assert runtime.compile_mode() == "optimised"
    monkeypatch.setenv(runtime.COMPILE_ENV, "quick")
    assert runtime.compile_mode() == "quick"
    monkeypatch.setenv(runtime.COMPILE_ENV, "fast")
    with pytest.raises(UserError, match="TAICHI_DEM_COMPILE must be one of optimised, quick"):
        runtime.compile_mode()


def test_the_suite_compiles_quick_kernels():
    import taichi as ti

    assert runtime.compile_mode() == "quick"
    assert not ti.lang.impl.current_cfg().advanced_optimization
