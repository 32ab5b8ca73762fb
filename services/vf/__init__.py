"""Virtual fixtures (paper, §Anatomical Virtual Fixtures): a pure library, no I/O, no clocks.

    from services.vf import VirtualFixtures, FixtureGeometry, VFParams
    geom = FixtureGeometry.build(model)            # heavy: another process, shipped as arrays
    vf = VirtualFixtures(geom, VFParams())         # cheap: binds references
    vf.reset(position, quaternion_wxyz)
    res = vf.step(ref_position, ref_quaternion_wxyz, t_seconds)   # every cycle
    status = schemas.VFStatus(epoch=..., seq=..., send_time_ns=..., **res.status_fields())
    vf.swap_geometry(FixtureGeometry.from_arrays(arrays))         # new model, between cycles
    vf.enabled = False                                            # baseline: pass-through

The leader synthesises the 80 Hz cue locally with `vibrotactile_force`.
"""

from services.vf.cues import cue_wrench, orientation_torque, vibrotactile_force
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.qp_solver import DEFAULT_SOLVER, SOLVERS, QPSolver, make_solver
from services.vf.virtual_fixtures import VFResult, VirtualFixtures, warm_up

__all__ = [
    "DEFAULT_SOLVER",
    "SOLVERS",
    "FixtureGeometry",
    "QPSolver",
    "VFParams",
    "VFResult",
    "VirtualFixtures",
    "cue_wrench",
    "make_solver",
    "orientation_torque",
    "vibrotactile_force",
    "warm_up",
]
