"""Split / merge / prune events and what the Q rows become (rules in quantizers.base)."""

import numpy as np

from camp_mujoco.agents import Merge, Prune, Split, apply_events


def test_split_then_merge_then_prune_by_hand():
    q = np.array([[1.0, 2.0], [3.0, 4.0]])
    n = np.array([[2.0, 0.0], [4.0, 4.0]])
    q1, n1 = apply_events(q, n, [Split(parent=0, child=2)])
    np.testing.assert_allclose(q1, [[1, 2], [3, 4], [1, 2]])      # child copies parent row
    np.testing.assert_allclose(n1, [[1, 0], [4, 4], [1, 0]])      # visits halved between them
    q2, n2 = apply_events(q1, n1, [Merge(keep=1, removed=2)])
    # action 0: (4*3 + 1*1) / 5 = 2.6; action 1: (4*4 + 0*2) / 4 = 4.0
    np.testing.assert_allclose(q2, [[1, 2], [2.6, 4.0]])
    np.testing.assert_allclose(n2, [[1, 0], [5, 4]])
    q3, n3 = apply_events(q2, n2, [Prune(removed=0)])
    np.testing.assert_allclose(q3, [[2.6, 4.0]])
    np.testing.assert_allclose(n3, [[5, 4]])
    # the input tables are not modified
    np.testing.assert_allclose(q, [[1, 2], [3, 4]])


def test_merge_of_unvisited_rows_is_plain_mean():
    q, n = apply_events(np.array([[1.0], [3.0], [7.0]]), np.zeros((3, 1)), [Merge(keep=0, removed=2)])
    np.testing.assert_allclose(q, [[4.0], [3.0]])
