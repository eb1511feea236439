"""Progress of a run: a thermo-style log line every output.log_interval of wall time in
run.log, and on stderr when no bar is shown (a batch job's log)."""
import io
import logging
import subprocess
import sys

import pytest

from taichi_dem.progress import RunProgress, format_line, parse_line

MEASURES = {"kinetic_energy": 1.5e-5, "contact_count": 42, "bed_height": 0.031}


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_a_line_reads_back_with_its_units_dropped():
    line = format_line("soaking", {"t": 1.25, "end": 20.0, "step": 3075, "steps_per_s": 1234.4,
                                   "kinetic_energy": 1.234e-5, "contacts": 4512, "bed_height": 0.03123,
                                   "measured_at": 1.0, "eta": 192.2})
    assert line == ("soaking t=1.25 s, end=20 s, step=3075, steps_per_s=1234, kinetic_energy=1.234e-05 J, "
                    "contacts=4512, bed_height=0.03123 m, measured_at=1 s, eta=192 s")
    phase, values = parse_line("2026-12-15 07:00:00,000 INFO " + line)
    assert phase == "soaking" and values["step"] == 3075 and values["eta"] == 192 and values["contacts"] == 4512
    with pytest.raises(ValueError):
        parse_line("case demo: 340 spheres")


def test_lines_come_every_interval_of_wall_time_with_rate_and_eta(caplog):
    clock, stream = Clock(), io.StringIO()
    progress = RunProgress(end=10.0, interval=5.0, bar=False, stream=stream, clock=clock)
    progress.start("soaking", 0.0, 0)
    with caplog.at_level(logging.INFO, logger="taichi_dem"):
        for k in range(1, 21):  # a launch of 100 steps (0.1 s simulated) per wall second
            clock.now += 1.0
            progress.advanced(0.1 * k, 100 * k)
            if k == 3:
                progress.measured(MEASURES, 0.3)
        progress.finish(2.0, 2000)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 5  # at 5, 10, 15 and 20 s, and the end
    assert [line for line in caplog.messages] == lines  # the same lines go to run.log
    phase, first = parse_line(lines[0])
    assert phase == "soaking" and first["t"] == pytest.approx(0.5) and first["steps_per_s"] == 100
    assert first["eta"] == pytest.approx(95.0) and first["kinetic_energy"] == 1.5e-5 and first["contacts"] == 42
    assert first["measured_at"] == pytest.approx(0.3) and first["end"] == 10.0


def test_with_the_bar_shown_lines_go_to_run_log_only(caplog):
    clock, stream = Clock(), io.StringIO()
    progress = RunProgress(end=1.0, interval=1.0, bar=True, stream=stream, clock=clock)
    with caplog.at_level(logging.INFO, logger="taichi_dem"):
        progress.start("preparing")
        clock.now += 2.0
        progress.advanced(0.05, 120)
        progress.finish(0.1, 240)
        progress.start("soaking")
        progress.finish(1.0, 2400)
    progress.close()
    assert [parse_line(m)[0] for m in caplog.messages] == ["preparing", "preparing", "soaking"]
    assert "preparing t=" not in stream.getvalue() and "soaking t=" not in stream.getvalue()


CASE = """
name = "progress"
[box]
lower = [0.0, 0.0, 0.0]
upper = [0.04, 0.04, 0.04]
[materials.sap]
youngs_modulus = 5.0e4
poisson_ratio = 0.5
density = 1600.0
[materials.wall]
youngs_modulus = 2.5e7
poisson_ratio = 0.25
[[species]]
name = "a"
material = "sap"
radius = 3.0e-3
[preparation]
method = "explicit"
particles = [{ species = "a", x = [0.01, 0.01, 0.003] }, { species = "a", x = [0.02, 0.02, 0.02] },
             { species = "a", x = [0.03, 0.01, 0.01] }]
[time]
soak = 0.1
output_interval = 0.05
[execution]
mode = "fused"
steps_per_launch = 20
[output]
renders = false
plots = false
"""


def run_piped(tmp_path, *overrides):
    (tmp_path / "case.toml").write_text(CASE)
    done = subprocess.run([sys.executable, "-m", "taichi_dem", "run", "case.toml", "--out", "run",
                           *[a for o in overrides for a in ("--set", o)]],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("soaking ")]
    logged = [line for line in (tmp_path / "run" / "run.log").read_text().splitlines() if " soaking t=" in line]
    return [parse_line(line) for line in lines], logged


def test_a_run_with_stderr_a_pipe_writes_log_lines(tmp_path):
    lines, logged = run_piped(tmp_path)
    assert len(lines) >= 1 and len(logged) == len(lines)  # the closing line at least
    phase, last = lines[-1]
    assert last["t"] == pytest.approx(0.1, rel=0.01) and last["eta"] == 0 and last["contacts"] >= 0
    assert last["step"] > 0 and last["steps_per_s"] > 0 and last["bed_height"] > 0


def test_a_tiny_interval_gives_a_line_at_every_launch(tmp_path):
    lines, logged = run_piped(tmp_path, "output.log_interval=1e-9")
    steps = [values["step"] for _, values in lines]
    assert len(lines) >= 5 and len(logged) == len(lines)
    assert steps == sorted(steps) and all(b - a <= 20 for a, b in zip(steps, steps[1:]))
    assert all(0 <= values["t"] <= 0.1 + 1e-9 for _, values in lines)
