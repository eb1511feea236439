"""The study's case matrix (SPEC.md section 2), derived in code from its rules.

Every count and box size is computed here from the study's stated inputs, never
typed: the fine radius, the size ratio, 50/50 solid volume, the porosity of a settled
bed (0.4) and the bed height.  ``python -m taichi_dem.study.matrix --write cases/``
writes one TOML file per case, each with a comment header saying what it is and how
its numbers were derived; ``tests/study/test_case_matrix.py`` checks the files equal
what this module derives and the counts equal the study's table.

Rules (and where the study is silent, our decision):

* Mixed and layered beds: 1997 fine spheres of radius 2 mm (the study's count; it is
  the bed of height 2.23e-2 m at porosity 0.4 in the 0.1 x 0.1 m box, half of it
  fines), coarse radius SR x 2 mm, coarse count ``ceil(1997 / SR^3)``: the smallest
  count whose solid volume is not below the fines'.  The study's table (592, 250, 74,
  32) follows this rule; ``round`` would give 31 at SR 4.
* Scale and cross-section studies (SR 1.5, a given total N): coarse count
  ``round(N / (1 + SR^3))`` (equal solid volume, nearest integer), fines the rest.
* Cross-section study: scaled-up radii, bed height H0 = 0.02 m, square cross-section
  of side ``sqrt(V_solid / ((1 - 0.4) H0))``, rounded to 0.1 mm; box height 1 m.
* Every box must hold the swollen bed: the estimated swollen height (H0 times the
  volume growth of the spheres at the end of soaking, porosity unchanged, an upper
  bound since soft swollen spheres compact) stays below 80 % of the box height
  (checked by :func:`check_box_heights`); the study's 1 m column passes for every case.
"""
from __future__ import annotations

import argparse
import copy
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

# ---------------------------------------------------------------- study inputs
FINE_RADIUS = 2.0e-3            # m, scaled-up system
SMALL_FINE_RADIUS = 2.0e-4      # m, the scale study's small system
MIXED_FINE_COUNT = 1997         # the study's fine count for the size-ratio beds
POROSITY = 0.4                  # of a settled bed, before swelling
CROSS_SECTION_BED_HEIGHT = 0.02  # m, H0 of the cross-section study
SCALED_BOX = (0.1, 0.1, 1.0)    # m
SMALL_BOX = (0.01, 0.01, 0.1)   # m
SCALED_TIME_STEP = 4.0e-4       # s, the study's step for r_f = 2 mm
SMALL_TIME_STEP = 4.0e-5        # s, the study's step for r_f = 0.2 mm
SCALE_SIZE_RATIO = 1.5
SCALE_TOTALS = (500, 1000, 3000)
CROSS_SECTION_TOTALS = (1000, 2000, 3000)
MIXED_SIZE_RATIOS = (1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
KINETIC_RATES = (0.001, 0.003, 0.006)  # 1/s
LAYERED_SIZE_RATIOS = (2.0, 3.0, 4.0)
DEFAULT_RATE = 0.003            # 1/s
DIAMETER_RATIO = 6.18           # final / initial diameter
SOAK = 20.0                     # s
OUTPUT_INTERVAL = 0.5           # s
SEED = 1
CROSS_SECTION_SIDE_ROUNDING = 1e-4  # m
BOX_HEIGHT_MARGIN = 1.25       # box height / estimated swollen bed height, at least

# Materials of the reference case cases/mixed_sr2.toml (the study's Table 1; e = 0.5
# is the project's decision where the study is silent).
MATERIALS = {
    "sap": {"youngs_modulus": 5.0e4, "poisson_ratio": 0.5, "density": 1600.0,
            "friction": 0.096, "restitution": 0.5},
    "wall": {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096,
             "restitution": 0.5},
}
WALLS = ["x-", "x+", "y-", "y+", "z-", "z+"]

# The precision the study's runs take (`taichi-dem reproduce --precision`; the case
# files leave it to the engine's default, f64): over the 20 runs of the study, f32
# moved the final indices about as much as a change of seed does, and made the soaking
# loops 15 % cheaper (docs/study.md, "Precision").
STUDY_PRECISION = "f32"

# Case groups of `taichi-dem reproduce`, in the order of SPEC.md section 2.
GROUP_NAMES = ("scale", "cross_section", "size_ratio_mixed", "kinetics", "layered")


def sphere_volume(radius: float) -> float:
    return 4.0 / 3.0 * math.pi * radius ** 3


def coarse_count_equal_volume(fine_count: int, size_ratio: float) -> int:
    """Coarse spheres for at least the fines' solid volume: ceil(n_f / SR^3)
    (a 1e-9 tolerance keeps an exact quotient from rounding up)."""
    return int(math.ceil(fine_count / size_ratio ** 3 - 1e-9))


def split_total_equal_volume(total: int, size_ratio: float) -> tuple[int, int]:
    """(fine, coarse) counts summing to ``total`` with equal solid volume, the coarse
    count rounded to the nearest integer: n_c = round(N / (1 + SR^3))."""
    coarse = int(round(total / (1.0 + size_ratio ** 3)))
    return total - coarse, coarse


def solid_volume(counts_radii) -> float:
    return sum(n * sphere_volume(r) for n, r in counts_radii)


def bed_height(counts_radii, cross_section_area: float, porosity: float = POROSITY) -> float:
    """Height of a settled bed: V_solid / ((1 - porosity) A)."""
    return solid_volume(counts_radii) / ((1.0 - porosity) * cross_section_area)


def cross_section_side(counts_radii, height: float = CROSS_SECTION_BED_HEIGHT,
                       porosity: float = POROSITY) -> float:
    """Side of the square cross-section holding the bed at ``height``:
    sqrt(V_solid / ((1 - porosity) H0)), rounded to 0.1 mm."""
    side = math.sqrt(solid_volume(counts_radii) / ((1.0 - porosity) * height))
    return round(round(side / CROSS_SECTION_SIDE_ROUNDING) * CROSS_SECTION_SIDE_ROUNDING, 10)


def radius_growth(rate: float, t: float, diameter_ratio: float = DIAMETER_RATIO) -> float:
    """r(t) / r0 = (1 + (Dbar^3 - 1)(1 - exp(-k t)))^(1/3)."""
    return (1.0 + (diameter_ratio ** 3 - 1.0) * (1.0 - math.exp(-rate * t))) ** (1.0 / 3.0)


def fmt_ratio(value: float) -> str:
    """1.5 -> '1.5', 2.0 -> '2' (for case names)."""
    return f"{value:g}"


# ---------------------------------------------------------------- case specs
@dataclass(frozen=True)
class CaseSpec:
    """One case of the matrix: its group, the case data (a load_case dict) and the
    lines of its file's comment header."""

    name: str
    group: str
    data: dict
    header: tuple[str, ...]
    label: str = ""                       # legend text in the study's figures
    parameter: float = math.nan           # the varied quantity (N, SR, k), for figures
    system: str = ""                      # scale study: "small" or "scaled-up"
    derived: dict = field(default_factory=dict)  # numbers behind the header (bed height...)
    # The case whose runs this one reads, where both are the same simulation (same bed,
    # seed and swelling; only the name and description differ): a study runs it once.
    same_run_as: str = ""

    @property
    def file_name(self) -> str:
        return f"{self.name}.toml"

    @property
    def run_name(self) -> str:
        """The case whose run folders hold this case's runs."""
        return self.same_run_as or self.name

    @property
    def counts(self) -> dict[str, int]:
        return {s["name"]: s["count"] for s in self.data["species"]}

    @property
    def box_upper(self) -> tuple[float, float, float]:
        return tuple(self.data["box"]["upper"])


def _species(name: str, radius: float, count: int, rate: float) -> dict:
    return {"name": name, "material": "sap", "radius": radius, "count": count,
            "swelling": {"law": "exponential", "rate": rate, "diameter_ratio": DIAMETER_RATIO}}


def _case(name: str, description: str, box: tuple, fine: tuple, coarse: tuple, rate: float,
          method: str = "mixed", time_step="auto") -> dict:
    data = {
        "name": name,
        "description": description,
        "seed": SEED,
        "gravity": [0.0, 0.0, -9.81],
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [float(v) for v in box], "walls": list(WALLS),
                "wall_material": "wall"},
        "materials": copy.deepcopy(MATERIALS),
        "species": [_species("fine", fine[0], fine[1], rate),
                    _species("coarse", coarse[0], coarse[1], rate)],
        "preparation": {"method": method},
        "time": {"step": time_step, "rayleigh_fraction": 0.2, "soak": SOAK,
                 "output_interval": OUTPUT_INTERVAL},
    }
    if method == "layered":
        data["preparation"]["order"] = ["coarse", "fine"]
    return data


def _bed_lines(n_f, r_f, n_c, r_c, box) -> tuple[list[str], float]:
    area = box[0] * box[1]
    h0 = bed_height([(n_f, r_f), (n_c, r_c)], area)
    vf, vc = n_f * sphere_volume(r_f), n_c * sphere_volume(r_c)
    lines = [f"solid volume: fines {vf:.4g} m^3, coarse {vc:.4g} m^3 (coarse/fine = {vc / vf:.4f});",
             f"settled bed height at porosity {POROSITY:g}: V_solid / ((1 - {POROSITY:g}) A) = {h0:.4g} m."]
    return lines, h0


def scale_cases() -> list[CaseSpec]:
    specs = []
    systems = [("small", SMALL_BOX, SMALL_FINE_RADIUS, SMALL_TIME_STEP),
               ("scaled", SCALED_BOX, FINE_RADIUS, SCALED_TIME_STEP)]
    for system, box, r_f, dt in systems:
        r_c = SCALE_SIZE_RATIO * r_f
        for total in SCALE_TOTALS:
            n_f, n_c = split_total_equal_volume(total, SCALE_SIZE_RATIO)
            name = f"scale_{system}_n{total}"
            long_name = "small system" if system == "small" else "scaled-up system"
            bed, h0 = _bed_lines(n_f, r_f, n_c, r_c, box)
            header = (
                f"Scale study (SPEC.md section 2, group 1), {long_name}: {total} spheres, SR {fmt_ratio(SCALE_SIZE_RATIO)},",
                f"box {box[0]:g} x {box[1]:g} x {box[2]:g} m, r_f = {r_f:g} m, r_c = {r_c:g} m, dt = {dt:g} s (the study's).",
                f"Counts: 50/50 by solid volume, n_c = round(N / (1 + SR^3)) = round({total} / {1 + SCALE_SIZE_RATIO ** 3:g}) = {n_c},",
                f"n_f = N - n_c = {n_f}.",
                *bed,
                "Generated by taichi_dem/study/matrix.py; do not edit by hand.")
            data = _case(name, f"Scale study, {long_name}, {total} spheres, SR {fmt_ratio(SCALE_SIZE_RATIO)}",
                         box, (r_f, n_f), (r_c, n_c), DEFAULT_RATE, time_step=dt)
            specs.append(CaseSpec(name, "scale", data, header, label=f"{long_name}, N = {total}",
                                  parameter=total, system=long_name, derived={"bed_height": h0}))
    return specs


def cross_section_cases() -> list[CaseSpec]:
    specs = []
    r_f, r_c = FINE_RADIUS, SCALE_SIZE_RATIO * FINE_RADIUS
    for total in CROSS_SECTION_TOTALS:
        n_f, n_c = split_total_equal_volume(total, SCALE_SIZE_RATIO)
        side = cross_section_side([(n_f, r_f), (n_c, r_c)])
        box = (side, side, SCALED_BOX[2])
        name = f"cross_n{total}"
        bed, h0 = _bed_lines(n_f, r_f, n_c, r_c, box)
        header = (
            f"Cross-section study (SPEC.md section 2, group 2): {total} spheres, SR {fmt_ratio(SCALE_SIZE_RATIO)}, "
            f"r_f = {r_f:g} m, r_c = {r_c:g} m,",
            f"bed height H0 = {CROSS_SECTION_BED_HEIGHT:g} m fixed, the x and y sides shrunk to hold the bed.",
            f"Counts: n_c = round(N / (1 + SR^3)) = {n_c}, n_f = {n_f}.",
            f"Side = sqrt(V_solid / ((1 - {POROSITY:g}) H0)) = {side:g} m (rounded to 0.1 mm); box height "
            f"{box[2]:g} m holds the swollen bed (~15x the dry volume).",
            *bed,
            "Generated by taichi_dem/study/matrix.py; do not edit by hand.")
        data = _case(name, f"Cross-section study, {total} spheres, H0 = {CROSS_SECTION_BED_HEIGHT:g} m, "
                           f"side {side:g} m", box, (r_f, n_f), (r_c, n_c), DEFAULT_RATE)
        specs.append(CaseSpec(name, "cross_section", data, header, label=f"N = {total}, side {side * 100:.2f} cm",
                              parameter=total, derived={"bed_height": h0, "side": side}))
    return specs


def _size_ratio_case(size_ratio: float, method: str, group: str, rate: float = DEFAULT_RATE,
                     name: str | None = None) -> CaseSpec:
    r_f = FINE_RADIUS
    r_c = round(size_ratio * r_f, 12)
    n_f = MIXED_FINE_COUNT
    n_c = coarse_count_equal_volume(n_f, size_ratio)
    sr = fmt_ratio(size_ratio)
    box = SCALED_BOX
    bed, h0 = _bed_lines(n_f, r_f, n_c, r_c, box)
    if method == "layered":
        what = f"Layered binary bed, SR {sr}: coarse spheres settled first, fines settled on top"
        where = "SPEC.md section 2, group 5"
    elif group == "kinetics":
        what = f"Swelling kinetics, k = {rate:g} 1/s: the SR {sr} mixed bed"
        where = "SPEC.md section 2, group 4"
    else:
        what = f"Mixed binary bed, SR {sr}: both species randomly interleaved"
        where = "SPEC.md section 2, group 3"
    bed_name = f"layered_sr{sr}" if method == "layered" else f"mixed_sr{sr}"  # the size-ratio groups' name
    name = name or bed_name
    header = (
        f"{what} ({where}).",
        f"{n_f} fine spheres (r = {r_f:g} m) and {n_c} coarse (r = {r_c:g} m) in a "
        f"{box[0]:g} x {box[1]:g} x {box[2]:g} m box,",
        f"soaked {SOAK:g} s (k = {rate:g} 1/s, Dbar = {DIAMETER_RATIO:g}); dt = 0.2 x Rayleigh time of the fines.",
        f"Coarse count for equal solid volume: ceil({n_f} / SR^3) = ceil({n_f / size_ratio ** 3:.3f}) = {n_c}.",
        *bed,
        "Generated by taichi_dem/study/matrix.py; do not edit by hand.")
    description = (f"{'Layered' if method == 'layered' else 'Mixed'} binary bed, size ratio {sr}"
                   + (f", k = {rate:g} 1/s" if group == "kinetics" else "") + ", study parameters (Table 1)")
    data = _case(name, description, box, (r_f, n_f), (r_c, n_c), rate, method=method)
    same_run_as = ""
    if group == "kinetics":
        label, parameter = f"k = {rate:g} 1/s", rate
        if rate == DEFAULT_RATE:  # the size-ratio group's bed itself
            same_run_as = bed_name
    else:
        label, parameter = f"SR {sr}", size_ratio
    return CaseSpec(name, group, data, header, label=label, parameter=parameter, derived={"bed_height": h0},
                    same_run_as=same_run_as)


def size_ratio_cases() -> list[CaseSpec]:
    return [_size_ratio_case(sr, "mixed", "size_ratio_mixed") for sr in MIXED_SIZE_RATIOS]


def kinetics_cases() -> list[CaseSpec]:
    return [_size_ratio_case(2.0, "mixed", "kinetics", rate=k, name=f"kinetics_k{k:g}") for k in KINETIC_RATES]


def layered_cases() -> list[CaseSpec]:
    return [_size_ratio_case(sr, "layered", "layered") for sr in LAYERED_SIZE_RATIOS]


def study_cases() -> list[CaseSpec]:
    """Every case of the study, in the order of SPEC.md section 2."""
    return scale_cases() + cross_section_cases() + size_ratio_cases() + kinetics_cases() + layered_cases()


def case_named(name: str) -> CaseSpec:
    """The study's case of that name."""
    return next(spec for spec in study_cases() if spec.name == name)


def cases_by_group() -> dict[str, list[CaseSpec]]:
    groups = {g: [] for g in GROUP_NAMES}
    for spec in study_cases():
        groups[spec.group].append(spec)
    return groups


# Files kept as they are: the reference case is written by hand (the generated case
# equals it, which the tests check); --write leaves it alone.
REFERENCE_FILES = ("mixed_sr2.toml",)


def swollen_bed_height(spec: CaseSpec) -> float:
    """Estimated height of the swollen bed at the end of soaking: H0 times the volume
    growth of the fastest-growing species (porosity unchanged)."""
    growth = max(radius_growth(s["swelling"]["rate"], spec.data["time"]["soak"]) for s in spec.data["species"])
    return spec.derived["bed_height"] * growth ** 3


def check_box_heights(specs=None) -> None:
    """Every box at least 1.25 times as tall as its estimated swollen bed."""
    for spec in specs or study_cases():
        need = BOX_HEIGHT_MARGIN * swollen_bed_height(spec)
        if spec.box_upper[2] < need:
            raise ValueError(f"{spec.name}: box height {spec.box_upper[2]:g} m is below {BOX_HEIGHT_MARGIN:g} x "
                             f"the swollen bed height estimate ({need:.3g} m)")


# ---------------------------------------------------------------- quick variants
@dataclass(frozen=True)
class QuickSettings:
    """A reduced study: every count divided by ``count_divisor`` (at least one sphere),
    the x and y sides by sqrt(count_divisor) so the bed keeps its height, and the
    soaking shortened to ``soak`` s."""

    count_divisor: float = 4.0
    soak: float = 5.0

    def overrides(self, spec: CaseSpec) -> list[str]:
        """``--set`` overrides turning ``spec`` into its quick variant."""
        shrink = math.sqrt(self.count_divisor)
        lower = spec.data["box"]["lower"]
        upper = list(spec.data["box"]["upper"])
        upper = [lower[0] + (upper[0] - lower[0]) / shrink, lower[1] + (upper[1] - lower[1]) / shrink, upper[2]]
        out = [f"time.soak={self.soak:g}",
               "box.upper=[" + ", ".join(repr(round(v, 10)) for v in upper) + "]"]
        for s in spec.data["species"]:
            out.append(f"species.{s['name']}.count={max(1, int(round(s['count'] / self.count_divisor)))}")
        return out


# ---------------------------------------------------------------- TOML writer
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def to_toml(spec: CaseSpec) -> str:
    """The case file of ``spec``: the comment header, then the tables, in the layout of
    cases/mixed_sr2.toml."""
    d = spec.data
    lines = [f"# {h}" for h in spec.header]
    for key in ("name", "description", "seed", "gravity"):
        lines.append(f"{key} = {_toml_value(d[key])}")
    lines += ["", "[box]"] + [f"{k} = {_toml_value(v)}" for k, v in d["box"].items()]
    for mat, props in d["materials"].items():
        lines += ["", f"[materials.{mat}]"] + [f"{k} = {_toml_value(v)}" for k, v in props.items()]
    for s in d["species"]:
        lines += ["", "[[species]]"] + [f"{k} = {_toml_value(v)}" for k, v in s.items()]
    lines += ["", "[preparation]"] + [f"{k} = {_toml_value(v)}" for k, v in d["preparation"].items()]
    lines += ["", "[time]"] + [f"{k} = {_toml_value(v)}" for k, v in d["time"].items()]
    return "\n".join(lines) + "\n"


def write_cases(directory, specs=None, overwrite_reference: bool = False) -> list[Path]:
    """Write every case file into ``directory``; the reference files are left alone
    unless ``overwrite_reference``.  Returns the paths written."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in specs or study_cases():
        path = directory / spec.file_name
        if spec.file_name in REFERENCE_FILES and path.exists() and not overwrite_reference:
            continue
        path.write_text(to_toml(spec))
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m taichi_dem.study.matrix",
                                     description="The study's case matrix (SPEC.md section 2).")
    parser.add_argument("--write", metavar="DIR", help="write the case files into DIR (e.g. cases/)")
    args = parser.parse_args(argv)
    check_box_heights()
    specs = study_cases()
    for spec in specs:
        counts = ", ".join(f"{k} {v}" for k, v in spec.counts.items())
        box = " x ".join(f"{v:g}" for v in spec.box_upper)
        print(f"{spec.group:17s} {spec.name:20s} {counts:24s} box {box} m, H0 {spec.derived['bed_height']:.4g} m")
    if args.write:
        for path in write_cases(args.write, specs):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
