"""The pybullet world: the one module that imports pybullet (DIRECT mode, no GUI).

It owns bodies and contacts only; forces are computed elsewhere and applied here in the world
frame (ENU), once per step, and cleared by pybullet after each step.
"""

from __future__ import annotations

import pybullet

from sim_bridge.terrain import Terrain

Vec = tuple[float, float, float]


class World:
    def __init__(self, dt: float, gravity: float, terrain: Terrain):
        self._client = pybullet.connect(pybullet.DIRECT)
        self._p = pybullet
        pybullet.setGravity(0, 0, -gravity, physicsClientId=self._client)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=1, physicsClientId=self._client)
        self.terrain = terrain
        self.ground = self._add_terrain(terrain)

    def _add_terrain(self, terrain: Terrain) -> int:
        p = self._p
        heights = terrain.heights
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD,
            meshScale=[terrain.resolution, terrain.resolution, 1.0],
            heightfieldData=heights.flatten().tolist(),
            numHeightfieldRows=terrain.n,
            numHeightfieldColumns=terrain.n,
            physicsClientId=self._client,
        )
        # pybullet centres a heightfield on the middle of its height range.
        mid = float(heights.max() + heights.min()) / 2
        body = p.createMultiBody(0, shape, -1, [0, 0, mid], [0, 0, 0, 1], physicsClientId=self._client)
        p.changeDynamics(body, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=self._client)
        return body

    def add_box(self, mass: float, size: Vec, position: Vec, friction: float) -> int:
        p = self._p
        half = [s / 2 for s in size]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self._client)
        body = p.createMultiBody(mass, shape, -1, list(position), [0, 0, 0, 1], physicsClientId=self._client)
        # No artificial damping: drag is modelled explicitly.
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, lateralFriction=friction,
                         restitution=0.0, physicsClientId=self._client)
        return body

    def state(self, body: int) -> tuple[Vec, tuple[float, float, float, float], Vec, Vec]:
        """(position, quaternion (w, x, y, z) FLU in ENU, linear velocity, angular velocity world)."""
        p = self._p
        pos, (x, y, z, w) = p.getBasePositionAndOrientation(body, physicsClientId=self._client)
        vel, ang = p.getBaseVelocity(body, physicsClientId=self._client)
        return pos, (w, x, y, z), vel, ang

    def apply(self, body: int, position: Vec, force: Vec, torque: Vec) -> None:
        p = self._p
        p.applyExternalForce(body, -1, force, position, p.WORLD_FRAME, physicsClientId=self._client)
        p.applyExternalTorque(body, -1, torque, p.WORLD_FRAME, physicsClientId=self._client)

    def step(self) -> None:
        self._p.stepSimulation(physicsClientId=self._client)

    def close(self) -> None:
        if self._client is not None and self._p.isConnected(self._client):
            self._p.disconnect(self._client)
        self._client = None
