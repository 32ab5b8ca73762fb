"""The fitted AnatomyModel's meshes, as the follower gets them off the wire, are what the
fixtures need (trimesh, tests/mesh_checks.py): each rib tube closed, consistently wound and
facing out; the skin consistently wound, its stored normals its winding's, facing out."""

from __future__ import annotations

from mesh_checks import assert_closed_outward_tube, assert_oriented_skin

from schemas import AnatomyModel, decode, encode
from services.vf.fixture_geometry import FixtureGeometry


def test_the_fitted_models_tubes_and_skin_are_closed_consistent_and_outward(fitted):
    model = decode(encode(fitted.model), AnatomyModel)  # what the follower builds from
    assert len(model.tubes) == 10
    for tube in model.tubes:
        assert_closed_outward_tube(tube.vertices, tube.faces, f"fitted tube {tube.rib_id}")
    skin = assert_oriented_skin(
        model.skin_vertices, model.skin_faces, model.skin_face_normals, "fitted skin"
    )
    # Anny's mesh is closed: outward-facing means a positive enclosed volume.
    assert skin.is_watertight and skin.volume > 0.0
    geometry = FixtureGeometry.build(model)  # the fixtures' own check accepts it
    assert geometry.topology.boundary_edges == 0
