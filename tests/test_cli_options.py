"""Every option of every command, given bad values, is refused: one line on stderr,
exit status 2, no traceback, no signal, and before any work starts.

The options come from the parser itself, so a new option is swept as soon as it is
registered; an option that takes a value needs a type from taichi_dem.arguments (or
choices) for the sweep to know its bad values, and the sweep fails until it has one.
"""
import argparse
import subprocess
import sys

import pytest

from taichi_dem import arguments
from taichi_dem.cli import build_parser, main

# Bad values of each value type; "{file}" is an existing file, "{dir}" an existing
# folder, "{missing}" a path that does not exist.
BAD_VALUES = {
    arguments.integer: ["junk", "2.5", "nan", ""],
    arguments.positive_int: ["0", "-1", "2.5", "junk", "nan"],
    arguments.non_negative_int: ["-1", "2.5", "junk"],
    arguments.thread_count: ["0", "-1", "junk", "1000000"],
    arguments.real: ["nan", "inf", "junk"],
    arguments.positive_real: ["0", "-1", "nan", "inf", "junk"],
    arguments.non_negative_real: ["-1", "nan", "-inf", "junk"],
    arguments.percentile: ["0", "101", "nan", "junk"],
    arguments.name: ["", " fine"],
    arguments.name_list: ["", "a,,b"],
    arguments.override: ["junk", "=2", ""],
    arguments.box: ["junk", "0,0,0,1,1", "0,0,0,1,1,nan", "1,0,0,0,1,1"],
    arguments.species_map: ["junk", "1=", "x=fine", "1=a,1=b"],
    arguments.picture_size: ["junk", "0x100", "100x", "-5x5"],
    arguments.output_folder: ["", "{file}", "{file}/sub"],
    arguments.output_file: ["", "{dir}", "{missing}/out.csv"],
    arguments.output_path: ["", "{file}/sub"],
    arguments.case_source: ["no_such_case", "{missing}/case.toml", "{dir}"],
    arguments.bench_bed: ["junk", "sr2:0", "lattice:-1", "sr2:x", "grid:10"],
}
# Options that take free text until their module gives them a type (commands/reproduce.py
# is another engineer's to edit); the test below fails once one of them has a type.
UNTYPED_FOR_NOW = {("reproduce", "--cases"), ("reproduce", "--report-root")}


def commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def value_options(parser):
    return [a for a in parser._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]


def positionals(parser):
    return [a for a in parser._actions if not a.option_strings and not isinstance(a, argparse._SubParsersAction)]


def bad_values(action) -> list[str]:
    if action.nargs == 0:  # a flag: a value given to it
        return ["=junk"]
    if action.choices is not None:
        return ["junk-choice"]
    if action.type in BAD_VALUES:
        return BAD_VALUES[action.type]
    return []


def sweep_cases():
    out = []
    for name, parser in commands().items():
        for action in value_options(parser):
            option = max(action.option_strings, key=len)
            for value in bad_values(action):
                out.append(pytest.param(name, option, value, id=f"{name} {option} {value!r}"))
    return out


@pytest.fixture
def places(tmp_path):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir").mkdir()
    return {"file": str(tmp_path / "a_file"), "dir": str(tmp_path / "a_dir"),
            "missing": str(tmp_path / "missing" / "deeper")}


def good_positionals(parser, places) -> list[str]:
    """Values that pass parsing for each positional of a command."""
    argv = []
    for action in positionals(parser):
        if action.nargs == "*":
            continue
        argv.append("demo" if action.type is arguments.case_source else places["dir"])
    return argv


def refusal(capsys, argv) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2, f"{argv}: exit {code}, stderr {captured.err!r}"
    err = captured.err.strip()
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, f"{argv}: not one line:\n{err}"
    return err


def test_every_option_that_takes_a_value_has_a_type_the_sweep_knows():
    unknown = [f"{name} {max(a.option_strings, key=len)}"
               for name, parser in commands().items() for a in value_options(parser)
               if not bad_values(a) and (name, max(a.option_strings, key=len)) not in UNTYPED_FOR_NOW]
    assert not unknown, ("options without a type from taichi_dem.arguments (or choices): "
                         + ", ".join(unknown))


def test_the_options_left_untyped_still_are():
    options = {(name, max(a.option_strings, key=len)): a for name, parser in commands().items()
               for a in value_options(parser)}
    for key in UNTYPED_FOR_NOW:
        assert key in options and not bad_values(options[key]), f"{key} has a type now: drop it from UNTYPED_FOR_NOW"


def test_the_sweep_covers_every_command():
    names = set(commands())
    swept = {p.values[0] for p in sweep_cases()}
    assert {"run", "cases", "warm-cache", "analyze", "compare", "render", "animate", "view", "export-html",
            "plot", "gallery", "reproduce", "bench"} <= names
    with_values = {n for n, p in commands().items() if value_options(p)}
    assert with_values <= swept


@pytest.mark.parametrize("command, option, value", sweep_cases())
def test_a_bad_value_is_one_line_exit_2(command, option, value, places, capsys):
    parser = commands()[command]
    value = value.format(**places)
    argv = [command, *good_positionals(parser, places)]
    argv += [option + value] if value.startswith("=") else [option, value]
    err = refusal(capsys, argv)
    assert option in err, err


def positional_cases():
    out = []
    for name, parser in commands().items():
        for k, action in enumerate(positionals(parser)):
            out.append(pytest.param(name, k, id=f"{name} {action.dest}"))
    return out


@pytest.mark.parametrize("command, index", positional_cases())
def test_a_missing_path_or_unknown_case_as_a_positional_is_one_line_exit_2(command, index, places, capsys):
    parser = commands()[command]
    argv = good_positionals(parser, places)
    action = positionals(parser)[index]
    bad = "no_such_case" if action.type is arguments.case_source else places["missing"]
    if action.nargs == "*":
        argv.insert(index, bad)
    else:
        argv[index] = bad
    err = refusal(capsys, [command, *argv])
    assert bad in err or "deeper" in err, err


def test_unknown_command_and_unknown_option(capsys):
    assert "invalid choice" in refusal(capsys, ["simulate"])
    assert "--frobnicate" in refusal(capsys, ["run", "demo", "--frobnicate"])


def test_version(capsys):
    from importlib.metadata import version

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"taichi-dem {version('taichi_dem')}"


def run_process(*argv):
    return subprocess.run([sys.executable, "-m", "taichi_dem", *argv], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("argv, says", [
    (["run", "demo", "--threads", "0"], "--threads: '0' is not a thread count"),
    (["run", "demo", "--threads", "-1"], "--threads: '-1' is not a thread count"),
    (["run", "demo", "--arch", "foo"], "--arch: invalid choice: 'foo'"),
    (["run", "no_such_case"], "packaged cases, runnable by name: "),
    (["bench", "--threads", "0"], "--threads: '0' is not a thread count"),
    (["analyze", "/nonexistent/run"], "/nonexistent/run does not exist"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_a_process_given_a_bad_value_exits_2_without_a_signal(argv, says):
    done = run_process(*argv)
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert says in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_python_dash_m_taichi_dem_is_the_cli():
    from importlib.metadata import version

    done = run_process("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"taichi-dem {version('taichi_dem')}"
    assert "COMMAND" in run_process("--help").stdout
