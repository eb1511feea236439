"""Case files: TOML (or a dict of the same shape) to frozen, validated dataclasses.

The schema is documented in docs/case-file.md.  Every error names the key's dotted
path and says what would be valid.  No Taichi here.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import math
from ._toml import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CaseError
from .io.bed_file import read_bed
from .physics import MASS_RULES, SWELLING_LAWS, radius_factor, rayleigh_time

WALL_NAMES = ("x-", "x+", "y-", "y+", "z-", "z+")
PREPARATIONS = ("mixed", "layered", "explicit")
TANGENTIAL_MODELS = ("history", "increment")
EXECUTIONS = ("auto", "fused", "parallel")
# Densest random packing a generated bed can reach: a bed whose spheres need more
# volume than this fraction of the box cannot fit.
RANDOM_CLOSE_PACKING = 0.64
# f32 resolves a position to one ulp of its coordinate; a slow sphere's impact drifts
# from its f64 value as that ulp grows against its travel per step (measured:
# docs/stability.md, "Where f32 stops being accurate").  f32 is refused where the box's
# farthest coordinate has an ulp above this fraction of the smallest radius.
F32_RESOLUTION_LIMIT = 2.5e-4
# Ranges of the physical keys: generous for any granular material, and narrow enough
# that the contact laws, the Rayleigh time and the masses stay finite in f64 and f32
# (1e308 overflows a stiffness, 1e-308 underflows a mass to 0).
YOUNGS_MODULUS_RANGE = (1e-3, 1e13)      # Pa: a soft gel to diamond, and margins
DENSITY_RANGE = (1e-3, 1e5)              # kg/m^3
RESTITUTION_RANGE = (1e-4, 1.0)          # ln(e) must stay finite and the damping bounded
FRICTION_RANGE = (0.0, 10.0)
RADIUS_RANGE = (1e-7, 1e3)               # m
DIAMETER_RATIO_RANGE = (0.1, 100.0)      # final / dry diameter
SKIN_FRACTION_RANGE = (1e-3, 10.0)
COORDINATE_LIMIT = 1e6                   # m, box corners
GRAVITY_LIMIT = 1e4                      # m/s^2 per component
SPEED_LIMIT = 1e4                        # m/s, explicit particles
SPIN_LIMIT = 1e7                         # rad/s, explicit particles
TIME_LIMIT = 1e9                         # s: soaking and settling durations
INT32_MAX = 2 ** 31 - 1                  # Taichi indexes fields with int32
# A run writes at most this many output times (frames and table rows): more is an
# output_interval typed wrong, not a run anyone can open.
MAX_OUTPUT_COUNT = 100_000
# Past this many steps the f64 soaking clock no longer resolves a step to 0.1 %
# (its ulp at the end, soak 2^-52, against dt): the step underflows the clock.
MAX_STEPS = int(2 ** 52 * 1e-3)


def _positive(v):
    return v > 0


def _within(lower, upper):
    """lower <= v <= upper."""
    return lambda v: lower <= v <= upper


def _all_within(bound):
    """Every entry of a list within [-bound, bound]."""
    return lambda values: all(-bound <= v <= bound for v in values)


def _non_negative(v):
    return v >= 0


def _fraction_open(v):
    return 0 < v <= 1


def _check(predicate, message):
    return (predicate, message)


# ---------------------------------------------------------------- dataclasses
PRECISIONS = ("f64", "f32")  # execution.precision


@dataclass(frozen=True)
class Material:
    """Elastic and contact properties of one named material."""
    youngs_modulus: float = field(metadata={"check": _check(_within(*YOUNGS_MODULUS_RANGE), "a Young's modulus in [1e-3, 1e13] Pa")})
    poisson_ratio: float = field(metadata={"check": _check(lambda v: -1 < v <= 0.5, "a Poisson ratio in (-1, 0.5]")})
    density: float = field(default=0.0, metadata={"check": _check(lambda v: v == 0 or DENSITY_RANGE[0] <= v <= DENSITY_RANGE[1],
                                                                  "a density in [1e-3, 1e5] kg/m^3 (0 for a wall-only material)")})
    friction: float = field(default=0.5, metadata={"check": _check(_within(*FRICTION_RANGE), "a friction coefficient in [0, 10]")})
    restitution: float = field(default=0.5, metadata={"check": _check(_within(*RESTITUTION_RANGE), "a restitution coefficient in [1e-4, 1]")})


@dataclass(frozen=True)
class Pair:
    """Restitution and friction for one pair of materials, overriding their own."""
    materials: tuple[str, str] = field(metadata={"len": 2})
    restitution: float | None = field(default=None, metadata={"check": _check(_within(*RESTITUTION_RANGE), "a restitution coefficient in [1e-4, 1]")})
    friction: float | None = field(default=None, metadata={"check": _check(_within(*FRICTION_RANGE), "a friction coefficient in [0, 10]")})


@dataclass(frozen=True)
class Swelling:
    """Radius from soaking time: r = r0 (1 + (Dbar^3 - 1)(1 - exp(-k t)))^(1/3)."""
    law: str = field(default="exponential", metadata={"choices": SWELLING_LAWS})
    rate: float = field(default=0.003, metadata={"check": _check(_within(0.0, 1e6), "a rate k in [0, 1e6] 1/s")})
    diameter_ratio: float = field(default=6.18, metadata={"check": _check(_within(*DIAMETER_RATIO_RANGE), "a final/initial diameter ratio in [0.1, 100]")})
    mass_rule: str = field(default="constant_density", metadata={"choices": MASS_RULES})


@dataclass(frozen=True)
class Species:
    name: str
    material: str
    radius: float = field(metadata={"check": _check(_within(*RADIUS_RANGE), "a radius in [1e-7, 1e3] m")})
    count: int = field(default=0, metadata={"check": _check(_within(0, INT32_MAX), "a count in [0, 2^31 - 1]")})
    swelling: Swelling = field(default_factory=lambda: Swelling(law="none"))

    def radius_at(self, t: float) -> float:
        """Radius (m) after soaking time t (s)."""
        sw = self.swelling
        if sw.law == "none":
            return self.radius
        return self.radius * radius_factor(t, sw.rate, sw.diameter_ratio)


@dataclass(frozen=True)
class Box:
    lower: tuple[float, float, float] = field(metadata={"len": 3, "check": _check(_all_within(COORDINATE_LIMIT), "coordinates within +-1e6 m")})
    upper: tuple[float, float, float] = field(metadata={"len": 3, "check": _check(_all_within(COORDINATE_LIMIT), "coordinates within +-1e6 m")})
    walls: tuple[str, ...] = field(default=WALL_NAMES, metadata={"choices_each": WALL_NAMES})
    wall_material: str = "wall"

    @property
    def size(self) -> tuple[float, float, float]:
        return tuple(u - l for l, u in zip(self.lower, self.upper))


@dataclass(frozen=True)
class ExplicitParticle:
    species: str
    x: tuple[float, float, float] = field(metadata={"len": 3})
    v: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata={"len": 3, "check": _check(_all_within(SPEED_LIMIT), "velocity components within +-1e4 m/s")})
    omega: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata={"len": 3, "check": _check(_all_within(SPIN_LIMIT), "angular velocity components within +-1e7 rad/s")})
    # The sphere's dry radius (a LIGGGHTS bed file gives one per sphere); none: the species' radius.
    radius: float | None = field(default=None, metadata={"check": _check(_within(*RADIUS_RANGE), "a radius in [1e-7, 1e3] m")})


@dataclass(frozen=True)
class Preparation:
    """How the bed is made before soaking starts."""
    method: str = field(default="mixed", metadata={"choices": PREPARATIONS})
    order: tuple[str, ...] = ()
    particles: tuple[ExplicitParticle, ...] = ()
    file: str = ""
    # A LIGGGHTS bed file's atom types to species names ({1 = "fine", 2 = "coarse"}), and
    # the timestep of the dump frame to read (none: the last).
    types: dict[str, str] = field(default_factory=dict)
    dump_timestep: int | None = field(default=None, metadata={"check": _check(_non_negative, "a timestep >= 0 of the dump")})
    # Generation: spheres are placed at random without overlap in a column of the
    # box whose solid fraction is this (random sequential addition jams near 0.38).
    generation_solid_fraction: float = field(default=0.2, metadata={"check": _check(lambda v: 0 < v <= 0.35, "a solid fraction in (0, 0.35]")})
    # Settling is over when the translational kinetic energy falls below this fraction
    # of the bed's energy scale  M |g| d_mean  (checked every check_interval).
    rest_kinetic_energy_ratio: float = field(default=1e-5, metadata={"check": _check(_positive, "a ratio > 0")})
    check_interval: float = field(default=0.05, metadata={"check": _check(_positive, "a time > 0 in s")})
    max_time: float = field(default=10.0, metadata={"check": _check(_within(1e-300, TIME_LIMIT), "a time in (0, 1e9] s")})
    min_time: float = field(default=0.2, metadata={"check": _check(_within(0.0, TIME_LIMIT), "a time in [0, 1e9] s")})


@dataclass(frozen=True)
class TimeSettings:
    step: float | str = "auto"
    rayleigh_fraction: float = field(default=0.2, metadata={"check": _check(_fraction_open, "a fraction in (0, 1]")})
    soak: float = field(default=20.0, metadata={"check": _check(_within(0.0, TIME_LIMIT), "a soaking duration in [0, 1e9] s")})
    output_interval: float = field(default=0.5, metadata={"check": _check(_positive, "an interval > 0 in s")})
    # Follow the growing Rayleigh time of the smallest sphere as the bed swells, no
    # faster than follow_limit allows: "stiffness" (the bed's stiffest sphere softens
    # more slowly than T_R grows: stiffness.py), or a factor >= 1 on the dry step.
    # Never below the dry step; false: the dry step throughout.
    follow_rayleigh: bool = True
    follow_limit: float | str = "stiffness"
    # Allow a time step above the Rayleigh time (stability studies only).
    allow_above_rayleigh: bool = False


@dataclass(frozen=True)
class ContactSettings:
    tangential: str = field(default="history", metadata={"choices": TANGENTIAL_MODELS})
    clip_normal_force: bool = False
    # Neighbour-list skin as a fraction of the current smallest radius.
    skin_fraction: float = field(default=0.4, metadata={"check": _check(_within(*SKIN_FRACTION_RANGE), "a fraction in [1e-3, 10]")})
    # Cell grid layout: dense over the box, hashed over occupied cells, or auto (dense
    # when the box holds at most 16 cells per sphere, or at most 65,536: sizing.py).
    grid: str = field(default="auto", metadata={"choices": ("auto", "dense", "hashed")})
    # Neighbours stored per sphere (half list); 0 = sized from the final size ratio.
    neighbour_capacity: int = field(default=0, metadata={"check": _check(_within(0, INT32_MAX), "a count in [0, 2^31 - 1] (0 = automatic)")})
    # Check only the walls a sphere was near (within r + 2 skin) at the last list build;
    # exact (a skipped wall cannot be touched before the next build), false checks every
    # wall every step.
    skip_far_walls: bool = True


@dataclass(frozen=True)
class ExecutionSettings:
    # fused: many steps per kernel launch, on a team of `workers` threads; parallel: one
    # parallel kernel per phase per step (large beds, many threads); auto: fused on up
    # to two CPU threads, else parallel above parallel_above spheres (GPU: parallel).
    mode: str = field(default="auto", metadata={"choices": EXECUTIONS})
    parallel_above: int = field(default=20000, metadata={"check": _check(_within(1, INT32_MAX), "a sphere count in [1, 2^31 - 1]")})
    # Workers of the fused step, one CPU thread each, splitting every pass by slots
    # (step.py, "team"): 0 = every thread of the pool (all cores unless --threads).
    workers: int = field(default=0, metadata={"check": _check(_within(0, 1024), "a worker count in [0, 1024] (0 = every thread)")})
    # Longest stretch of steps run by one launch in fused mode.
    steps_per_launch: int = field(default=500, metadata={"check": _check(_within(1, INT32_MAX), "a step count in [1, 2^31 - 1]")})
    # Renumber the spheres in cell order every sort_interval steps, so that neighbours
    # sit near each other in memory: on, off, or auto (on from sort_above spheres).
    spatial_sort: str = field(default="auto", metadata={"choices": ("auto", "on", "off")})
    sort_above: int = field(default=10000, metadata={"check": _check(_within(1, INT32_MAX), "a sphere count in [1, 2^31 - 1]")})
    sort_interval: int = field(default=1000, metadata={"check": _check(_within(1, INT32_MAX), "a step count in [1, 2^31 - 1]")})
    # Floating-point precision of the fields and kernels: f64, or f32 (half the memory;
    # a process runs one precision, so a case with f32 needs its own process).
    precision: str = field(default="f64", metadata={"choices": PRECISIONS})


@dataclass(frozen=True)
class OutputSettings:
    vtk: bool = True
    renders: bool = True
    plots: bool = True
    preparation_frames: bool = True
    # contacts.pvd: the touching pairs with overlap and normal force (force chains)
    contacts: bool = False
    # wall-clock seconds between checkpoints of a soak (checkpoint.py); 0: only on
    # SIGINT and SIGTERM
    checkpoint_interval: float = field(default=300.0, metadata={"check": _check(
        lambda v: v >= 0 and math.isfinite(v), "a wall time >= 0 in s (0: checkpoints only when stopped)")})
    # wall-clock s between progress lines in run.log (and on stderr without the bar): progress.py
    log_interval: float = field(default=10.0, metadata={"check": _check(
        lambda v: 0 < v <= TIME_LIMIT, "a wall time > 0 in s")})


@dataclass(frozen=True)
class Case:
    box: Box
    materials: dict[str, Material]
    species: tuple[Species, ...]
    name: str = "case"
    description: str = ""
    seed: int = field(default=0, metadata={"check": _check(_within(0, 2 ** 63 - 1), "an integer in [0, 2^63 - 1]")})
    gravity: tuple[float, float, float] = field(default=(0.0, 0.0, -9.81), metadata={"len": 3, "check": _check(
        _all_within(GRAVITY_LIMIT), "components within +-1e4 m/s^2")})
    pairs: tuple[Pair, ...] = ()
    preparation: Preparation = field(default_factory=Preparation)
    time: TimeSettings = field(default_factory=TimeSettings)
    contact: ContactSettings = field(default_factory=ContactSettings)
    execution: ExecutionSettings = field(default_factory=ExecutionSettings)
    output: OutputSettings = field(default_factory=OutputSettings)
    source: str = field(default="", metadata={"internal": True})

    # ------------------------------------------------------------ derived values
    def species_index(self, name: str) -> int:
        for i, s in enumerate(self.species):
            if s.name == name:
                return i
        raise KeyError(name)

    def particle_count(self) -> int:
        if self.preparation.method == "explicit":
            return len(self.preparation.particles)
        return sum(s.count for s in self.species)

    def pair_property(self, a: str, b: str, key: str) -> float:
        """Restitution or friction for materials a and b: a [[pairs]] entry if any,
        else the mean of the two materials' own values (equal values give that value)."""
        for p in self.pairs:
            if set(p.materials) == {a, b} and getattr(p, key) is not None:
                return getattr(p, key)
        va, vb = getattr(self.materials[a], key), getattr(self.materials[b], key)
        return 0.5 * (va + vb)

    def rayleigh_time(self, t: float = 0.0) -> float:
        """Smallest Rayleigh time over the species at soaking time t (s):
        T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu))."""
        return min(rayleigh_time(s.radius_at(t), self.materials[s.material]) for s in self.species)

    def time_step(self) -> float:
        if self.time.step == "auto":
            return self.time.rayleigh_fraction * self.rayleigh_time(0.0)
        return float(self.time.step)

    def final_radius_max(self) -> float:
        return max(s.radius_at(self.time.soak) for s in self.species)

    def to_dict(self) -> dict:
        """The resolved case as plain data (every default filled), TOML-ready."""
        def plain(obj):
            if dataclasses.is_dataclass(obj):
                out = {}
                for f in dataclasses.fields(obj):
                    if f.metadata.get("internal"):
                        continue
                    v = getattr(obj, f.name)
                    if v is None or (f.name in ("particles", "order", "pairs", "types") and not v) or (f.name == "file" and not v):
                        continue
                    out[f.name] = plain(v)
                return out
            if isinstance(obj, dict):
                return {k: plain(v) for k, v in obj.items()}
            if isinstance(obj, (tuple, list)):
                return [plain(v) for v in obj]
            return obj
        return plain(self)


# ---------------------------------------------------------------- generic builder
def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    if origin in (tuple, list):
        return "a list"
    if origin is dict:
        return "a table"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(tp, str(tp))


def _coerce(value, tp, path: str):
    """Convert TOML data to the annotated type, or raise CaseError naming the path."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Union or origin is types.UnionType:
        for a in args:
            if a is type(None):
                if value is None:
                    return None
                continue
            try:
                return _coerce(value, a, path)
            except CaseError:
                continue
        raise CaseError(f"{path}: expected {_type_name(tp)}, got {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise CaseError(f"{path}: expected a table (key = value entries), got {value!r}")
        return _build(tp, value, path)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise CaseError(f"{path}: expected a list, got {value!r}")
        item_type = args[0]
        return tuple(_coerce(v, item_type, f"{path}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise CaseError(f"{path}: expected a table, got {value!r}")
        return {k: _coerce(v, args[1], f"{path}.{k}") for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise CaseError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(f"{path}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise CaseError(f"{path}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise CaseError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise CaseError(f"{path}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported schema type {tp}")  # a bug, not a user error


@functools.cache
def _field_types(cls) -> dict:
    """A schema class's annotations resolved to types (once per class: a bed of
    listed particles builds one record per sphere)."""
    return typing.get_type_hints(cls)


def _build(cls, data: dict, path: str):
    hints = _field_types(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    unknown = [k for k in data if k not in fields]
    if unknown:
        where = f"{path}." if path else ""
        raise CaseError(f"unknown key '{where}{unknown[0]}'; valid keys here: {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        key = f"{path}.{name}" if path else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise CaseError(f"missing key '{key}' ({_type_name(hints[name])})")
            continue
        value = _coerce(data[name], hints[name], key)
        meta = f.metadata
        if "len" in meta and len(value) != meta["len"]:
            raise CaseError(f"{key}: expected a list of {meta['len']} values, got {len(value)}")
        if "choices" in meta and value not in meta["choices"]:
            raise CaseError(f"{key}: '{value}' is not one of {', '.join(meta['choices'])}")
        if "choices_each" in meta:
            for v in value:
                if v not in meta["choices_each"]:
                    raise CaseError(f"{key}: '{v}' is not one of {', '.join(meta['choices_each'])}")
        if "check" in meta and value is not None:
            predicate, valid = meta["check"]
            if not predicate(value):
                raise CaseError(f"{key} = {value!r} is not valid: expected {valid}")
        kwargs[name] = value
    return cls(**kwargs)


# ---------------------------------------------------------------- overrides
def parse_value(text: str):
    """A --set value: TOML syntax (numbers, true/false, lists, quoted strings); a bare
    word is taken as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(data: dict, dotted: str, value) -> None:
    """Set ``a.b.c = value`` in nested case data.  List entries are addressed by index
    or, for species and materials, by name (``species.fine.count``)."""
    parts = dotted.split(".")
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[: i + 1])
        if isinstance(node, list):
            idx = None
            if part.lstrip("-").isdigit():
                idx = int(part)
            else:
                for k, item in enumerate(node):
                    if isinstance(item, dict) and item.get("name") == part:
                        idx = k
            if idx is None or not -len(node) <= idx < len(node):
                raise CaseError(f"--set {dotted}: '{where}' names no entry (give an index 0..{len(node) - 1} or a name)")
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise CaseError(f"--set {dotted}: '{'.'.join(parts[:i])}' is a value, not a table")


# ---------------------------------------------------------------- loading
def load_case(source, overrides: list[str] | dict | None = None) -> Case:
    """Load a case from a TOML path, a TOML string path-like, or a dict; apply
    ``overrides`` (``["time.soak=2", ...]`` or ``{"time.soak": 2}``); validate."""
    base_dir = Path(".")
    if isinstance(source, Case):
        data = source.to_dict()
    elif isinstance(source, dict):
        data = copy.deepcopy(source)
    else:
        path = Path(source)
        if not path.is_file():
            raise CaseError(f"case file {path} does not exist")
        data = tomllib_loads_file(path)
        data.setdefault("name", path.stem)
        base_dir = path.parent
    if overrides:
        items = overrides.items() if isinstance(overrides, dict) else []
        if not isinstance(overrides, dict):
            parsed = []
            for text in overrides:
                if "=" not in text:
                    raise CaseError(f"--set '{text}': expected KEY=VALUE, e.g. time.soak=2")
                key, val = text.split("=", 1)
                parsed.append((key.strip(), parse_value(val.strip())))
            items = parsed
        for key, val in items:
            apply_override(data, key, val)
    prep = data.get("preparation")
    if isinstance(prep, dict) and prep.get("file") and not isinstance(prep["file"], str):
        raise CaseError(f"preparation.file: expected a string (the path of a bed file), got {prep['file']!r}")
    case = _build(Case, data, "")
    if case.preparation.file:
        prep = case.preparation
        particles = read_bed(base_dir / prep.file, prep.types, prep.dump_timestep, case)
        particles = _coerce(particles, tuple[ExplicitParticle, ...], "preparation.particles")
        case = dataclasses.replace(case, preparation=dataclasses.replace(prep, particles=particles))
    case = dataclasses.replace(case, source=str(source) if not isinstance(source, dict) else "")
    validate(case)
    return case


def tomllib_loads_file(path: Path) -> dict:
    """The TOML of a case file; unreadable, non-UTF-8 or malformed text is a CaseError."""
    from .io.text import read_text

    text = read_text(path, "the case file", "save the case file as UTF-8")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path} is not valid TOML: {exc}") from None


def validate(case: Case) -> None:
    """Cross-field checks: names resolve, sizes are possible, the time step is stable,
    the work is within what the machine and the engine's int32 indices can hold."""
    _check_name(case.name)
    if not case.species:
        raise CaseError("species: a case needs at least one [[species]] entry")
    names = [s.name for s in case.species]
    if len(set(names)) != len(names):
        raise CaseError(f"species: names must be unique, got {names}")
    for i, s in enumerate(case.species):
        if s.material not in case.materials:
            raise CaseError(f"species[{i}].material: '{s.material}' is not a material; defined: {', '.join(case.materials)}")
        if case.materials[s.material].density <= 0:
            raise CaseError(f"materials.{s.material}.density must be > 0 for a sphere material (kg/m^3)")
    if case.box.walls and case.box.wall_material not in case.materials:
        raise CaseError(f"box.wall_material: '{case.box.wall_material}' is not a material; "
                        f"add [materials.{case.box.wall_material}] or name one of {', '.join(case.materials)}")
    for i, p in enumerate(case.pairs):
        for m in p.materials:
            if m not in case.materials:
                raise CaseError(f"pairs[{i}].materials: '{m}' is not a material; defined: {', '.join(case.materials)}")
    size = case.box.size
    for axis, extent in zip("xyz", size):
        if extent <= 0:
            raise CaseError(f"box: upper.{axis} must exceed lower.{axis} (got extent {extent})")
    biggest = max(s.radius for s in case.species)
    if 2 * biggest >= min(size):
        raise CaseError(f"box: the largest sphere (diameter {2 * biggest:g} m) does not fit in the box "
                        f"(smallest side {min(size):g} m); enlarge the box or reduce the radius")
    if case.execution.precision == "f32":
        _check_f32_resolution(case)
    prep = case.preparation
    for key, given in (("preparation.types", prep.types), ("preparation.dump_timestep", prep.dump_timestep is not None)):
        if given and not prep.file:
            raise CaseError(f"{key} is given without preparation.file; it applies to a LIGGGHTS bed file only: "
                            f"give preparation.file or remove {key}")
    if prep.method == "explicit":
        if not prep.particles:
            raise CaseError("preparation.particles: an explicit preparation needs particles (inline list or preparation.file)")
        for k, p in enumerate(prep.particles):
            if p.species not in names:
                raise CaseError(f"preparation.particles[{k}].species: '{p.species}' is not a species; defined: {', '.join(names)}")
        _check_particles_inside(case)
    else:
        if prep.particles or prep.file:
            key = "preparation.file" if prep.file else "preparation.particles"
            raise CaseError(f"{key} is given but preparation.method = \"{prep.method}\" generates the bed and would "
                            "ignore it; set preparation.method = \"explicit\" to use these particles, or remove "
                            f"{key}")
        if case.particle_count() == 0:
            raise CaseError("species: every count is 0; give at least one sphere (species[i].count)")
        solid = sum(s.count * 4 / 3 * math.pi * s.radius ** 3 for s in case.species)
        volume = size[0] * size[1] * size[2]
        if solid > RANDOM_CLOSE_PACKING * volume:
            raise CaseError(f"box: the bed's solid volume {solid:.3g} m^3 exceeds {RANDOM_CLOSE_PACKING} of the box "
                            f"volume {volume:.3g} m^3, so it cannot fit; enlarge the box or reduce species counts")
        if prep.method == "layered":
            if sorted(prep.order) != sorted(names):
                raise CaseError(f"preparation.order: a layered bed lists every species once, bottom to top; "
                                f"got {list(prep.order)}, species are {names}")
    limit = case.time.follow_limit
    if limit != "stiffness" and (isinstance(limit, (str, bool)) or not 1.0 <= limit <= 1e3):
        raise CaseError(f"time.follow_limit = {limit!r} is not valid: expected \"stiffness\" or a factor in [1, 1000] "
                        "on the dry time step")
    if case.time.step != "auto":
        if isinstance(case.time.step, str) or case.time.step <= 0:
            raise CaseError(f"time.step = {case.time.step!r} is not valid: expected \"auto\" or a time step > 0 in s")
        tr = case.rayleigh_time(0.0)
        if case.time.step > tr and not case.time.allow_above_rayleigh:
            raise CaseError(f"time.step = {case.time.step:.3g} s is {case.time.step / tr:.2f}x the Rayleigh time "
                            f"{tr:.3g} s of the smallest sphere, above the stability bound; use time.step = \"auto\" "
                            f"(= {case.time.rayleigh_fraction:g} x Rayleigh time) or a step <= {tr:.3g} s")
    if prep.min_time > prep.max_time:
        raise CaseError(f"preparation.min_time = {prep.min_time:g} s exceeds preparation.max_time = {prep.max_time:g} s, "
                        "so settling could never finish; lower min_time or raise max_time")
    _check_time_and_work(case)


def _check_name(name: str) -> None:
    """The name is a folder under the output folder (runs/<name>/): one plain component."""
    bad = [c for c in ("/", "\\", "\0") if c in name]
    if not name.strip() or bad or name in (".", ".."):
        raise CaseError(f"name = {name!r} is not valid: the name is the run folder's name (runs/<name>/), so it "
                        "must be one non-empty path component without '/', '\\' or NUL and not '.' or '..'; "
                        "e.g. name = \"mixed_sr2\"")


# An explicit sphere may press into a wall (a packed bed's spheres do, into the floor
# under the bed's weight) by up to this fraction of its radius; deeper, it is through
# the wall and would be shot out.
WALL_OVERLAP_LIMIT = 0.5


def _check_particles_inside(case: Case) -> None:
    """Explicit spheres lie inside the box: their centres in it, and no deeper into a
    wall the box has than WALL_OVERLAP_LIMIT of their radius."""
    radius = {s.name: s.radius for s in case.species}
    lower, upper = case.box.lower, case.box.upper
    source = case.preparation.file
    for k, p in enumerate(case.preparation.particles):
        r = radius[p.species] if p.radius is None else p.radius
        clearance = (1.0 - WALL_OVERLAP_LIMIT) * r
        for axis, name in enumerate("xyz"):
            c = p.x[axis]
            lo = lower[axis] + (clearance if f"{name}-" in case.box.walls else 0.0)
            hi = upper[axis] - (clearance if f"{name}+" in case.box.walls else 0.0)
            if not lo <= c <= hi:
                through = (f"{name}-" in case.box.walls and c < lo) or (f"{name}+" in case.box.walls and c > hi)
                what = (f"crosses the {name}{'-' if c < lo else '+'} wall (its radius is {r:g} m)" if through
                        else "lies outside the box")
                place = (f"row {k + 1} of {source}, after the header" if p.radius is None  # a CSV
                         else f"sphere {k + 1} of {source}, in atom-id order")  # a LIGGGHTS file
                where = f" ({place})" if source else ""
                raise CaseError(f"preparation.particles[{k}]{where}: the sphere at "
                                f"{name} = {c:g} m {what}; its centre must lie in [{lo:g}, {hi:g}] m along {name} "
                                f"(a sphere may press into a wall by {WALL_OVERLAP_LIMIT:g} of its radius at most): "
                                "move it or enlarge the box")


def _check_time_and_work(case: Case) -> None:
    """The time step is a finite positive number, outputs are at least one step apart
    and at most MAX_OUTPUT_COUNT, the step count does not underflow the clock, and the
    fields fit the machine's memory and int32 indices (estimate_work)."""
    dt = case.time_step()
    if not (math.isfinite(dt) and dt > 0):
        raise CaseError(f"the time step is {dt!r} s, not a finite positive time: the materials' moduli and "
                        "densities give a Rayleigh time the step cannot follow; check the materials")
    where = "time.step" if case.time.step != "auto" else f"time.step = \"auto\" ({case.time.rayleigh_fraction:g} x Rayleigh time)"
    interval = case.time.output_interval
    if interval < dt * (1 - 1e-9):
        raise CaseError(f"time.output_interval = {interval:g} s is shorter than the time step dt = {dt:.4g} s "
                        f"({where}): each output would still advance a whole step, so the run would simulate "
                        f"more time than time.soak asks; use time.output_interval >= {dt:.4g} s")
    work = estimate_work(case)
    if work.output_count > MAX_OUTPUT_COUNT:
        raise CaseError(f"time.output_interval = {interval:g} s over time.soak = {case.time.soak:g} s writes "
                        f"{work.output_count:,} frames and table rows, more than {MAX_OUTPUT_COUNT:,}; use "
                        f"time.output_interval >= {case.time.soak / MAX_OUTPUT_COUNT:.3g} s")
    for key, steps, duration in (("time.soak", work.soak_steps, case.time.soak),
                                 ("preparation.max_time", work.settling_steps, case.preparation.max_time)):
        if steps > MAX_STEPS:
            raise CaseError(f"{key} = {duration:g} s takes {steps:.3g} steps of dt = {dt:.3g} s ({where}), more than "
                            f"{MAX_STEPS:.2g}: the f64 clock can no longer resolve one step; shorten {key} or "
                            "raise the time step (time.rayleigh_fraction, time.step, or stiffer/larger spheres)")
    too_big = work.int32_overflow()
    if too_big:
        raise CaseError(f"the case needs {too_big}, beyond the 2^31 - 1 entries a field can index ({work.describe()}); "
                        "reduce species counts, contact.neighbour_capacity or contact.skin_fraction, or use "
                        "contact.grid = \"hashed\"")
    available = machine_memory()
    if available and work.memory_bytes > available:
        raise CaseError(f"the case needs an estimated {work.memory_bytes / 2 ** 30:.3g} GiB ({work.describe()}), more "
                        f"than this machine's {available / 2 ** 30:.3g} GiB of memory; reduce species counts, "
                        "contact.neighbour_capacity or contact.skin_fraction, use execution.precision = \"f32\", "
                        "or run on a machine with more memory")


def machine_memory() -> int | None:
    """Physical memory of this machine in bytes (os.sysconf), None where unknown."""
    import os

    try:
        pages, page_size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    return pages * page_size if pages > 0 and page_size > 0 else None


# ---------------------------------------------------------------- the work of a run
@dataclass(frozen=True)
class Work:
    """What a run of a case costs before it starts (estimate_work): its spheres, its
    steps (settling at most, soaking at the dry time step: follow_rayleigh can only
    shorten it), its output times, and the memory of its fields."""
    spheres: int
    time_step: float
    settling_steps: int      # at most: preparation.max_time / dt (0 for explicit beds)
    soak_steps: int          # time.soak / dt at the dry time step
    output_count: int        # frames and table rows of the soak
    neighbour_capacity: int
    grid_layout: str         # "dense" or "hashed"
    grid_cells: int          # buckets of the neighbour grid
    memory_bytes: int        # device fields and the host's snapshots
    step_follows: bool = False  # the soaking step may grow (time.follow_rayleigh with swelling)

    @property
    def steps(self) -> int:
        return self.settling_steps + self.soak_steps

    def int32_overflow(self) -> str:
        """The first field too large for int32 indices, described, or ''.  Fields are
        allocated in shared sizes (sizing.py), so their lengths are counted."""
        from . import sizing

        slots = sizing.sphere_slots(self.spheres)
        for what, entries in (("sphere slots", slots),
                              ("neighbour-list entries (sphere slots x list entries)",
                               slots * sizing.list_slots(self.neighbour_capacity, self.spheres)),
                              ("wall-spring entries (sphere slots x 6)", slots * 6),
                              (f"{self.grid_layout} grid cells",
                               sizing.cell_slots(self.grid_layout, self.grid_cells, self.spheres))):
            if entries > INT32_MAX:
                return f"{entries:.3g} {what}"
        return ""

    def describe(self) -> str:
        """One line: spheres, steps, outputs, memory."""
        settling = f"up to {self.settling_steps:,} settling steps + " if self.settling_steps else ""
        soaking = (f"up to {self.soak_steps:,} soaking steps of {self.time_step:.3g} s (fewer as the step follows "
                   "the swelling bed)" if self.step_follows else f"{self.soak_steps:,} soaking steps of {self.time_step:.3g} s")
        return (f"{self.spheres:,} spheres, {settling}{soaking}, "
                f"{self.output_count:,} outputs, neighbour capacity {self.neighbour_capacity}, "
                f"{self.grid_layout} grid of {self.grid_cells:,} cells, about {self.memory_bytes / 2 ** 20:,.1f} MiB")


def _steps(duration: float, dt: float) -> int:
    steps = duration / dt
    return int(steps) if steps < 2 ** 62 else 2 ** 62


def estimate_work(case: Case) -> Work:
    """Spheres, steps, outputs and memory of a run of ``case``, without Taichi.

    The memory counts the engine's per-sphere fields (state, wall springs, swelling,
    neighbour lists and their rebuild copies, the dense grid's renumbering twins), the
    grid's cells and two host snapshots; the neighbour capacity and the grid layout
    are the grid's own rules (sizing.py)."""
    n = case.particle_count()
    dt = case.time_step()
    real = 4 if case.execution.precision == "f32" else 8
    index = 4
    from . import sizing

    capacity = case.contact.neighbour_capacity or neighbour_capacity(case)
    cell = sizing.smallest_cell_size([s.radius for s in case.species], case.contact.skin_fraction)
    layout = sizing.choose_layout(case.contact.grid, n, case.box.lower, case.box.upper, cell)
    cells = (math.prod(sizing.dense_cell_limits(case.box.lower, case.box.upper, cell)) if layout == "dense"
             else sizing.bucket_count_for(max(n, 1)))
    state = 20 * real + 2 * index
    walls = 18 * real + index
    swelling = 6 * real + index
    grid = 4 * index + 4 * real + 2 * sizing.list_slots(capacity, n) * (index + 3 * real)
    twins = state + walls + index if layout == "dense" else 0
    host = 2 * (11 * 8 + 2 * 8)
    memory = (sizing.sphere_slots(n) * (state + walls + swelling + grid + twins) + n * host
              + 3 * index * sizing.cell_slots(layout, cells, n))
    soak = case.time.soak
    outputs = int(math.floor(soak / case.time.output_interval + 1e-9)) + 1 if soak > 0 else 1
    settling = _steps(case.preparation.max_time, dt) if case.preparation.method != "explicit" else 0
    return Work(spheres=n, time_step=dt, settling_steps=settling, soak_steps=_steps(soak, dt),
                output_count=outputs, neighbour_capacity=capacity, grid_layout=layout, grid_cells=cells,
                memory_bytes=int(memory),
                step_follows=case.time.follow_rayleigh and any(sp.swelling.law != "none" for sp in case.species))


def neighbour_capacity(case: Case) -> int:
    """The automatic neighbour capacity (contact.neighbour_capacity = 0): sized on the
    radii at the start and the end of soaking (sizing.estimate_capacity)."""
    from .sizing import estimate_capacity

    radii_over_time = [tuple(s.radius_at(t) for s in case.species) for t in (0.0, case.time.soak)]
    return estimate_capacity(radii_over_time, case.contact.skin_fraction)


def _check_f32_resolution(case: Case) -> None:
    import numpy as np

    farthest = max(abs(c) for c in case.box.lower + case.box.upper)
    ulp = float(np.spacing(np.float32(farthest)))
    smallest = min(s.radius for s in case.species)
    if ulp > F32_RESOLUTION_LIMIT * smallest:
        raise CaseError(
            f"execution.precision = \"f32\": positions {farthest:g} m from the origin are resolved to {ulp:.2g} m, "
            f"{ulp / smallest:.1e} of the smallest radius ({smallest:g} m), coarser than the {F32_RESOLUTION_LIMIT:g} "
            f"up to which f32 was measured accurate; use execution.precision = \"f64\", or move the box's "
            f"origin to its centre (every coordinate within {_f32_reach(F32_RESOLUTION_LIMIT * smallest):.3g} m)")


def _f32_reach(ulp: float) -> float:
    """The largest |coordinate| whose f32 ulp is at most ``ulp``."""
    return 2.0 ** (math.floor(math.log2(ulp)) + 24)
