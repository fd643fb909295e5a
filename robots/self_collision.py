"""Which self-collision pairs of an arm to check, and how.

PyBullet collides each link's convex hull. Sampling random arm configurations counts how often each pair
of hulls touches: pairs that never do are not checked, nor adjacent links. A pair whose hulls touch where
the real meshes do not (the PR2's upper arm and forearm: the hull of the U-shaped upper arm spans the
elbow; the forearm's fork around the palm) is a false overlap: the real meshes are tested at the sampled
hull contacts with Coal (Pinocchio's collision library, exact triangle meshes). A falsely overlapping
pair is not dropped: it stays checked, and every hull contact of it is confirmed on the real triangle
meshes (:class:`MeshConfirmer`), so a configuration where the real links meet is caught and one where only
the hulls do is not.

Measured on the PR2 (3,000 random configurations of the right arm, 2 cores): a convex decomposition of
the links in PyBullet instead (CoACD, threshold 0.03, 54 pieces for the forearm) still reported the
forearm inside the palm in 88 % of random configurations where the real meshes never meet (0 of 300 with
Coal), and made a check 9x slower (1.1 ms against 0.12 ms); confirming on the real meshes costs 65-200 us,
and only when a falsely overlapping pair's hulls touch.

Results are cached: in ``robots/data/<robot>_self_collision_pairs.json`` for the built-in robots, else in
the user cache, keyed by the robot file's digest.
"""
from __future__ import annotations

import json
import logging
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import coal
import numpy as np
import trimesh

from mocap_io.atomic import atomic_write_text
from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.bullet import pb
from pipeline.core.diskcache import DiskCache
from robots.robot import Robot
from robots.robot_file import RobotSpec

__all__ = ["self_collision_pairs", "pairs_data_file", "link_meshes", "real_meshes_collide", "MeshConfirmer",
           "arm_links", "collision_links", "FALSE_SHARE"]

log = logging.getLogger(__name__)

DATA_DIR = Path(__file__).parent / "data"
_PAIRS = DiskCache("self_collision", ".json")  # sampled pairs of robots that ship none (or another version)
#: a pair is a false overlap when the real meshes touch at fewer than this share of its hull contacts
FALSE_SHARE = 0.5
_REAL_SAMPLES = 20  # hull contacts per pair re-tested on the real meshes


def pairs_data_file(robot_name: str) -> Path:
    """The package data file of a built-in robot's sampled self-collision pairs."""
    return DATA_DIR / f"{robot_name}_self_collision_pairs.json"


def arm_links(robot: Robot) -> list[int]:
    """Links moved by the arm joints (everything distal to the first arm joint)."""
    first = robot.arm_joints[0]
    out = []
    for j in range(pb.getNumJoints(robot.body, physicsClientId=robot.client)):
        k = j
        while k >= 0:
            if k == first:
                out.append(j)
                break
            k = pb.getJointInfo(robot.body, k, physicsClientId=robot.client)[16]
    return out


def collision_links(robot: Robot) -> list[int]:
    out = []
    for j in [-1] + list(range(pb.getNumJoints(robot.body, physicsClientId=robot.client))):
        if pb.getCollisionShapeData(robot.body, j, physicsClientId=robot.client):
            out.append(j)
    return out


# ---------------------------------------------------------------------------------------------- geometry
def _origin(el) -> np.ndarray:
    o = el.find("origin")
    if o is None:
        return np.eye(4)
    xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
    return make_pose(rpy_to_matrix(np.array(rpy)), np.array(xyz))


def _geometry_mesh(geom) -> trimesh.Trimesh | None:
    """A <geometry> element as a triangle mesh in its own frame (mesh files with their scale, primitives)."""
    m = geom.find("mesh")
    if m is not None:
        scale = np.array([float(v) for v in m.get("scale", "1 1 1").split()])
        mesh = trimesh.load(m.get("filename"), force="mesh")
        mesh.apply_scale(scale)
        return mesh
    if geom.find("box") is not None:
        return trimesh.creation.box([float(v) for v in geom.find("box").get("size").split()])
    if geom.find("cylinder") is not None:
        c = geom.find("cylinder")
        return trimesh.creation.cylinder(float(c.get("radius")), float(c.get("length")))
    if geom.find("sphere") is not None:
        return trimesh.creation.icosphere(radius=float(geom.find("sphere").get("radius")))
    return None


def link_meshes(urdf: Path, only: frozenset | None = None) -> dict[str, trimesh.Trimesh]:
    """Each link's (or each of ``only``'s) collision geometry as one triangle mesh in the link frame (the
    real shape, not hulls)."""
    out = {}
    for link in ET.parse(urdf).getroot().findall("link"):
        if only is not None and link.get("name") not in only:
            continue
        parts = []
        for col in link.findall("collision"):
            g = col.find("geometry")
            mesh = None if g is None else _geometry_mesh(g)
            if mesh is not None and len(mesh.faces):
                parts.append(mesh.apply_transform(_origin(col)))
        if parts:
            out[link.get("name")] = trimesh.util.concatenate(parts)
    return out


@lru_cache(maxsize=16)
def link_bvhs(urdf: Path, names: frozenset | None = None) -> dict:
    """Coal BVHs of the real link meshes (of ``names``, or all), built once per URDF and read-only after."""
    return {n: _bvh(m) for n, m in link_meshes(urdf, names).items()}


def _bvh(mesh: trimesh.Trimesh):
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(mesh.faces), len(mesh.vertices))
    m.addVertices(np.asarray(mesh.vertices, dtype=float))
    m.addTriangles(np.asarray(mesh.faces, dtype=np.int64))
    m.endModel()
    return m


def real_meshes_collide(robot: Robot, bvhs: dict, a: int, b: int) -> bool:
    """Do links ``a`` and ``b`` (PyBullet indices) intersect as real triangle meshes in the current state?"""
    na, nb = robot.link_name[a], robot.link_name[b]
    if na not in bvhs or nb not in bvhs:
        return True  # no mesh to test: trust the hulls
    Ta, Tb = robot.link_pose(a), robot.link_pose(b)
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    return coal.collide(bvhs[na], coal.Transform3s(Ta[:3, :3], Ta[:3, 3]), bvhs[nb],
                        coal.Transform3s(Tb[:3, :3], Tb[:3, 3]), req, res) > 0


class MeshConfirmer:
    """Confirms hull contacts of falsely overlapping pairs on the real link meshes (Coal BVHs, built once)."""

    def __init__(self, robot: Robot, pairs: list):
        self.robot = robot
        idx = robot.link_index
        self.pairs = {tuple(sorted((idx[a], idx[b]))) for a, b in pairs if a in idx and b in idx}
        names = {robot.link_name[j] for p in self.pairs for j in p}
        self.bvhs = link_bvhs(robot.spec.urdf, frozenset(names))
        self.n_confirms = 0

    def real(self, a: int, b: int) -> bool:
        """Do links a and b (a falsely overlapping pair) really intersect in the current state?"""
        self.n_confirms += 1
        return real_meshes_collide(self.robot, self.bvhs, a, b)


# ---------------------------------------------------------------------------------------------- sampling
def _sample(robot: Robot, pairs: list, rng: np.random.Generator, n_samples: int) -> tuple[dict, dict]:
    """Hull contact counts per pair over random configurations, and up to ``_REAL_SAMPLES`` of the
    configurations (arm q, varied held joints) where each pair touched."""
    c, body, spec = robot.client, robot.body, robot.spec
    counts = {p: 0 for p in pairs}
    where: dict = {p: [] for p in pairs}
    vary = {n: pb.getJointInfo(body, robot.joint_index[n], physicsClientId=c)[8:10] for n in spec.sample_fixed}
    for _ in range(n_samples):
        q = robot.kin.random_q(rng)
        robot.set_arm(q)
        held = {n: rng.uniform(lo, hi) for n, (lo, hi) in vary.items()}
        for n, v in held.items():
            robot.set_joint(n, v)
        pb.performCollisionDetection(physicsClientId=c)
        hit = set()
        for cp in pb.getContactPoints(body, body, physicsClientId=c):
            if cp[8] < 0:
                hit.add(tuple(sorted((cp[3], cp[4]))))
        for p in hit:
            if p in counts:
                counts[p] += 1
                if len(where[p]) < _REAL_SAMPLES:
                    where[p].append((q, held))
    robot.set_arm(spec.rest)
    for n in vary:
        robot.set_joint(n, robot.fixed.get(n, 0.0))
    return counts, where


def _false_overlaps(robot: Robot, where: dict, adjacent: set) -> dict:
    """Pairs whose hulls touched at sampled configurations where the real meshes mostly do not: pair ->
    (hull contacts re-tested, real contacts among them)."""
    bvhs = link_bvhs(robot.spec.urdf)
    out = {}
    for p, qs in where.items():
        if not qs or p in adjacent:
            continue
        real = 0
        for q, held in qs:
            robot.set_arm(q)
            for n, v in held.items():
                robot.set_joint(n, v)
            real += real_meshes_collide(robot, bvhs, *p)
        if real < FALSE_SHARE * len(qs):
            out[p] = (len(qs), real)
    robot.set_arm(robot.spec.rest)
    return out


def _classify(robot: Robot, counts: dict, adjacent: set, n_samples: int, false: set) -> dict:
    """Check, confirm on the real meshes (``false``: the falsely overlapping pairs, by link index), or
    disable as adjacent, never touching or always touching."""
    name = robot.link_name
    check, confirm, never, always, adj = [], [], [], [], []
    for (a, b), n in counts.items():
        nm = tuple(sorted((name[a], name[b])))
        if (a, b) in adjacent:
            adj.append(nm)
        elif n >= 0.95 * n_samples:  # nested neighbours (a shoulder link inside the next one's hull)
            always.append(nm)
        elif (a, b) in false:
            confirm.append(nm)
        elif n == 0:
            never.append(nm)
        else:
            check.append(nm)
    return {"check": sorted(check), "confirm_on_meshes": sorted(confirm),
            "disabled": {"adjacent": sorted(adj), "never_in_samples": sorted(never),
                         "always_in_samples": sorted(always)},
            "counts": {f"{name[a]}|{name[b]}": n for (a, b), n in counts.items() if n}}


def _pairs_of(robot: Robot) -> tuple[list, set]:
    c, body = robot.client, robot.body
    arm = set(arm_links(robot))
    links = collision_links(robot)
    parent = {j: pb.getJointInfo(body, j, physicsClientId=c)[16] for j in links if j >= 0}
    pairs = [(a, b) for i, a in enumerate(links) for b in links[i + 1:] if a in arm or b in arm]
    adjacent = {(a, b) for a, b in pairs if parent.get(a) == b or parent.get(b) == a}
    return pairs, adjacent


def _compute(spec: RobotSpec, n_samples: int, seed: int) -> dict:
    c = pb.connect(pb.DIRECT)
    try:
        robot = Robot.load(c, spec)
        pairs, adjacent = _pairs_of(robot)
        counts, where = _sample(robot, pairs, np.random.default_rng(seed), n_samples)
        arm = set(arm_links(robot))
        # a falsely overlapping pair inside the arm would be switched off; one with a link that the arm does
        # not move stays checked on its hulls (conservative: a false contact only narrows the free space)
        false = {p: v for p, v in _false_overlaps(robot, where, adjacent).items() if p[0] in arm and p[1] in arm}
        d = _classify(robot, counts, adjacent, n_samples, set(false))
        name = robot.link_name
    finally:
        pb.disconnect(c)
    d["false_overlaps"] = {f"{name[a]}|{name[b]}": {"hull_contacts": h, "real_contacts": r}
                           for (a, b), (h, r) in false.items()}
    return d


def self_collision_pairs(spec: RobotSpec, n_samples: int = 3000, seed: int = 0, recompute: bool = False) -> dict:
    """Arm self-collision pairs to check, found once by sampling (in a PyBullet client of its own) and cached.

    Returns ``{"check": [[link_a, link_b], ...], "confirm_on_meshes": [...], "disabled": {reason: pairs},
    "false_overlaps": {...}}`` by link name. The held joints that a task may set (``[collision]
    sample_fixed``) are sampled over their limits too."""
    key = {"robot_digest": spec.digest, "n_samples": n_samples, "seed": seed, "false_share": FALSE_SHARE}
    user = _PAIRS.path(spec.digest, name=spec.name)
    if not recompute:
        for f in (pairs_data_file(spec.name), user):
            try:
                d = json.loads(f.read_text())
                if d.get("key") == key:
                    return d
            except (OSError, ValueError):
                pass
    log.info("%s: sampling %d configurations for the self-collision pairs (once; cached in %s)", spec.name,
             n_samples, user)
    d = {"key": key, **_compute(spec, n_samples, seed)}
    try:
        atomic_write_text(user, json.dumps(d, indent=1))
    except OSError as e:
        log.warning("could not cache self-collision pairs in %s: %s", user, e)
    return d
