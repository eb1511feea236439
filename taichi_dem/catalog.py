"""The case files that ship with the package, runnable by name.

The study's cases (and the small ``demo``) live in ``taichi_dem/cases/`` as package
data, so an installed package has them; in a checkout, ``cases/`` is a link to that
folder.  ``taichi-dem run mixed_sr2`` finds ``mixed_sr2.toml`` there; ``taichi-dem
cases`` lists them.  A case is named by its file name without ``.toml``.
"""
from __future__ import annotations

from ._toml import tomllib
from importlib import resources
from pathlib import Path

from .errors import CaseError

SUFFIX = ".toml"


def cases_dir() -> Path:
    """The folder of the packaged case files."""
    return Path(str(resources.files("taichi_dem") / "cases"))


def packaged_cases() -> dict[str, Path]:
    """Every packaged case, name to file, sorted by name."""
    folder = cases_dir()
    if not folder.is_dir():
        return {}
    return {p.name[: -len(SUFFIX)]: p for p in sorted(folder.iterdir()) if p.name.endswith(SUFFIX)}


def case_description(path: Path) -> str:
    """A case file's ``description`` entry ('' when it has none)."""
    with open(path, "rb") as fh:
        return str(tomllib.load(fh).get("description", ""))


def resolve_case(text: str) -> Path:
    """The case file ``text`` names: an existing file, else a packaged case by name
    (with or without ``.toml``).  Anything else is a CaseError that lists the names."""
    path = Path(text)
    if path.is_file():
        return path
    known = packaged_cases()
    name = path.name[: -len(SUFFIX)] if path.name.endswith(SUFFIX) else path.name
    if path.parent == Path(".") and name in known:
        return known[name]
    if path.exists():
        raise CaseError(f"case {text} is a folder, not a case file")
    where = f"case file {text} does not exist" if path.parent != Path(".") or path.suffix == SUFFIX \
        else f"no case file or packaged case is named {text!r}"
    names = ", ".join(known) or "none (the package's cases/ folder is missing)"
    raise CaseError(f"{where}; packaged cases, runnable by name: {names} (taichi-dem cases describes them)")
