"""The pybullet world: the one module that imports pybullet (DIRECT mode, no GUI).

It owns bodies, contacts and ray tests only; forces are computed elsewhere and applied here in
the world frame (ENU), once per step, and cleared by pybullet after each step.
"""

from __future__ import annotations

import math
from typing import Sequence

import pybullet

from sim_bridge.cave import Cave
from sim_bridge.terrain import Terrain

Vec = tuple[float, float, float]

GROUND_FRICTION = 1.0
# Bullet's StaticFilter: the collision group pybullet gives every body of mass 0 (terrain, cave).
# Rays that only test this group pass through every vehicle, the two ends included.
STATIC_GROUP = 2
FLAT_BOX_DEPTH_M = 2.0  # the pad's box reaches this far below ground level
# A dock's joint never gives way by itself: the docking model opens it when the load exceeds
# what the magnets and funnels hold (well below this).
JOINT_MAX_FORCE_N = 5000.0
RAY_BATCH = pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE - 1  # a full batch silently loses its last ray


class World:
    def __init__(self, dt: float, gravity: float, terrain: Terrain):
        self._client = pybullet.connect(pybullet.DIRECT)
        self._p = pybullet
        pybullet.setGravity(0, 0, -gravity, physicsClientId=self._client)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=1, physicsClientId=self._client)
        self.terrain = terrain
        self.ground = self._add_terrain(terrain)  # its static bodies
        self._level_radius = terrain.level_radius()
        self._tunnel_boxes: list[tuple[Vec, Vec]] = []  # (min, max) corners of the tunnel's bodies
        self._tunnel_near_disc = False  # whether a tunnel box reaches over the level disc
        self._joined: dict[int, tuple[int, int]] = {}  # joint -> (parent, child) bodies

    def _add_terrain(self, terrain: Terrain) -> list[int]:
        """The terrain as static bodies: its flat square around the origin (the pad) as a box whose
        top is ground level, the rest as heightfield tiles around it. Same surface, cheaper
        contacts: the contact of a body resting on a heightfield cost pybullet 12-21 us a step
        (convex against each triangle under it), on the box 6-7."""
        s, half = terrain.flat_half_side(), terrain.half
        bodies = []
        if s > 0:
            bodies.append(self._as_ground(self._box(0.0, (2 * s, 2 * s, FLAT_BOX_DEPTH_M), (0.0, 0.0, -FLAT_BOX_DEPTH_M / 2))))
        tiles = [(-half, half, -half, half)] if s == 0 else [
            (-half, half, -half, -s), (-half, half, s, half), (-half, -s, -s, s), (s, half, -s, s)]  # S, N, W, E
        for x0, x1, y0, y1 in tiles:
            if x1 > x0 and y1 > y0:
                bodies.append(self._heightfield(terrain, x0, x1, y0, y1))
        return bodies

    def _heightfield(self, terrain: Terrain, x0: float, x1: float, y0: float, y1: float) -> int:
        """A heightfield body of the terrain's grid over [x0, x1] x [y0, y1] (on grid lines)."""
        p, r = self._p, terrain.resolution
        i0, i1 = (round((x + terrain.half) / r) for x in (x0, x1))
        j0, j1 = (round((y + terrain.half) / r) for y in (y0, y1))
        heights = terrain.heights[j0:j1 + 1, i0:i1 + 1]  # heights[row=y][col=x]
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD,
            meshScale=[r, r, 1.0],
            heightfieldData=heights.flatten().tolist(),  # x fastest: pybullet's rows run along x
            numHeightfieldRows=i1 - i0 + 1,
            numHeightfieldColumns=j1 - j0 + 1,
            physicsClientId=self._client,
        )
        # pybullet centres a heightfield on the middle of its extent and of its height range.
        mid = float(heights.max() + heights.min()) / 2
        centre = [(x0 + x1) / 2, (y0 + y1) / 2, mid]
        return self._as_ground(p.createMultiBody(0, shape, -1, centre, [0, 0, 0, 1], physicsClientId=self._client))

    def _as_ground(self, body: int) -> int:
        self._p.changeDynamics(body, -1, lateralFriction=GROUND_FRICTION, restitution=0.0, physicsClientId=self._client)
        return body

    def _box(self, mass: float, size: Vec, position: Vec, yaw: float = 0.0) -> int:
        p = self._p
        half = [s / 2 for s in size]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self._client)
        orientation = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
        return p.createMultiBody(mass, shape, -1, list(position), orientation, physicsClientId=self._client)

    def add_tunnel(self, cave: Cave) -> list[int]:
        """The cave's floor, walls, roof and far end as static boxes (ground friction)."""
        bodies = [self._as_ground(self._box(0.0, box.size, box.centre, box.yaw)) for box in cave.boxes()]
        self._tunnel_boxes += [self._p.getAABB(body, physicsClientId=self._client) for body in bodies]
        r = self._level_radius
        self._tunnel_near_disc = any(lo[0] <= r and hi[0] >= -r and lo[1] <= r and hi[1] >= -r and hi[2] >= 0.0
                                     for lo, hi in self._tunnel_boxes)
        return bodies

    def add_plate(self, size: Vec, position: Vec, yaw: float) -> int:
        """A static box on the ground (the lander, a bay's plate), with the ground's friction."""
        return self._as_ground(self._box(0.0, size, position, yaw))

    def add_box(self, mass: float, size: Vec, position: Vec, friction: float) -> int:
        p = self._p
        body = self._box(mass, size, position)
        # No artificial damping: drag is modelled explicitly.
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, lateralFriction=friction,
                         restitution=0.0, physicsClientId=self._client)
        return body

    def add_shell(self, mass: float, length: float, width: float, height: float, position: Vec, friction: float,
                  segments: int = 128) -> int:
        """A Cobot's hemicylindrical shell: the axis along body x, the flat docking face at the
        bottom (z = -height / 2), the dome over it; the inertia of the box it fills (the mass is
        the frame, motors and battery inside it, not the shell)."""
        p = self._p
        verts = [[x, width / 2 * math.cos(math.pi * i / segments), -height / 2 + height * math.sin(math.pi * i / segments)]
                 for x in (-length / 2, length / 2) for i in range(segments + 1)]
        shape = p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=self._client)
        body = p.createMultiBody(mass, shape, -1, list(position), [0, 0, 0, 1], physicsClientId=self._client)
        inertia = [mass / 12 * (width ** 2 + height ** 2), mass / 12 * (length ** 2 + height ** 2),
                   mass / 12 * (length ** 2 + width ** 2)]
        p.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, lateralFriction=friction, restitution=0.0,
                         localInertiaDiagonal=inertia, physicsClientId=self._client)
        return body

    def set_rolling_resistance(self, body: int, c_rr: float, radius: float) -> None:
        """A rolling body's resistance on the ground, the report's tau = C_rr (r . n) l: Bullet's
        rolling friction is a length (torque over normal force) that it combines with the other
        body's friction, here the ground's. It costs Bullet about as much as the contact itself
        (a resting Cobot 6 -> 11 us a step), so only what rolls has it."""
        self._p.changeDynamics(body, -1, rollingFriction=c_rr * radius / GROUND_FRICTION, physicsClientId=self._client)

    def place(self, body: int, position: Vec, q_wxyz: tuple[float, float, float, float]) -> None:
        """Put a body at a pose (FLU in ENU), at rest."""
        w, x, y, z = q_wxyz
        self._p.resetBasePositionAndOrientation(body, list(position), [x, y, z, w], physicsClientId=self._client)
        self._p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self._client)

    def fix(self, parent: int, child: int) -> int:
        """A rigid joint holding the two bodies in their present relative pose (a latched dock)."""
        p = self._p
        c = self._client
        pa, qa = p.getBasePositionAndOrientation(parent, physicsClientId=c)
        pb, qb = p.getBasePositionAndOrientation(child, physicsClientId=c)
        inv_pos, inv_q = p.invertTransform(pa, qa)
        rel_pos, rel_q = p.multiplyTransforms(inv_pos, inv_q, pb, qb)
        joint = p.createConstraint(parent, -1, child, -1, p.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0], rel_q, [0, 0, 0, 1],
                                   physicsClientId=c)
        p.changeConstraint(joint, maxForce=JOINT_MAX_FORCE_N, physicsClientId=c)
        # joined, the faces do not collide: contact pushing them apart would load the joint
        p.setCollisionFilterPair(parent, child, -1, -1, 0, physicsClientId=c)
        self._joined[joint] = (parent, child)
        return joint

    def unfix(self, joint: int) -> None:
        parent, child = self._joined.pop(joint)
        self._p.removeConstraint(joint, physicsClientId=self._client)
        self._p.setCollisionFilterPair(parent, child, -1, -1, 1, physicsClientId=self._client)

    def joint_load(self, joint: int) -> Vec:
        """The force (world frame, N) the child body exerts on the parent through the joint in the
        last step: a pull of the child away from the parent shows as a force along that pull."""
        f = self._p.getConstraintState(joint, physicsClientId=self._client)
        return f[0], f[1], f[2]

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

    def line_of_sight(self, pairs: Sequence[tuple[Vec, Vec]]) -> list[bool]:
        """Per segment, whether terrain and cave leave it clear; vehicles never block.

        A segment between two points above ground over the level disc around the origin, whose
        box meets none of the tunnel's, is clear without a ray: the disc is convex and the ground
        under it level, so the segment stays above it (a ray across a heightfield costs pybullet
        7-14 us). The others go in one rayTestBatch (split only beyond pybullet's batch limit)."""
        near = self._tunnel_near_disc
        clear = [self._over_level_disc(a) and self._over_level_disc(b) and not (near and self._meets_tunnel(a, b))
                 for a, b in pairs]
        rays = [i for i, c in enumerate(clear) if not c]
        for i, hit in zip(rays, self.ray_clear([pairs[i] for i in rays])):
            clear[i] = hit
        return clear

    def ray_clear(self, pairs: Sequence[tuple[Vec, Vec]]) -> list[bool]:
        """Per segment, whether a ray along it meets no static body (terrain, cave)."""
        p = self._p
        clear: list[bool] = []
        for i in range(0, len(pairs), RAY_BATCH):
            chunk = pairs[i:i + RAY_BATCH]
            hits = p.rayTestBatch([a for a, _ in chunk], [b for _, b in chunk], collisionFilterMask=STATIC_GROUP,
                                  physicsClientId=self._client)
            clear.extend(hit[0] == -1 for hit in hits)
        return clear

    def _over_level_disc(self, point: Vec) -> bool:
        x, y, z = point
        return z > 0.0 and x * x + y * y < self._level_radius ** 2

    def _meets_tunnel(self, a: Vec, b: Vec) -> bool:
        """Whether the segment's box meets a tunnel box's (asked only when one reaches over the disc)."""
        for lo, hi in self._tunnel_boxes:
            if all(min(a[k], b[k]) <= hi[k] and max(a[k], b[k]) >= lo[k] for k in range(3)):
                return True
        return False

    def step(self) -> None:
        self._p.stepSimulation(physicsClientId=self._client)

    def close(self) -> None:
        if self._client is not None and self._p.isConnected(self._client):
            self._p.disconnect(self._client)
        self._client = None
