"""Checkpoints of a soak: everything a run needs to continue exactly where it was.

A checkpoint (``checkpoint.npz`` in the run folder) holds
- the device state: each owner's checkpoint fields (the particles, the walls' springs
  and lists, the neighbour lists with their springs and build records, the grid's
  skin bookkeeping), read back bit for bit.  Per-sphere fields are stored for the
  case's spheres only, not for the engine's spare slots (sizing.sphere_slots), which
  a restore fills with zeros.  The neighbour lists are stored as their
  listed entries only (:data:`LISTS`: sphere i's first ``neighbour_count[i]`` entries,
  row after row), not at their full capacity: nothing reads an entry past a list's
  count, so restoring the rest as zeros changes no step, and a run may continue with
  another ``contact.neighbour_capacity`` (:data:`RESUMABLE_CHANGES`: the one to raise
  when a bed outgrows its lists) as long as every list fits;
- the host state as JSON: the soaking clock (time, steps, dt, where inside the current
  output interval), the random generator, the sorting clock, the preparation time, the
  case, the arch, precision, mode, thread count and grid layout, and each operation's
  bookmark (how far each file was written).
It is written to ``checkpoint.npz.tmp``, flushed to disk and renamed over the previous
one, so a kill at any moment leaves the previous checkpoint or the new one, whole.

Resuming on the same arch, precision, mode and thread count continues bit for bit as
the uninterrupted run would have: the steps after the checkpoint are the same launches
from the same state.  A different arch or precision is refused (the fields' types and
kernels differ); a different mode or thread count is refused too, because the parallel
pair loop sums forces in a thread-dependent order and the result would drift from the
uninterrupted run by round-off (test_step_paths.py measures how far), and so is another
grid layout (the automatic one is the code's choice, which may change between versions;
a dense grid renumbers the spheres at every build).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import UserError
from .io.atomic import replacing

CHECKPOINT_NAME = "checkpoint.npz"
HOST_KEY = "__host__"
FORMAT = 2  # 1 stored the neighbour lists at full capacity
# The (sphere, capacity) fields stored as listed entries (under NAME + LISTED), and the
# count that lists them.
LISTS = ("grid.neighbours", "grid.springs")
LIST_COUNT = "grid.neighbour_count"
LISTED = ":listed"
# Case keys a resumed run may change: they size buffers, not the physics.
RESUMABLE_CHANGES = ("contact.neighbour_capacity",)


def device_fields(engine) -> dict:
    """Every field the step carries from one step to the next, by a stable name."""
    out = {}
    for owner_name, owner in (("state", engine.state), ("walls", engine.walls), ("grid", engine.grid)):
        for name, field in owner.checkpoint_fields().items():
            out[f"{owner_name}.{name}"] = field
    return out


def write(folder: Path, engine, host: dict) -> Path:
    """Write the run's checkpoint atomically; returns its path."""
    path = Path(folder) / CHECKPOINT_NAME
    state = engine.state
    arrays = {name: _cut(field.to_numpy(), field, state) for name, field in device_fields(engine).items()}
    listed = _listed(arrays[LIST_COUNT], arrays[LISTS[0]].shape[1])
    for name in LISTS:
        arrays[name + LISTED] = arrays.pop(name)[listed]
    arrays[HOST_KEY] = np.frombuffer(json.dumps({"format": FORMAT, **host}, default=_plain).encode(), dtype=np.uint8)
    with replacing(path, durable=True) as fh:  # a full disk: the previous checkpoint stays, the partial one goes
        np.savez(fh, **arrays)
    return path


def read(folder: Path) -> tuple[dict, dict]:
    """(device arrays by name, host state) of a run folder's checkpoint."""
    path = Path(folder) / CHECKPOINT_NAME
    if not path.is_file():
        raise UserError(f"{folder} holds no checkpoint ({CHECKPOINT_NAME}) to resume from; run the case again "
                        "with --overwrite")
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files if name != HOST_KEY}
            host = _host_state(data)
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"{path} cannot be read ({exc}); run the case again with --overwrite") from None
    if host.get("format") not in (1, FORMAT):
        raise UserError(f"{path} is of checkpoint format {host.get('format')}, not {FORMAT}; run the case again "
                        "with --overwrite")
    return arrays, host


def written_workers(folder: Path) -> int:
    """The team size a run folder's checkpoint was written with (1 for checkpoints
    from before teams); 0 when there is no readable checkpoint (read() then says why)."""
    try:
        with np.load(Path(folder) / CHECKPOINT_NAME) as data:
            return int(_host_state(data).get("workers", 1))
    except (OSError, ValueError, KeyError):
        return 0


def _host_state(data) -> dict:
    """The host state a checkpoint's arrays carry (JSON in one byte array)."""
    return json.loads(bytes(data[HOST_KEY]).decode())


def restore(engine, arrays: dict) -> None:
    """Load the device state of a checkpoint into an engine built for the same case."""
    fields = device_fields(engine)
    arrays = dict(arrays)
    for name in LISTS:  # format 1: lists at their full capacity, as listed entries
        if name in arrays and LIST_COUNT in arrays:
            full = arrays.pop(name)
            arrays[name + LISTED] = full[_listed(arrays[LIST_COUNT], full.shape[1])]
    arrays = {name: _pad(values, fields.get(name), engine.state) for name, values in arrays.items()}
    if any(name + LISTED in arrays for name in LISTS):
        counts = arrays.get(LIST_COUNT)
        capacity = engine.capacity
        if counts is None or counts.max(initial=0) > capacity:
            needed = 0 if counts is None else int(counts.max())
            raise UserError(f"a neighbour list in the checkpoint holds {needed} entries, more than this run's "
                            f"contact.neighbour_capacity of {capacity}; resume with --set "
                            f"contact.neighbour_capacity={int(needed * 1.5) + 1} or more")
        for name in LISTS:
            if name + LISTED in arrays:
                arrays[name] = _expand(arrays.pop(name + LISTED), counts, fields[name])
    missing = sorted(set(fields) ^ set(arrays))
    if missing:
        raise UserError(f"the checkpoint does not fit this engine (fields {', '.join(missing)}); run the case "
                        "again with --overwrite")
    for name, field in fields.items():
        values = arrays[name]
        if values.shape != tuple(field.shape) + tuple(np.shape(field.to_numpy())[len(field.shape):]):
            raise UserError(f"the checkpoint's {name} has shape {values.shape}, the engine's "
                            f"{field.to_numpy().shape}; run the case again with --overwrite")
        field.from_numpy(values)


def differing_keys(a, b, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two plain-data cases, but for those a
    resumed run may change (RESUMABLE_CHANGES)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += differing_keys(a.get(key), b.get(key), f"{prefix}{key}.")
        return out
    key = prefix.rstrip(".")
    return [] if a == b or key in RESUMABLE_CHANGES else [key]


def _per_sphere(field, state) -> bool:
    """A field with a row per sphere slot."""
    return field is not None and tuple(field.shape[:1]) == (state.slots,)


def _cut(values: np.ndarray, field, state) -> np.ndarray:
    """A per-sphere field's rows of the case's spheres (the spare slots dropped)."""
    return values[:state.count] if _per_sphere(field, state) else values


def _pad(values: np.ndarray, field, state) -> np.ndarray:
    """A per-sphere field's stored rows with zeros for the spare slots."""
    if not _per_sphere(field, state) or len(values) != state.count:
        return values
    return state.padded(values)


def _listed(counts: np.ndarray, capacity: int) -> np.ndarray:
    """Mask (sphere, capacity) of the listed entries: sphere i's first counts[i]."""
    return np.arange(capacity)[None, :] < counts[:, None]


def _expand(values: np.ndarray, counts: np.ndarray, field) -> np.ndarray:
    """A list field at full capacity from its listed entries, the entries past each
    count zero."""
    shape = tuple(field.shape) + values.shape[1:]
    if values.shape[0] != counts.sum():
        raise UserError(f"the checkpoint's lists ({values.shape}) do not match their counts ({int(counts.sum())} "
                        "entries); run the case again with --overwrite")
    full = np.zeros(shape, dtype=values.dtype)
    full[_listed(counts, shape[1])] = values
    return full


def _plain(value):
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in a checkpoint")
