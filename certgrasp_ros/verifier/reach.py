"""Conservative reachability of object poses over the whole finger motion.

Time τ runs over [0, N_T − 1] (waypoint w at τ = w; fingers move linearly in between) and
is cut into intervals in which no finger moves more than `max_finger_step`. Orientation is
cut into intervals I_k = [kΔθ, (k+1)Δθ]. A node is one component of a cell's possible free
space (see cspace_cells). Because every free pose of a cell lies in the possible free
space, and a continuous path of the object can only pass from one cell to a neighbouring
one through a pose that is free in both, the nodes reached from the goal's node contain
every pose the object can possibly be in, for every initial pose in the caging component
at τ = 0. (Object paths are monotone in time, so layers are processed forward.)

Nothing is reached lazily out of ±θ_max: reaching that interval is a failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.verifier.cspace_cells import (
    ORIGIN,
    Cell,
    PieceSet,
    components,
    polygonal,
    sure_obstacles,
    sure_obstacles_between,
)

PROOF_DEPTH = 3  # halvings of (τ, θ) tried when proving a stray group holds no free pose


@dataclass
class Layer:
    """A time interval [ta, tb] (ta == tb for an instant) with finger positions at its ends."""

    ta: float
    tb: float
    pa: np.ndarray
    pb: np.ndarray

    @property
    def instant(self) -> bool:
        return self.ta == self.tb


@dataclass
class LayerReach:
    layer: Layer
    nodes: set[tuple[int, int]]  # (k, hole index)
    groups: int = 1
    k_range: tuple[int, int] | None = None
    members: list[set[tuple[int, int]]] = field(default_factory=list)  # θ-linked groups
    pruned: int = 0  # groups proven to contain no free pose (dropped)


@dataclass
class Failure:
    kind: str  # "escape", "theta", "vanish", "start"
    t: float  # waypoint time (1-based, like the paper)
    theta_deg: float
    text: str


@dataclass
class ReachResult:
    start: LayerReach | None  # closure at τ = 0 (the caging component)
    layers: list[LayerReach] = field(default_factory=list)
    instants: list[LayerReach] = field(default_factory=list)  # at waypoints 1..N_T-1
    failure: Failure | None = None
    cells_evaluated: int = 0


class Reach:
    """Lazy cell cache + the layered breadth-first search."""

    def __init__(
        self,
        ps: PieceSet,
        waypoints: np.ndarray,
        dtheta: float,
        theta_max: float,
        max_finger_step: float,
        stop_at_split: bool = False,
    ):
        # stop_at_split: end the search at the first layer whose reachable poses form two
        # groups; such a plan is not certified whatever follows, so a caller that needs only
        # the verdict is spared the later layers
        self.stop_at_split = stop_at_split
        self.ps = ps
        self.wp = waypoints
        self.dtheta = dtheta
        self.kmax = max(2, int(round(theta_max / dtheta)))  # valid k in [-kmax, kmax-1]
        self.layers = time_layers(waypoints, max_finger_step)
        self._cells: dict[tuple[int, int], Cell] = {}
        self._layer_ids: dict[tuple[float, float], int] = {}
        self.cells_evaluated = 0

    # ---- cells -------------------------------------------------------------------------
    def cells(self, layer: Layer, ks: list[int]) -> list[Cell]:
        lid = self._layer_ids.setdefault((layer.ta, layer.tb), len(self._layer_ids))
        missing = sorted({k for k in ks if (lid, k) not in self._cells})
        if missing:
            unions = sure_obstacles(self.ps, layer.pa, layer.pb, self.dtheta, missing)
            for k, u in zip(missing, unions, strict=True):
                self._cells[(lid, k)] = components(u)
            self.cells_evaluated += len(missing)
        return [self._cells[(lid, k)] for k in ks]

    def cell(self, layer: Layer, k: int) -> Cell:
        return self.cells(layer, [k])[0]

    def _theta_deg(self, k: int) -> float:
        return float(np.degrees((k + 0.5) * self.dtheta))

    # ---- search ------------------------------------------------------------------------
    def run(self) -> ReachResult:
        wp = self.wp
        start_layer = Layer(0.0, 0.0, wp[0], wp[0])
        seeds = set()
        for k in (-1, 0):
            c = self.cell(start_layer, k)
            for h, region in enumerate(c.holes):
                if region.covers(ORIGIN):
                    seeds.add((k, h))
        result = ReachResult(start=None)
        if not seeds:
            result.failure = Failure(
                "start",
                1.0,
                0.0,
                "the goal pose is not enclosed at t = 1: the object can escape (not caged)",
            )
            return self._done(result)
        start, fail = self._close(start_layer, seeds)
        result.start = start
        if fail:
            result.failure = fail
            return self._done(result)
        previous = start
        for layer in self.layers:
            nxt, fail = self._advance(previous, layer, close=True)
            if fail:
                result.failure = fail
                return self._done(result)
            if nxt.groups > 1:
                self._prune(nxt)
            result.layers.append(nxt)
            if self.stop_at_split and nxt.groups > 1:
                return self._done(result)
            if abs(layer.tb - round(layer.tb)) < 1e-12:
                inst = Layer(layer.tb, layer.tb, layer.pb, layer.pb)
                snap, fail = self._advance(nxt, inst, close=False)
                if fail:
                    result.failure = fail
                    return self._done(result)
                result.instants.append(snap)
            previous = nxt
        return self._done(result)

    def _done(self, result: ReachResult) -> ReachResult:
        result.cells_evaluated = self.cells_evaluated
        return result

    def _advance(self, prev: LayerReach, layer: Layer, close: bool):
        """Nodes of `layer` that meet a reached node of the previous layer (same k)."""
        ks = sorted({k for k, _ in prev.nodes})
        prev_cells = dict(zip(ks, self.cells(prev.layer, ks), strict=True))
        cells = dict(zip(ks, self.cells(layer, ks), strict=True))
        seeds = set()
        for k, h in prev.nodes:
            region = prev_cells[k].holes[h]
            cell = cells[k]
            if cell.touches_outside(region):
                return None, self._escape(layer, k)
            for h2, other in enumerate(cell.holes):
                if other.intersects(region):
                    seeds.add((k, h2))
        if not seeds:
            return None, Failure(
                "vanish",
                layer.ta + 1.0,
                0.0,
                f"the caging component vanishes at t = {layer.ta + 1.0:.2f}: the fingers "
                "would squeeze or penetrate the object",
            )
        if not close:
            return self._summary(layer, seeds, groups=None), None
        return self._close(layer, seeds)

    def _close(self, layer: Layer, seeds: set[tuple[int, int]]):
        """All nodes of `layer` connected to `seeds` through θ-adjacent cells."""
        parent: dict[tuple[int, int], tuple[int, int]] = {s: s for s in seeds}

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        ks = sorted({k for k, _ in seeds})
        self.cells(layer, sorted(set(ks) | {k - 1 for k in ks} | {k + 1 for k in ks}))
        stack = list(seeds)
        while stack:
            k, h = stack.pop()
            if k <= -self.kmax or k >= self.kmax - 1:
                return None, Failure(
                    "theta",
                    layer.ta + 1.0,
                    self._theta_deg(k),
                    f"the object can rotate to ±{np.degrees(self.kmax * self.dtheta):.0f}° "
                    f"at t = {layer.ta + 1.0:.2f} (not caged in orientation)",
                )
            region = self.cell(layer, k).holes[h]
            for nk in (k - 1, k + 1):
                cell = self.cell(layer, nk)
                if cell.touches_outside(region):
                    return None, self._escape(layer, nk)
                for h2, other in enumerate(cell.holes):
                    if other.intersects(region):
                        node = (nk, h2)
                        if node not in parent:
                            parent[node] = node
                            stack.append(node)
                        ra, rb = find((k, h)), find(node)
                        if ra != rb:
                            parent[ra] = rb
        # Nodes of one cell can also be joined only through other cells; count groups.
        members: dict[tuple[int, int], set] = {}
        for n in parent:
            members.setdefault(find(n), set()).add(n)
        lr = self._summary(layer, set(parent), len(members))
        lr.members = list(members.values())
        return lr, None

    def _summary(self, layer: Layer, nodes: set, groups: int | None) -> LayerReach:
        ks = [k for k, _ in nodes]
        return LayerReach(
            layer=layer,
            nodes=nodes,
            groups=groups if groups is not None else 1,
            k_range=(min(ks), max(ks)),
        )

    # ---- stray groups ------------------------------------------------------------------
    def _prune(self, lr: LayerReach) -> None:
        """Drop θ-linked groups that provably hold no free pose anywhere in their cells.

        The possible free space of a cell can contain pockets made only of the slack of the
        over-approximation. Such a pocket, cut off from the main group, would read as a
        split. A group is dropped only if, after halving its cells in τ and θ up to
        PROOF_DEPTH times, the sure obstacles of the sub-cells cover its regions entirely:
        then no object pose can be there, so dropping it loses nothing.
        """
        keep = [g for g in lr.members if not all(self._node_empty(lr.layer, n) for n in g)]
        lr.pruned = len(lr.members) - len(keep)
        if keep:
            lr.members = keep
            lr.nodes = set().union(*keep)
            lr.groups = len(keep)
            ks = [k for k, _ in lr.nodes]
            lr.k_range = (min(ks), max(ks))

    def _node_empty(self, layer: Layer, node: tuple[int, int]) -> bool:
        k, h = node
        pending = [
            (
                layer.ta,
                layer.tb,
                k * self.dtheta,
                (k + 1) * self.dtheta,
                self.cell(layer, k).holes[h],
            )
        ]
        for _ in range(PROOF_DEPTH):
            nxt = []
            for ta, tb, a, b, region in pending:
                spans = [(ta, tb)] if ta == tb else [(ta, 0.5 * (ta + tb)), (0.5 * (ta + tb), tb)]
                m = 0.5 * (a + b)
                for t0, t1 in spans:
                    pa, pb = self._fingers(layer, t0), self._fingers(layer, t1)
                    sure = sure_obstacles_between(
                        self.ps, pa, pb, np.array([a, m]), np.array([m, b])
                    )
                    for (s0, s1), obstacle in zip(((a, m), (m, b)), sure, strict=True):
                        rest = polygonal(region.difference(obstacle))
                        if not rest.is_empty:
                            nxt.append((t0, t1, s0, s1, rest))
            if not nxt:
                return True
            pending = nxt
        return False

    @staticmethod
    def _fingers(layer: Layer, t: float) -> np.ndarray:
        if layer.tb == layer.ta:
            return layer.pa
        s = (t - layer.ta) / (layer.tb - layer.ta)
        return layer.pa + s * (layer.pb - layer.pa)

    def _escape(self, layer: Layer, k: int) -> Failure:
        t = layer.ta + 1.0
        when = f"t = {t:.2f}" if layer.instant else f"t = {t:.2f}..{layer.tb + 1.0:.2f}"
        return Failure(
            "escape",
            t,
            self._theta_deg(k),
            f"the object can escape at {when} near θ = {self._theta_deg(k):.1f}°",
        )

    # ---- queries on results ------------------------------------------------------------
    def theta_range(self, lr: LayerReach) -> tuple[float, float]:
        lo, hi = lr.k_range
        return lo * self.dtheta, (hi + 1) * self.dtheta

    def regions(self, lr: LayerReach):
        return [self.cell(lr.layer, k).holes[h] for k, h in sorted(lr.nodes)]


def time_layers(waypoints: np.ndarray, max_step: float) -> list[Layer]:
    """Sub-steps of each waypoint segment so that no finger moves more than max_step."""
    layers = []
    for w in range(len(waypoints) - 1):
        a, b = waypoints[w], waypoints[w + 1]
        dist = float(np.max(np.linalg.norm(b - a, axis=1)))
        n = max(1, int(np.ceil(dist / max_step - 1e-9)))
        for j in range(n):
            s0, s1 = j / n, (j + 1) / n
            ta = w + s0
            tb = float(w + 1) if j == n - 1 else w + s1
            layers.append(Layer(ta, tb, a + s0 * (b - a), a + s1 * (b - a) if j < n - 1 else b))
    return layers
