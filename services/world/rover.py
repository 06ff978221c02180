"""The differential-drive rover: a chassis, two motored wheels, a frictionless caster.

The rover frame is the chassis centre (x forward, z up). pybullet reports and
resets the base by its centre of mass, which sits `COM_OFFSET` below the
chassis centre for stability; `pose`/`place` convert between the two.
"""

from __future__ import annotations

import math

CHASSIS_HALF = (0.12, 0.09, 0.035)
CHASSIS_Z = 0.065  # chassis centre height when resting
WHEEL_R, WHEEL_W = 0.05, 0.025
WHEEL_Y = 0.115  # lateral wheel offset
WHEEL_X = 0.03  # axle ahead of the chassis centre
CASTER_R = 0.02
CASTER_POS = (-0.09, 0.0, CASTER_R - CHASSIS_Z)
COM_OFFSET = (0.0, 0.0, -0.015)
MAX_WHEEL_SPEED = 8.0  # rad/s at command 100: 0.4 m/s
WHEEL_FORCE = 1.5  # N m
WHEEL_ACCEL = 40.0  # rad/s^2 ramp on the target speed (avoids slip)
RAY_START = 0.08  # the ray starts inside the chassis ...
SENSOR_X = CHASSIS_HALF[0]  # ... and distances are measured from the front face
RAY_RANGE = 2.0
# The forward sensor is one thin ray by default. `beam=(half_angle, rays)` makes it a beam,
# like an ultrasonic ranger's: the nearest hit of `rays` rays spread evenly over
# +-half_angle (radians) around the heading (benchmarks/reactive_wander.py measures why).


def check_beam(deg: float, rays: int) -> None:
    """Raise ValueError unless (deg, rays) is a beam the sensor can be: one thin ray (0, 1),
    or an odd number of rays, 3 or more, over +-deg with 0 < deg < 90."""
    if rays < 1 or not 0.0 <= deg < 90.0:
        raise ValueError(
            f"beam: rays >= 1 and 0 <= degrees < 90, got {rays} rays over {deg} degrees"
        )
    if (rays == 1) != (deg == 0.0) or rays % 2 == 0:
        raise ValueError(
            "beam: one ray has no width, and a beam of width needs an odd "
            "number of rays, 3 or more, one of them straight ahead (got "
            f"{rays} over {deg} deg)"
        )


# relative to the chassis centre: 1 cm behind the front face and 2.5 cm above the top, so
# that with the near plane (camera.NEAR) the view starts behind anything the rover touches
CAMERA_POS = (CHASSIS_HALF[0] - 0.01, 0.0, 0.06)
# Bullet puts static bodies in group 2 and dynamic ones in group 1; the rover gets its own
# group so the distance ray (mask) skips it: a ray starting inside a moving body can hit it.
ROVER_GROUP = 4
RAY_MASK = 0xFFFF ^ ROVER_GROUP
LEFT, RIGHT = 0, 1  # joint indices (2 = caster, fixed)


class Rover:
    """Builds the rover in client `p` and exposes wheels, pose and the distance ray."""

    def __init__(
        self, p, x: float, y: float, yaw: float, beam: tuple[float, int] = (0.0, 1)
    ) -> None:
        self.p = p
        half, rays = beam
        self.beam_angles = (
            [0.0] if rays == 1 else [half * (2 * k / (rays - 1) - 1) for k in range(rays)]
        )
        chassis_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=CHASSIS_HALF)
        chassis_vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=CHASSIS_HALF, rgbaColor=[0.2, 0.2, 0.2, 1]
        )
        wheel_col = p.createCollisionShape(p.GEOM_CYLINDER, radius=WHEEL_R, height=WHEEL_W)
        wheel_vis = p.createVisualShape(
            p.GEOM_CYLINDER, radius=WHEEL_R, length=WHEEL_W, rgbaColor=[0.1, 0.1, 0.1, 1]
        )
        caster_col = p.createCollisionShape(p.GEOM_SPHERE, radius=CASTER_R)
        caster_vis = p.createVisualShape(
            p.GEOM_SPHERE, radius=CASTER_R, rgbaColor=[0.5, 0.5, 0.5, 1]
        )
        axle_z = WHEEL_R - CHASSIS_Z
        wheel_orn = p.getQuaternionFromEuler([-math.pi / 2, 0, 0])  # cylinder z -> world +y
        self.body = p.createMultiBody(
            baseMass=1.2,
            baseCollisionShapeIndex=chassis_col,
            baseVisualShapeIndex=chassis_vis,
            basePosition=[x, y, CHASSIS_Z],
            baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]),
            baseInertialFramePosition=COM_OFFSET,
            linkMasses=[0.1, 0.1, 0.02],
            linkCollisionShapeIndices=[wheel_col, wheel_col, caster_col],
            linkVisualShapeIndices=[wheel_vis, wheel_vis, caster_vis],
            linkPositions=[
                [WHEEL_X, WHEEL_Y, axle_z],
                [WHEEL_X, -WHEEL_Y, axle_z],
                list(CASTER_POS),
            ],
            linkOrientations=[wheel_orn, wheel_orn, [0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, 0]] * 3,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 3,
            linkParentIndices=[0, 0, 0],
            linkJointTypes=[p.JOINT_REVOLUTE, p.JOINT_REVOLUTE, p.JOINT_FIXED],
            linkJointAxis=[[0, 0, 1], [0, 0, 1], [0, 0, 1]],
        )
        for link in (LEFT, RIGHT):
            p.changeDynamics(
                self.body, link, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0
            )
        p.changeDynamics(
            self.body, 2, lateralFriction=0.0, rollingFriction=0.0, spinningFriction=0.0
        )
        p.changeDynamics(self.body, -1, lateralFriction=0.3)
        for link in (-1, LEFT, RIGHT, 2):  # own group, so the distance ray skips the rover
            p.setCollisionFilterGroupMask(self.body, link, ROVER_GROUP, 0xFFFF)
        self.target = [0.0, 0.0]  # ramped wheel speed targets, rad/s
        self.place(x, y, yaw)

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the rover at rest with its chassis centre at (x, y) and heading `yaw`."""
        p = self.p
        orn = p.getQuaternionFromEuler([0, 0, yaw])
        com, _ = p.multiplyTransforms([x, y, CHASSIS_Z], orn, COM_OFFSET, [0, 0, 0, 1])
        p.resetBasePositionAndOrientation(self.body, com, orn)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for link in (LEFT, RIGHT):
            p.resetJointState(self.body, link, 0.0, 0.0)
        self.target = [0.0, 0.0]
        self.drive(0.0, 0.0, 1.0)

    def pose(self) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of the chassis centre (not the centre of mass)."""
        p = self.p
        com, orn = p.getBasePositionAndOrientation(self.body)
        inv_pos, inv_orn = p.invertTransform(COM_OFFSET, [0, 0, 0, 1])
        pos, _ = p.multiplyTransforms(com, orn, inv_pos, inv_orn)
        yaw = p.getEulerFromQuaternion(orn)[2]
        return pos[0], pos[1], pos[2], yaw

    def frame(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """World position and orientation of the chassis frame."""
        p = self.p
        com, orn = p.getBasePositionAndOrientation(self.body)
        inv_pos, inv_orn = p.invertTransform(COM_OFFSET, [0, 0, 0, 1])
        pos, _ = p.multiplyTransforms(com, orn, inv_pos, inv_orn)
        return pos, orn

    def drive(self, left: float, right: float, dt: float) -> None:
        """Move the ramped targets toward commands (-100..100) and set the motors."""
        for k, cmd in enumerate((left, right)):
            goal = cmd / 100.0 * MAX_WHEEL_SPEED
            step = WHEEL_ACCEL * dt
            self.target[k] += max(-step, min(step, goal - self.target[k]))
        self.p.setJointMotorControlArray(
            self.body,
            [LEFT, RIGHT],
            self.p.VELOCITY_CONTROL,
            targetVelocities=self.target,
            forces=[WHEEL_FORCE] * 2,
        )

    def wheel_speeds(self) -> tuple[float, float]:
        """Measured wheel speeds in the command scale, clamped to -100..100."""
        states = self.p.getJointStates(self.body, [LEFT, RIGHT])
        return tuple(max(-100.0, min(100.0, s[1] / MAX_WHEEL_SPEED * 100.0)) for s in states)  # type: ignore[return-value]

    def distance(self) -> float:
        """Forward ray (or the beam's nearest hit) from inside the chassis; metres from the
        front face, 0..RAY_RANGE."""
        if len(self.beam_angles) > 1:
            return self._beam_distance()
        p = self.p
        pos, orn = self.frame()
        start, _ = p.multiplyTransforms(pos, orn, [RAY_START, 0, 0], [0, 0, 0, 1])
        end, _ = p.multiplyTransforms(pos, orn, [SENSOR_X + RAY_RANGE, 0, 0], [0, 0, 0, 1])
        hit = p.rayTest(start, end, collisionFilterMask=RAY_MASK)[0]
        if hit[0] < 0:
            return RAY_RANGE
        length = SENSOR_X + RAY_RANGE - RAY_START
        return max(0.0, min(RAY_RANGE, hit[2] * length - (SENSOR_X - RAY_START)))

    def _beam_distance(self) -> float:
        p = self.p
        pos, orn = self.frame()
        start, _ = p.multiplyTransforms(pos, orn, [RAY_START, 0, 0], [0, 0, 0, 1])
        length = SENSOR_X + RAY_RANGE - RAY_START  # every ray's, from its start
        ends = [
            p.multiplyTransforms(
                pos, orn, [RAY_START + length * math.cos(a), length * math.sin(a), 0], [0, 0, 0, 1]
            )[0]
            for a in self.beam_angles
        ]
        hits = p.rayTestBatch([start] * len(ends), ends, collisionFilterMask=RAY_MASK)
        fractions = [hit[2] for hit in hits if hit[0] >= 0]
        if not fractions:
            return RAY_RANGE
        return max(0.0, min(RAY_RANGE, min(fractions) * length - (SENSOR_X - RAY_START)))
