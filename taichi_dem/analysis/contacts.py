"""Touching sphere pairs of a snapshot and their counts by species pair.

A contact is a pair of distinct spheres ``i < j`` with ``|x_i - x_j| < r_i + r_j``
(strictly: spheres that only touch at a point do not count).  When the engine hands
over its own contact list it is used as given (after removing self pairs and
duplicates); otherwise the pairs are found with a k-d tree.
"""
from __future__ import annotations

import numpy as np


def find_contacts(x: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Pairs ``(i, j)``, ``i < j``, of overlapping spheres, as an (M, 2) int64 array.

    ``x`` (N, 3) sphere centres (m), ``radius`` (N,) radii (m).  Candidates come from a
    k-d tree query at twice the largest radius, then the exact test
    ``|x_i - x_j| < r_i + r_j`` keeps the touching ones.  Cost O(N log N) for beds of
    similar sizes; a bed of very unequal sizes queries more candidates but stays exact.
    """
    x = np.asarray(x, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    if len(x) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    from scipy.spatial import cKDTree  # on first use: it costs start-up time a run does not need

    tree = cKDTree(x)
    candidates = tree.query_pairs(r=2.0 * float(radius.max()), output_type="ndarray")
    if len(candidates) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = candidates[:, 0], candidates[:, 1]
    distance = np.linalg.norm(x[i] - x[j], axis=1)
    touching = distance < radius[i] + radius[j]
    pairs = np.sort(candidates[touching], axis=1).astype(np.int64)
    return pairs


def clean_contacts(contacts, sphere_count: int) -> np.ndarray:
    """Validate a contact list given by the caller: an (M, 2) array of sphere indices in
    ``[0, sphere_count)``.  Self pairs are dropped and each unordered pair kept once.
    Raises ValueError for a wrong shape or an index out of range."""
    pairs = np.asarray(contacts)
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ValueError(f"contacts must be an (M, 2) array of sphere indices, got shape {pairs.shape}")
    pairs = pairs.astype(np.int64)
    if pairs.min() < 0 or pairs.max() >= sphere_count:
        raise ValueError(f"contact indices must lie in [0, {sphere_count}); got "
                         f"{pairs.min()} to {pairs.max()}")
    first, second = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    distinct = first != second
    # One key per pair, i * N + j (0 <= j < N): the keys sort as the rows (i, j) do, so
    # their np.unique gives np.unique(rows, axis=0), which sorts rows as records and
    # costs several times more at a run's 10^4 contacts per output.
    keys = np.unique(first[distinct] * sphere_count + second[distinct])
    return np.stack([keys // sphere_count, keys % sphere_count], axis=1)


def contact_counts(species: np.ndarray, contacts: np.ndarray, species_a: int, species_b: int) -> tuple[int, int, int]:
    """Numbers of contacts ``(C_aa, C_ab, C_bb)`` between species indices ``a`` and ``b``.
    Contacts involving any other species are not counted."""
    species = np.asarray(species)
    if len(contacts) == 0:
        return 0, 0, 0
    si = species[contacts[:, 0]]
    sj = species[contacts[:, 1]]
    aa = int(np.count_nonzero((si == species_a) & (sj == species_a)))
    bb = int(np.count_nonzero((si == species_b) & (sj == species_b)))
    ab = int(np.count_nonzero(((si == species_a) & (sj == species_b)) | ((si == species_b) & (sj == species_a))))
    return aa, ab, bb
