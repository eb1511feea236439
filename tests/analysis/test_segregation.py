import math

import numpy as np
import pytest

from analysis_beds import lattice, layered_bed
from taichi_dem.analysis import (clean_contacts, contact_counts, find_contacts, segregation_index,
                                 segregation_index_from_counts)


def brute_force_pairs(x, r):
    out = []
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            if np.linalg.norm(x[i] - x[j]) < r[i] + r[j]:
                out.append((i, j))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def test_find_contacts_equals_brute_force_on_polydisperse_spheres():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 0.02, size=(300, 3))
    r = rng.uniform(0.0005, 0.002, size=300)
    got = find_contacts(x, r)
    want = brute_force_pairs(x, r)
    assert len(want) > 50
    assert np.array_equal(np.unique(got, axis=0), want)


def test_touching_at_a_point_is_not_a_contact():
    x = np.array([[0.0, 0, 0], [0.5, 0, 0], [1.1, 0, 0]])
    r = np.array([0.25, 0.25, 0.5])  # 0-1 touch exactly; 1-2 overlap by 0.15
    assert find_contacts(x, r).tolist() == [[1, 2]]


def test_separated_layers_give_two():
    bed = layered_bed()
    assert segregation_index(bed["x"], bed["radius"], bed["species"], fine=0, coarse=1) == 2.0


def test_checkerboard_gives_zero():
    x = lattice(6, 6, 6, 0.0019)
    idx = np.rint(x / 0.0019 - 0.5).astype(int)
    species = idx.sum(axis=1) % 2  # every neighbour is of the other species
    r = np.full(len(x), 0.001)
    pairs = find_contacts(x, r)
    assert len(pairs) == 3 * 5 * 36  # nearest neighbours only
    assert segregation_index(x, r, species, 0, 1) == 0.0


def test_random_labels_give_two_thirds():
    rng = np.random.default_rng(7)
    x = lattice(14, 14, 14, 0.0019)
    r = np.full(len(x), 0.001)
    species = rng.integers(0, 2, len(x))
    assert segregation_index(x, r, species, 0, 1) == pytest.approx(2.0 / 3.0, abs=0.03)


def test_counts_by_hand_and_given_contacts():
    species = np.array([0, 0, 1, 1, 2])
    contacts = np.array([[0, 1], [1, 2], [2, 3], [3, 2], [0, 4], [2, 2], [0, 3]])
    # after cleaning: (0,1) ff, (1,2) fc, (2,3) cc, (0,4) other, (0,3) fc
    s = segregation_index(None, None, species, 0, 1, contacts=contacts)
    assert s == pytest.approx(1 / 3 + 1 / 3)
    assert contact_counts(species, np.array([[0, 1], [1, 2], [2, 3], [0, 3]]), 0, 1) == (1, 2, 1)


def test_cleaned_contacts_are_the_sorted_unique_pairs():
    """clean_contacts against its definition: each unordered pair once, no self pair,
    rows in lexicographic order (what np.unique(rows, axis=0) gives)."""
    rng = np.random.default_rng(3)
    n = 50
    contacts = rng.integers(0, n, size=(4000, 2))
    expected = np.unique(np.sort(contacts, axis=1)[contacts[:, 0] != contacts[:, 1]], axis=0)
    cleaned = clean_contacts(contacts, n)
    assert cleaned.dtype == np.int64 and cleaned.shape == expected.shape
    assert np.array_equal(cleaned, expected)
    assert clean_contacts(np.array([[n - 1, 0], [0, n - 1]]), n).tolist() == [[0, n - 1]]


def test_undefined_without_coarse_contacts():
    assert math.isnan(segregation_index_from_counts(0, 0, 5))
    assert segregation_index_from_counts(3, 0, 5) == 2.0


def test_bad_contact_list_is_rejected():
    with pytest.raises(ValueError, match="in \\[0, 3\\)"):
        segregation_index(None, None, np.zeros(3, int), 0, 1, contacts=np.array([[0, 3]]))
