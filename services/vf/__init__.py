"""Virtual fixtures (paper, §Anatomical Virtual Fixtures): a pure library, no I/O, no clocks.

    from services.vf import VirtualFixtures, FixtureGeometry, VFParams
    geom = FixtureGeometry.build(model)            # heavy: another process, shipped as arrays
    vf = VirtualFixtures(geom, VFParams())         # cheap: binds references
    vf.reset(position, quaternion_wxyz)
    res = vf.step(ref_position, ref_quaternion_wxyz, t_seconds)   # every cycle
    status = schemas.VFStatus(epoch=..., seq=..., send_time_ns=..., **res.status_fields())
    vf.swap_geometry(FixtureGeometry.from_arrays(arrays))         # new model, between cycles
    vf.enabled = False                                            # baseline: pass-through

The follower sends the cue's activations and parameters (`res.cue`, from VFParams) in
VFStatus; the leader synthesises the 80 Hz wave locally with `cues.CueSynthesiser`.
"""

from services.vf.cues import CueParameters, CueSynthesiser
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.qp_solver import DEFAULT_SOLVER, SOLVERS, QPSolver, make_solver
from services.vf.virtual_fixtures import VFResult, VirtualFixtures, warm_up

__all__ = [
    "DEFAULT_SOLVER",
    "SOLVERS",
    "CueParameters",
    "CueSynthesiser",
    "FixtureGeometry",
    "QPSolver",
    "VFParams",
    "VFResult",
    "VirtualFixtures",
    "make_solver",
    "warm_up",
]
