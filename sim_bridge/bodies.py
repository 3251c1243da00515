"""PyBullet bodies for object specs (SPEC 5): compound convex prisms with true mass properties.

PyBullet is imported by the caller and passed in (``bullet`` is the ``pybullet`` module), so
this module imports without it. Each convex piece of the outline becomes a prism, one object
(``o``) of a single OBJ file; PyBullet takes the convex hull of each object of a collision
mesh and makes them one compound shape: holes stay holes. (A compound built from an array of
shapes, ``createCollisionShapeArray``, keeps only its first 16 and drops the rest without a
word: a ring or a plate with round holes has 20 to 60 pieces.) Collision outlines are
simplified to within :data:`SIMPLIFY_TOLERANCE_M`; the visual mesh and the mass properties use
the exact outline.
The visual mesh is an OBJ file too: PyBullet keeps in-memory (``vertices=``) visual shapes
after ``resetSimulation``, about 65 kB each, but frees file meshes when its file cache is off.
The body frame is the object's centroid, with the z axis along the extrusion; the inertia
tensor is given in its principal axes.
"""
from __future__ import annotations

import os

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from grasp_executor.outline import is_simple, point_in_polygon, signed_area
from sim_bridge.objects import ObjectSpec, convex_pieces, triangulate

COLLISION_MARGIN_M = 0.0005
SIMPLIFY_TOLERANCE_M = 0.0005  # collision outlines may deviate this much from the spec


def simplify_ring(ring: np.ndarray, tolerance: float = SIMPLIFY_TOLERANCE_M) -> np.ndarray:
    """Douglas-Peucker simplification of a closed ring (N, 2), metres, keeping >= 3 points."""
    scaled = (np.asarray(ring, np.float64) * 1e4).astype(np.float32).reshape(-1, 1, 2)
    simplified = cv2.approxPolyDP(scaled, tolerance * 1e4, True).reshape(-1, 2) / 1e4
    return simplified if len(simplified) >= 3 else np.asarray(ring, float)


def collision_outline(spec: ObjectSpec) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Outer and holes simplified for the collision shape (fine circles give hundreds of
    convex pieces otherwise); the spec's own outline if simplifying would make it invalid."""
    outer = simplify_ring(spec.outer)
    holes = tuple(simplify_ring(hole) for hole in spec.holes)
    valid = is_simple(outer) and all(is_simple(h) for h in holes) and all(
        point_in_polygon(h, outer).all() for h in holes)
    return (outer, holes) if valid else (spec.outer, spec.holes)


def write_prisms_obj(path: str, polygons: list[np.ndarray], thickness: float) -> None:
    """Closed prisms over convex counter-clockwise polygons, z from -t/2 to t/2, each its own
    object (``o piece<k>``) of one OBJ file."""
    lines: list[str] = []
    first = 1  # OBJ vertex numbers run on across objects
    for index, polygon in enumerate(polygons):
        count = len(polygon)
        lines.append(f'o piece{index}')
        lines += [f'v {x:.9f} {y:.9f} {z:.9f}' for z in (-thickness / 2, thickness / 2)
                  for x, y in polygon]
        lines.append('f ' + ' '.join(str(first + k) for k in reversed(range(count))))
        lines.append('f ' + ' '.join(str(first + count + k) for k in range(count)))
        for k in range(count):
            j = (k + 1) % count
            lines.append(f'f {first + k} {first + j} {first + count + j} {first + count + k}')
        first += 2 * count
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')


def write_mesh_obj(path: str, vertices: np.ndarray, normals: np.ndarray,
                   faces: np.ndarray, uvs: np.ndarray | None = None) -> None:
    """A triangle mesh (OBJ) with one normal per vertex: vertices, normals (V, 3), faces
    (F, 3), and optionally texture coordinates (V, 2)."""
    lines = [f'v {x:.9f} {y:.9f} {z:.9f}' for x, y, z in vertices]
    lines += [f'vn {x:.6f} {y:.6f} {z:.6f}' for x, y, z in normals]
    if uvs is None:
        lines += ['f ' + ' '.join(f'{k}//{k}' for k in face) for face in np.asarray(faces) + 1]
    else:
        lines += [f'vt {a:.9f} {b:.9f}' for a, b in uvs]
        lines += ['f ' + ' '.join(f'{k}/{k}/{k}' for k in face)
                  for face in np.asarray(faces) + 1]
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')


def extruded_mesh(outer: np.ndarray, holes: tuple[np.ndarray, ...], thickness: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact triangle mesh of the extruded polygon with holes.

    Returns vertices (V, 3), unit normals (V, 3) and faces (F, 3): caps from the earcut
    triangulation, walls from every ring's edges, each wall quad with its own vertices so that
    caps and walls shade flat; faces wind counter-clockwise seen from outside.
    """
    flat = np.vstack([outer, *holes])
    count = len(flat)
    low, high = -thickness / 2, thickness / 2
    vertices = [np.column_stack([flat, np.full(count, z)]) for z in (low, high)]
    normals = [np.tile([0.0, 0.0, -1.0], (count, 1)), np.tile([0.0, 0.0, 1.0], (count, 1))]
    caps = triangulate(outer, holes)
    caps = np.array([t if signed_area(flat[t]) > 0 else t[::-1] for t in caps])
    faces = [caps[:, ::-1], caps + count]
    used = 2 * count
    for ring in (outer, *holes):
        following = np.roll(ring, -1, axis=0)
        edge = following - ring
        outward = np.column_stack([edge[:, 1], -edge[:, 0]])
        outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
        quads = np.stack([np.column_stack([ring, np.full(len(ring), low)]),
                          np.column_stack([following, np.full(len(ring), low)]),
                          np.column_stack([following, np.full(len(ring), high)]),
                          np.column_stack([ring, np.full(len(ring), high)])], axis=1)
        vertices.append(quads.reshape(-1, 3))
        normals.append(np.repeat(np.column_stack([outward, np.zeros(len(ring))]), 4, axis=0))
        base = used + 4 * np.arange(len(ring))
        faces.append(np.column_stack([base, base + 1, base + 2]))
        faces.append(np.column_stack([base, base + 2, base + 3]))
        used += 4 * len(ring)
    return np.vstack(vertices), np.vstack(normals), np.vstack(faces).astype(np.int32)


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) and quaternion (x, y, z, w) of the principal frame.

    For an extruded polygon z is always a principal axis, so the frame is a rotation about z.
    """
    angle = 0.5 * np.arctan2(-2.0 * inertia[0, 1], inertia[0, 0] - inertia[1, 1])
    c, s = np.cos(angle), np.sin(angle)
    axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moments = np.einsum('ij,jk,ki->i', axes.T, inertia, axes)
    return moments, np.array([0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)])


def body_pose(bullet, client: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """Pose (position, quaternion x y z w) of a body's own frame, not of its inertial frame.

    PyBullet reports a base's centre-of-mass frame; this removes the local inertial frame.
    """
    position, orientation = bullet.getBasePositionAndOrientation(body, physicsClientId=client)
    info = bullet.getDynamicsInfo(body, -1, physicsClientId=client)
    inverse = bullet.invertTransform(info[3], info[4])
    base = bullet.multiplyTransforms(position, orientation, *inverse)
    return np.array(base[0]), np.array(base[1])


def nudge(bullet, client: int, body: int, dx: float, dy: float, dyaw: float) -> None:
    """Shift a body by (``dx``, ``dy``) (world, m) and turn it by ``dyaw`` (rad) about the
    world vertical through its centre of mass, at rest."""
    position, orientation = bullet.getBasePositionAndOrientation(body, physicsClientId=client)
    turned = (Rotation.from_euler('z', dyaw) * Rotation.from_quat(orientation)).as_quat()
    bullet.resetBasePositionAndOrientation(
        body, [position[0] + dx, position[1] + dy, position[2]], turned.tolist(),
        physicsClientId=client)
    bullet.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=client)


def cap_outline(bullet, client: int, body: int, spec: ObjectSpec, cap: float = 1.0
                ) -> list[np.ndarray]:
    """The rings (outer first, then the holes; each (N, 3), world frame, m) of one cap of
    an extruded body as it lies now: ``cap`` +1 the top face (the extrusion's +z side),
    -1 the bottom one."""
    position, orientation = body_pose(bullet, client, body)
    rotation = np.array(bullet.getMatrixFromQuaternion(list(orientation))).reshape(3, 3)
    centroid = spec.mass_properties().centroid
    return [np.column_stack([ring - centroid, np.full(len(ring), cap * spec.thickness_m / 2)])
            @ rotation.T + position for ring in (spec.outer, *spec.holes)]


def create_object(bullet, client: int, spec: ObjectSpec, position: np.ndarray,
                  orientation: np.ndarray, folder: str, uvs=None) -> int:
    """A dynamic body for an extruded spec; returns its body id.

    ``position``/``orientation`` place the body frame (the polygon's centroid, z along the
    extrusion) in the world. The OBJ files go to ``folder`` with fixed names: PyBullet's file
    cache keys meshes by path, so a folder may be used again only with caching off.
    ``uvs``, if given, maps the visual mesh's vertices and normals in the world's
    orientation of the body to texture coordinates (V, 2).
    """
    props = spec.mass_properties()
    collision_file = os.path.join(folder, 'collision.obj')
    write_prisms_obj(collision_file, [piece - props.centroid for piece in
                                      convex_pieces(*collision_outline(spec))], spec.thickness_m)
    collision = bullet.createCollisionShape(bullet.GEOM_MESH, fileName=collision_file,
                                            physicsClientId=client)
    vertices, normals, indices = extruded_mesh(spec.outer - props.centroid,
                                               tuple(h - props.centroid for h in spec.holes),
                                               spec.thickness_m)
    visual_file = os.path.join(folder, 'visual.obj')
    textured = None
    if uvs is not None:  # coordinates of the mesh as it lies in the world, about its centre
        rotation = np.array(bullet.getMatrixFromQuaternion(list(orientation))).reshape(3, 3)
        textured = uvs(vertices @ rotation.T + position, normals @ rotation.T)
    write_mesh_obj(visual_file, vertices, normals, indices, textured)
    visual = bullet.createVisualShape(bullet.GEOM_MESH, fileName=visual_file,
                                      physicsClientId=client)
    moments, frame = principal_axes(props.inertia)
    body = bullet.createMultiBody(
        baseMass=spec.mass_kg, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual,
        basePosition=list(position), baseOrientation=list(orientation),
        baseInertialFramePosition=[0, 0, 0], baseInertialFrameOrientation=list(frame),
        physicsClientId=client)
    bullet.changeDynamics(body, -1, localInertiaDiagonal=list(moments),
                          lateralFriction=spec.friction, spinningFriction=0.003,
                          collisionMargin=COLLISION_MARGIN_M, frictionAnchor=1,
                          physicsClientId=client)
    return body
