"""The one entry point the follower calls every cycle: reference pose in, constrained pose
and cue wrench out.

    vf = VirtualFixtures.from_model(model, VFParams())
    vf.reset(position, orientation)                 # where the robot's reference is now
    res = vf.step(ref_position, ref_orientation, t)  # t: seconds, the loop's own clock
    vf.swap_geometry(FixtureGeometry.from_arrays(a))  # new model, built in another process

Order in a cycle: ideal frame at the previous constrained position (its skin query also
gives the skin distance for the step bound), then the position fixture, then the
orientation fixture against the filtered ideal frame, then the cues. With `enabled` False
the reference passes through and the state tracks it, so switching on is seamless.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import schemas
from services.geometry.so3 import (
    Matrix,
    Quat,
    from_matrix,
    matrix_log,
    matrix_times_transpose,
    to_matrix_normalising,
)
from services.vf.cues import CueParameters
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.ideal_frame import IdealFrame
from services.vf.orientation_fixture import OrientationFixture
from services.vf.params import VFParams
from services.vf.position_fixture import PositionFixture, PositionStep
from services.vf.qp_solver import DEFAULT_SOLVER, QPSolver, make_solver

Vec3 = tuple[float, float, float]


@dataclass
class VFResult:
    position: Vec3
    orientation: Quat
    """(w, x, y, z)."""
    enabled: bool
    position_active: bool
    orientation_active: bool
    active_ribs: tuple[int, ...]
    active_cones: tuple[int, ...]
    inside_tube: bool
    orientation_error: Vec3
    """ω_err: axis-angle from the reference to the constrained orientation (base frame)."""
    position_error: Vec3
    """constrained − reference (m)."""
    cue: CueParameters
    """What the leader's cue synthesiser renders the activations with."""
    ideal_orientation: Quat | None
    skin_distance: float
    constraint_rows: int
    solve_us: float
    failed_solves: int
    solver: str
    model_id: str

    def status_fields(self) -> dict[str, object]:
        """Keyword arguments for schemas.VFStatus (add epoch, seq, send_time_ns), as plain
        Python values (numpy scalars are not part of the wire contract)."""
        return {
            "enabled": bool(self.enabled),
            "position_active": bool(self.position_active),
            "orientation_active": bool(self.orientation_active),
            "active_ribs": [int(r) for r in self.active_ribs],
            "active_cones": [int(c) for c in self.active_cones],
            "constraint_rows": int(self.constraint_rows),
            "orientation_error": tuple(float(v) for v in self.orientation_error),
            "position_error": tuple(float(v) for v in self.position_error),
            "inside_tube": bool(self.inside_tube),
            "solver": self.solver,
            "solve_us": float(self.solve_us),
            "failed_solves": int(self.failed_solves),
            "model_id": self.model_id,
            "ideal_orientation": self.ideal_orientation,  # plain floats (IdealFrame)
            **self.cue.status_fields(),
        }


@dataclass
class _State:
    t: float | None = None
    r: Matrix | None = None  # constrained orientation


class VirtualFixtures:
    def __init__(
        self,
        geometry: FixtureGeometry,
        params: VFParams | None = None,
        solver: str | QPSolver = DEFAULT_SOLVER,
        timer: Callable[[], int] = time.perf_counter_ns,
    ) -> None:
        warm_up()  # once per process it compiles; afterwards it costs microseconds
        self.params = params or VFParams()
        self._cue = CueParameters.of(self.params)
        self._solver = (
            make_solver(solver, self.params.max_rows) if isinstance(solver, str) else solver
        )
        self._timer = timer
        self.enabled = True
        self._orient = OrientationFixture(
            self._solver,
            self.params.cone_half_angles_rad,
            self.params.gamma_per_s,
            self.params.max_angular_speed_radps,
        )
        self._state = _State()
        self._pos: PositionFixture
        self._frame: IdealFrame
        self.geometry: FixtureGeometry
        self._bind(geometry, keep_state=False)

    @classmethod
    def from_model(
        cls, model: schemas.AnatomyModel, params: VFParams | None = None, **kw: object
    ) -> VirtualFixtures:
        return cls(FixtureGeometry.build(model, params), params, **kw)  # type: ignore[arg-type]

    # --- model swap -----------------------------------------------------------------------
    def _bind(self, geometry: FixtureGeometry, keep_state: bool) -> None:
        if abs(geometry.lookup_radius_m - self.params.lookup_radius_m) > 1e-12:
            raise ValueError("geometry was built for another look-up radius (other VFParams)")
        p = self.params
        pos = PositionFixture(geometry.topology, geometry.index, geometry.interior, p,
                              self._solver, geometry.tables)  # fmt: skip
        frame = IdealFrame(geometry.skin, p.slerp_step, p.nominal_dt_s, p.ideal_frame_refresh_m)
        if keep_state:
            pos.x = self._pos.x
            pos.was_active = self._pos.was_active
            pos.failed_solves = self._pos.failed_solves
            frame.q = self._frame.q
        self._pos, self._frame, self.geometry = pos, frame, geometry

    def swap_geometry(self, geometry: FixtureGeometry) -> None:
        """Switch to a new model's geometry between two cycles (references only; no build).
        The constrained pose carries over; if it now lies inside a tube the inside policy
        applies."""
        self._bind(geometry, keep_state=True)

    # --- control ----------------------------------------------------------------------------
    def reset(self, position: Vec3, orientation: Quat) -> None:
        """Constrained pose := this pose (e.g. the robot's current reference)."""
        self._pos.reset(position)
        self._state.r = to_matrix_normalising(orientation)
        self._state.t = None
        self._frame.reset()

    @property
    def failed_solves(self) -> int:
        return self._pos.failed_solves + self._orient.failed_solves

    @property
    def position_failed_solves(self) -> int:
        """Cycles whose position QP failed (each held the last constrained position)."""
        return self._pos.failed_solves

    def step(self, ref_position: Vec3, ref_orientation: Quat, t: float) -> VFResult:
        """One cycle. t: seconds on the caller's clock (the fixtures own none)."""
        t0 = self._timer()
        p = self.params
        st = self._state
        dt = p.nominal_dt_s if st.t is None else min(max(t - st.t, 0.0), p.max_dt_s)
        st.t = t
        r_ref = to_matrix_normalising(ref_orientation)
        ref = (float(ref_position[0]), float(ref_position[1]), float(ref_position[2]))
        if not self.enabled or st.r is None or self._pos.x is None:
            self._pos.reset(ref)
            st.r = r_ref
            if not self.enabled:
                self._frame.reset()
                return self._result(ref, ref, r_ref, None, (), (), t0)
        r_old = st.r
        x_old = self._pos.x
        assert r_old is not None and x_old is not None
        rc = self._frame.update(x_old, (r_old[0], r_old[3], r_old[6]), dt)
        near = self._frame.skin_distance < p.near_skin_distance_m
        ps = self._pos.step(ref, dt, near)
        if rc is None:  # no skin in reach: nothing to align with
            st.r = r_ref
            oa, cones = False, ()
        else:
            os_ = self._orient.step(r_old, r_ref, rc, dt)
            st.r = os_.orientation
            oa, cones = os_.active, os_.active_cones
        return self._result(ps.position, ref, r_ref, ps, oa, cones, t0)

    def _result(self, pos: Vec3, ref: Vec3, r_ref: Matrix, ps: PositionStep | None, oa: bool,
                cones: tuple[int, ...], t0: int) -> VFResult:  # fmt: skip
        r = self._state.r
        assert r is not None
        werr = matrix_log(matrix_times_transpose(r, r_ref)) if oa else (0.0, 0.0, 0.0)
        pa = ps is not None and ps.active
        return VFResult(
            position=pos,
            orientation=from_matrix(r),
            enabled=self.enabled,
            position_active=pa,
            orientation_active=oa,
            active_ribs=ps.active_ribs if ps is not None else (),
            active_cones=cones,
            inside_tube=ps is not None and ps.inside,
            orientation_error=werr,
            position_error=_sub(pos, ref),
            cue=self._cue,
            ideal_orientation=self._frame.q,
            skin_distance=self._frame.skin_distance,
            constraint_rows=ps.rows if ps is not None else 0,
            solve_us=(self._timer() - t0) / 1000.0,
            failed_solves=self.failed_solves,
            solver=self._solver.name,
            model_id=self.geometry.model_id,
        )


def warm_up() -> None:
    """Compile, or load from numba's on-disk cache, every kernel a fixture cycle calls:
    before a 1 kHz loop starts, never at its first model (a compile takes seconds)."""
    from services.vf import active_set_qp, orientation_kernel, position_kernel

    position_kernel.warm_up()
    orientation_kernel.warm_up()
    active_set_qp.warm_up()


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])
