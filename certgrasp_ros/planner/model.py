"""MIQP1 (the paper's certified-grasping program) as a mixed-integer program, in cm.

Decision variables: finger waypoints p[t] (2 x N) for t = 0..N_T-1, and per constraint
group the auxiliary points and binaries named below. Each paper certificate is one
function; each adds named constraint groups (see `LinearProgram`):

- `add_observability`   final grasp: contacts on the chosen facets of O_r, first-order form
                         closure made linear by the fixed facet tuple (candidates.py);
- `add_invariance`       at every slice of every segment a loop of C-obstacles
                         CO_i(theta) = p_i - R(theta) O_r in the cyclic order 1..N: witness
                         points w_i in CO_i ∩ CO_{i+1}, consecutive witnesses in ONE convex
                         piece of CO_i (piece binaries per obstacle per segment), witnesses
                         in angular sectors around the goal at theta = 0 (winding number 1);
                         the same pieces at both ends of a segment (the paper's non-break
                         condition: the cage persists along the straight segment);
- `add_convergence`      at +-cap[k] a triangulation of the loop with a point in the three
                         chosen C-obstacle pieces of each triangle: the loop's interior is
                         covered, so the component around the goal is compact with limit
                         orientations inside the schedule's range;
- `add_non_penetration`  each finger's segment in one convex free region (binaries per
                         finger per segment), at every free slice of the step;
- `add_initial_box`      optionally, every pose of a requested box Q0 free at t = 1;
- `add_smoothness`       |p''| <= a_max and the paper's cost sum ||p''||^2.

Why the loops make a cage (the argument the margins serve): witnesses with the same pieces
at neighbouring slices and at both ends of a segment are interpolated bilinearly in
(time, theta); the interpolated witness stays in its pieces if the sampled memberships hold
with the margin `interpolation_margin` (arc sagitta + witness motion between slices). The
loops then form a continuous tube of closed curves inside the C-obstacles around the goal
axis for theta in [-cap, cap], closed at both ends by covered caps (a triangulation of the
loop whose triangles' points lie in three C-obstacles each): the free configurations
inside are a compact set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.planner.candidates import CONTACT_END_MARGIN, GraspCandidate
from certgrasp_ros.planner.object_model import CM, ObjectModel, Piece
from certgrasp_ros.planner.program import Affine, LinearProgram, VariableMatrix, scaled, total
from certgrasp_ros.planner.schedule import Schedule

SECTOR_GAP = math.radians(3.0)  # between neighbouring witness sectors
SECTOR_CLEARANCE = 0.05  # cm, witnesses at least this far from the sector lines
WITNESS_STEP = 1.0  # cm, max witness motion between neighbouring slices (sets a margin)
BASE_MARGIN = 0.01  # cm, numerical room on every membership
CAP_MARGIN = 0.01  # cm, depth of the fingers inside the object at a cap
CONTACT_CLEARANCE = 1e-4  # cm: final contacts 1 µm outside O_r (verifier: touch, no overlap)
ACCEL_MAX = 4.0  # cm per step^2 (|p''|_inf)
BOX_SLICE_STEP = math.radians(8.0)  # between the orientations at which Q0's box is kept free


@dataclass
class ModelOptions:
    fingers: int = 4
    form_closure_fraction: float = 0.5  # of the candidate's best LP margin
    caps: tuple[bool, ...] | None = None  # per segment; default all
    accel_max: float = ACCEL_MAX
    # Each finger may only use free regions near its final contact (the candidate LP's):
    # fingers approach their final facets from nearby. Much faster; False searches all.
    regions_near_contact: bool = True
    loop_segments: tuple[int, ...] | None = None  # segments with loops (default: all but last)
    last_segment_cage: bool = True  # loop and cap at the start of the last segment
    final_approach: float = 1.0  # cm: |p(N_T-1) - p(N_T)|_inf, the last (uncapped) squeeze
    region_radius: float = 2.5  # cm: "near" = within this distance of the final contact
    layout_variants: int = 3  # sector layouts per side (N = 4: variants^2 layouts per loop)
    cap_hubs: int = 2  # hub fingers the caps may use (fan covers)
    # Loops of 6+ nodes: every triangulation, not only `cap_hubs` fans (the thin bar with 6
    # fingers needs one that is not a fan), the same at both ends of a segment so that the
    # cap is proven all along it (with two covers it is proven at the ends only: the bar's
    # plans escaped in between).
    every_cover: bool = False
    # Multi-piece objects: a loop may enter a finger's C-obstacle by one convex piece and
    # leave by another (see `loop_nodes`); doubles the loop's witnesses and piece binaries.
    junctions: bool = False
    # With junctions: the fingers whose C-obstacle may host one (None: all). The others keep
    # one piece per segment (exit piece = entry piece): a restriction of the junction model,
    # which HiGHS's presolve shrinks (the T at +-15 deg needs a junction at one finger only).
    junction_fingers: tuple[int, ...] | None = None
    # The paper's robust inner box Q0 = [x1,x2] x [y1,y2] x [th1,th2] (cm, cm, cm, cm, rad,
    # rad): every pose of it is kept free at the first waypoint (see `add_initial_box`).
    q0_box: tuple[float, ...] | None = None


@dataclass
class Miqp1:
    """The built program and handles to its variables."""

    program: LinearProgram
    p: list[VariableMatrix]  # per waypoint, (2, N) cm
    schedule: Schedule
    om: ObjectModel
    candidate: GraspCandidate
    loop: tuple[int, ...] = ()  # cyclic order of the fingers' C-obstacles in the loop
    pieces: list = field(default_factory=list)  # loop nodes per segment (or None)

    def waypoints_cm(self, x: np.ndarray) -> np.ndarray:
        """(N_T, N, 2) finger positions in cm from a solution vector."""
        return np.stack([p.values(x).T for p in self.p])


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def big_m(a_rot: np.ndarray, rhs: np.ndarray, radius: float) -> np.ndarray:
    """Tight big-M per row of a_rot x <= rhs for |x| <= radius: max(radius |a| - rhs, 0)."""
    return np.maximum(radius * np.linalg.norm(a_rot, axis=1) - rhs, 0.0) + 1e-3


def member(
    prog: LinearProgram,
    name: str,
    piece: Piece,
    theta: float,
    x: Affine,
    margin: float,
    choice: Affine | None = None,
    radius: float = 0.0,
) -> None:
    """x ∈ R(theta) piece shrunk by `margin`: A R^T x <= b - margin (if `choice` = 1)."""
    a_rot = piece.A @ rot(theta).T
    rhs = piece.b - margin
    lhs = a_rot @ x
    if choice is not None:
        lhs = lhs + scaled(big_m(a_rot, rhs, radius), choice) - big_m(a_rot, rhs, radius)
    prog.add_le(name, lhs, rhs)


def segment_ends(k: int, schedule: Schedule, last_start: bool = True) -> tuple[int, ...]:
    """Ends of segment k with loops and caps: both, except the last segment's final grasp.

    At the final grasp the component is the single goal pose: neighbouring C-obstacles of
    opposed contacts only touch at the goal, so loops with margins do not exist there, and
    first-order form closure forbids a cap. The last segment gets a tight loop and cap at its
    start (bounding what enters it); its convergence is the verifier's to check.
    """
    if k == schedule.steps - 2:
        return (0,) if last_start else ()
    return (0, 1)


def sagitta_margin(radius: float, delta: float) -> float:
    """Membership margin that keeps a point within `radius` of the origin inside a convex
    set between two orientations `delta` apart at which it is inside: its arc leaves the
    chord by at most the sagitta."""
    return BASE_MARGIN + radius * (1.0 - math.cos(delta / 2.0))


def interpolation_margin(slices, object_radius: float) -> float:
    """Membership margin that keeps bilinearly interpolated witnesses inside their pieces."""
    if len(slices) < 2:
        return BASE_MARGIN
    delta = max(b - a for a, b in zip(slices[:-1], slices[1:], strict=False))
    return sagitta_margin(object_radius, delta) + delta / 4.0 * math.sqrt(2.0) * WITNESS_STEP


def build_miqp1(
    om: ObjectModel,
    schedule: Schedule,
    candidate: GraspCandidate,
    options: ModelOptions,
    loop: tuple[int, ...] | None = None,
) -> Miqp1:
    """Variables, then each certificate's constraint groups, then the cost (paper order)."""
    prog = LinearProgram()
    n, steps = options.fingers, schedule.steps
    x0, y0, x1, y1 = om.box
    p = [
        prog.variable(f"p[{t}]", (2, n), lb=np.tile([x0, y0], n), ub=np.tile([x1, y1], n))
        for t in range(steps)
    ]
    model = Miqp1(
        prog, p, schedule, om, candidate, tuple(loop) if loop is not None else tuple(range(n))
    )
    add_observability(model, options)
    model.pieces = add_invariance(model, options)
    add_convergence(model, options)
    add_final_approach(model, options)
    add_non_penetration(model, options)
    add_smoothness(model, options)
    return model


def final_contacts_guess(om: ObjectModel, candidate: GraspCandidate) -> np.ndarray:
    """The candidate LP's contact points (N, 2) cm."""
    return np.array(
        [om.facets[j].point(r) for j, r in zip(candidate.facets, candidate.rho, strict=True)]
    )


# -- observability (t = N_T) -------------------------------------------------------------------
def add_observability(model: Miqp1, options: ModelOptions) -> None:
    """Contacts on the candidate's facets at the goal, first-order form closure (linear)."""
    prog, om, cand = model.program, model.om, model.candidate
    n = options.fingers
    rho = prog.variable("observability.rho", n, lb=CONTACT_END_MARGIN, ub=1.0 - CONTACT_END_MARGIN)
    final = model.p[-1]
    tau = []
    for i, j in enumerate(cand.facets):
        f = om.facets[j]
        prog.add_eq(
            "observability.contact",
            final.col(i),
            scaled(f.end - f.start, rho[i, 0]) + f.start + CONTACT_CLEARANCE * f.normal,
        )
        force = -f.normal
        tau.append(final[0, i] * force[1] - final[1, i] * force[0])
    gap = 2.0 * om.finger_radius * CM + 0.2
    for i in range(n - 1):
        if cand.facets[i] == cand.facets[i + 1]:
            length = om.facets[cand.facets[i]].length
            prog.add_le("observability.finger_spacing", rho[i, 0] + gap / length, rho[i + 1, 0])
    margin = options.form_closure_fraction * cand.margin
    pos = total([t * w for t, w in zip(tau, cand.positive_ray, strict=True)])
    neg = total([t * w for t, w in zip(tau, cand.negative_ray, strict=True)])
    prog.add("observability.form_closure_positive", pos, lb=margin)
    prog.add("observability.form_closure_negative", neg, ub=-margin)


# -- invariance (loops at every slice, persistence along segments) -----------------------------
def loop_nodes(loop: tuple[int, ...], y_in, y_out, junctions: bool) -> list[tuple]:
    """The loop as a cycle of convex sets: (finger, piece choice) per node.

    Without junctions each finger's C-obstacle is one node (one convex piece per segment).
    With junctions a finger is two nodes, the piece its loop portion enters by and the
    piece it leaves by; the witness between them (a junction) lies in both pieces, so a
    loop may run through the stem and the bar of one C-obstacle of a T. Every loop edge
    still lies in one convex piece, which is all the cage and cap arguments need.
    """
    if not junctions:
        return [(f, y_in) for f in loop]
    return [node for f in loop for node in ((f, y_in), (f, y_out))]


def add_invariance(model: Miqp1, options: ModelOptions) -> list:
    """Loops of C-obstacles enclosing the goal; returns the loop nodes per segment."""
    prog, om, sch = model.program, model.om, model.schedule
    n = options.fingers
    pieces = om.obstacle_pieces
    multi = len(pieces) > 1
    junctions = multi and options.junctions
    radius = om.box_radius + om.object_radius
    layouts = sector_layouts_for(model, n, options.layout_variants)
    choices = []
    for k, slices in enumerate(sch.loop_slices):
        if options.loop_segments is not None and k not in options.loop_segments:
            choices.append(None)
            continue
        y_in = y_out = None
        if multi:
            y_in = _piece_choice(prog, f"invariance.piece[{k}]", len(pieces), n)
            y_out = (
                _piece_choice(prog, f"invariance.exit_piece[{k}]", len(pieces), n)
                if junctions
                else y_in
            )
            if junctions and options.junction_fingers is not None:
                for i in set(range(n)) - set(options.junction_fingers):
                    for a in range(len(pieces)):
                        prog.add_eq("invariance.no_junction", y_out[a, i] - y_in[a, i], 0.0)
        nodes = loop_nodes(model.loop, y_in, y_out, junctions)
        choices.append(nodes)
        margin = interpolation_margin(slices, om.object_radius)
        m = len(nodes)
        for e in segment_ends(k, sch, options.last_segment_cage):
            pt = model.p[k + e]
            prev = None
            for s, theta in enumerate(slices):
                w = prog.variable(f"invariance.witness[{k},{e},{s}]", (2, m), lb=-radius, ub=radius)
                for c in range(m):
                    for finger, y in (nodes[c], nodes[(c + 1) % m]):
                        for a, piece in enumerate(pieces):
                            member(
                                prog,
                                "invariance.loop_overlap",
                                piece,
                                theta,
                                pt.col(finger) - w.col(c),
                                margin,
                                None if y is None else y[a, finger],
                                2 * radius,
                            )
                if prev is not None:
                    prog.add(
                        "invariance.witness_step",
                        w.vec() - prev.vec(),
                        lb=-WITNESS_STEP,
                        ub=WITNESS_STEP,
                    )
                prev = w
                if abs(theta) < 1e-12:
                    add_enclosure(prog, f"[{k},{e}]", w, n, radius, layouts, junctions)
    return choices


def _piece_choice(prog: LinearProgram, name: str, pieces: int, n: int) -> VariableMatrix:
    y = prog.binary(name, (pieces, n))
    for i in range(n):
        prog.add_eq("invariance.one_piece", total([y[a, i] for a in range(pieces)]), 1.0)
    return y


def _spread(variants: int) -> list[float]:
    """Where in a feasible interval of sector boundaries the layouts go (fractions): the
    middle for one, else spread over its middle half, clear of the estimates at its ends."""
    return [0.5] if variants == 1 else [float(f) for f in np.linspace(0.25, 0.75, variants)]


def equal_sector_layouts(
    n: int, variants: int, angles: np.ndarray | None = None
) -> list[np.ndarray]:
    """Equal sectors of 360°/N (N >= 5: consecutive witnesses then differ by < 180°).

    With witness angle estimates (CCW) the rotations are spread over those that put every
    estimate strictly inside its own sector; without (or when none does) every rotation of
    the sectors is offered, `variants` per sector width. Rotations within one width only
    always put witness 0 near angle 0: a square with 5 fingers, whose first witness lies
    below the goal, had no feasible loop at all.
    """
    width = 2.0 * math.pi / n
    if angles is not None:
        a = np.unwrap(np.asarray(angles, dtype=float))
        if np.all(np.diff(a) > 0) and a[-1] - a[0] < 2 * math.pi:
            lo = float(np.max(a - (np.arange(n) + 1) * width))
            hi = float(np.min(a - np.arange(n) * width))
            if hi > lo:
                return [lo + f * (hi - lo) + np.arange(n) * width for f in _spread(variants)]
    return [o * width / variants + np.arange(n) * width for o in range(n * variants)]


def two_line_layouts(angles: np.ndarray, variants: int = 3) -> list[np.ndarray] | None:
    """Sector boundaries (beta_0..beta_3) from estimated witness angles (CCW, N = 4).

    Two lines through the goal: beta_2 = beta_0 + 180°, beta_3 = beta_1 + 180°. beta_0 must
    lie between witnesses 3 and 0 and its opposite between 1 and 2; beta_1 between 0 and 1
    and its opposite between 2 and 3. Returns `variants` layouts spread over the feasible
    intervals (None when the estimates admit no such lines).
    """
    a = np.unwrap(np.asarray(angles, dtype=float))
    if not np.all(np.diff(a) > 0) or a[3] - a[0] >= 2 * math.pi:
        return None
    lo0, hi0 = max(a[3] - 2 * math.pi, a[1] - math.pi), min(a[0], a[2] - math.pi)
    lo1, hi1 = max(a[0], a[2] - math.pi), min(a[1], a[3] - math.pi)
    if hi0 <= lo0 or hi1 <= lo1:
        return None
    fr = _spread(variants)
    out = []
    for f0 in fr:
        for f1 in fr:
            b0 = lo0 + f0 * (hi0 - lo0)
            b1 = lo1 + f1 * (hi1 - lo1)
            out.append(np.array([b0, b1, b0 + math.pi, b1 + math.pi]))
    return out


def add_enclosure(
    prog: LinearProgram,
    tag: str,
    w: VariableMatrix,
    n: int,
    radius: float,
    layouts: list[np.ndarray],
    junctions: bool = False,
) -> None:
    """The loop polygon w_1..w_N winds exactly once around the goal.

    Witness i lies strictly inside sector [beta_i, beta_{i+1}] of one of the `layouts`
    (binary per layout). With N = 4 the layouts are two lines through the goal (each sector
    < 180°, adjacent ones sum to 180°), for N >= 5 equal sectors: every step
    w_i -> w_{i+1} turns by less than 180°, and the steps add up to exactly 360°.
    With junctions (columns 2i junction of finger i, 2i+1 witness i) the junction between
    witnesses i-1 and i lies in the union of their sectors, a cone of at most 180°: the
    detour through it turns by the same angle as the straight step.
    """
    sigma = prog.binary(f"invariance.sector_layout{tag}", len(layouts))
    prog.add_eq("invariance.one_layout", total([sigma[o, 0] for o in range(len(layouts))]), 1.0)
    big = 2.0 * radius
    for o, beta in enumerate(layouts):
        for i in range(n):
            hi = beta[(i + 1) % n] + (2 * math.pi if i == n - 1 else 0.0)
            cones = [(i, beta[i], hi)]
            if junctions:
                cones = [
                    (2 * i + 1, beta[i], hi),
                    (2 * i, beta[i - 1] - (2 * math.pi if i == 0 else 0.0), hi),
                ]
            for col, lo, hi in cones:
                # u_lo x w >= c and w x u_hi >= c (c: clearance from the lines)
                rows = np.array([[-math.sin(lo), math.cos(lo)], [math.sin(hi), -math.cos(hi)]])
                prog.add(
                    "invariance.sector",
                    rows @ w.col(col) - scaled([big, big], sigma[o, 0]) + big,
                    lb=SECTOR_CLEARANCE,
                )


def sector_layouts_for(model: Miqp1, n: int, variants: int = 3) -> list[np.ndarray]:
    """Layouts from the witness estimates of the loop near the final grasp: two lines for
    N = 4, equal sectors for N >= 5 (and for N = 4 when no two lines fit the estimates)."""
    from certgrasp_ros.planner.loop_orders import deepest_common_point

    contacts = final_contacts_guess(model.om, model.candidate)
    normals = np.array([model.om.facets[j].normal for j in model.candidate.facets])
    pts = contacts + 0.3 * normals
    loop = model.loop
    angles = []
    for j in range(n):
        _, wpt = deepest_common_point(model.om, pts[loop[j]], pts[loop[(j + 1) % n]])
        angles.append(math.atan2(wpt[1], wpt[0]))
    if n == 4:
        layouts = two_line_layouts(np.array(angles), variants)
        if layouts:
            return layouts
    return equal_sector_layouts(n, variants, np.array(angles))


# -- convergence (caps at the limit orientations) ----------------------------------------------
def _triangulations(nodes: tuple[int, ...]):
    """Every triangulation of the convex polygon on `nodes` (in order), lazily: the edge
    (first, last) lies in one triangle (first, k, last), and the two sides recurse."""
    if len(nodes) < 3:
        yield ()
        return
    for k in range(1, len(nodes) - 1):
        for left in _triangulations(nodes[: k + 1]):
            for right in _triangulations(nodes[k:]):
                yield left + right + ((nodes[0], nodes[k], nodes[-1]),)


def cap_covers(
    n: int, paired: bool = False, hubs: int = 2, every: bool = False
) -> list[list[tuple[int, int, int]]]:
    """Triangulations of a cycle of n loop nodes the caps may use: the fans of the first
    `hubs` hubs (hub h: triangles (h, j, j+1)); with `every` and 6+ nodes, every
    triangulation (the fans first).

    Any triangulation serves the cover proof (see `add_convergence`), but a fan asks one
    node's C-obstacle to meet every other pair, which a long thin object's cage cannot give:
    turned, a bar covers one end's upper corner and the other end's lower corner, not both
    corners of one end and a far finger, so the thin bar's 6-finger caps need a
    triangulation across the bar's diagonal. For 4 nodes two hubs give both diagonals and
    for 5 every triangulation is a fan; there the cheap levels keep to one (two cost rpg12
    its certificate at +-15 deg, docs/planner.md), so `every` acts from 6 nodes on. For
    junction loops (`paired`: two nodes per finger) the entry node of each finger comes
    first, then the exit nodes."""
    if n == 4:
        order = list(range(2))
    elif paired:
        order = list(range(0, n, 2)) + list(range(1, n, 2))
    else:
        order = list(range(n))
    fans = [[(h, (h + j) % n, (h + j + 1) % n) for j in range(1, n - 1)] for h in order]
    if not every or n < 6:
        return fans[: max(1, hubs)]
    known = {frozenset(frozenset(t) for t in fan) for fan in fans}
    return fans + [
        list(tri)
        for tri in _triangulations(tuple(range(n)))
        if frozenset(frozenset(t) for t in tri) not in known
    ]


def add_convergence(model: Miqp1, options: ModelOptions) -> None:
    """At +-cap[k], at both ends of segment k, the loop's interior is covered (a cap).

    Cover proof: take a triangulation of the polygon of loop nodes (a cover, see
    `cap_covers`) and a point T_t in C_a ∩ C_b ∩ C_c (the nodes' chosen convex pieces) for
    each of its triangles t = (a, b, c). For each node i, the closed polygon from witness
    w_{i-1} along the loop to w_i and back through the T's of the triangles at i lies in
    C_i (all its vertices do, and the piece is convex). These n polygons sum to the loop
    (each connecting edge is run once each way), so a point outside every C_i has winding
    number 0 about each of them and about the loop: every point the loop winds around is
    inside a C-obstacle. Physically: for each triangle one pose of the object at theta =
    cap holds those three fingers. One binary per cover, at each end of the segment (with
    `every_cover` one for both ends). Where both ends take the same cover the cover rows
    are linear in (finger positions, cap points) under the same active rows, so the
    interpolated cap covers the interpolated loop all along the segment; where they differ
    the model proves the cap at the ends only, and the verifier decides in between. The
    two ends' fans are not tied: tied, they cost the benchmark an object at +-15 deg
    (docs/planner.md, Measured alternatives). Triangles shared by several covers share
    their point, which halves the rows of a 6-finger MILP (docs/planner.md, Convergence).
    """
    sch = model.schedule
    caps = options.caps if options.caps is not None else (True,) * len(sch.cap)
    for k, cap in enumerate(sch.cap):
        nodes = model.pieces[k]
        if not caps[k] or nodes is None:
            continue
        paired = len(nodes) == 2 * len(model.loop)
        covers = cap_covers(len(nodes), paired, options.cap_hubs, options.every_cover)
        # each triangle (as first met) and the covers holding it
        triangles: dict[frozenset, tuple[tuple[int, ...], list[int]]] = {}
        for h, cover in enumerate(covers):
            for tri in cover:
                triangles.setdefault(frozenset(tri), (tri, []))[1].append(h)
        tied = options.every_cover and len(covers) > 1
        for sign in (-1, 1):
            _cap_cover_rows(model, k, sign, cap, nodes, len(covers), triangles, tied, options)


def _cap_cover_rows(
    model: Miqp1,
    k: int,
    sign: int,
    cap: float,
    nodes: list,
    n_covers: int,
    triangles: dict,
    tied: bool,
    options: ModelOptions,
) -> None:
    """The cover choice and one cap point per triangle at orientation sign * cap, at each
    end of segment k: the rows of `add_convergence` for one sign of the cap."""
    prog, om = model.program, model.om
    radius = om.box_radius + om.object_radius
    hub = None
    for e in segment_ends(k, model.schedule, options.last_segment_cage):
        tag = f"[{k},{sign},{e}]"
        if hub is None or not tied:
            hub = prog.binary(f"convergence.cap_hub{tag}", n_covers)
            prog.add_eq("convergence.one_hub", total([hub[h, 0] for h in range(n_covers)]), 1.0)
        pt = model.p[k + e]
        for j, (tri, users) in enumerate(triangles.values()):
            # one cap point per triangle, wanted when a cover holding it is chosen
            chosen = total([hub[h, 0] for h in users])
            c = prog.variable(f"convergence.cap_point{tag}[{j}]", 2, lb=-radius, ub=radius)
            for finger, y in (nodes[q] for q in tri):
                for a, piece in enumerate(om.obstacle_pieces):
                    act = chosen if y is None else chosen + y[a, finger] - 1.0
                    member(
                        prog,
                        "convergence.cap_cover",
                        piece,
                        sign * cap,
                        pt.col(finger) - c.col(0),
                        CAP_MARGIN,
                        act,
                        2 * radius,
                    )


def add_final_approach(model: Miqp1, options: ModelOptions) -> None:
    """The last segment is a short squeeze onto the final contacts: each finger starts it
    within `final_approach` (cm, per axis) of its contact, on the free side of the contact
    facet's line. Its loops and caps exist only at its start (see `segment_ends`), so a short,
    inward last motion is what keeps the verifier's sub-steps close to the modelled cage."""
    prog, om = model.program, model.om
    before, final = model.p[-2], model.p[-1]
    d = options.final_approach
    for i, j in enumerate(model.candidate.facets):
        step = before.col(i) - final.col(i)
        prog.add("convergence.final_approach", step, lb=-d, ub=d)
        prog.add("convergence.final_approach", om.facets[j].normal @ step, lb=0.0)


# -- non-penetration ---------------------------------------------------------------------------
def allowed_regions(model: Miqp1, options: ModelOptions) -> list[list[int]]:
    """Per finger, the free regions it may use (all, or those holding its final contact)."""
    om = model.om
    everything = list(range(len(om.regions)))
    if not options.regions_near_contact:
        return [everything] * options.fingers
    from shapely.geometry import Point, Polygon

    polys = [Polygon(reg.vertices) for reg in om.regions]
    out = []
    for q in final_contacts_guess(om, model.candidate):
        near = [
            r for r, poly in enumerate(polys) if poly.distance(Point(q)) <= options.region_radius
        ]
        out.append(near or everything)
    return out


def add_non_penetration(model: Miqp1, options: ModelOptions) -> None:
    """Finger segments in one free region each, at the free slices of the segment."""
    prog, om, sch = model.program, model.om, model.schedule
    n = model.p[0].cols
    regions = om.regions
    radius = om.box_radius
    allowed = allowed_regions(model, options)
    for k in range(sch.steps - 1):
        z = prog.binary(f"non_penetration.region[{k}]", (len(regions), n))
        for i in range(n):
            prog.add_eq("non_penetration.one_region", total([z[r, i] for r in allowed[i]]), 1.0)
            for r in set(range(len(regions))) - set(allowed[i]):
                prog.add_eq("non_penetration.one_region", z[r, i], 0.0)
        for e in (0, 1):
            t = k + e
            slices = set(sch.free_slices[k])
            if t == 0:
                slices |= set(sch.start_slices)
            slices = sorted(slices)
            delta = max((b - a for a, b in zip(slices[:-1], slices[1:], strict=False)), default=0.0)
            for theta in slices:
                is_contact = t == sch.steps - 1 and abs(theta) < 1e-12
                margin = 0.0 if is_contact else sagitta_margin(radius, delta)
                for i in range(n):
                    for r in allowed[i]:
                        member(
                            prog,
                            "non_penetration.free_region",
                            regions[r],
                            theta,
                            model.p[t].col(i),
                            margin,
                            z[r, i] if len(allowed[i]) > 1 else None,
                            radius,
                        )
        if k == 0 and options.q0_box is not None:
            add_initial_box(model, options.q0_box, z, allowed)


def add_initial_box(
    model: Miqp1, box: tuple[float, ...], z: VariableMatrix, allowed: list[list[int]]
) -> None:
    """The paper's robust inner box: the object at every pose of [x1,x2]x[y1,y2]x[th1,th2]
    (cm, rad) misses every finger at t = 1, each finger in its first segment's free region.

    Why that is all the box needs: the box's poses at one orientation form a convex set
    containing the goal position, and it is free, so it cannot meet the caging loop, which
    lies in the C-obstacles; the loop's winding number around the goal (one) is then its
    winding number around the whole box, and the free box is connected to the free goal
    axis. So the box lies in the caged component at t = 1, i.e. in Q0. A finger misses the
    object at every translation of the box at one orientation when its position relative to
    the 4 corners lies in one convex free region (those 4 points span the set); between the
    sampled orientations the arcs stay inside with the sagitta margin.
    """
    prog, om = model.program, model.om
    x1, x2, y1, y2, th1, th2 = box
    corners = {(x, y) for x in (x1, x2) for y in (y1, y2)}
    slices = np.linspace(th1, th2, max(2, math.ceil((th2 - th1) / BOX_SLICE_STEP) + 1))
    delta = (th2 - th1) / (len(slices) - 1)
    for c in sorted(corners):
        reach = om.box_radius + math.hypot(*c)
        margin = sagitta_margin(reach, delta)
        for theta in slices:
            for i in range(model.p[0].cols):
                for r in allowed[i]:
                    member(
                        prog,
                        "initial_box.free_region",
                        om.regions[r],
                        float(theta),
                        model.p[0].col(i) - np.asarray(c),
                        margin,
                        z[r, i] if len(allowed[i]) > 1 else None,
                        reach,
                    )


# -- smoothness and cost -----------------------------------------------------------------------
def add_smoothness(model: Miqp1, options: ModelOptions) -> None:
    """|p''|_inf <= a_max; the paper's cost sum_t sum_i ||p''||^2 (unit time steps)."""
    prog, p = model.program, model.p
    for t in range(1, len(p) - 1):
        acc = p[t + 1].vec() - 2.0 * p[t].vec() + p[t - 1].vec()
        prog.add("smoothness.accel_bound", acc, lb=-options.accel_max, ub=options.accel_max)
        prog.squares.append(acc)
