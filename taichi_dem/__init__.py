"""taichi_dem: discrete element simulation of swelling granular beds, on Taichi.

Python API::

    import taichi_dem
    case = taichi_dem.load_case("cases/mixed_sr2.toml")   # or a dict
    sim = taichi_dem.Simulation(case, arch="cpu")
    sim.prepare()            # random generation and settling
    sim.step(100)            # advance 100 time steps
    sim.run()                # soak to the end, writing the run folder
    p = sim.particles()      # numpy arrays: id, species, x, v, omega, radius, mass
"""
from .errors import CaseError, StabilityError, UserError

__version__ = "0.1.0"


def load_case(source, overrides=None):
    """Load and validate a case from a TOML path or a dict (see docs/case-file.md)."""
    from .config import load_case as _load

    return _load(source, overrides=overrides)


def __getattr__(name):
    if name == "Simulation":
        from .simulation import Simulation

        return Simulation
    raise AttributeError(name)


__all__ = ["load_case", "Simulation", "UserError", "CaseError", "StabilityError"]
