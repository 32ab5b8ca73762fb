"""The small QP both fixtures solve, behind one interface, with four exact back ends.

Problem (unit Hessian, as in both fixtures):  min ½‖z − target‖²  s.t.  A z ≥ b,  |z_j| ≤ bound.
The fixtures scale their variables to order one (mm, mrad) before calling, so absolute
tolerances of 1e-7 mean 1e-10 m. A solver returns None on failure or infeasibility; the
fixture then holds its last constrained pose and counts the failure.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

_INF = 1e30


class QPSolver(Protocol):
    """min ½‖z − target‖² s.t. A z ≥ b, −bound ≤ z ≤ bound (3 variables)."""

    name: str

    def solve(
        self, target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float
    ) -> np.ndarray | None: ...


class ActiveSetSolver:
    """pleura's compiled dual active-set method (`active_set_qp.solve_qp3`)."""

    name = "active-set"

    def __init__(self, max_rows: int = 32) -> None:
        from services.vf.active_set_qp import solve_qp3

        self._solve = solve_qp3
        self._max_rows = max_rows
        self._out = np.zeros(3)

    def solve(
        self, target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float
    ) -> np.ndarray | None:
        m = a.shape[0]
        if m > self._max_rows or self._solve(target, a, b, m, bound, self._out) < 0:
            return None
        z = self._out.copy()
        return z if math.isfinite(z[0] + z[1] + z[2]) else None


class DaqpSolver:
    """DAQP (dual active set). Box bounds go in as DAQP's native simple bounds."""

    name = "daqp"

    def __init__(self, max_rows: int = 32) -> None:
        import daqp

        self._solve = daqp.solve
        self._h = np.eye(3)
        self._bu = np.full(3 + max_rows, _INF)
        self._bl = np.full(3 + max_rows, -_INF)
        self._sense = np.zeros(3 + max_rows, dtype=np.intc)
        self._max_rows = max_rows

    def solve(
        self, target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float
    ) -> np.ndarray | None:
        m = a.shape[0]
        if m > self._max_rows:
            return None
        bu = self._bu[: 3 + m]
        bl = self._bl[: 3 + m]
        bu[:3] = bound
        bl[:3] = -bound
        bl[3:] = b
        try:
            x, _, flag, _ = self._solve(self._h, -target, a, bu, bl, self._sense[: 3 + m])
        except Exception:
            return None
        return x if flag > 0 else None


class QuadprogSolver:
    """quadprog (Goldfarb-Idnani dual method)."""

    name = "quadprog"

    def __init__(self, max_rows: int = 32) -> None:
        import quadprog

        self._solve = quadprog.solve_qp
        self._g = np.eye(3)
        self._c = np.zeros((3, 6 + max_rows))
        self._c[:, :3] = np.eye(3)
        self._c[:, 3:6] = -np.eye(3)
        self._b = np.zeros(6 + max_rows)
        self._max_rows = max_rows

    def solve(
        self, target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float
    ) -> np.ndarray | None:
        m = a.shape[0]
        if m > self._max_rows:
            return None
        c = self._c[:, : 6 + m]
        c[:, 6:] = a.T
        bb = self._b[: 6 + m]
        bb[:6] = -bound
        bb[6:] = b
        try:
            return self._solve(self._g, target, np.ascontiguousarray(c), bb, 0)[0]
        except ValueError:
            return None


class OsqpSolver:
    """OSQP set up once with a fixed block of `max_rows` rows; unused rows are padded as
    inactive (zero row, l = −inf). Each cycle only q, l, u and the A values are updated;
    warm started; tight tolerances and polishing make it exact at the 0.01 mm scale."""

    name = "osqp"

    def __init__(self, max_rows: int = 32, eps: float = 1e-7) -> None:
        import osqp
        import scipy.sparse as sp

        self._n = max_rows
        block = np.vstack([np.ones((max_rows, 3)), np.eye(3)])
        self._a_data = np.vstack([np.zeros((max_rows, 3)), np.ones((1, 3))])
        self._l = np.full(max_rows + 3, -np.inf)
        self._u = np.full(max_rows + 3, np.inf)
        self._solver = osqp.OSQP()
        self._solver.setup(
            sp.csc_matrix(np.eye(3)),
            np.zeros(3),
            sp.csc_matrix(block),
            self._l,
            self._u,
            verbose=False,
            eps_abs=eps,
            eps_rel=eps,
            polishing=True,
            polish_refine_iter=5,
            warm_starting=True,
            max_iter=4000,
        )
        self._solver.update(Ax=self._a_data.ravel(order="F"))

    def solve(
        self, target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float
    ) -> np.ndarray | None:
        m = a.shape[0]
        if m > self._n:
            return None
        ad = self._a_data
        ad[:m] = a
        ad[m : self._n] = 0.0
        lo, up = self._l, self._u
        lo[:m] = b
        lo[m : self._n] = -np.inf
        lo[self._n :] = -bound
        up[self._n :] = bound
        s = self._solver
        s.update(q=-target, l=lo, u=up, Ax=ad.ravel(order="F"))
        r = s.solve(raise_error=False)  # a failed solve is ours to count, not an exception
        if r.info.status_val not in (1, 2):
            return None
        return np.array(r.x)


SOLVERS = {
    "active-set": ActiveSetSolver,
    "daqp": DaqpSolver,
    "quadprog": QuadprogSolver,
    "osqp": OsqpSolver,
}
DEFAULT_SOLVER = "active-set"
"""Fastest exact back end in `services.bench.vf` on this machine (see the README's table):
the compiled dual active-set method, about 3 µs a call against DAQP's 15 µs through its
Python wrapper (the solve itself is similar; the wrapper's argument handling is not)."""


def make_solver(name: str = DEFAULT_SOLVER, max_rows: int = 32) -> QPSolver:
    try:
        return SOLVERS[name](max_rows=max_rows)
    except KeyError:
        raise ValueError(f"unknown QP solver {name!r}; one of {sorted(SOLVERS)}") from None
