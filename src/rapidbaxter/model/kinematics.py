"""A pinocchio model of Baxter, built from the same URDF as everything else."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh

from rapidbaxter.errors import UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.model.description import BaxterDescription
from rapidbaxter.model.meshes import convex_parts


def _package_root(desc: BaxterDescription) -> Path:
    """The directory that ``package://example-robot-data/...`` mesh paths resolve in."""
    root = desc.package_dir
    while root.name != "robots" and root != root.parent:
        root = root.parent
    return root.parent.parent  # .../share, which holds example-robot-data/robots/...


HEAD_LINKS = frozenset(
    {"collision_head_link_1", "collision_head_link_2", "head", "screen", "sonar_ring"}
)
"""Links with a thinner safety margin (:data:`HEAD_PADDING`): the URDF's head and sonar
shapes are already generous spheres around them, and a full margin would forbid
reaching near the robot's front (the elbow passes close by)."""
HEAD_PADDING = 0.004
"""m around the head links: with none, a planned elbow pass 0 mm from the head sphere
touched it by 0.1 mm in execution (tracking error of the realistic profile)."""


TOUCHING_BY_CONSTRUCTION = ("Adjacent", "Default")
"""SRDF reasons that mean two links touch by construction (MoveIt's setup assistant:
``Adjacent`` links share a joint, ``Default`` pairs collide at the default pose). The
other reasons, ``Never`` and ``User``, mean that random sampling found the pair apart
or that someone chose not to check it: no guarantee (85 of them are between the arms,
e.g. ``left_gripper``–``right_gripper``, and about a hundred between an arm and the
torso, pedestal or head), so they stay checked — except within one arm, or within the
body and its panning head, where the joint limits are mechanical stops and the URDF's
coarse shapes overlap before them (measured: ``left_upper_forearm`` and
``left_upper_elbow_visual`` at a goal the planning tests reach, ``screen`` and
``torso`` with the head panned past 1 rad): the SRDF's word stands there."""
REST_POSES = ("neutral", "untucked", "parked")
"""The robot's own named postures: a link pair in contact in one of them (gripper
fingers open or closed) touches by construction of the chain, e.g. the upper elbow's
hull overlaps the upper shoulder's at the SDK's untucked pose."""


@functools.cache
def exempt_collisions(desc: BaxterDescription) -> frozenset[tuple[str, str]]:
    """Robot link pairs (sorted) that neither the simulator nor the planner collides:
    the SRDF's ``Adjacent`` and ``Default`` pairs, its pairs within one arm or within
    the body (see
    :data:`TOUCHING_BY_CONSTRUCTION`), one gripper's fingers and fingertips with each
    other, and the pairs in contact (as convex
    hulls, as MuJoCo collides them) at a rest pose of :data:`REST_POSES`. Every other
    pair is checked, the SRDF's ``Never`` and ``User`` pairs included."""
    from rapidbaxter.model.poses import named_pose  # poses imports nothing of ours

    model = pinocchio_model(desc)
    side_of = _arm_of_links(desc)
    exempt = {
        p
        for p, why in desc.disabled_collisions.items()
        if why in TOUCHING_BY_CONSTRUCTION or side_of.get(p[0], "body") == side_of.get(p[1], "body")
    }
    for arm in desc.arms.values():  # a gripper closing on nothing: its fingertips meet
        parts = (*arm.gripper.finger_links, *arm.gripper.tip_links)
        exempt |= {_sorted(a, b) for a in parts for b in parts if a != b}
    geom = _hull_geometry(desc)
    links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    _pairs_but(geom, links, exempt)
    data, gdata = model.createData(), collision_data(geom)
    kin = Kinematics(desc)
    for pose in REST_POSES:
        for opening in (0.0, 1.0):
            joints: dict[str, float] = {}
            for side, arm in desc.arms.items():
                joints.update(zip(arm.joints, named_pose(desc, pose, side), strict=True))
                lo, hi = arm.gripper.opening_range
                driver, follower = arm.gripper.finger_joints
                joints[driver] = lo + opening * (hi - lo)
                joints[follower] = -joints[driver]
            pin.computeCollisions(model, data, geom, gdata, kin.configuration(joints), False)
            for k, res in enumerate(gdata.collisionResults):
                if res.isCollision():
                    p = geom.collisionPairs[k]
                    exempt.add(_sorted(links[p.first], links[p.second]))
    return frozenset(exempt)


def convex_hull(mesh: trimesh.Trimesh) -> coal.ConvexBase:
    """coal's true convex hull (qhull) of ``mesh``'s vertices."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    bvh.addVertices(np.asarray(mesh.vertices, dtype=np.float64))
    bvh.addTriangles(np.asarray(mesh.faces))
    bvh.endModel()
    bvh.buildConvexHull(False, "Qt")
    return bvh.convex


def collision_data(geom: pin.GeometryModel) -> pin.GeometryData:
    """Collision data for ``geom`` whose every narrow-phase check starts GJK afresh.
    With coal's cached guess (pinocchio's default), a check that followed one at
    another configuration missed a 2 mm overlap of the wrist and forearm cylinders
    (the untucked pose checked after the neutral one). The broad-phase managers the
    planner checks paths with were not affected."""
    data = pin.GeometryData(geom)
    with warnings.catch_warnings():  # coal deprecates the flag; its replacement lacks "off"
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in data.collisionRequests:
            req.enable_cached_gjk_guess = False
    return data


def _arm_of_links(desc: BaxterDescription) -> dict[str, str]:
    """Link name -> the arm whose joints move it (links of the body are absent)."""
    model = pinocchio_model(desc)
    out = {}
    for side, arm in desc.arms.items():
        joints = {model.getJointId(j) for j in (*arm.joints, *arm.gripper.finger_joints)}
        for frame in model.frames:
            j = frame.parentJoint
            while j > 0 and j not in joints:
                j = model.parents[j]
            if j in joints:
                out[frame.name] = side
    return out


def _sorted(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def _hull_geometry(desc: BaxterDescription) -> pin.GeometryModel:
    """The URDF's collision geometry, each mesh as the convex parts the simulator
    collides (:func:`rapidbaxter.model.meshes.convex_parts`)."""
    urdf = pin.buildGeomFromUrdf(
        pinocchio_model(desc),
        str(desc.urdf_path),
        pin.GeometryType.COLLISION,
        package_dirs=[str(_package_root(desc))],
    )
    geom = pin.GeometryModel()
    for g in urdf.geometryObjects:
        if not isinstance(g.geometry, coal.BVHModelBase):
            geom.addGeometryObject(g)
            continue
        for i, part in enumerate(convex_parts(Path(g.meshPath))):
            mesh = trimesh.load(part, force="mesh")
            assert isinstance(mesh, trimesh.Trimesh)  # force='mesh' guarantees it
            geom.addGeometryObject(
                pin.GeometryObject(
                    f"{g.name}_part{i}", g.parentJoint, g.parentFrame, g.placement,
                    convex_hull(mesh),
                )
            )  # fmt: skip
    return geom


@functools.cache
def collision_model(desc: BaxterDescription) -> pin.GeometryModel:
    """The URDF's collision geometry with every pair checked but those that touch by
    construction (:func:`exempt_collisions`; built once per description; copy it before
    changing it). Meshes are the convex parts the simulator collides, each a true hull:
    coal's plain convex representation of a raw mesh is none (its support search
    stops at a local maximum: it put the torso's front 17 cm back)."""
    model = pinocchio_model(desc)
    geom = _hull_geometry(desc)
    links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    _pairs_but(geom, links, exempt_collisions(desc))
    return geom


def _pairs_but(
    geom: pin.GeometryModel,
    links: list[str],
    exempt: set[tuple[str, str]] | frozenset[tuple[str, str]],
) -> None:
    """Every collision pair of ``geom`` but those whose links (sorted) are ``exempt``."""
    geom.addAllCollisionPairs()
    for k in reversed(range(len(geom.collisionPairs))):
        p = geom.collisionPairs[k]
        if _sorted(links[p.first], links[p.second]) in exempt:
            geom.removeCollisionPair(p)


@functools.cache
def pinocchio_model(desc: BaxterDescription) -> pin.Model:
    """The kinematic tree (fixed base at the URDF ``base`` frame = the world frame),
    with the description's calibration folded in: each offset joint's origin turned
    back about its axis by its offset, so that the reported angle ``q`` poses the link
    where the true angle ``q - offset`` does."""
    model = pin.buildModelFromUrdf(str(desc.urdf_path))
    if desc.calibration is not None:
        for joint, offset in desc.calibration.joint_offsets:
            jid = model.getJointId(joint)
            turn = pin.SE3(pin.exp3(-offset * np.asarray(desc.joint(joint).axis)), np.zeros(3))
            model.jointPlacements[jid] = model.jointPlacements[jid] * turn
    return model


class Kinematics:
    """Forward kinematics of named frames for a given set of joint values.

    Not thread-safe: each thread should own one (they are cheap, the model is shared).
    """

    def __init__(self, desc: BaxterDescription) -> None:
        self.desc = desc
        self.model = pinocchio_model(desc)
        self.data = self.model.createData()

    def configuration(self, joints: Mapping[str, float]) -> np.ndarray:
        """A full pinocchio configuration: neutral, overridden by ``joints``."""
        q = pin.neutral(self.model)
        for name, value in joints.items():
            if not self.model.existJointName(name):
                raise UnknownName("joint", name, list(self.model.names)[1:])
            jid = self.model.getJointId(name)
            q[self.model.joints[jid].idx_q] = value
        return q

    def frame_pose(self, frame: str, joints: Mapping[str, float]) -> Pose:
        """World pose of URDF link or joint frame ``frame``."""
        if not self.model.existFrame(frame):
            raise UnknownName("frame", frame, [f.name for f in self.model.frames])
        q = self.configuration(joints)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.model.getFrameId(frame)]
        return Pose.from_rotation(np.array(oMf.translation), np.array(oMf.rotation))


def camera_in_hand(desc: BaxterDescription, side: str) -> Pose:
    """The pose of ``side``'s hand camera's optical frame in its end-effector frame
    (between the fingers): fixed, both are on the hand (the description's mount
    correction included, when it is calibrated)."""
    arm = desc.arm(side)
    kinematics = Kinematics(desc)
    ee = kinematics.frame_pose(arm.ee_link, {})
    camera = kinematics.frame_pose(desc.camera_link(arm.camera), {})
    return ee.inverse() @ camera @ desc.optical_frame(arm.camera)
