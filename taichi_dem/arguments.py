"""Value types of the command-line options.

Each is an argparse ``type``: it turns an option's text into its value or refuses it
with a one-line reason, so that a bad value stops the command while its line is
parsed, before any work starts (``taichi-dem run --threads 0`` never reaches Taichi).
The CLI reports the reason as ``taichi-dem run: error: argument --threads: ...`` and
exits with status 2.  ``tests/test_cli_options.py`` sweeps every option of every
command with bad values of its type.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from .errors import UserError


class ValueType:
    """An argparse ``type`` named for what it accepts (``description`` completes
    "'0' is not ..."); ``parse`` returns the value or raises ValueError with the reason
    (or a UserError, whose message is shown as it is)."""

    def __init__(self, description: str, parse):
        self.description = description
        self.parse = parse
        self.__name__ = description  # argparse names the type by it in its own messages

    def __call__(self, text: str):
        try:
            return self.parse(text)
        except UserError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        except ValueError as exc:
            detail = f" ({exc})" if str(exc) else ""
            raise argparse.ArgumentTypeError(f"{text!r} is not {self.description}{detail}") from None

    def __repr__(self) -> str:
        return f"ValueType({self.description!r})"


def _integer_at_least(lowest: int | None):
    def parse(text: str) -> int:
        value = int(text.strip())  # ValueError for '2.5', 'nan', 'junk'
        if lowest is not None and value < lowest:
            raise ValueError("")
        return value
    return parse


def _finite_real(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError("")
    return value


def _real_in(lowest: float, inclusive: bool, highest: float = math.inf):
    def parse(text: str) -> float:
        value = _finite_real(text)
        if value < lowest or (value == lowest and not inclusive) or value > highest:
            raise ValueError("")
        return value
    return parse


integer = ValueType("an integer", _integer_at_least(None))
positive_int = ValueType("an integer of 1 or more", _integer_at_least(1))
non_negative_int = ValueType("an integer of 0 or more", _integer_at_least(0))
real = ValueType("a finite number", _finite_real)
positive_real = ValueType("a finite number above 0", _real_in(0.0, inclusive=False))
non_negative_real = ValueType("a finite number of 0 or more", _real_in(0.0, inclusive=True))
percentile = ValueType("a percentile in (0, 100]", _real_in(0.0, inclusive=False, highest=100.0))


def usable_cores() -> int:
    """CPU cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


_idle = {}


def idle_cores(window: float = 0.1) -> int:
    """Of the cores this process may use, how many the system left idle (or to niced
    programs) over ``window`` s (Linux /proc/stat; elsewhere all of them), measured once per
    process: a team of workers spins at its barriers, so it takes only the cores no
    other program is busy on (engine.team_size).  Time the hypervisor gave to other
    machines (steal) is left out: it is no program on these cores, and a smaller team
    would not get it back.  A count short of all the cores is measured again over three
    times the window and the larger count kept, so that a blip (a process ending as
    this one starts) does not halve a team, while a program that keeps a core busy
    shows in both."""
    if "cores" not in _idle:
        cores = usable_cores()
        try:
            count = _idle_over(window, cores)
            if count < cores:
                count = max(count, _idle_over(3 * window, cores))
            _idle["cores"] = count
        except (OSError, ValueError, IndexError):
            _idle["cores"] = cores
    return _idle["cores"]


def _idle_over(window: float, cores: int) -> int:
    """The idle cores of :func:`idle_cores` over one ``window``."""
    import time

    def ticks():
        with open("/proc/stat") as f:
            user, nice, system, idle, iowait, irq, softirq = (int(v) for v in f.readline().split()[1:8])
        # idle, iowait and niced time (a team at nice 0 takes a core from a niced
        # program, such as this run's own drawing process), of all but steal
        return nice + idle + iowait, user + nice + system + idle + iowait + irq + softirq

    idle0, total0 = ticks()
    time.sleep(window)
    idle1, total1 = ticks()
    share = (idle1 - idle0) / max(total1 - total0, 1)  # of all the machine's cores
    return max(1, min(cores, round(share * (os.cpu_count() or cores))))


def _thread_count(text: str) -> int:
    value = _integer_at_least(1)(text)
    if value > usable_cores():
        raise ValueError(f"this machine lets the process use {usable_cores()} cores")
    return value


thread_count = ValueType("a thread count from 1 to the cores", _thread_count)


def _name(text: str) -> str:
    if not text.strip() or text != text.strip():
        raise ValueError("empty, or with spaces around it")
    return text


name = ValueType("a name", _name)


def _names(text: str) -> str:
    parts = [p.strip() for p in text.split(",")]
    if not all(parts):
        raise ValueError("an empty entry")
    return text


name_list = ValueType("a comma-separated list of names", _names)


def _override(text: str) -> str:
    key, sep, _ = text.partition("=")
    if not sep or not key.strip():
        raise ValueError("expected KEY=VALUE, e.g. time.soak=2")
    return text


override = ValueType("a KEY=VALUE override", _override)


def _box(text: str) -> tuple[float, ...]:
    values = tuple(_finite_real(s) for s in text.split(","))
    if len(values) != 6:
        raise ValueError(f"{len(values)} numbers")
    if not all(values[k] < values[k + 3] for k in range(3)):
        raise ValueError("a lower bound is not below its upper bound")
    return values


box = ValueType("six numbers XLO,YLO,ZLO,XHI,YHI,ZHI (m), each lower bound below its upper", _box)


def _species_map(text: str) -> dict[int, str]:
    from .analysis.table import parse_species_map

    return parse_species_map(text)


species_map = ValueType("a TYPE=NAME,... map", _species_map)


def _picture_size(text: str) -> tuple[int, int]:
    from .render.snapshots import parse_size

    return parse_size(text)


picture_size = ValueType("a picture size WIDTHxHEIGHT", _picture_size)


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _output_folder(text: str) -> Path:
    """A folder to write into: created with its parents when missing."""
    if not text.strip():
        raise ValueError("empty")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise ValueError("it exists and is not a folder")
    if not _nearest_existing(path).is_dir():
        raise ValueError(f"{_nearest_existing(path)} is a file, not a folder")
    return path


output_folder = ValueType("a folder to write into", _output_folder)


def _output_file(text: str) -> Path:
    """A file to write, in a folder that exists."""
    if not text.strip():
        raise ValueError("empty")
    path = Path(text)
    if path.is_dir():
        raise ValueError("it is a folder")
    if not path.absolute().parent.is_dir():
        raise ValueError(f"the folder {path.parent} does not exist")
    return path


output_file = ValueType("a file to write", _output_file)


def _output_path(text: str) -> Path:
    """A file or a folder to write, whichever the command makes of it."""
    if not text.strip():
        raise ValueError("empty")
    path = Path(text)
    if not path.exists() and not _nearest_existing(path).is_dir():
        raise ValueError(f"{_nearest_existing(path)} is a file, not a folder")
    return path


output_path = ValueType("a file or folder to write", _output_path)


def _case_source(text: str) -> Path:
    from .catalog import resolve_case

    return resolve_case(text)


case_source = ValueType("a case file or the name of a packaged case", _case_source)


def _bench_bed(text: str) -> str:
    if text == "sr2":
        return text
    kind, sep, count = text.partition(":")
    if sep:
        if kind not in ("sr2", "lattice"):
            raise ValueError("give sr2, sr2:N, lattice:N or a case")
        if not (count.isdigit() and int(count) > 0):
            raise ValueError(f"the sphere count after '{kind}:' must be an integer of 1 or more")
        return text
    from .catalog import resolve_case

    return str(resolve_case(text))


bench_bed = ValueType("a bed (sr2, sr2:N, lattice:N or a case)", _bench_bed)
