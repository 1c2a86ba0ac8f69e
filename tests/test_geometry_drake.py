"""The convex pieces seen by Drake (FCL convex-convex queries) form the pocket with the
configured clearance: the peg inserted at the identity clears the walls, a lateral shift
beyond the clearance collides."""

import numpy as np
import pytest

from bctoolkit.core.config import build

FIVE = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]


def _scene(g):
    import trimesh
    from pydrake.common import MemoryFile
    from pydrake.geometry import Convex, InMemoryMesh
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    from pydrake.systems.framework import DiagramBuilder

    from bctoolkit.geometry.meshes import mesh_to_obj

    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
    mu = CoulombFriction(0.5, 0.5)

    def convex(text, name):
        return Convex(InMemoryMesh(mesh_file=MemoryFile(text, ".obj", name)))

    for k in range(len(g.convex_pieces())):
        plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(),
                                        convex(g.convex_piece_obj(k), f"h{k}.obj"), f"hole_{k}", mu)
    inertia = SpatialInertia(0.1, np.zeros(3), UnitInertia.SolidBox(0.01, 0.01, 0.01))
    peg = plant.AddRigidBody("peg", inertia)
    for k, v in enumerate(g.peg_convex_pieces()):
        piece = convex(mesh_to_obj(trimesh.convex.convex_hull(v)), f"p{k}.obj")
        plant.RegisterCollisionGeometry(peg, RigidTransform(), piece, f"peg_{k}", mu)
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc, sgc = plant.GetMyMutableContextFromRoot(ctx), sg.GetMyContextFromRoot(ctx)

    def collides(x, y, z, yaw=0.0):
        from pydrake.math import RollPitchYaw

        plant.SetFreeBodyPose(pc, peg, RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, z]))
        return sg.get_query_output_port().Eval(sgc).HasCollisions()

    return collides


@pytest.mark.parametrize("kind", FIVE)
def test_drake_sees_the_pocket_with_its_clearance(kind):
    g = build("geometry", {"kind": kind})
    collides = _scene(g)
    c, d = g.clearance, g.pocket_depth
    z_in = -d + 0.002  # tip 2 mm above the pocket floor
    assert not collides(0.0, 0.0, z_in)
    for ux, uy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        assert not collides(0.8 * c * ux, 0.8 * c * uy, z_in), (ux, uy)
        assert collides(1.5 * c * ux, 1.5 * c * uy, z_in), (ux, uy)
    assert collides(0.0, 0.0, -d - 0.0005)  # through the floor
    assert not collides(0.005, 0.0, 0.0005)  # above the block top
    assert collides(0.005, 0.0, -0.0005)  # on the rim, 0.5 mm down
