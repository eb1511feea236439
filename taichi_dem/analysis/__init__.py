"""Mixing and percolation analysis of granular beds (numpy and scipy, no Taichi).

Functions work on any snapshot (positions, radii, masses, species, optionally a
contact list), so they serve taichi_dem runs and other codes' outputs (LIGGGHTS dumps)
alike.  Definitions, units and edge cases: docs/analysis.md.

- :mod:`.segregation`: the segregation index S from contact counts;
- :mod:`.mixing`: Lacey's M1 and Govender's M2 (generalised) on sampling cells;
- :mod:`.cells`: slab or cube sampling cells;
- :mod:`.percolation`: centres of mass, bed height, D_p, v_p, v_b, vbar_p;
- :mod:`.statistics`: X%, Student and Welch t-tests, replicate summaries;
- :mod:`.tracker`: :class:`IndexTracker`, one ``indices.csv`` row per snapshot;
- :mod:`.table`: the whole table from a run folder, a ``.pvd`` series or LIGGGHTS dumps.
"""
from .cells import Box, CellAssignment, SamplingCells
from .contacts import clean_contacts, contact_counts, find_contacts
from .mixing import IndexValue, govender_cell_indices, govender_index, lacey_index
from .percolation import bed_height, centre_of_mass_z, percolation
from .segregation import segregation_index, segregation_index_from_counts
from .statistics import (Summary, TTest, index_change_percent, replicate_summary, second_half,
                         student_t_test, t_test, welch_t_test)
from .tracker import INDEX_COLUMNS, IndexTracker

__all__ = [
    "Box", "CellAssignment", "SamplingCells", "find_contacts", "clean_contacts", "contact_counts",
    "IndexValue", "lacey_index", "govender_index", "govender_cell_indices", "bed_height",
    "centre_of_mass_z", "percolation", "segregation_index", "segregation_index_from_counts",
    "Summary", "TTest", "index_change_percent", "replicate_summary", "second_half",
    "student_t_test", "welch_t_test", "t_test", "INDEX_COLUMNS", "IndexTracker",
]
