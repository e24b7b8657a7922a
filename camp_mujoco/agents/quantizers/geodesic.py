"""Geodesic cells: a state belongs to the codevector nearest to it along the explored ground.

Voronoi cells of the Euclidean distance cross walls and racks: the states on both sides of a
rack share one cell, one Q row and one greedy heading, though the heading that is right on
one side drives into the rack or away from the route on the other (`voda`'s cells on
dense_aisles, ``benchmarks/results/grid_vs_oda_2000ep/voda_voronoi_dense_aisles.png``).
Here the distance is measured along the ground the robot has reached (`ExploredGround`):
its visited bins, joined to their 8 (in d dimensions 3^d - 1) neighbours, edges as long as
the step between the bin centres. Each codevector starts at its own bin when that is
visited, otherwise at the visited bin whose mean state is nearest to it (Euclidean); a
multi-source Dijkstra search (``scipy.sparse.csgraph.dijkstra``) gives each visited bin the
start nearest along the graph; when several codevectors start in one bin, the bins reached
from it go to the Euclidean-nearest of them. A visited bin no start reaches keeps the
Euclidean nearest codevector; unvisited bins have no label, and the quantizer assigns their
states by its own (Euclidean) rule. Every state of a visited bin has the bin's cell, so
cell boundaries follow the bin grid (steps of one bin width).

The graph knows no map: bins are adjacent when their centres are one bin step apart, so
with bins at least as wide as one decision's step the states of consecutive decisions lie
in adjacent bins, and two visited bins are joined only where the robot could pass between
them. Where a shelf keeps robot centres a distance D apart (its thickness plus twice the
robot's radius), bins of width < D / 2 on its two sides are never adjacent.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .ground import ExploredGround

__all__ = ["GeodesicCells"]


def _neighbour_offsets(dim: int) -> np.ndarray:
    """Half of the 3^d - 1 neighbour offsets (m, d), one of each pair +-o (the graph is
    undirected)."""
    offsets = [o for o in itertools.product((-1, 0, 1), repeat=dim) if any(o)]
    return np.array([o for o in offsets if o > tuple(-v for v in o)], dtype=np.intp)


class GeodesicCells:
    """Cell labels of the bins of ``ground`` for a codebook (module docstring).

    ``relabel(mu)`` computes them for codevectors mu (K, d); ``labels_of(X)`` reads them
    for states X (m, d), as cells of the codebook of the last relabel (the caller keeps
    them in step)."""

    def __init__(self, ground: ExploredGround):
        self.ground = ground
        self.labels = np.full(ground.count.shape, -1, dtype=np.intp)  # cell of each bin (-1: Euclidean)
        self.n_relabels = 0

    def relabel(self, mu: np.ndarray) -> None:
        """Label every visited bin with its geodesic cell among codevectors mu (K, d)."""
        ground = self.ground
        self.labels.fill(-1)
        self.n_relabels += 1
        visited = np.flatnonzero(ground.count > 0)
        if not len(visited) or not len(mu):
            return
        points = ground.total[visited] / ground.count[visited][:, None]       # (M, d)
        d2 = ((points[:, None, :] - mu[None, :, :]) ** 2).sum(axis=2)         # (M, K)
        start = d2.argmin(axis=0)                                            # (K,) node of each codevector
        node = np.full(self.labels.shape, -1, dtype=np.intp)
        node[visited] = np.arange(len(visited))
        own_bin = node[ground.bins(mu)]
        start = np.where(own_bin >= 0, own_bin, start)  # its own bin when visited
        sources = np.unique(start)
        reached = self._nearest_source(visited, node, sources)               # (M,) node, -9999 if none
        own = start[None, :] == reached[:, None]                             # (M, K)
        label = np.where(own, d2, np.inf).argmin(axis=1)
        unreached = ~own.any(axis=1)
        label[unreached] = d2[unreached].argmin(axis=1)
        self.labels[visited] = label

    def _nearest_source(self, visited: np.ndarray, node: np.ndarray, sources: np.ndarray) -> np.ndarray:
        """For each visited bin (flat indices, M; ``node``: each bin's index into them, -1
        when unvisited), the node of the nearest of ``sources`` along the graph; -9999
        where none is connected."""
        shape = np.array(self.ground.shape)
        coords = np.stack(np.unravel_index(visited, self.ground.shape), axis=1)  # (M, d)
        rows, cols, lengths = [], [], []
        for offset in _neighbour_offsets(coords.shape[1]):
            other = coords + offset
            inside = ((other >= 0) & (other < shape)).all(axis=1)
            j = np.full(len(visited), -1, dtype=np.intp)
            j[inside] = node[np.ravel_multi_index(tuple(other[inside].T), self.ground.shape)]
            linked = j >= 0
            rows.append(np.flatnonzero(linked))
            cols.append(j[linked])
            lengths.append(np.full(int(linked.sum()), self.ground.bin_width * np.sqrt(np.abs(offset).sum())))
        graph = coo_matrix((np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(len(visited), len(visited))).tocsr()
        _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True,
                                 return_predecessors=True)
        return nearest

    def labels_of(self, X: np.ndarray) -> np.ndarray:
        """Geodesic cell (K-index) of each state of X (m, d): its bin's label, -1 where the
        bin has none (an unvisited bin: the caller's Euclidean rule decides)."""
        return self.labels[self.ground.bins(X)]
