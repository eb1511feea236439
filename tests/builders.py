"""Small cases built in code for the tests (dicts in the case-file schema)."""
import copy
import math

import numpy as np

SAP = {"youngs_modulus": 5e4, "poisson_ratio": 0.5, "density": 1600.0, "friction": 0.096, "restitution": 0.5}
STIFF = {"youngs_modulus": 1e7, "poisson_ratio": 0.3, "density": 1000.0, "friction": 0.3, "restitution": 0.5}
WALL = {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096, "restitution": 0.5}


def explicit_case(particles, material=None, radius=2e-3, gravity=(0.0, 0.0, 0.0), walls=(), box=0.1,
                  species=None, time=None, contact=None, wall_material=None, **extra):
    """A case of explicit particles: ``particles`` is a list of dicts with species, x, v, omega."""
    material = dict(material or STIFF)
    mats = {"m": material, "wall": dict(wall_material or WALL)}
    species = species or [{"name": "a", "material": "m", "radius": radius}]
    case = {
        "name": "test",
        "box": {"lower": [-box, -box, -box], "upper": [box, box, box], "walls": list(walls)},
        "gravity": list(gravity),
        "materials": mats,
        "species": species,
        "preparation": {"method": "explicit", "particles": particles},
        "time": dict(time or {}),
        "output": {"renders": False, "plots": False},
    }
    if contact:
        case["contact"] = contact
    case.update(extra)
    return case


def sphere(x, v=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), species="a"):
    return {"species": species, "x": list(x), "v": list(v), "omega": list(omega)}


def generated_case(counts=(60, 10), radii=(2e-3, 4e-3), box=(0.03, 0.03, 0.2), soak=0.2, output=0.1, method="mixed",
                   **extra):
    """A tiny generated bed with the study's materials."""
    names = ["fine", "coarse", "third"][: len(counts)]
    case = {
        "name": "tiny",
        "seed": 3,
        "box": {"lower": [0.0, 0.0, 0.0], "upper": list(box)},
        "materials": {"sap": dict(SAP), "wall": dict(WALL)},
        "species": [{"name": n, "material": "sap", "radius": r, "count": c,
                     "swelling": {"law": "exponential", "rate": 0.003, "diameter_ratio": 6.18}}
                    for n, r, c in zip(names, radii, counts)],
        "preparation": {"method": method},
        "time": {"soak": soak, "output_interval": output},
        "output": {"renders": False, "plots": False},
    }
    if method == "layered":
        case["preparation"]["order"] = list(reversed(names))
    for k, v in extra.items():
        case[k] = copy.deepcopy(v)
    return case


def mass_of(radius, density):
    return density * 4.0 / 3.0 * math.pi * radius ** 3


def hertz_peak_overlap(m_eff, r_eff, y_eff, v):
    """Peak overlap of an elastic Hertz impact at approach speed v (m)."""
    return (15.0 * m_eff * v ** 2 / (16.0 * y_eff * math.sqrt(r_eff))) ** 0.4


def hertz_duration(m_eff, r_eff, y_eff, v):
    """Duration of an elastic Hertz impact (s): 2 int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432
    times delta_max / v (equivalently 2.868 (m*^2 / (R* Y*^2 v))^(1/5))."""
    return 2.9432 * hertz_peak_overlap(m_eff, r_eff, y_eff, v) / v


def brute_force_pairs(x, r, skin):
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    reach = r[:, None] + r[None, :] + skin
    i, j = np.nonzero(np.triu(d < reach, k=1))
    return set(zip(i.tolist(), j.tolist()))


def slots_by_id(engine) -> dict:
    """The slot of each sphere id (0-based): a dense grid renumbers the slots at every build."""
    return {int(k): s for s, k in enumerate(engine.state.ids())}
