"""A PyBullet world (DIRECT mode, its own client): the Panda and the scene's primitives.

Joint motion is kinematic (joint states are set, never integrated by the physics engine),
so every query is deterministic. Contacts are read with closest-point queries between the
arm's links and the obstacle bodies.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from cfplan.core.geometry import BOX, CYLINDER, SPHERE, Primitives
from cfplan.robot.clearance import (
    CONTACT_SCREEN,
    primitive_args,
    primitive_clearance,
)
from cfplan.sim import quiet_c_output

with quiet_c_output():  # PyBullet prints its build time on import
    import pybullet
    import pybullet_data
    from pybullet_utils import bullet_client

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
EE_LINK = 11  # panda_grasptarget: the point between the fingertips
PANDA_URDF = "franka_panda/panda.urdf"
AWAY = (0.0, 0.0, -50.0)  # m: where the moving obstacle waits while what stands still is checked


class SimWorld:
    """One PyBullet client holding the Panda and a set of static obstacle bodies."""

    holds_obstacles = True  # in_contact() tests the link meshes against its bodies

    def __init__(self) -> None:
        with quiet_c_output():
            self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.robot = self.client.loadURDF(PANDA_URDF, useFixedBase=True)
        info = [self.client.getJointInfo(self.robot, j) for j in ARM_JOINTS]
        self.q_lower = np.array([i[8] for i in info])
        self.q_upper = np.array([i[9] for i in info])
        self.obstacles: list[int] = []
        self._primitive_of: dict[int, Primitives] = {}  # body id -> its primitive
        self._truth: tuple | None = None  # primitive_args of the bodies, built when asked
        self.mover: int | None = None  # the body of the obstacle that moves, if any
        self._movable = [
            j
            for j in range(self.client.getNumJoints(self.robot))
            if self.client.getJointInfo(self.robot, j)[2] != pybullet.JOINT_FIXED
        ]
        self.set_q(np.zeros(7))

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ----------------------------------------------------------------- obstacles
    def set_obstacles(self, prims: Primitives) -> None:
        """Replace every obstacle body with the given primitives."""
        for body in self.obstacles:
            self.client.removeBody(body)
        self.obstacles, self._primitive_of, self._truth, self.mover = [], {}, None, None
        for i in range(len(prims)):
            self.add_obstacle(prims.select(slice(i, i + 1)))

    def add_obstacle(self, prim: Primitives) -> int:
        """Add one primitive (a length-1 Primitives) as a static body; returns its body id."""
        kind, size = int(prim.kind[0]), prim.size[0]
        c = self.client
        if kind == BOX:
            col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=size.tolist())
            vis = c.createVisualShape(
                pybullet.GEOM_BOX, halfExtents=size.tolist(), rgbaColor=_COLOURS[kind]
            )
        elif kind == SPHERE:
            col = c.createCollisionShape(pybullet.GEOM_SPHERE, radius=float(size[0]))
            vis = c.createVisualShape(
                pybullet.GEOM_SPHERE, radius=float(size[0]), rgbaColor=_COLOURS[kind]
            )
        elif kind == CYLINDER:
            r, length = float(size[0]), 2.0 * float(size[1])
            col = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=r, height=length)
            vis = c.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=r, length=length, rgbaColor=_COLOURS[kind]
            )
        else:
            raise ValueError(f"unknown primitive kind {kind}")
        body = c.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=prim.position[0].tolist(),
            baseOrientation=prim.quaternion[0].tolist(),
        )
        self.obstacles.append(body)
        self._primitive_of[body], self._truth = prim, None
        return body

    def add_mover(self, prim: Primitives) -> int:
        """Add the obstacle that moves (move it with move_obstacle(world.mover, p))."""
        self.mover = self.add_obstacle(prim)
        return self.mover

    def move_obstacle(self, body: int, position: np.ndarray) -> None:
        """Put obstacle `body` at position (3,) (a moving obstacle at the next instant)."""
        prim = self._primitive_of[body]
        self.client.resetBasePositionAndOrientation(
            body, np.asarray(position, float).tolist(), prim.quaternion[0].tolist()
        )
        moved = np.asarray(position, float)[None]
        self._primitive_of[body] = Primitives(prim.kind, moved, prim.quaternion, prim.size)
        self._truth = None

    @contextlib.contextmanager
    def mover_away(self) -> Iterator[None]:
        """The moving obstacle out of the scene meanwhile (checks against what stands
        still: a mover frozen where it is now would be met where it no longer is), then
        put back where it was."""
        if self.mover is None:
            yield
            return
        was = self._primitive_of[self.mover].position[0].copy()
        self.move_obstacle(self.mover, np.array(AWAY))
        try:
            yield
        finally:
            self.move_obstacle(self.mover, was)

    def remove_obstacle(self, body: int) -> None:
        self.client.removeBody(body)
        self.obstacles.remove(body)
        del self._primitive_of[body]
        self._truth = None

    @property
    def primitive_args(self) -> tuple:
        """The obstacle bodies' primitives as arm_primitive_clearance takes them."""
        if self._truth is None:
            prims = Primitives.empty()
            for body in self.obstacles:
                prims = prims.concat(self._primitive_of[body])
            self._truth = primitive_args(prims)
        return self._truth

    # ----------------------------------------------------------------- the arm
    def set_q(self, q: np.ndarray) -> None:
        """Set the 7 arm joints (fingers held open) kinematically."""
        for j, value in zip(ARM_JOINTS, q, strict=True):
            self.client.resetJointState(self.robot, j, float(value))
        for j in FINGER_JOINTS:
            self.client.resetJointState(self.robot, j, 0.04)

    def ee_position(self) -> np.ndarray:
        state = self.client.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True)
        return np.array(state[4])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The translational Jacobian (3, 7) of the end-effector point at joint angles q."""
        full_q = self._movable_positions(q)
        zeros = [0.0] * len(full_q)
        lin, _ = self.client.calculateJacobian(
            self.robot, EE_LINK, [0.0, 0.0, 0.0], full_q, zeros, zeros
        )
        return np.asarray(lin)[:, :7]

    def _movable_positions(self, q: np.ndarray) -> list[float]:
        values = []
        for j in self._movable:
            values.append(float(q[j]) if j < 7 else 0.04)
        return values

    def inverse_kinematics(self, target: np.ndarray, rest_q: np.ndarray) -> np.ndarray:
        """PyBullet's damped IK for the end-effector point, biased towards rest_q. PyBullet
        iterates from the current joint state, so start from rest_q: the answer is then a
        function of (target, rest_q) alone. Leaves the arm at rest_q."""
        self.set_q(rest_q)
        n = len(self._movable)
        lower = list(self.q_lower) + [0.0] * (n - 7)
        upper = list(self.q_upper) + [0.04] * (n - 7)
        ranges = [u - lo for u, lo in zip(upper, lower, strict=True)]
        rest = list(rest_q) + [0.04] * (n - 7)
        q = self.client.calculateInverseKinematics(
            self.robot,
            EE_LINK,
            target.tolist(),
            lowerLimits=lower,
            upperLimits=upper,
            jointRanges=ranges,
            restPoses=rest,
            maxNumIterations=200,
            residualThreshold=1e-5,
        )
        return np.clip(np.array(q[:7]), self.q_lower, self.q_upper)

    # ----------------------------------------------------------------- contacts
    def arm_clearance_below(self, margin: float) -> bool:
        """True if any robot link is within `margin` of (or touching) an obstacle body."""
        for body in self.obstacles:
            if self.client.getClosestPoints(self.robot, body, distance=margin):
                return True
        return False

    def body_near_arm(self, body: int, margin: float) -> bool:
        return bool(self.client.getClosestPoints(self.robot, body, distance=margin))

    def arm_min_distance(self, max_distance: float) -> float:
        """Smallest link-to-obstacle distance, capped at max_distance (negative = penetration)."""
        best = max_distance
        for body in self.obstacles:
            for pt in self.client.getClosestPoints(self.robot, body, distance=max_distance):
                best = min(best, pt[8])
        return best

    def in_contact(self) -> bool:
        """True if any arm link touches or penetrates an obstacle body."""
        return arm_in_contact(self)

    def contact_at(self, q: np.ndarray) -> bool:
        """in_contact() with the arm at q (7,), asked of PyBullet only where the arm's sphere
        model comes within CONTACT_SCREEN of an obstacle (the spheres cover the link
        meshes, so farther off nothing touches); the arm is left at q only when asked."""
        if primitive_clearance(q, self.primitive_args) > CONTACT_SCREEN:
            return False
        self.set_q(q)
        return arm_in_contact(self)

    # ----------------------------------------------------------------- camera
    def render(
        self, view: np.ndarray, projection: np.ndarray, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8, OpenGL depth buffer (H, W) in [0, 1], body ids (H, W) int."""
        _, _, rgb, depth, seg = self.client.getCameraImage(
            width,
            height,
            viewMatrix=view.T.reshape(-1).tolist(),
            projectionMatrix=projection.T.reshape(-1).tolist(),
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK * 0,
        )
        rgb = np.asarray(rgb, np.uint8).reshape(height, width, 4)[..., :3]
        depth = np.asarray(depth, np.float32).reshape(height, width)
        seg = np.asarray(seg, np.int64).reshape(height, width)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        return rgb, depth, body


_COLOURS = {
    BOX: [0.80, 0.45, 0.25, 1.0],
    SPHERE: [0.25, 0.55, 0.85, 1.0],
    CYLINDER: [0.35, 0.70, 0.40, 1.0],
}


def arm_in_contact(world: SimWorld) -> bool:
    """True if any arm link penetrates or touches an obstacle body (distance <= 0)."""
    c = world.client
    c.performCollisionDetection()
    obstacles = set(world.obstacles)
    return any(pt[2] in obstacles and pt[8] <= 0.0 for pt in c.getContactPoints(bodyA=world.robot))


def world_validity(world: SimWorld):
    """valid_q for baselines.rrt.plan_rrt_connect on the true scene: the arm at q (7,) in
    the world touches none of its obstacles (link meshes, arm_in_contact)."""

    def valid(q: np.ndarray) -> bool:
        world.set_q(q)
        return not arm_in_contact(world)

    return valid
