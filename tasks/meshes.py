"""Load a user's object geometry (STL, OBJ, PLY, GLB or a URDF) as a :class:`~tasks.geometry.Body` of convex
pieces, which is what the collision checks need.

- A file whose parts are all convex (each OBJ object, each URDF collision element) is taken as it is: the
  pieces are exact.
- A concave part is split into convex pieces by CoACD (Wei et al., "Approximate Convex Decomposition for 3D
  Meshes with Collision-Aware Concavity and Tree Search", SIGGRAPH 2022), with a finer threshold until the
  pieces stay within ``max_deviation_m`` of the original surface. The pieces are cached by the mesh's
  content hash in ``~/.cache/lfd_narrow_passages/coacd/``.
- The decomposition is checked against the original: ``excess_m`` is how far the pieces reach outside the
  original solid (false contacts), ``gap_m`` how far the original surface lies outside every piece (missed
  contacts). A convex hull of a concave part would show up here as a large excess.

Meshes are read with trimesh.
"""
from __future__ import annotations

import logging
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.convex import coacd_pieces
from pipeline.core.errors import MeshFileError
from tasks.geometry import Body

__all__ = ["UNITS_M", "MeshFileError", "DecompositionReport", "read_parts", "load_body", "decomposition_deviation"]

log = logging.getLogger(__name__)

#: length units a task file may give for a mesh, in metres
UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
#: CoACD concavity thresholds tried in turn until the pieces are within the allowed deviation
COACD_THRESHOLDS = (0.05, 0.02, 0.01)
_CONVEX_REL_TOL = 1e-3



@dataclass(frozen=True)
class DecompositionReport:
    """How a body's convex pieces were made and how far they are from the original geometry (m)."""

    source: str
    method: str  # "as-given" (all parts convex) or "coacd"
    n_pieces: int
    excess_m: float
    gap_m: float
    threshold: float | None = None
    seconds: float = 0.0
    cached: bool = False

    @property
    def deviation_m(self) -> float:
        return max(self.excess_m, self.gap_m)

    def as_dict(self) -> dict:
        return {"source": self.source, "method": self.method, "n_pieces": self.n_pieces,
                "excess_mm": round(self.excess_m * 1000, 4), "gap_mm": round(self.gap_m * 1000, 4),
                "threshold": self.threshold, "seconds": round(self.seconds, 2), "cached": self.cached}


def _is_convex(m: trimesh.Trimesh) -> bool:
    if len(m.faces) < 4 or not m.is_watertight:
        return False
    hull = m.convex_hull
    return hull.volume > 0 and abs(hull.volume - abs(m.volume)) <= _CONVEX_REL_TOL * hull.volume


def _read_mesh_parts(path: Path, scale: float, T: np.ndarray, where: str) -> list[trimesh.Trimesh]:
    """The parts of a mesh file (one per OBJ object or scene node), scaled to metres and placed by ``T``."""
    if not path.is_file():
        raise MeshFileError(f"{where}: mesh file {path} does not exist")
    try:
        if path.suffix.lower() == ".obj":
            meshes = _obj_objects(path)
        else:
            meshes = trimesh.load(str(path), force="scene", process=False).dump()
    except (ValueError, IndexError, KeyError, TypeError, OSError) as exc:
        raise MeshFileError(f"{where}: cannot read mesh {path}: {exc}") from exc
    parts = []
    for g in meshes:
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        g = trimesh.Trimesh(g.vertices * scale, g.faces, process=True)
        g.apply_transform(T)
        parts.append(g)
    if not parts:
        raise MeshFileError(f"{where}: mesh {path} has no triangles")
    return parts


def _obj_objects(path: Path) -> list[trimesh.Trimesh]:
    """The objects (``o``/``g`` groups) of an OBJ file, each its own mesh (trimesh merges them into one)."""
    verts, groups, cur = [], {}, "default"
    for line in path.read_text(errors="replace").splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "v":
            verts.append([float(x) for x in tok[1:4]])
        elif tok[0] in ("o", "g"):
            cur = " ".join(tok[1:]) or f"group{len(groups)}"
        elif tok[0] == "f":
            idx = [int(t.split("/")[0]) for t in tok[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            groups.setdefault(cur, []).extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    V = np.asarray(verts, dtype=float).reshape(-1, 3)
    out = []
    for faces in groups.values():
        F = np.asarray(faces, dtype=np.int64)
        used, inv = np.unique(F, return_inverse=True)
        out.append(trimesh.Trimesh(V[used], inv.reshape(-1, 3), process=False))
    return out


def _origin(el, where: str) -> np.ndarray:
    o = el.find("origin") if el is not None else None
    if o is None:
        return np.eye(4)
    try:
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
    except ValueError as exc:
        raise MeshFileError(f"{where}: bad <origin>: {exc}") from exc
    return make_pose(rpy_to_matrix(np.array(rpy)), np.array(xyz))


def _primitive(geom, T: np.ndarray, scale: float, where: str) -> trimesh.Trimesh | None:
    try:
        if (b := geom.find("box")) is not None:
            m = trimesh.creation.box(np.array([float(v) for v in b.get("size").split()]) * scale)
        elif (c := geom.find("cylinder")) is not None:
            m = trimesh.creation.cylinder(float(c.get("radius")) * scale, float(c.get("length")) * scale, sections=32)
        elif (s := geom.find("sphere")) is not None:
            m = trimesh.creation.icosphere(subdivisions=2, radius=float(s.get("radius")) * scale)
        else:
            return None
    except (TypeError, ValueError) as exc:
        raise MeshFileError(f"{where}: bad primitive geometry: {exc}") from exc
    m.apply_transform(T)
    return m


def _link_poses(root, where: str) -> dict[str, np.ndarray]:
    """Poses of the URDF's links in its root link, through fixed joints (a rigid object has no others)."""
    links = [lk.get("name") for lk in root.findall("link")]
    joints = root.findall("joint")
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise MeshFileError(f"{where}: the URDF must have one root link (it has {len(roots)})")
    poses = {roots[0]: np.eye(4)}
    pending = list(joints)
    while pending:
        progressed = False
        for j in list(pending):
            parent, child = j.find("parent").get("link"), j.find("child").get("link")
            if parent in poses:
                if j.get("type") != "fixed":
                    raise MeshFileError(f"{where}: joint {j.get('name')!r} is {j.get('type')}; an object URDF "
                                        "may only have fixed joints")
                poses[child] = poses[parent] @ _origin(j, where)
                pending.remove(j)
                progressed = True
        if not progressed:
            raise MeshFileError(f"{where}: the URDF's joints do not form a tree from {roots[0]!r}")
    return poses


def _read_urdf_parts(path: Path, scale: float, T: np.ndarray, where: str) -> list[trimesh.Trimesh]:
    """The collision geometry of an object URDF (meshes, boxes, cylinders, spheres) in its root link, its
    lengths multiplied by ``scale`` and placed by ``T``."""
    if not path.is_file():
        raise MeshFileError(f"{where}: URDF file {path} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MeshFileError(f"{where}: {path} is not valid XML: {exc}") from exc
    here = f"{where}: {path}"
    poses = _link_poses(root, here)
    parts = []
    for lk in root.findall("link"):
        for col in lk.findall("collision"):
            geom = col.find("geometry")
            if geom is None:
                continue
            T_c = poses[lk.get("name")] @ _origin(col, here)
            found = _primitive(geom, T_c, 1.0, here)
            found = [found] if found is not None else _urdf_mesh(geom.find("mesh"), path, T_c, here)
            for g in found:
                g = trimesh.Trimesh(g.vertices * scale, g.faces)
                g.apply_transform(T)
                parts.append(g)
    if not parts:
        raise MeshFileError(f"{here} has no collision geometry")
    return parts


def _urdf_mesh(mesh, urdf: Path, T_c: np.ndarray, where: str) -> list[trimesh.Trimesh]:
    if mesh is None:
        return []
    fn = mesh.get("filename", "")
    if "://" in fn:
        raise MeshFileError(f"{where}: mesh {fn!r} is a URI; give its path relative to the URDF")
    s = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
    out = []
    for g in _read_mesh_parts((urdf.parent / fn).resolve(), 1.0, np.eye(4), where):
        g = trimesh.Trimesh(g.vertices * s, g.faces)
        g.apply_transform(T_c)
        out.append(g)
    return out


def _hull_planes(pieces: list[np.ndarray]) -> list[np.ndarray]:
    return [ConvexHull(p).equations for p in pieces]


def decomposition_deviation(parts: list[trimesh.Trimesh], pieces: list[np.ndarray], n_samples: int = 3000,
                            rng: np.random.Generator | None = None) -> tuple[float, float]:
    """``(excess_m, gap_m)`` of convex ``pieces`` against the original ``parts``: the farthest a sampled point
    of the pieces' surfaces lies outside the original solid, and the farthest a sampled point of the
    original surface lies outside every piece."""
    rng = rng if rng is not None else np.random.default_rng(0)
    orig = trimesh.util.concatenate(parts)
    planes = _hull_planes(pieces)
    seed = int(rng.integers(2 ** 31))
    surf = trimesh.sample.sample_surface(orig, n_samples, seed=seed)[0]
    outside = np.min(np.stack([np.max(surf @ P[:, :3].T + P[:, 3], axis=1) for P in planes]), axis=0)
    gap = float(max(0.0, outside.max()))
    hulls = [trimesh.Trimesh(*_hull_mesh(p)) for p in pieces]
    per = max(50, n_samples // max(1, len(hulls)))
    pts = np.concatenate([trimesh.sample.sample_surface(h, per, seed=seed + i)[0] for i, h in enumerate(hulls)])
    if orig.is_watertight:
        sd = trimesh.proximity.signed_distance(orig, pts)  # positive inside
        excess = float(max(0.0, -sd.min()))
    else:  # no inside: how far the pieces' surfaces are from the original surface at all
        excess = float(trimesh.proximity.closest_point(orig, pts)[1].max())
    return excess, gap


def _hull_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h = ConvexHull(p)
    return p, h.simplices


def _convex_pieces(parts: list[trimesh.Trimesh], max_deviation_m: float, where: str
                   ) -> tuple[list[np.ndarray], DecompositionReport]:
    t0 = time.perf_counter()
    flags = [_is_convex(g) for g in parts]  # each a convex hull: once a part
    convex = [np.asarray(g.vertices, dtype=float) for g, f in zip(parts, flags) if f]
    if all(flags):
        return convex, DecompositionReport(where, "as-given", len(convex), 0.0, 0.0, seconds=time.perf_counter() - t0)
    concave = [g for g, f in zip(parts, flags) if not f]
    best = None
    for thr in COACD_THRESHOLDS:
        pieces, cached = list(convex), True
        for g in concave:
            got, hit = coacd_pieces(g.vertices, g.faces, thr)
            pieces += got
            cached &= hit
        excess, gap = decomposition_deviation(parts, pieces)
        rep = DecompositionReport(where, "coacd", len(pieces), excess, gap, thr, time.perf_counter() - t0, cached)
        log.info("%s: CoACD threshold %.2f: %d convex pieces, %.3f mm outside the mesh, %.3f mm uncovered", where,
                 thr, len(pieces), excess * 1000, gap * 1000)
        best = (pieces, rep)
        if rep.deviation_m <= max_deviation_m:
            break
    return best


def _check_volume(pieces: list[np.ndarray], where: str) -> None:
    vol = 0.0
    for p in pieces:
        try:
            vol += ConvexHull(p).volume
        except (QhullError, ValueError):
            continue
    if vol < 1e-12:
        raise MeshFileError(f"{where}: the geometry has no volume (flat, empty or degenerate); check the file "
                            "and its units")


def read_parts(path: Path, scale_m: float, T: np.ndarray, where: str) -> list[trimesh.Trimesh]:
    """The parts of a mesh or URDF file, scaled to metres by ``scale_m`` and placed by ``T``; a
    :class:`MeshFileError` naming ``where`` for a file that is missing, unreadable or of an unknown format."""
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return _read_urdf_parts(path, scale_m, T, where)
    if suffix in MESH_SUFFIXES:
        return _read_mesh_parts(path, scale_m, T, where)
    raise MeshFileError(f"{where}: {path.name}: unknown geometry format {suffix or '(none)'!r}; use one of "
                        f"{', '.join(MESH_SUFFIXES + ('.urdf',))}")


def load_body(path: Path, name: str, scale_m: float, *, T_body_geometry: np.ndarray | None = None,
              rgba: tuple = (0.6, 0.6, 0.6, 1.0), mass_kg: float = 0.0, max_deviation_m: float = 5e-5,
              where: str = "") -> tuple[Body, DecompositionReport]:
    """The body of a mesh or URDF file as convex pieces in the body frame (metres), and how they were made.

    ``scale_m`` converts the file's units to metres; ``T_body_geometry`` places the file's origin in the body
    frame (default: the file's origin is the body's). ``where`` prefixes error messages (the task file and
    key)."""
    path = Path(path)
    where = where or str(path)
    T = np.eye(4) if T_body_geometry is None else np.asarray(T_body_geometry, dtype=float)
    parts = read_parts(path, scale_m, T, where)
    _check_volume([np.asarray(g.vertices) for g in parts], where)
    pieces, rep = _convex_pieces(parts, max_deviation_m, where)
    _check_volume(pieces, where)
    return Body(name, tuple(pieces), tuple(float(c) for c in rgba), float(mass_kg)), rep
