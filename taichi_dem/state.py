"""Per-particle state on Taichi fields, with numpy snapshots for writers and analysis."""

import numpy as np
import taichi as ti

from .integrator import sphere_inertia, sphere_inertia_host
from .runtime import host_real


@ti.data_oriented
class ParticleState:
    """Every per-particle field: position x, velocity v, angular velocity omega, force,
    torque, radius, dry radius (before soaking), dry mass, mass, moment of inertia,
    species.  SI units throughout."""

    def __init__(self, count: int, alloc, dtype=float, slots: int | None = None):
        if count <= 0:
            raise ValueError("a state needs at least one particle")
        # count: the spheres of the case; slots: the fields' length (sizing.sphere_slots,
        # at least count), the slots past count unused.
        self.count = count
        self.slots = max(count, slots or count)
        vec = lambda: ti.Vector.field(3, dtype)
        self.x, self.v, self.omega, self.force, self.torque = vec(), vec(), vec(), vec(), vec()
        self.radius = ti.field(dtype)
        self.dry_radius = ti.field(dtype)
        self.dry_mass = ti.field(dtype)
        self.mass = ti.field(dtype)
        self.inertia = ti.field(dtype)
        self.species = ti.field(ti.i32)
        # The sphere's id (0-based, fixed for the run) held in each slot: slots are
        # renumbered in cell order (grid.py); snapshots are in id order.
        self.ident = ti.field(ti.i32)
        # What a contact reads of its partner j sits together (one record per sphere),
        # and so do the loads a contact writes.
        alloc.place(self.slots, self.x, self.v, self.omega, self.radius, self.mass, self.species)
        alloc.place(self.slots, self.force, self.torque)
        alloc.place(self.slots, self.dry_radius, self.dry_mass, self.inertia, self.ident)
        # Spheres 0..active-1 take part; the rest wait (a layered bed adds its upper
        # layers later without a new state).
        self.active = alloc.field(ti.i32)
        # What a sphere carries when it moves to another slot (a renumbering).
        self.carried_fields = [getattr(self, name) for name in self.PER_SPHERE]

    def configure(self, count: int) -> None:
        """Another case's ``count`` spheres in these slots (engine.Engine.take_case)."""
        if not 0 < count <= self.slots:
            raise ValueError(f"{count} spheres do not fit {self.slots} slots")
        self.count = count

    def initialise(self) -> None:
        self.active[None] = self.count

    def load(self, x, v, omega, radius, dry_radius, dry_mass, mass, species):
        """Every sphere's values (arrays of ``count`` rows), in id order."""
        inertia = sphere_inertia_host(np.asarray(mass, float), np.asarray(radius, float))
        for f, values in ((self.x, x), (self.v, v), (self.omega, omega), (self.radius, radius),
                          (self.dry_radius, dry_radius), (self.dry_mass, dry_mass), (self.mass, mass),
                          (self.inertia, inertia)):
            f.from_numpy(self.padded(np.asarray(values, dtype=host_real())))
        self.species.from_numpy(self.padded(np.asarray(species, dtype=np.int32)))
        self.ident.from_numpy(np.arange(self.slots, dtype=np.int32))
        self.force.fill(0.0)
        self.torque.fill(0.0)

    @ti.kernel
    def _write_range(self, start: ti.i32, x: ti.types.ndarray(), radius: ti.types.ndarray(),
                     mass: ti.types.ndarray(), species: ti.types.ndarray()):
        for k in range(x.shape[0]):
            i = start + k
            for d in ti.static(range(3)):
                self.x[i][d] = x[k, d]
            self.v[i] = ti.Vector([0.0, 0.0, 0.0])
            self.omega[i] = ti.Vector([0.0, 0.0, 0.0])
            self.force[i] = ti.Vector([0.0, 0.0, 0.0])  # no loads of a slot's former sphere
            self.torque[i] = ti.Vector([0.0, 0.0, 0.0])
            self.radius[i] = radius[k]
            self.dry_radius[i] = radius[k]
            self.dry_mass[i] = mass[k]
            self.mass[i] = mass[k]
            self.inertia[i] = sphere_inertia(mass[k], radius[k])
            self.species[i] = species[k]
            self.ident[i] = i  # slots below start hold ids below start, in any order

    def append(self, x, radius, mass, species) -> None:
        """Activate more spheres at rest (dry), after the active ones; the state of the
        spheres already active (and their contact history) is untouched."""
        start = self.active_count
        n = len(radius)
        if start + n > self.count:
            raise ValueError(f"state holds {self.count} spheres; cannot add {n} to {start}")
        real = host_real()
        self._write_range(start, np.ascontiguousarray(x, dtype=real),
                          np.ascontiguousarray(radius, dtype=real),
                          np.ascontiguousarray(mass, dtype=real),
                          np.ascontiguousarray(species, dtype=np.int32))
        self.active[None] = start + n

    def padded(self, values: np.ndarray) -> np.ndarray:
        """Per-sphere values of ``count`` (or fewer) rows as the fields' ``slots`` rows,
        zeros after them."""
        if len(values) == self.slots:
            return values
        out = np.zeros((self.slots,) + values.shape[1:], dtype=values.dtype)
        out[:len(values)] = values
        return out

    def checkpoint_fields(self) -> dict:
        """Every field a checkpoint must restore (checkpoint.py), by name."""
        return {**{name: getattr(self, name) for name in self.PER_SPHERE}, "active": self.active}

    @property
    def active_count(self) -> int:
        return int(self.active[None])

    # Per-sphere fields a renumbering permutes (grid.py).
    PER_SPHERE = ("x", "v", "omega", "force", "torque", "radius", "dry_radius", "dry_mass", "mass", "inertia",
                  "species", "ident")

    def ids(self) -> np.ndarray:
        """The 0-based id held by each active slot."""
        return self.ident.to_numpy()[:self.active_count]

    def snapshot(self) -> dict:
        """numpy copies of the active spheres in id order: id (1-based), species, x, v,
        omega, f, radius, mass, dry_radius, dry_mass; reals as float64 whatever the
        fields' precision, so that writers and analysis see one type."""
        n = self.active_count
        fields = {"species": self.species, "x": self.x, "v": self.v, "omega": self.omega,
                  "f": self.force, "radius": self.radius, "mass": self.mass,
                  "dry_radius": self.dry_radius, "dry_mass": self.dry_mass}
        ids = self.ids()
        slot_of = np.empty(n, dtype=np.int64)
        slot_of[ids] = np.arange(n)
        out = {"id": np.arange(1, n + 1, dtype=np.int64)}
        out.update({name: f.to_numpy()[:n][slot_of] for name, f in fields.items()})
        for name in out:
            if out[name].dtype == np.float32:
                out[name] = out[name].astype(np.float64)
        return out
