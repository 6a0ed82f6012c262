r"""Communication topology of the followers and their access to the leader.

Followers are numbered ``0 … N−1`` (the paper numbers them 1 … N). ``a_ij > 0`` means that
follower ``i`` receives follower ``j``'s information (for an undirected graph a_ij = a_ji);
``h_i = H_a^i > 0`` means that follower ``i`` hears the leader.

.. math::

    L = D − A,\quad D = \mathrm{diag}\big(\textstyle\sum_j a_{ij}\big),\quad
    \bar H = \mathrm{diag}(H_a),\quad K_i = H_a^i + \textstyle\sum_j a_{ij}.

**Admissibility (Lemma 1, completed).** ``L + H̄`` is nonsingular (positive definite for an
undirected graph) iff every follower receives the leader's information through some chain of
links: for an undirected graph, every connected component contains a follower that hears the
leader; for a directed graph (Remark 5), the leader is the root of a spanning tree. The paper
prints the condition as "L is positive semi-definite and H_a is nonzero", which misses
disconnected graphs. :class:`Topology` rejects anything else and names the followers cut off.

Storage is sparse (CSR), so a team's cost grows with its edges, not N².
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from quadform_env._validation import check_count, check_memory, check_name, check_positive, real_array


def _as_csr(adjacency) -> sp.csr_array:
    if type(adjacency).__module__.startswith("networkx"):
        import networkx as nx

        nodes = sorted(adjacency.nodes)
        if nodes != list(range(len(nodes))):
            raise ValueError("networkx graph nodes must be the integers 0 … N−1 (the follower indices)")
        adjacency = nx.to_scipy_sparse_array(adjacency, nodelist=nodes, weight="weight", format="csr")
    if sp.issparse(adjacency):
        matrix = sp.csr_array(adjacency, dtype=np.float64)
    else:
        dense = real_array(adjacency, "adjacency", allow_bool=True)  # a bool matrix: unit weights
        if dense.ndim != 2 or dense.shape[0] != dense.shape[1]:
            raise ValueError(f"adjacency must be a square (N, N) matrix, got shape {dense.shape}")
        matrix = sp.csr_array(dense)
    if matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"adjacency must be a square (N, N) matrix, got shape {matrix.shape}")
    matrix.sum_duplicates()
    matrix.eliminate_zeros()
    matrix.sort_indices()
    return matrix


class Topology:
    """Follower graph ``A`` plus leader access ``H_a``, validated on construction.

    Args:
        adjacency: (N, N) weights a_ij ≥ 0 with a zero diagonal: a dense array, a scipy
            sparse matrix or a networkx graph on the nodes 0 … N−1 (edge attribute
            ``weight``, default 1). Row i lists whom follower i listens to.
        leader_access: (N,) weights H_a^i ≥ 0 (the paper uses 0/1).
        name: label used in reports.

    Raises:
        ValueError: bad shape, non-finite or negative weights, self-loops, or followers that
            cannot receive the leader's information (the message names them).
    """

    def __init__(self, adjacency, leader_access, name: str = "custom") -> None:
        matrix = _as_csr(adjacency)
        n = matrix.shape[0]
        if n < 1:
            raise ValueError("a topology needs at least one follower")
        if not np.all(np.isfinite(matrix.data)):
            raise ValueError("adjacency weights must be finite")
        if np.any(matrix.data < 0.0):
            raise ValueError("adjacency weights must be >= 0 (negative weights make L indefinite)")
        loops = np.flatnonzero(matrix.diagonal())
        if loops.size:
            raise ValueError(f"adjacency has self-loops at followers {loops.tolist()}; the diagonal must be zero")
        access = real_array(leader_access, "leader_access", allow_bool=True)
        if access.shape != (n,):
            raise ValueError(f"leader_access must have shape ({n},) to match the adjacency, got {access.shape}")
        if not np.all(np.isfinite(access)) or np.any(access < 0.0):
            raise ValueError("leader_access weights must be finite and >= 0")
        self._adjacency = matrix
        self._leader_access = access
        self._leader_access.flags.writeable = False
        self.name = str(name)
        unit = matrix / matrix.data.max() if matrix.nnz else matrix  # sums of weights near 1e308 overflow
        self.directed = bool((abs(unit - unit.T)).sum() > 1e-12 * max(1.0, unit.sum()))
        cut_off = self.unreachable_followers()
        if cut_off.size:
            rule = (
                "the leader must be the root of a spanning tree of the directed graph (Remark 5)"
                if self.directed
                else "every connected component of the follower graph needs a follower that hears the leader"
            )
            listed = cut_off.tolist() if cut_off.size <= 20 else f"{cut_off[:20].tolist()} … ({cut_off.size} in all)"
            raise ValueError(
                f"followers {listed} cannot receive the leader's information: {rule} "
                "(Lemma 1: otherwise L + diag(H_a) is singular)"
            )
        self._build_neighbour_tables()

    # ----------------------------------------------------------------- construction helpers
    @classmethod
    def from_edges(
        cls,
        num_followers: int,
        edges: Iterable[tuple[int, int]],
        informed: Sequence[int] = (0,),
        directed: bool = False,
        name: str = "custom",
    ) -> Topology:
        """Unit-weight graph from an edge list; ``(i, j)`` directed means i listens to j.

        ``informed`` lists the followers that hear the leader (H_a^i = 1).
        """
        num_followers = check_count(num_followers)
        edges = np.asarray(list(edges), dtype=np.int64).reshape(-1, 2)
        if edges.size and (edges.min() < 0 or edges.max() >= num_followers):
            raise ValueError(f"edge endpoints must lie in 0 … {num_followers - 1}")
        rows, cols = edges[:, 0], edges[:, 1]
        if not directed:
            rows, cols = np.concatenate([rows, cols]), np.concatenate([cols, rows])
        adjacency = sp.csr_array(
            (np.ones(rows.size), (rows, cols)), shape=(num_followers, num_followers), dtype=np.float64
        )
        adjacency.data[:] = 1.0  # repeated edges keep unit weight
        return cls(adjacency, _access_vector(num_followers, informed), name=name)

    @classmethod
    def ring(cls, num_followers: int, informed: Sequence[int] = (0,)) -> Topology:
        """Ring 0 − 1 − … − (N−1) − 0."""
        n = check_count(num_followers)
        _check_edges(n, f"a ring topology of {n} followers")
        if n > 2:
            edges = [(i, (i + 1) % n) for i in range(n)]
        else:
            edges = [(0, 1)] if n == 2 else []
        return cls.from_edges(n, edges, informed, name="ring")

    @classmethod
    def path(cls, num_followers: int, informed: Sequence[int] = (0,)) -> Topology:
        """Path 0 − 1 − … − (N−1)."""
        n = check_count(num_followers)
        _check_edges(n, f"a path topology of {n} followers")
        return cls.from_edges(n, [(i, i + 1) for i in range(n - 1)], informed, name="path")

    @classmethod
    def star(cls, num_followers: int, center: int = 0, informed: Sequence[int] | None = None) -> Topology:
        """Star around ``center``; by default only the centre hears the leader."""
        n = check_count(num_followers)
        _check_edges(n, f"a star topology of {n} followers")
        informed = (center,) if informed is None else informed
        return cls.from_edges(n, [(center, j) for j in range(n) if j != center], informed, name="star")

    @classmethod
    def complete(cls, num_followers: int, informed: Sequence[int] = (0,)) -> Topology:
        """Every follower linked to every other."""
        n = check_count(num_followers)
        _check_edges(n * (n - 1) / 2.0, f"a complete topology of {n} followers")
        edges = [(i, j) for i in range(n) for j in range(i + 1, n)]
        return cls.from_edges(n, edges, informed, name="complete")

    @classmethod
    def directed_path(cls, num_followers: int) -> Topology:
        """Chain leader → 0 → 1 → … → N−1 (Remark 5: a spanning tree rooted at the leader)."""
        n = check_count(num_followers)
        _check_edges(n, f"a directed_path topology of {n} followers")
        return cls.from_edges(n, [(i + 1, i) for i in range(n - 1)], (0,), directed=True, name="directed_path")

    @classmethod
    def random_connected(
        cls,
        num_followers: int,
        edge_probability: float = 0.3,
        num_informed: int = 1,
        seed: int = 0,
    ) -> Topology:
        """Random connected undirected graph: a random spanning tree plus each other edge with
        probability ``edge_probability``; ``num_informed`` random followers hear the leader.

        The graph is drawn from ``numpy.random.default_rng(seed)`` (default 0): the same
        arguments give the same graph in every call and every process."""
        n = check_count(num_followers)
        num_informed = check_count(num_informed, "num_informed")
        check_memory(8.0 * n * n * 3, f"a random topology of {n} followers (dense draw of N x N edges)")
        if not 0.0 <= edge_probability <= 1.0:
            raise ValueError(f"edge_probability must lie in [0, 1], got {edge_probability}")
        if not 1 <= num_informed <= n:
            raise ValueError(f"num_informed must lie in 1 … {n}, got {num_informed}")
        rng = np.random.default_rng(seed)
        order = rng.permutation(n)
        edges = {tuple(sorted((int(order[k]), int(order[rng.integers(k)])))) for k in range(1, n)}
        upper = np.triu(rng.random((n, n)) < edge_probability, k=1)
        edges |= {(int(i), int(j)) for i, j in zip(*np.nonzero(upper), strict=True)}
        informed = rng.choice(n, size=num_informed, replace=False)
        return cls.from_edges(n, sorted(edges), informed.tolist(), name="random_connected")

    @classmethod
    def random_geometric(
        cls,
        num_followers: int,
        mean_degree: float = 6.0,
        seed: int = 0,
    ) -> Topology:
        """Random geometric graph in the unit square (links between followers closer than a
        radius chosen for ``mean_degree``), made connected by linking each extra component to
        its nearest neighbour in the rest; the follower nearest the centre hears the leader.
        Built with a k-d tree, so it scales to 10⁵ followers. The points are drawn from
        ``numpy.random.default_rng(seed)`` (default 0): the same arguments give the same graph."""
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        n = check_count(num_followers)
        check_positive(mean_degree, "mean_degree")
        _check_edges(n * (1.0 + mean_degree), f"a geometric topology of {n} followers")
        rng = np.random.default_rng(seed)
        points = rng.random((n, 2))
        radius = math.sqrt(mean_degree / (math.pi * max(n - 1, 1)))
        tree = cKDTree(points)
        pairs = tree.query_pairs(radius, output_type="ndarray")
        edges = [tuple(p) for p in pairs.tolist()]
        graph = sp.csr_array((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else None
        if graph is None:
            graph = sp.csr_array((n, n))
        count, labels = connected_components(graph, directed=False)
        if count > 1:
            main_label = np.bincount(labels).argmax()
            main = np.flatnonzero(labels == main_label)
            main_tree = cKDTree(points[main])
            for component in range(count):
                if component == main_label:
                    continue
                members = np.flatnonzero(labels == component)
                dist, idx = main_tree.query(points[members])
                k = int(np.argmin(dist))
                edges.append((int(members[k]), int(main[idx[k]])))
        center = int(np.argmin(np.sum((points - 0.5) ** 2, axis=1)))
        return cls.from_edges(n, edges, (center,), name="random_geometric")

    @classmethod
    def paper(cls) -> Topology:
        """Default of the paper scenario: ring 1−2−3−4−5−6−1, leader heard by followers 1 and 4
        (0-based: ring of six with ``informed=(0, 3)``, H_a = [1, 0, 0, 1, 0, 0])."""
        topology = cls.ring(6, informed=(0, 3))
        topology.name = "paper"
        return topology

    @classmethod
    def named(cls, name: str, num_followers: int, seed: int = 0) -> Topology:
        """Build a topology by name: ``paper``, ``ring``, ``path``, ``star``, ``complete``,
        ``directed_path``, ``random`` or ``geometric``; ``informed`` defaults to follower 0
        (``ring`` with N = 6 hears the leader at 0 and 3 as in the paper).

        ``random`` and ``geometric`` are drawn from ``seed`` (an integer, default 0), so the
        same name, size and seed give the same graph. Sizes whose edge lists cannot fit in
        memory are refused before anything is built."""
        name = check_name(name, "topology", NAMED_TOPOLOGIES)
        n = check_count(num_followers)
        seed = check_count(seed, "topology_seed", minimum=0)
        edges = {"complete": n * (n - 1) / 2.0, "random": n * n * 0.3 / 2.0 + n, "geometric": 7.0 * n}.get(name, n)
        _check_edges(edges, f"the {name} topology of {n} followers")
        if name == "paper" and n != 6:
            raise ValueError(f"the paper topology has 6 followers, not {n}")
        builders = {
            "paper": lambda: cls.paper(),
            "ring": lambda: cls.ring(n, informed=(0, n // 2) if n > 3 else (0,)),
            "path": lambda: cls.path(n),
            "star": lambda: cls.star(n),
            "complete": lambda: cls.complete(n),
            "directed_path": lambda: cls.directed_path(n),
            "random": lambda: cls.random_connected(n, seed=seed),
            "geometric": lambda: cls.random_geometric(n, seed=seed),
        }
        return builders[name]()

    # ------------------------------------------------------------------------ quantities
    @property
    def num_followers(self) -> int:
        return self._adjacency.shape[0]

    @property
    def adjacency(self) -> sp.csr_array:
        """Sparse (N, N) adjacency, a_ij > 0: follower i listens to follower j."""
        return self._adjacency

    @property
    def leader_access(self) -> np.ndarray:
        """(N,) accessibility vector H_a (read-only)."""
        return self._leader_access

    @property
    def degree(self) -> np.ndarray:
        """(N,) weighted in-degrees Σ_j a_ij."""
        return np.asarray(self._adjacency.sum(axis=1)).ravel()

    @property
    def normaliser(self) -> np.ndarray:
        """(N,) K_i = H_a^i + Σ_j a_ij of eq. (9)."""
        return self._leader_access + self.degree

    def laplacian(self) -> sp.csr_array:
        """Sparse (N, N) Laplacian L = D − A."""
        return sp.csr_array(sp.diags_array(self.degree) - self._adjacency)

    def grounded_laplacian(self) -> sp.csr_array:
        """Sparse (N, N) matrix L + diag(H_a) of eq. (15)."""
        return sp.csr_array(self.laplacian() + sp.diags_array(self._leader_access))

    def dense_adjacency(self) -> np.ndarray:
        return self._adjacency.toarray()

    def neighbours(self, i: int) -> np.ndarray:
        """Indices j with a_ij > 0 (whom follower i listens to), ascending."""
        if not 0 <= i < self.num_followers:
            raise IndexError(f"follower {i} is not in 0 … {self.num_followers - 1}")
        a = self._adjacency
        return a.indices[a.indptr[i] : a.indptr[i + 1]].copy()

    @property
    def max_degree(self) -> int:
        """Largest number of neighbours of any follower (the observation's padding size)."""
        return int(self.neighbour_index.shape[1])

    def unreachable_followers(self) -> np.ndarray:
        """Followers that receive no information from the leader through the links."""
        n = self.num_followers
        # Information flows j → i when a_ij > 0, and leader (node n) → i when h_i > 0.
        flow = sp.csr_array(self._adjacency.T)
        informed = np.flatnonzero(self._leader_access > 0.0)
        leader_row = sp.csr_array((np.ones(informed.size), (np.full(informed.size, n), informed)), shape=(n + 1, n + 1))
        graph = sp.csr_array(sp.block_diag([flow, sp.csr_array((1, 1))], format="csr") + leader_row)
        reached = breadth_first_order(graph, n, directed=True, return_predecessors=False)
        mask = np.ones(n, dtype=bool)
        mask[reached[reached < n]] = False
        return np.flatnonzero(mask)

    def _build_neighbour_tables(self) -> None:
        a = self._adjacency
        counts = np.diff(a.indptr)
        width = int(counts.max()) if counts.size else 0
        n = self.num_followers
        # Padding slots point at the follower itself with weight 0, so gathers stay valid.
        index = np.repeat(np.arange(n)[:, None], max(width, 0), axis=1)
        weight = np.zeros((n, width))
        rows = np.repeat(np.arange(n), counts)
        slots = np.arange(a.nnz) - np.repeat(a.indptr[:-1], counts)
        index[rows, slots] = a.indices
        weight[rows, slots] = a.data
        index.flags.writeable = False
        weight.flags.writeable = False
        self.neighbour_index = index  #: (N, M) neighbour indices, padded with the follower itself
        self.neighbour_weight = weight  #: (N, M) a_ij per slot, 0 in padding

    # -------------------------------------------------------------------------- dunder
    def __repr__(self) -> str:
        kind = "directed" if self.directed else "undirected"
        informed = np.flatnonzero(self._leader_access).tolist()
        informed_text = informed if len(informed) <= 10 else f"{len(informed)} followers"
        return (
            f"Topology(name={self.name!r}, N={self.num_followers}, {kind}, edges={self._adjacency.nnz}, "
            f"informed={informed_text})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Topology):
            return NotImplemented
        return (
            self.num_followers == other.num_followers
            and np.array_equal(self._leader_access, other._leader_access)
            and (abs(self._adjacency - other._adjacency)).sum() == 0
        )

    __hash__ = None  # type: ignore[assignment]


#: Names accepted by :meth:`Topology.named`.
NAMED_TOPOLOGIES = ("paper", "ring", "path", "star", "complete", "directed_path", "random", "geometric")

#: Bytes per edge while a named topology is built (Python edge lists, then the sparse tables).
BYTES_PER_EDGE = 400


def _check_edges(edges: float, what: str) -> None:
    check_memory(BYTES_PER_EDGE * edges, what)


def _access_vector(num_followers: int, informed: Sequence[int]) -> np.ndarray:
    informed = np.asarray(list(informed), dtype=np.int64).ravel()
    if informed.size and (informed.min() < 0 or informed.max() >= num_followers):
        raise ValueError(f"informed followers must lie in 0 … {num_followers - 1}, got {informed.tolist()}")
    access = np.zeros(num_followers)
    access[informed] = 1.0
    return access
