"""``taichi-dem export-liggghts RUN [--frame N | --time T] [--out FILE] [--atom-types N]``:
a frame of a run folder as a LIGGGHTS data file (``read_data``, atom_style granular)."""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import arguments


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export-liggghts", help="write a frame of a run as a LIGGGHTS data file (read_data, atom_style granular)",
        description="Write the spheres of one frame of a run folder (default the last) as a LIGGGHTS data file: "
                    "atom_style granular (id type diameter density x y z), velocities and spins, the run's box. "
                    "Atom type = species index + 1 (the title line lists them); atom ids 1..N in the run's "
                    "sphere order.")
    p.add_argument("run", type=Path, help="run folder written by 'taichi-dem run'")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--frame", type=arguments.integer, help="frame N (negative counts from the end; default -1)")
    which.add_argument("--time", type=arguments.non_negative_real, help="the frame nearest this simulated time (s)")
    p.add_argument("--out", type=arguments.output_file, default=None,
                   help="data file to write (default RUN/liggghts_NNNNNN.data, NNNNNN the frame)")
    p.add_argument("--atom-types", type=arguments.positive_int, default=None,
                   help="atom types the file declares (default: the species'); more leaves room for a wall's "
                        "material type in the LIGGGHTS input")
    p.set_defaults(func=export_command)


def export_command(args: argparse.Namespace) -> int:
    out = export_frame(args.run, frame=args.frame, time=args.time, out=args.out, atom_types=args.atom_types)
    print(out)
    return 0


def export_frame(run: str | Path, frame: int | None = None, time: float | None = None, out=None,
                 atom_types: int | None = None) -> Path:
    """Write frame ``frame`` (or the one nearest ``time``; default the last) of the run
    folder ``run`` as a LIGGGHTS data file; returns its path."""
    import numpy as np

    from ..io.liggghts_data import write_data_file
    from ..io.run_folder import RunFolder

    folder = RunFolder(run)
    count = len(folder.frames())
    index = folder.frame_at_time(time) if time is not None else (-1 if frame is None else frame)
    snap = folder.load_frame(index)
    index = index % count
    order = np.argsort(snap["id"], kind="stable") if "id" in snap else np.arange(len(snap["x"]))
    snap = {k: (np.asarray(v)[order] if np.ndim(v) and len(v) == len(order) else v) for k, v in snap.items()}
    names = folder.species_names
    types = np.asarray(snap["species"], dtype=np.int64) + 1
    atom_types = atom_types or len(names)
    box = folder.meta["box"]
    listed = ", ".join(f"type {k + 1} = {n}" for k, n in enumerate(names))
    title = (f"taichi_dem run {folder.meta.get('case_name', folder.path.name)}, frame {index} at t = {snap['t']!r} s: "
             f"{listed} (atom_style granular)")
    out = Path(out) if out else folder.path / f"liggghts_{index:06d}.data"
    write_data_file(out, snap, types, box["lower"], box["upper"], atom_types=atom_types, title=title)
    return out
