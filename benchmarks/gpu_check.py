"""One prepared check of the GPU arch (issue 16; docs/gpu.md): correctness against
closed forms and the CPU, speed from 2k to 1M spheres, and the SR 2 case end to end,
in under 8 minutes on a machine with the project set up (scripts/setup.sh).

    bash benchmarks/gpu_check.sh [OUT]              # every step
    bash benchmarks/gpu_check.sh --list             # the steps and their time limits
    bash benchmarks/gpu_check.sh OUT --only bench_sr2_f64 --only run_gpu --limit-scale 2
    bash benchmarks/gpu_check.sh OUT --self-check   # the whole script on the CPU, small beds

OUT is the argument, else $GPU_CHECK_OUT, else $OUT, else ./gpu_check_out. It receives
four files: gpu_check.json (every figure, rewritten after each step), gpu_check.log
(each step's whole output), and the SR 2 runs' indices.csv as indices_gpu.csv and
indices_cpu.csv; the run folders, bench JSON and test report stay in --work
(default runs/gpu_check/).

Each step is a process group of its own, killed at its time limit (STEPS; their sum
is the budget, printed first); a step that fails or is killed does not stop the later
ones, and each records its status, exit code, wall time, the tail of its output, the
card's memory in use (nvidia-smi memory.used of the whole card: before the step, and
the peak of samples taken every second while it ran) and the load average after it.
The CPU reference of the SR 2 case starts first and runs beside the GPU steps, under
its own limit, ending before the budget does. Without a GPU (the probe step asks
Taichi in a subprocess) the GPU steps and the CPU reference are skipped, with the
probe's answer as the reason.

--self-check runs every step on the CPU instead (the gpu tests with
TAICHI_DEM_GPU_TEST_ARCH=cpu:1, bench on small beds for SELF_CHECK_STEPS steps, a 1 s
soak): it checks this script and its parsing, and its figures are not GPU figures.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]  # taichi_dem.devices, bed_accuracy

BUDGET_S = 480  # the whole check must end within 8 minutes
CASE = "cases/mixed_sr2.toml"
CPU_REFERENCE_LIMIT_S = 300  # runs beside the GPU steps, from the start
MEMORY_SAMPLE_S = 1.0
TAIL_CHARS = 3000
# The SR 2 indices compared at the end of the soak, as bed_accuracy.py reads them
# (vbar_p: its mean over the soak), in units of its replicate-bed floor.
INDICES = ("S", "M1", "M2", "vbar_p", "bed_height")


@dataclass
class Step:
    name: str
    limit_s: float
    what: str
    needs_gpu: bool = True


# The GPU steps, in the order they run; the first ones say the most (is there a GPU,
# is it right, how fast on the study's bed), the slowest to prepare come last.
STEPS = [
    Step("nvidia_smi", 10, "nvidia-smi -L and the card's name, driver and memory", needs_gpu=False),
    Step("probe", 20, "Taichi's version and the arch it picks for arch=gpu (a subprocess)", needs_gpu=False),
    Step("pytest_gpu", 110, "python -m pytest -m gpu: a Hertz impact on the GPU, parity bed against the CPU"),
    Step("bench_sr2_f64", 40, "taichi-dem bench --arch gpu --bed sr2 (the study's bed, 2247 spheres), f64"),
    Step("bench_sr2_f32", 40, "the same in f32"),
    Step("bench_lattice_1m_f64", 45, "taichi-dem bench --arch gpu --bed lattice:1000000, f64"),
    Step("bench_lattice_1m_f32", 45, "the same in f32"),
    Step("run_gpu", 65, f"taichi-dem run {CASE} --arch gpu, whole process timed"),
    Step("bench_sr2_100k_f64", 45, "taichi-dem bench --arch gpu --bed sr2:100000 (generated and settled), f64"),
    Step("bench_sr2_100k_f32", 45, "the same in f32"),
]
BENCH_BEDS = {"sr2": "sr2", "lattice_1m": "lattice:1000000", "sr2_100k": "sr2:100000"}
SELF_CHECK_BEDS = {"sr2": "sr2:1000", "lattice_1m": "lattice:5000", "sr2_100k": "sr2:3000"}
SELF_CHECK_STEPS = 200


def python_exe() -> str:
    """The checkout's virtual environment (scripts/setup.sh), else python3 on PATH."""
    venv = ROOT / ".venv" / "bin" / "python"
    if venv.is_file():
        return str(venv)
    return shutil.which("python3") or sys.executable


def taichi_dem_cmd() -> list[str]:
    venv = ROOT / ".venv" / "bin" / "taichi-dem"
    if venv.is_file():
        return [str(venv)]
    found = shutil.which("taichi-dem")
    return [found] if found else [python_exe(), "-m", "taichi_dem.cli"]


def gpu_memory_used_mib():
    from taichi_dem.devices import gpu_memory_used_mib as query

    return query()


class MemorySampler:
    """Samples the cards' memory in use every MEMORY_SAMPLE_S while a step runs."""

    def __init__(self):
        self.before = gpu_memory_used_mib()
        self.peak = list(self.before) if self.before else None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        if self.before is not None:
            self._thread.start()

    def _run(self):
        while not self._stop.wait(MEMORY_SAMPLE_S):
            now = gpu_memory_used_mib()
            if now and self.peak and len(now) == len(self.peak):
                self.peak = [max(a, b) for a, b in zip(self.peak, now)]

    def stop(self) -> dict:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=MEMORY_SAMPLE_S * 3)
        return {"source": "nvidia-smi --query-gpu=memory.used (whole card, MiB)" if self.before is not None
                else "no nvidia-smi", "before_mib": self.before, "peak_mib": self.peak}


class Job:
    """A command in a process group of its own, killed (the whole group) at its time
    limit by a watcher thread, so that a job running beside others keeps its limit and
    its own wall time."""

    def __init__(self, cmd: list[str], log_path: Path, limit_s: float, env: dict | None = None):
        self.cmd, self.log_path, self.limit_s = cmd, log_path, limit_s
        self.timed_out = False
        self.wall_s = None
        self._log = open(log_path, "w")
        self.started = time.perf_counter()
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=self._log, stderr=subprocess.STDOUT,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
                                     start_new_session=True)
        self._watcher = threading.Thread(target=self._watch, daemon=True)
        self._watcher.start()

    def _watch(self) -> None:
        try:
            self.proc.wait(timeout=self.limit_s)
        except subprocess.TimeoutExpired:
            self.timed_out = True
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()
        self.wall_s = time.perf_counter() - self.started

    def wait(self) -> dict:
        self._watcher.join()
        self._log.close()
        output = self.log_path.read_text(errors="replace")
        status = "timeout" if self.timed_out else ("ok" if self.proc.returncode == 0 else "failed")
        return {"status": status, "returncode": self.proc.returncode, "wall_s": round(self.wall_s, 3),
                "limit_s": self.limit_s, "command": shlex.join(self.cmd), "output_tail": output[-TAIL_CHARS:]}


class Check:
    def __init__(self, args):
        self.out = Path(args.out or os.environ.get("GPU_CHECK_OUT") or os.environ.get("OUT") or "gpu_check_out")
        self.out = self.out.resolve()
        self.work = Path(args.work).resolve()
        self.self_check = args.self_check
        self.arch = "cpu" if args.self_check else "gpu"
        self.beds = SELF_CHECK_BEDS if args.self_check else BENCH_BEDS
        self.scale = args.limit_scale
        self.only = set(args.only or [])
        self.out.mkdir(parents=True, exist_ok=True)
        self.work.mkdir(parents=True, exist_ok=True)
        self.log = open(self.out / "gpu_check.log", "w")
        self.started = time.perf_counter()
        self.gpu_reason = ""  # why the GPU steps are skipped, if they are
        self.report = {
            "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "self_check": self.self_check, "arch": self.arch,
            "python": python_exe(), "taichi_dem": shlex.join(taichi_dem_cmd()), "checkout": str(ROOT),
            "git_commit": _git_commit(), "cpu_count": os.cpu_count(), "load_average_start": _load(),
            "budget": {"limit_s": BUDGET_S, "steps": {s.name: s.limit_s * self.scale for s in STEPS},
                       "sum_of_step_limits_s": sum(s.limit_s for s in STEPS) * self.scale,
                       "cpu_reference_limit_s": CPU_REFERENCE_LIMIT_S * self.scale,
                       "note": "the CPU reference runs beside the GPU steps, from the start"},
            "steps": {}, "comparison": None,
        }

    # ------------------------------------------------------------ bookkeeping
    def save(self) -> None:
        self.report["wall_s"] = round(time.perf_counter() - self.started, 3)
        self.report["load_average_end"] = _load()
        tmp = self.out / "gpu_check.json.tmp"
        tmp.write_text(json.dumps(self.report, indent=2, default=str))
        tmp.replace(self.out / "gpu_check.json")

    def say(self, text: str) -> None:
        print(text, flush=True)
        self.log.write(text + "\n")
        self.log.flush()

    def wanted(self, name: str) -> bool:
        return not self.only or name in self.only

    # ------------------------------------------------------------ steps
    def command(self, step: Step) -> tuple[list[str], dict]:
        py, tdem = python_exe(), taichi_dem_cmd()
        if step.name == "nvidia_smi":
            script = ("nvidia-smi -L; nvidia-smi --query-gpu=name,driver_version,memory.total,memory.used "
                      "--format=csv")
            return ["bash", "-c", script], {}
        if step.name == "probe":
            return [py, "-m", "taichi_dem.devices"], {}
        if step.name == "pytest_gpu":
            xml = self.work / "pytest_gpu.xml"
            cmd = [py, "-m", "pytest", "-m", "gpu", "-q", "-rA", "-p", "no:cacheprovider", "tests/test_gpu.py",
                   "-o", "junit_family=xunit1", f"--junitxml={xml}"]
            return cmd, ({"TAICHI_DEM_GPU_TEST_ARCH": "cpu:1"} if self.self_check else {})
        if step.name.startswith("bench_"):
            key, precision = step.name[len("bench_"):].rsplit("_", 1)
            cmd = tdem + ["bench", "--arch", self.arch, "--bed", self.beds[key], "--precision", precision,
                          "--json", str(self.work / f"{step.name}.json")]
            return cmd + (["--threads", "1", "--steps", str(SELF_CHECK_STEPS)] if self.self_check else []), {}
        if step.name == "run_gpu":
            return self.run_command(self.arch, "run_gpu"), {}
        raise ValueError(step.name)

    def run_command(self, arch: str, name: str) -> list[str]:
        folder = self.work / name
        shutil.rmtree(folder, ignore_errors=True)
        cmd = taichi_dem_cmd() + ["run", CASE, "--arch", arch, "--out", str(folder), "--no-progress"]
        return cmd + (["--set", "time.soak=1"] if self.self_check else [])

    def figures(self, step: Step, record: dict) -> None:
        """What a step's files and output say, added to its record."""
        name = step.name
        if name == "probe":
            lines = [line for line in record["output_tail"].splitlines() if line.startswith("{")]
            if lines:
                record["found"] = json.loads(lines[-1])
        elif name == "pytest_gpu":
            record["tests"] = _junit(self.work / "pytest_gpu.xml")
        elif name.startswith("bench_"):
            path = self.work / f"{name}.json"
            if path.is_file():
                data = json.loads(path.read_text())
                record["machine"] = data.get("machine")
                record["results"] = data.get("results", [])
        elif name == "run_gpu":
            record["run"] = _run_folder(self.work / "run_gpu")

    def run_step(self, step: Step) -> None:
        limit = step.limit_s * self.scale
        if step.needs_gpu and self.gpu_reason:
            record = {"status": "skipped", "reason": self.gpu_reason, "limit_s": limit}
        else:
            cmd, env = self.command(step)
            self.say(f"== {step.name} (limit {limit:g} s): {shlex.join(cmd)}")
            memory = MemorySampler()
            job = Job(cmd, self.work / f"{step.name}.log", limit, env)
            record = job.wait()
            record["gpu_memory"] = memory.stop()
            record["load_average_after"] = _load()
            self.log.write(job.log_path.read_text(errors="replace"))
            try:
                self.figures(step, record)
            except (OSError, ValueError, KeyError, ElementTree.ParseError) as exc:
                record["figures_error"] = f"{type(exc).__name__}: {exc}"
        record["what"] = step.what
        self.report["steps"][step.name] = record
        self.say(f"-- {step.name}: {record['status']}" + (f" in {record['wall_s']:.1f} s" if "wall_s" in record
                                                          else f" ({record.get('reason', '')})"))
        if step.name == "probe" and not self.self_check:
            found = record.get("found") or {}
            if not found.get("available"):
                self.gpu_reason = "no GPU: " + (found.get("reason") or f"the probe step {record['status']}")
        self.save()

    def main(self) -> int:
        self.say(f"gpu_check: out {self.out}, work {self.work}, arch {self.arch}"
                 + (" (self-check: no GPU figures)" if self.self_check else ""))
        budget = self.report["budget"]
        for s in STEPS:
            self.say(f"   {s.name:24s} {s.limit_s * self.scale:6.0f} s  {s.what}")
        self.say(f"   sum of step limits {budget['sum_of_step_limits_s']:.0f} s (budget {BUDGET_S} s); "
                 f"CPU reference {budget['cpu_reference_limit_s']:.0f} s beside them")
        self.save()
        reference = None
        for step in STEPS:
            if not self.wanted(step.name):
                continue
            # Once the probe has said whether there is a GPU, before the first GPU step.
            if step.needs_gpu and reference is None and self.wanted("run_gpu") and not self.gpu_reason:
                cmd = self.run_command("cpu", "run_cpu")
                self.say(f"== run_cpu (beside the GPU steps, limit {CPU_REFERENCE_LIMIT_S * self.scale:g} s): "
                         f"{shlex.join(cmd)}")
                reference = Job(cmd, self.work / "run_cpu.log", CPU_REFERENCE_LIMIT_S * self.scale)
            self.run_step(step)
        if reference is not None:
            record = reference.wait()
            record["what"] = f"taichi-dem run {CASE} --arch cpu, beside the GPU steps (its wall time is not clean)"
            record["run"] = _run_folder(self.work / "run_cpu")
            self.log.write(reference.log_path.read_text(errors="replace"))
            self.report["steps"]["run_cpu"] = record
            self.say(f"-- run_cpu: {record['status']} in {record['wall_s']:.1f} s")
            self.report["comparison"] = self.compare()
        self.report["summary"] = self.summary()
        self.save()
        for line in self.report["summary"]:
            self.say(line)
        self.say(f"gpu_check: done in {self.report['wall_s']:.0f} s; figures in {self.out / 'gpu_check.json'}")
        return 0

    def summary(self) -> list[str]:
        """One line per step, and one per bench row and per comparison."""
        lines = []
        for name, r in self.report["steps"].items():
            took = f" in {r['wall_s']:.1f} s" if "wall_s" in r else ""
            lines.append(f"{name}: {r['status']}{took}")
            for row in r.get("results", []):
                split = "/".join(f"{100 * row[f'share_{k}']:.0f}" for k in ("detection", "forces", "integration"))
                lines.append(f"  {row['bed']} {row['precision']} on {row.get('taichi_arch')} ({row['mode']}): "
                             f"{row['particle_steps_per_s']:.3g} particle-steps/s, {row['us_per_step']:.0f} us/step, "
                             f"detection/forces/integration {split} % (phases alone / step "
                             f"{row['phase_time_over_step']:.2f}), fields {row['field_bytes'] / 2 ** 20:.0f} MiB "
                             f"({row['field_bytes_per_sphere']:.0f} B/sphere at capacity "
                             f"{row['neighbour_capacity']}), card memory used {row['device_memory_used_mib']} MiB")
            for test in r.get("tests", []):
                lines.append(f"  {test['name']}: {test['outcome']} {test['properties'] or ''}")
        comparison = self.report.get("comparison") or {}
        if comparison.get("difference_in_floors"):
            lines.append("SR 2 at the end, GPU against CPU, in replicate floors: " + ", ".join(
                f"{k} {v:.2f}" for k, v in comparison["difference_in_floors"].items())
                         + f" (within noise: {comparison['within_noise']})")
        return lines

    def compare(self) -> dict:
        """The SR 2 indices at the end of the GPU and CPU soaks, and their difference in
        replicate-bed floors (benchmarks/results/bed_accuracy.json): the two runs settle
        their beds apart (round-off differs, granular flow amplifies it), so they are
        two samples of one bed, and differ by more than 2 sqrt(2) floors only 5 % of
        the time where the GPU is right."""
        ends = {}
        for name in ("run_gpu", "run_cpu"):
            table = self.work / name / "indices.csv"
            if table.is_file():
                shutil.copyfile(table, self.out / f"indices_{name.split('_')[1]}.csv")
                ends[name] = _indices_at_end(table)
        out = {"gpu": ends.get("run_gpu"), "cpu": ends.get("run_cpu")}
        if len(ends) < 2:
            out["note"] = "a run left no indices.csv"
            return out
        floors, significant = _replicate_floors()
        out["floor"] = floors
        out["significant_floors"] = significant
        out["difference"] = {k: abs(ends["run_gpu"][k] - ends["run_cpu"][k]) for k in INDICES}
        if floors:
            out["difference_in_floors"] = {k: out["difference"][k] / floors[k] for k in INDICES
                                           if floors.get(k) and not math.isnan(floors[k])}
            out["within_noise"] = all(v <= significant for v in out["difference_in_floors"].values())
        return out


def _indices_at_end(table: Path) -> dict:
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    end = {k: float(rows[-1][k]) for k in ("S", "M1", "M2", "bed_height")}
    vbar = [float(r["vbar_p"]) for r in rows[1:] if r.get("vbar_p")]
    vbar = [v for v in vbar if not math.isnan(v)]
    end["vbar_p"] = sum(vbar) / len(vbar) if vbar else math.nan
    end["t"] = float(rows[-1]["t"])
    return end


def _replicate_floors() -> tuple[dict | None, float]:
    path = ROOT / "benchmarks" / "results" / "bed_accuracy.json"
    try:
        import bed_accuracy

        _, floor, _ = bed_accuracy.deviations(json.loads(path.read_text()))
        return floor, bed_accuracy.SIGNIFICANT
    except (ImportError, OSError, KeyError, ValueError):
        return None, 2 * math.sqrt(2)


def _run_folder(folder: Path) -> dict:
    meta = folder / "run.json"
    out = {"folder": str(folder)}
    if meta.is_file():
        data = json.loads(meta.read_text())
        out.update({k: data.get(k) for k in ("status", "message", "engine", "wall_time", "frames")})
    return out


def _junit(path: Path) -> list[dict]:
    tests = []
    for case in ElementTree.parse(path).getroot().iter("testcase"):
        outcome = "passed"
        message = ""
        for tag in ("failure", "error", "skipped"):
            found = case.find(tag)
            if found is not None:
                outcome = {"failure": "failed", "error": "error", "skipped": "skipped"}[tag]
                message = (found.get("message") or "")[:500]
        props = {p.get("name"): p.get("value") for p in case.iter("property")}
        tests.append({"name": case.get("name"), "outcome": outcome, "time_s": float(case.get("time", 0)),
                      "message": message, "properties": props})
    return tests


def _git_commit() -> str | None:
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        return done.stdout.strip() or None
    except (OSError, subprocess.TimeoutExpired):
        return None


def _load() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", nargs="?", help="folder for the figures (default $GPU_CHECK_OUT, else $OUT, "
                                          "else ./gpu_check_out)")
    p.add_argument("--work", default=str(ROOT / "runs" / "gpu_check"),
                   help="folder for run folders, bench JSON and test reports (default runs/gpu_check)")
    p.add_argument("--only", action="append", metavar="STEP", choices=[s.name for s in STEPS],
                   help="run only these steps (repeatable; the probe runs whenever a GPU step does)")
    p.add_argument("--limit-scale", type=float, default=1.0,
                   help="multiply every step's time limit (for a rerun of a few steps)")
    p.add_argument("--self-check", action="store_true",
                   help="run every step on the CPU with small beds: checks the script, gives no GPU figures")
    p.add_argument("--list", action="store_true", help="list the steps and their limits, then exit")
    args = p.parse_args(argv)
    if args.list:
        for s in STEPS:
            print(f"{s.name:24s} {s.limit_s:5.0f} s  {s.what}")
        print(f"{'sum':24s} {sum(s.limit_s for s in STEPS):5.0f} s  (budget {BUDGET_S} s); CPU reference "
              f"{CPU_REFERENCE_LIMIT_S} s beside the GPU steps")
        return 0
    if args.only and any(next(s for s in STEPS if s.name == n).needs_gpu for n in args.only):
        args.only = list(dict.fromkeys(list(args.only) + ["probe"]))
    return Check(args).main()


if __name__ == "__main__":
    sys.exit(main())
