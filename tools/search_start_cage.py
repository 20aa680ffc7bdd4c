"""How much rotation can fingers cage at all? A verifier-only search (planner development tool).

MIQP1 is a sufficient model: when every MIP is infeasible, the question is whether the
geometry or the model is the limit. This tool never uses the MIP. It hill-climbs the
fingers' START positions and scores each try by the rotation half-range alpha such that
the goal's rotation axis {(0, 0, theta) : |theta| <= alpha} is free of the fingers (what
`--theta` promises a user) and lies inside the verifier's caged start component. A start
cage of +-alpha is necessary for any certified plan of +-alpha, so the best score found is
evidence (not proof: a local search) of the largest range a plan could certify.

    python tools/search_start_cage.py OBJECT [--robot NAME [--free-yaw]] [--fingers N]
                                      [--from PLAN.json] [--iters N] [--seed S]
                                      [--finger-radius M] [--json]

Without --from, every final-grasp candidate the planner would use (the robot's, with
--robot) is a seed: its contacts pushed off the object. With --robot the search moves
each gripper's centre and opening with its yaw fixed, inside the stroke, the reach
regions and the hand distance; without, each finger freely.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.gripper_candidates import (
    FEASIBILITY_TOL,
    contacts,
    gripper_grasp_candidates,
    gripper_violation,
)
from certgrasp_ros.planner.object_model import CM, build_object_model
from certgrasp_ros.verifier.certificate import DEFAULTS
from certgrasp_ros.verifier.cspace_cells import prepare_pieces
from certgrasp_ros.verifier.reach import Reach

STEP_DEG = 0.5  # the verifier's orientation slice
LIMIT_DEG = 45.0  # largest half-range scored


class Scorer:
    """Start-cage half-range of finger positions (m), verifier cells + a free-axis check."""

    def __init__(self, obj, radius: float) -> None:
        self.radius = radius
        self.dtheta = math.radians(DEFAULTS["dtheta_deg"])
        self.ps = prepare_pieces(
            [np.asarray(p) for p in obj.pieces],
            radius,
            self.dtheta,
            math.radians(DEFAULTS["disc_step_deg"]),
        )
        body = shapely.union_all([Polygon(p) for p in obj.pieces])
        self.turned = [
            (affinity.rotate(body, a, origin=(0, 0)), affinity.rotate(body, -a, origin=(0, 0)))
            for a in np.arange(STEP_DEG, LIMIT_DEG + 1e-9, STEP_DEG)
        ]
        self.calls = 0

    def axis_free(self, w: np.ndarray) -> float:
        """Largest alpha (deg, on the slice grid) with no finger in the object at (0, 0, theta)."""
        pts = [Point(*p) for p in w]
        for k, pair in enumerate(self.turned):
            if any(b.distance(q) < self.radius for b in pair for q in pts):
                return k * STEP_DEG
        return LIMIT_DEG

    def __call__(self, w: np.ndarray) -> float:
        self.calls += 1
        free = self.axis_free(w)
        if free <= 0.0:
            return -1.0
        reach = Reach(
            self.ps, np.asarray([w]), self.dtheta, math.radians(90.0), DEFAULTS["max_finger_step"]
        )
        start = reach.run().start
        if start is None:
            return -1.0
        lo, hi = (math.degrees(v) for v in reach.theta_range(start))
        return min(free, -lo, hi) + 1e-3 * (hi - lo)  # width breaks ties


class FreeFingers:
    """Each finger moves on its own; it only has to stay out of the object."""

    step_scale = 1.0  # per coordinate, times the climb's step in metres

    def __init__(self, start: np.ndarray, body) -> None:
        self.x0 = np.asarray(start, float).copy()
        self.body = body

    def fingers(self, x: np.ndarray) -> np.ndarray:
        return x

    def feasible(self, x: np.ndarray, radius: float) -> bool:
        return all(self.body.distance(Point(*p)) >= radius for p in x)


class Grippers:
    """Per gripper centre and opening along its fixed yaw, inside its robot limits."""

    step_scale = 1.0

    def __init__(self, start: np.ndarray, gc, body) -> None:
        w = np.asarray(start, float)
        self.gc, self.body = gc, body
        self.axes = []
        x = []
        for g in gc.grippers:
            a, b = g.fingers
            d = w[b] - w[a]
            u = self.axis(g, d)
            self.axes.append(u)
            x.append([*(0.5 * (w[a] + w[b])), float(u @ d)])
        self.x0 = np.array(x)
        self.n = len(w)

    @staticmethod
    def axis(g, d: np.ndarray) -> np.ndarray:
        """The yaw candidate nearest to the seed's direction d (a pushed-off seed is a few
        degrees off its grasp's yaw; off the grid every step would be infeasible)."""
        psi = min(g.yaw_candidates, key=lambda p: -float(np.dot(d, (math.cos(p), math.sin(p)))))
        return np.array([math.cos(psi), math.sin(psi)])

    def fingers(self, x: np.ndarray) -> np.ndarray:
        return self.place(x, self.axes)

    def place(self, x: np.ndarray, axes) -> np.ndarray:
        """Finger positions from each gripper's (centre x, centre y, opening) and axis."""
        w = np.zeros((self.n, 2))
        for g, u, (cx, cy, o) in zip(self.gc.grippers, axes, x[:, :3], strict=True):
            a, b = g.fingers
            w[a] = (cx, cy) - 0.5 * o * u
            w[b] = (cx, cy) + 0.5 * o * u
        return w

    def feasible(self, x: np.ndarray, radius: float) -> bool:
        w = self.fingers(x)
        if gripper_violation(w * CM, self.gc) > FEASIBILITY_TOL:  # the planner's own rules
            return False
        return all(self.body.distance(Point(*p)) >= radius for p in w)


class FreeYawGrippers(Grippers):
    """As Grippers, but each gripper's yaw is a search coordinate too (any angle, fixed for
    the plan): the ceiling a finer yaw set could reach. Opening and reach as the planner's
    rules; the hands' footprints are kept apart by their exact polygon distance (the
    trajectory check's rule), since the planner's separating axes assume grid yaws."""

    def __init__(self, start: np.ndarray, gc, body) -> None:
        super().__init__(start, gc, body)
        psi = [math.atan2(u[1], u[0]) for u in self.axes]
        self.x0 = np.column_stack([self.x0, psi])
        self.step_scale = np.ones(self.x0.shape)
        self.step_scale[:, 3] = 30.0  # a yaw step is 30 rad per metre of the climb's step

    @staticmethod
    def axis(g, d: np.ndarray) -> np.ndarray:
        """The seed's own direction: the yaw is searched from there."""
        return d / np.linalg.norm(d)

    def fingers(self, x: np.ndarray) -> np.ndarray:
        return self.place(x, [np.array([math.cos(p), math.sin(p)]) for p in x[:, 3]])

    def feasible(self, x: np.ndarray, radius: float) -> bool:
        from certgrasp_ros.robot.joint_trajectory import footprint

        w = self.fingers(x)
        # opening and reach by the planner's own rule, each gripper at its searched yaw;
        # the hands' distance below, exactly
        at_yaw = replace(
            self.gc,
            hand_clearance=0.0,
            grippers=tuple(
                replace(g, yaw_candidates=(float(row[3]),), footprint=(0.0, 0.0))
                for g, row in zip(self.gc.grippers, x, strict=True)
            ),
        )
        if gripper_violation(w * CM, at_yaw) > FEASIBILITY_TOL:
            return False
        hands = [footprint(w[g.fingers[0]], w[g.fingers[1]], g.footprint) for g in self.gc.grippers]
        if len(hands) == 2 and hands[0].distance(hands[1]) < self.gc.hand_clearance:
            return False
        return all(self.body.distance(Point(*p)) >= radius for p in w)


def climb(
    space, score: Scorer, iters: int, rng: np.random.Generator, radius: float
) -> tuple[float, np.ndarray]:
    """Accept-if-not-worse random steps of 0.3, 1 or 3 mm on half the coordinates."""
    x = space.x0
    best = score(space.fingers(x)) if space.feasible(x, radius) else -1.0
    for _ in range(iters):
        step = rng.choice([0.3e-3, 1e-3, 3e-3])  # m
        x2 = x + space.step_scale * rng.normal(0.0, step, x.shape) * (rng.random(x.shape) < 0.5)
        if not space.feasible(x2, radius):
            continue
        s = score(space.fingers(x2))
        if s >= best:
            x, best = x2, s
    return best, space.fingers(x)


def pushed_off(
    w: np.ndarray, body, radius: float, rng: np.random.Generator, space_of
) -> object | None:
    """A feasible space around contacts w: small random pushes until the fingers are free."""
    for _ in range(500):
        space = space_of(w + rng.normal(0.0, 1e-3, w.shape))
        if space.feasible(space.x0, radius):
            return space
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("object")
    ap.add_argument("--robot", default=None)
    ap.add_argument("--fingers", type=int, default=4)
    ap.add_argument("--finger-radius", type=float, default=0.004)
    ap.add_argument("--from", dest="plan", default=None, help="seed: a plan's first waypoint")
    ap.add_argument("--iters", type=int, default=1000, help="verifier calls per seed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--free-yaw",
        action="store_true",
        help="with --robot: search each gripper's yaw too (any fixed angle)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    obj = load_object(args.object)
    radius = args.finger_radius
    body = shapely.union_all([Polygon(p) for p in obj.pieces])
    gc = None
    if args.robot:
        from certgrasp_ros.robot.planning_constraints import gripper_constraints

        gc = gripper_constraints(args.robot)

    def space_of(w):
        if gc is None:
            return FreeFingers(w, body)
        return FreeYawGrippers(w, gc, body) if args.free_yaw else Grippers(w, gc, body)

    seeds: list[tuple[str, np.ndarray]] = []
    if args.plan:
        with open(args.plan) as f:
            seeds.append((args.plan, np.asarray(json.load(f)["waypoints"][0], float)))
    else:
        om = build_object_model(obj, radius)
        gap = 2.0 * radius * CM + 0.2
        cands = grasp_candidates(om.facets, args.fingers, gap)
        if gc is not None:
            cands = gripper_grasp_candidates(om, cands, gc, gap)
        for c in cands:
            seeds.append(
                (f"facets {tuple(c.facets)}", contacts(om.facets, tuple(c.facets), c.rho) / CM)
            )
    rng = np.random.default_rng(args.seed)
    score = Scorer(obj, radius)
    t0 = time.perf_counter()
    rows = []
    for name, w in seeds:
        space = space_of(w) if args.plan else pushed_off(w, body, radius, rng, space_of)
        if space is None:
            rows.append({"seed": name, "half_range_deg": None, "start": None})
            continue
        best, fingers = climb(space, score, args.iters, rng, radius)
        half = math.floor(best / STEP_DEG + 1e-6) * STEP_DEG if best >= 0 else None
        rows.append({"seed": name, "half_range_deg": half, "start": fingers.tolist()})
        if not args.json:
            print(
                f"{name}: start cage with the goal axis free: "
                + (f"+-{half:.1f} deg" if half is not None else "none found"),
                flush=True,
            )
    found = [r["half_range_deg"] for r in rows if r["half_range_deg"] is not None]
    summary = {
        "object": args.object,
        "robot": args.robot,
        "fingers": args.fingers,
        "iters_per_seed": args.iters,
        "verifier_calls": score.calls,
        "time_s": round(time.perf_counter() - t0, 1),
        "best_half_range_deg": max(found) if found else None,
        "seeds": rows,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"best +-{summary['best_half_range_deg']} deg over {len(rows)} seeds, "
            f"{score.calls} verifier calls, {summary['time_s']} s"
        )


if __name__ == "__main__":
    main()
