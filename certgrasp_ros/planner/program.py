"""A small mixed-integer linear program with a convex quadratic cost, solved through CasADi.

The model is written like Drake's MathematicalProgram: named variable blocks, affine
expressions in them, named constraint groups `lb <= expr <= ub`, a cost. It is assembled
straight into sparse matrices (`Affine` keeps a dense coefficient block over the few
variables an expression touches: building MIQP1 this way takes tens of milliseconds, where
CasADi SX expressions took seconds), and it is solved through `casadi.conic` (HiGHS by
default; CasADi's Gurobi plugin when a licensed library loads) or `casadi.nlpsol`
('bonmin'). Every group keeps its name, so a point can be checked group by group
(`violations`) and tests can feed hand-made points that must satisfy or violate a group.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sp

from certgrasp_ros.errors import InputError

SOLVERS = ("highs", "gurobi", "bonmin")
# The MILPs have a zero objective, so HiGHS stops at its first incumbent. Its root
# feasibility-jump heuristic rarely supplies one here and costs more than it saves, on every
# benchmark object that certifies (docs/benchmarks.md, HiGHS options).
MILP_HIGHS_OPTIONS = {"mip_heuristic_run_feasibility_jump": False}
QP_REGULARISATION = 1e-6
# cm: largest row/bound violation accepted from the first-order polish (ProxQP); 1e-9 m
POLISH_FEASIBILITY_TOL = 1e-7
# s (at least), times (rows / POLISH_HIGHS_ROWS)^2 for larger QPs: HiGHS polish attempt
# before ProxQP takes over. HiGHS answers small QPs (< 5 k rows) at once or stalls (the
# square), so their budget is short; ProxQP, which has no time limit of its own, needs
# about a minute on the T's junction-loop QPs (9.6 k rows) that HiGHS solves in seconds,
# so a large QP's budget must cover HiGHS even with the other core busy. Quadratic, as
# active-set QP time grows faster than the row count: 9.6 k rows get about 15 s, above
# what HiGHS needs there (docs/planner.md, Cost).
POLISH_HIGHS_TIME = 1.0
POLISH_HIGHS_ROWS = 2500


class Affine:
    """An affine vector expression C x[idx] + c0 (C dense (m, k) over variable indices idx)."""

    __slots__ = ("idx", "C", "c0")
    __array_ufunc__ = None  # numpy defers `M @ expr` and `array + expr` to Affine

    def __init__(self, idx, C, c0) -> None:
        self.idx = np.asarray(idx, dtype=np.int64)
        self.C = np.asarray(C, dtype=float).reshape(-1, len(self.idx))
        self.c0 = np.asarray(c0, dtype=float).reshape(-1)

    @staticmethod
    def constant(values) -> Affine:
        v = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
        return Affine(np.zeros(0, np.int64), np.zeros((len(v), 0)), v)

    @property
    def size(self) -> int:
        return len(self.c0)

    def _aligned(self, other: Affine):
        idx = np.union1d(self.idx, other.idx)
        a = np.zeros((self.size, len(idx)))
        b = np.zeros((other.size, len(idx)))
        a[:, np.searchsorted(idx, self.idx)] = self.C
        b[:, np.searchsorted(idx, other.idx)] = other.C
        return idx, a, b

    def __add__(self, other) -> Affine:
        if not isinstance(other, Affine):
            return Affine(self.idx, self.C, self.c0 + np.asarray(other, float).ravel())
        idx, a, b = self._aligned(other)
        return Affine(idx, a + b, self.c0 + other.c0)

    __radd__ = __add__

    def __neg__(self) -> Affine:
        return Affine(self.idx, -self.C, -self.c0)

    def __sub__(self, other) -> Affine:
        return self + (-other if isinstance(other, Affine) else -np.asarray(other, float))

    def __rsub__(self, other) -> Affine:
        return (-self) + other

    def __mul__(self, s: float) -> Affine:
        return Affine(self.idx, self.C * float(s), self.c0 * float(s))

    __rmul__ = __mul__

    def __rmatmul__(self, M) -> Affine:
        M = np.atleast_2d(np.asarray(M, dtype=float))
        return Affine(self.idx, M @ self.C, M @ self.c0)

    def __getitem__(self, k) -> Affine:
        rows = np.atleast_1d(np.arange(self.size)[k])
        return Affine(self.idx, self.C[rows], self.c0[rows])

    def value(self, x: np.ndarray) -> np.ndarray:
        return self.C @ x[self.idx] + self.c0


def scaled(vector, scalar: Affine) -> Affine:
    """The vector expression `vector * scalar` for a numeric vector and a scalar expression."""
    v = np.asarray(vector, dtype=float).reshape(-1, 1)
    return Affine(scalar.idx, v @ scalar.C, v[:, 0] * scalar.c0[0])


def vstack(items: list[Affine]) -> Affine:
    out = items[0]
    for it in items[1:]:
        idx, a, b = out._aligned(it)
        out = Affine(idx, np.vstack([a, b]), np.concatenate([out.c0, it.c0]))
    return out


def total(items: list[Affine]) -> Affine:
    out = items[0]
    for it in items[1:]:
        out = out + it
    return out


class VariableMatrix:
    """A named (rows, cols) block of variables; entries, columns and rows as `Affine`."""

    def __init__(self, name: str, start: int, rows: int, cols: int, binary: bool) -> None:
        self.name, self.start, self.rows, self.cols, self.binary = name, start, rows, cols, binary

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def indices(self) -> np.ndarray:
        return np.arange(self.start, self.start + self.size)

    def index(self, r: int, c: int) -> int:
        return self.start + r + self.rows * c  # column-major

    def __getitem__(self, rc) -> Affine:
        r, c = rc
        return Affine([self.index(r, c)], [[1.0]], [0.0])

    def col(self, c: int) -> Affine:
        idx = [self.index(r, c) for r in range(self.rows)]
        return Affine(idx, np.eye(self.rows), np.zeros(self.rows))

    def row(self, r: int) -> Affine:
        idx = [self.index(r, c) for c in range(self.cols)]
        return Affine(idx, np.eye(self.cols), np.zeros(self.cols))

    def vec(self) -> Affine:
        return Affine(self.indices, np.eye(self.size), np.zeros(self.size))

    def values(self, x: np.ndarray) -> np.ndarray:
        return x[self.indices].reshape((self.rows, self.cols), order="F")


@dataclass
class ConstraintGroup:
    name: str
    expr: Affine
    lb: np.ndarray
    ub: np.ndarray


@dataclass
class SolveResult:
    status: str
    success: bool
    x: np.ndarray | None
    objective: float | None
    solve_time_s: float
    stats: dict = field(default_factory=dict)


class LinearProgram:
    """Variables, named linear constraint groups, and a cost (linear + sum of squares)."""

    def __init__(self) -> None:
        self.blocks: dict[str, VariableMatrix] = {}
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self.groups: list[ConstraintGroup] = []
        self.linear_cost: Affine | None = None
        self.squares: list[Affine] = []  # cost += sum ||term||^2
        self._size = 0

    def variable(self, name: str, shape, lb=-np.inf, ub=np.inf, binary=False) -> VariableMatrix:
        rows, cols = (shape, 1) if isinstance(shape, int) else shape
        if name in self.blocks:
            raise ValueError(f"variable block '{name}' defined twice")
        block = VariableMatrix(name, self._size, rows, cols, binary)
        n = block.size
        self._lb.append(
            np.broadcast_to(
                np.asarray(0.0 if binary else lb, float).ravel()
                if np.ndim(lb)
                else (0.0 if binary else lb),
                (n,),
            ).copy()
        )
        self._ub.append(
            np.broadcast_to(
                np.asarray(1.0 if binary else ub, float).ravel()
                if np.ndim(ub)
                else (1.0 if binary else ub),
                (n,),
            ).copy()
        )
        self.blocks[name] = block
        self._size += n
        return block

    def binary(self, name: str, shape) -> VariableMatrix:
        return self.variable(name, shape, binary=True)

    @property
    def num_variables(self) -> int:
        return self._size

    @property
    def num_binaries(self) -> int:
        return sum(b.size for b in self.blocks.values() if b.binary)

    @property
    def num_constraints(self) -> int:
        return sum(g.expr.size for g in self.groups)

    def add(self, name: str, expr: Affine, lb=-np.inf, ub=np.inf) -> None:
        n = expr.size
        if n == 0:
            return
        lo = np.broadcast_to(np.asarray(lb, float).ravel() if np.ndim(lb) else lb, (n,))
        hi = np.broadcast_to(np.asarray(ub, float).ravel() if np.ndim(ub) else ub, (n,))
        self.groups.append(ConstraintGroup(name, expr, np.array(lo), np.array(hi)))

    def add_le(self, name: str, lhs: Affine, rhs) -> None:
        self.add(name, lhs - rhs, ub=0.0)

    def add_eq(self, name: str, lhs: Affine, rhs) -> None:
        self.add(name, lhs - rhs, lb=0.0, ub=0.0)

    def group_names(self) -> list[str]:
        return list(dict.fromkeys(g.name for g in self.groups))

    def violations(self, values, tol: float = 1e-6) -> dict[str, float]:
        """Largest violation per constraint group (and bounds) at a point."""
        x = self.stack(values)
        out: dict[str, float] = {}
        for g in self.groups:
            val = g.expr.value(x)
            worst = float(np.max(np.maximum(g.lb - val, val - g.ub), initial=0.0))
            if worst > tol:
                out[g.name] = max(out.get(g.name, 0.0), worst)
        lbx, ubx = np.concatenate(self._lb), np.concatenate(self._ub)
        worst = float(np.max(np.maximum(lbx - x, x - ubx), initial=0.0))
        if worst > tol:
            out["variable_bounds"] = worst
        return out

    def stack(self, values) -> np.ndarray:
        """A full x from a dict {block name: values (rows, cols)}; missing blocks are 0."""
        if isinstance(values, np.ndarray):
            return values
        x = np.zeros(self._size)
        for name, val in values.items():
            b = self.blocks[name]
            x[b.indices] = np.asarray(val, float).reshape((b.rows, b.cols)).ravel(order="F")
        return x

    def matrices(self) -> dict:
        """Conic data: A (scipy csc), lba, uba, lbx, ubx, g, H (scipy csc), discrete."""
        rows, cols, vals, lb, ub = [], [], [], [], []
        offset = 0
        for g in self.groups:
            m, k = g.expr.C.shape
            rows.append(np.repeat(np.arange(offset, offset + m), k))
            cols.append(np.tile(g.expr.idx, m))
            vals.append(g.expr.C.ravel())
            lb.append(g.lb - g.expr.c0)
            ub.append(g.ub - g.expr.c0)
            offset += m
        a_mat = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(offset, self._size),
        )
        a_mat.eliminate_zeros()
        grad = np.zeros(self._size)
        if self.linear_cost is not None:
            np.add.at(grad, self.linear_cost.idx, self.linear_cost.C[0])
        hess = sp.csc_matrix((self._size, self._size))
        for term in self.squares:
            block = 2.0 * term.C.T @ term.C
            ii, jj = np.meshgrid(term.idx, term.idx, indexing="ij")
            hess = hess + sp.csc_matrix((block.ravel(), (ii.ravel(), jj.ravel())), shape=hess.shape)
            np.add.at(grad, term.idx, 2.0 * term.C.T @ term.c0)
        discrete = np.concatenate([[b.binary] * b.size for b in self.blocks.values()])
        return {
            "A": a_mat,
            "lba": np.concatenate(lb),
            "uba": np.concatenate(ub),
            "lbx": np.concatenate(self._lb),
            "ubx": np.concatenate(self._ub),
            "g": grad,
            "H": hess,
            "discrete": discrete.astype(bool),
        }

    def quadratic_value(self, x: np.ndarray) -> float:
        return float(sum(np.sum(t.value(x) ** 2) for t in self.squares))


def _dm(mat: sp.spmatrix) -> ca.DM:
    mat = sp.csc_matrix(mat)
    mat.sort_indices()
    spars = ca.Sparsity(mat.shape[0], mat.shape[1], mat.indptr.tolist(), mat.indices.tolist())
    return ca.DM(spars, mat.data.tolist())


def solve(
    program: LinearProgram,
    *,
    solver: str = "highs",
    time_limit: float = 60.0,
    fixed: dict[int, float] | None = None,
    quadratic: bool = False,
    verbose: bool = False,
) -> SolveResult:
    """Solve the MILP (zero cost unless a linear cost is set), or with `quadratic` the QP.

    `fixed` pins variables (index -> value): the QP polish fixes every binary this way. The
    pinned variables are substituted out and rows that the bounds already imply (big-M rows
    switched off) are dropped, so the QP the solver sees is small.
    """
    m = program.matrices()
    n = program.num_variables
    grad = m["g"] if quadratic else np.zeros(n)
    if not quadratic and program.linear_cost is not None:
        np.add.at(grad, program.linear_cost.idx, program.linear_cost.C[0])
    hess = m["H"] if quadratic else None
    keep = np.ones(n, bool)
    x_fixed = np.zeros(n)
    a_mat, lba, uba, lbx, ubx = m["A"], m["lba"], m["uba"], m["lbx"], m["ubx"]
    if fixed:
        idx = np.fromiter(fixed.keys(), int)
        keep[idx] = False
        x_fixed[idx] = np.fromiter(fixed.values(), float)
        a_mat, lba, uba, lbx, ubx, grad, hess = _substitute_fixed(m, keep, x_fixed, grad, hess)
    discrete = m["discrete"][keep]
    has_h = hess is not None and hess.nnz > 0
    a_dm = _dm(a_mat)
    t0 = time.perf_counter()
    if solver == "bonmin":
        res = _solve_bonmin(
            a_dm, lba, uba, grad, hess if has_h else None, lbx, ubx, discrete, time_limit, t0
        )
    elif solver == "highs" and has_h and not discrete.any():
        res = _solve_polish(a_mat, a_dm, lba, uba, grad, hess, lbx, ubx, time_limit, verbose, t0)
    else:
        res = _solve_conic(
            solver,
            a_dm,
            lba,
            uba,
            grad,
            hess if has_h else None,
            lbx,
            ubx,
            discrete,
            time_limit,
            verbose,
            t0,
        )
    if res.x is not None:
        full = x_fixed.copy()
        full[keep] = res.x
        full[m["discrete"]] = np.round(full[m["discrete"]])
        res.x = full
    return res


def _substitute_fixed(m: dict, keep: np.ndarray, x_fixed: np.ndarray, grad, hess):
    """The program over the free variables only: pinned values move to the right-hand
    sides, and rows the free variables' bounds already satisfy are dropped (the big-M rows a
    fixed binary switches off), so the polish QP is small."""
    a_mat, lba, uba, lbx, ubx = m["A"], m["lba"], m["uba"], m["lbx"], m["ubx"]
    shift = a_mat @ x_fixed
    a_free = a_mat[:, keep]
    lo_b, hi_b = lbx[keep], ubx[keep]
    pos, neg = a_free.maximum(0), a_free.minimum(0)
    row_max = pos @ hi_b + neg @ lo_b
    row_min = pos @ lo_b + neg @ hi_b
    needed = ~((row_max <= uba - shift + 1e-9) & (row_min >= lba - shift - 1e-9))
    a_mat = a_free[needed]
    lba, uba = (lba - shift)[needed], (uba - shift)[needed]
    if hess is not None:
        grad = grad[keep] + (hess @ x_fixed)[keep]
        hess = hess[keep][:, keep]
    else:
        grad = grad[keep]
    return a_mat, lba, uba, lo_b, hi_b, grad, hess


def _solve_conic(
    solver, a_dm, lba, uba, grad, hess, lbx, ubx, discrete, time_limit, verbose, t0
) -> SolveResult:
    if solver == "gurobi" and not ca.has_conic("gurobi"):
        raise InputError(
            "solver 'gurobi': CasADi's Gurobi plugin could not load a licensed "
            "libgurobi (set GUROBI_VERSION and the library path) - use highs"
        )
    opts: dict = {"error_on_fail": False}
    if solver == "highs":
        opts["highs"] = {
            "time_limit": float(time_limit),
            "output_flag": bool(verbose),
            "threads": 1,
        }
        if discrete.any():
            opts["highs"].update(MILP_HIGHS_OPTIONS)
    elif solver == "proxqp":
        opts["proxqp"] = {"eps_abs": 1e-9, "max_iter": 20000}
    elif solver == "gurobi":
        opts["gurobi"] = {"TimeLimit": float(time_limit), "OutputFlag": int(verbose)}
    if discrete.any():
        opts["discrete"] = discrete.tolist()
    spec = {"a": a_dm.sparsity()}
    args = {"g": grad, "a": a_dm, "lba": lba, "uba": uba, "lbx": lbx, "ubx": ubx}
    if hess is not None:
        if solver in ("highs", "proxqp"):
            # The polish QP has a large null space (witness and cap points carry no cost, and
            # straight-line finger motions have zero acceleration): a 1e-6 cm^2 Tikhonov term
            # makes its optimum unique, so both polish solvers return the same trajectory,
            # and moves the optimum by ~1e-9 relative. The cost reported is recomputed
            # exactly anyway.
            hess = sp.csc_matrix(hess + QP_REGULARISATION * sp.eye(hess.shape[0]))
        h_dm = _dm(hess)
        spec["h"] = h_dm.sparsity()
        args["h"] = h_dm
    conic = ca.conic("miqp1", solver, spec, opts)
    res = conic(**args)
    stats = conic.stats()
    success = bool(stats.get("success", False))
    return SolveResult(
        str(stats.get("return_status", "unknown")),
        success,
        np.array(res["x"]).ravel() if success else None,
        float(res["cost"]) if success else None,
        time.perf_counter() - t0,
        stats,
    )


def _solve_polish(
    a_mat, a_dm, lba, uba, grad, hess, lbx, ubx, time_limit, verbose, t0
) -> SolveResult:
    """The convex polish QP: HiGHS for at most POLISH_HIGHS_TIME, then ProxQP.

    Neither solver is fast on every polish QP: HiGHS's active-set method can stall for the
    whole time limit (the square at +-15 deg: no answer in 20 s) where ProxQP (proximal
    augmented Lagrangian) needs 0.08 s, and ProxQP needs 8 s where HiGHS needs a fraction
    of one (rpg04). A stalled polish hands the MILP's vertex solution to the verifier, which
    tends to reject it. With the Tikhonov term the optimum is unique, so it does not matter
    which solver answers; ProxQP's answer is accepted only if every row and bound holds to
    POLISH_FEASIBILITY_TOL (cm).
    """
    no_int = np.zeros(len(lbx), bool)
    highs_time = POLISH_HIGHS_TIME * max(1.0, a_mat.shape[0] / POLISH_HIGHS_ROWS) ** 2
    res = _solve_conic(
        "highs",
        a_dm,
        lba,
        uba,
        grad,
        hess,
        lbx,
        ubx,
        no_int,
        min(highs_time, time_limit),
        verbose,
        t0,
    )
    if res.success:
        res.stats = {**res.stats, "polish_solver": "highs", "polish_rows": a_mat.shape[0]}
        return res
    res = _solve_conic(
        "proxqp", a_dm, lba, uba, grad, hess, lbx, ubx, no_int, time_limit, verbose, t0
    )
    violation = float("inf")
    if res.success and res.x is not None:
        ax = a_mat @ res.x
        violation = max(
            np.max(lba - ax, initial=0.0),
            np.max(ax - uba, initial=0.0),
            np.max(lbx - res.x, initial=0.0),
            np.max(res.x - ubx, initial=0.0),
        )
    if violation > POLISH_FEASIBILITY_TOL:
        res.success, res.x = False, None
    res.stats = {
        **res.stats,
        "polish_solver": "proxqp",
        "violation": violation,
        "polish_rows": a_mat.shape[0],
    }
    return res


def _solve_bonmin(a_dm, lba, uba, grad, hess, lbx, ubx, discrete, time_limit, t0):
    xs = ca.MX.sym("x", len(lbx))
    cost = ca.dot(ca.DM(grad), xs)
    if hess is not None:
        cost = cost + 0.5 * ca.dot(xs, ca.mtimes(_dm(hess), xs))
    nlp = {"x": xs, "f": cost, "g": ca.mtimes(a_dm, xs)}
    opts = {
        "discrete": discrete.tolist(),
        "error_on_fail": False,
        "print_time": False,
        "bonmin": {"time_limit": float(time_limit), "print_level": 0},
    }
    sol = ca.nlpsol("miqp1_bonmin", "bonmin", nlp, opts)
    res = sol(lbx=lbx, ubx=ubx, lbg=lba, ubg=uba, x0=np.clip(np.zeros(len(lbx)), lbx, ubx))
    stats = sol.stats()
    success = bool(stats.get("success", False))
    return SolveResult(
        str(stats.get("return_status", "unknown")),
        success,
        np.array(res["x"]).ravel() if success else None,
        float(res["f"]) if success else None,
        time.perf_counter() - t0,
        stats,
    )
