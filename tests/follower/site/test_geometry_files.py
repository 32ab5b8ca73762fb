"""The follower site's fixture-geometry files: written by the worker, mapped by the loop, bit
exact, of the types the kernels were compiled for, and gone when the slot closes."""

from __future__ import annotations

import numpy as np
import pytest
from pleura_testing import wait_for

from services.anatomy.synthetic.synthetic_anatomy import synthetic_model
from services.follower.core.fixture_slot import FixtureSlot
from services.follower.site.geometry_files import GeometryFiles, read_geometry, write_geometry
from services.vf import FixtureGeometry, VFParams, VirtualFixtures

PARAMS = VFParams()


@pytest.fixture(scope="module")
def geometry() -> FixtureGeometry:
    return FixtureGeometry.build(synthetic_model(), PARAMS)


def test_mapped_geometry_is_bit_exact_writable_and_plain(geometry, tmp_path):
    write_geometry(geometry, tmp_path / "g")
    mapped = read_geometry(tmp_path / "g", mmap=True)
    read = read_geometry(tmp_path / "g", mmap=False)
    want = geometry.arrays()
    for back in (mapped, read):
        got = back.arrays()
        assert set(got) == set(want)
        for name, array in want.items():
            assert got[name].dtype == array.dtype, name
            assert np.array_equal(got[name], array), name
        assert back.model_id == geometry.model_id
        assert back.index.shape == geometry.index.shape
    # Plain writable ndarrays (not np.memmap, not read-only): the kernels' compiled types.
    tri = mapped.topology.tri_data
    assert type(tri) is np.ndarray and tri.flags.writeable
    assert not tri.flags.owndata  # mapped, not read into memory


def test_no_kernel_compiles_after_warm_up_even_on_a_mapped_geometry(geometry, tmp_path):
    """The follower maps a worker's geometry from disk: its arrays must be of the types the
    warm-up compiled, or the first cycle after a swap would stall for a compile."""
    from services.bench.vf import crossing_trajectory
    from services.vf import active_set_qp, orientation_kernel, position_kernel, warm_up

    kernels = [
        getattr(position_kernel, n)
        for n in ("gather_rows", "keep_most_constraining", "tight_rows", "apply_inside_policy")
    ]
    kernels += [active_set_qp.solve_qp3, orientation_kernel.prepare, orientation_kernel.finish]
    warm_up()
    before = [len(k.signatures) for k in kernels]
    write_geometry(geometry, tmp_path / "g")
    mapped = read_geometry(tmp_path / "g", mmap=True)
    vf = VirtualFixtures(mapped, PARAMS)
    traj = crossing_trajectory(600)
    vf.reset(traj[0][0], traj[0][1])
    inside = active = turned = 0
    for p, q, t in traj:
        r = vf.step(p, q, t)
        inside += r.inside_tube
        active += r.position_active
        turned += r.orientation_active
    assert inside > 0 and active > 0 and turned > 0  # every kernel's path ran
    assert [len(k.signatures) for k in kernels] == before


def test_slot_builds_in_its_worker_maps_the_files_and_removes_them(geometry, tmp_path):
    root = tmp_path / "scratch"
    root.mkdir()
    slot = FixtureSlot(PARAMS, transfer=GeometryFiles(root=str(root)))
    try:
        slot.load_model(synthetic_model()).result(timeout=120)
        assert len(list(root.iterdir())) == 1  # one directory per model
        position = np.array([0.5, 0.5, 0.5])  # far from every tube: passes through
        down = (0.0, 1.0, 0.0, 0.0)
        assert wait_for(lambda: slot(position, down, None, 1_000_000) and slot.swaps == 1, 10.0)
        loaded = slot.fixtures.geometry
        assert np.array_equal(loaded.topology.tri_data, geometry.topology.tri_data)
        assert not loaded.topology.tri_data.flags.owndata  # mapped from the worker's files
    finally:
        slot.close()
    assert list(root.iterdir()) == []


def test_a_slot_without_a_transfer_refuses_worker_builds():
    slot = FixtureSlot(PARAMS)
    with pytest.raises(RuntimeError, match="transfer"):
        slot.load_model(synthetic_model())
    slot.load_geometry(FixtureGeometry.build(synthetic_model(), PARAMS))  # in process: fine


def test_the_standing_chest_the_follower_tests_load_is_closed_and_outward():
    """The synthetic model stood up in front of the robot (a proper rotation and a shift)
    keeps every tube closed, consistently wound and outward, and the skin's normals."""
    from mesh_checks import assert_closed_outward_tube, assert_oriented_skin

    from .standing_chest import standing_model

    model = standing_model()
    for tube in model.tubes:
        assert_closed_outward_tube(tube.vertices, tube.faces, f"standing {tube.rib_id}")
    assert_oriented_skin(
        model.skin_vertices, model.skin_faces, model.skin_face_normals, "standing skin"
    )
