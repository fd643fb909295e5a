"""Robot files (``robots/<name>.toml``, see ``docs/robot-file.md``): which URDF, which arm, which gripper.

A robot file names the URDF (from an installed Python package such as ``example-robot-data``, or a file
beside the robot file), the arm's tool frame and joints, the joints held still and their values, the
gripper joints with how an opening in metres maps to them, and the velocity and acceleration limits used
for retiming. The tool frame is the project's convention for every robot: x is the approach direction,
the fingers close along y, the origin sits between the fingertips; ``tool_offset`` places it in the
URDF's tool link. So one grasp (``T_tool_object``) holds for any robot whose gripper opens wide enough.

Every error names the file and the key, as ``robots/panda.toml: [arm] tool: no link 'hand_tcp' in ...``.
"""
from __future__ import annotations

import enum
import importlib.metadata
import logging
import re

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from pipeline.core.errors import ModelError, RobotFileError
from pipeline.core.diskcache import DiskCache, digest
from pipeline.core.tables import Table, sub_pose
from pipeline.core.toml_io import read_toml
from robots.kinematics import ArmKinematics

__all__ = ["RobotFileError", "GripperMode", "GripperSpec", "RobotSpec", "ROBOT_NAMES", "ROBOTS_DIR", "get_robot",
           "load_robot_file", "resolve_robot"]

log = logging.getLogger(__name__)

ROBOTS_DIR = Path(__file__).resolve().parent
#: the robots that come with the project (``robots/<name>.toml``)
ROBOT_NAMES = tuple(sorted(p.stem for p in ROBOTS_DIR.glob("*.toml")))
_RESOLVED = DiskCache("robots", ".urdf")  # robot files' URDFs with their mesh paths resolved
_TOP = {"robot", "urdf", "arm", "fixed", "gripper", "limits", "execution", "collision"}



class GripperMode(enum.Enum):
    """How an opening in metres maps to the gripper joints."""

    LINEAR = "linear"  # each joint = per_m * opening + offset (prismatic fingers)
    MEASURED = "measured"  # a table of fingertip gaps measured in PyBullet over the joints' range (linkages)


@dataclass(frozen=True)
class GripperSpec:
    """The gripper: ``joints`` driven together; ``links`` may touch the held object."""

    joints: tuple[str, ...]
    mode: GripperMode
    links: tuple[str, ...]
    max_opening_m: float
    per_m: tuple[float, ...] = ()  # LINEAR
    offset: tuple[float, ...] = ()  # LINEAR
    fingertips: tuple[str, ...] = ()  # MEASURED: the two links whose gap is the opening
    range: tuple[float, float] = (0.0, 0.0)  # MEASURED: the joints' range swept for the table

    def linear_values(self, opening_m: float) -> np.ndarray:
        return np.array(self.per_m) * float(opening_m) + np.array(self.offset)


@dataclass(frozen=True)
class RobotSpec:
    """One robot file, read. ``urdf`` is a resolved copy (``package://`` URIs made absolute) in the user
    cache; ``source`` the URDF the file names."""

    name: str
    file: Path
    description: str
    source: Path
    urdf: Path
    tool_link: str
    T_link_tool: np.ndarray
    arm_joints: tuple[str, ...]
    rest: np.ndarray
    fixed: dict = field(default_factory=dict)
    gripper: GripperSpec | None = None
    velocity_rad_s: np.ndarray | None = None  # None: the URDF's
    acceleration_rad_s2: np.ndarray | None = None
    counterbalance: bool = True
    root: str = ""  # the link a task's base pose places ("": the URDF's root link)
    T_urdfroot_root: np.ndarray = field(default_factory=lambda: np.eye(4))
    sample_fixed: tuple[str, ...] = ()  # held joints a task may set: sampled when finding self-collision pairs
    digest: str = ""

    @property
    def dof(self) -> int:
        return len(self.arm_joints)

    def joint_limits(self, joint: str) -> tuple[float, float]:
        """A URDF joint's position limits (-inf, inf for a continuous or unlimited joint)."""
        for j in ET.parse(self.urdf).getroot().findall("joint"):
            if j.get("name") == joint:
                lim = j.find("limit")
                if lim is None or j.get("type") == "continuous":
                    return -np.inf, np.inf
                return float(lim.get("lower", "-inf")), float(lim.get("upper", "inf"))
        raise KeyError(joint)

    def joint_units(self) -> tuple[str, ...]:
        """Each arm joint's position unit: ``"m"`` for a prismatic joint, ``"rad"`` for the others."""
        kinds = {j.get("name"): j.get("type") for j in ET.parse(self.urdf).getroot().findall("joint")}
        return tuple("m" if kinds.get(n) == "prismatic" else "rad" for n in self.arm_joints)

    def kinematics(self, fixed: dict | None = None) -> ArmKinematics:
        """The arm's kinematics with the file's held joints, overridden by ``fixed`` (a task's values)."""
        values = dict(self.fixed)
        values.update(fixed or {})
        try:
            return ArmKinematics(self.urdf.read_text(), self.tool_link, self.arm_joints, values, self.T_link_tool,
                                 source=f"{self.file}: {self.source.name}")
        except ModelError as exc:
            raise RobotFileError(str(exc)) from None


def _package_urdf(t: Table, package: str, rel: str) -> Path:
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        raise t.err("package", f"the Python package {package!r} is not installed (pip install {package})") from None
    rel = rel.strip("/")
    for f in dist.files or []:
        if str(f).replace("\\", "/").endswith(rel):
            return Path(dist.locate_file(f)).resolve()
    raise t.err("path", f"package {package!r} has no file ending in {rel!r}")


def _resolve_uri(uri_path: str, urdf: Path) -> Path | None:
    """``package://NAME/rest``: the folder above the URDF that holds ``NAME/rest`` (or is ``NAME``)."""
    name, _, rest = uri_path.partition("/")
    for d in urdf.parents:
        if (d / name / rest).exists():
            return d / name / rest
        if d.name == name and (d / rest).exists():
            return d / rest
    return None


def _resolved_urdf(source: Path, file: Path) -> Path:
    """A copy of the URDF with its mesh URIs (``package://`` or relative) made absolute, in the user cache
    (made once per URDF content); PyBullet and Pinocchio then read the same file."""
    text = source.read_text()
    missing = []

    def repl(m: re.Match) -> str:
        uri = m.group(1)
        if uri.startswith("package://"):
            p = _resolve_uri(uri[len("package://"):], source)
        elif uri.startswith("file://"):
            p = Path(uri[len("file://"):])
        else:
            p = (source.parent / uri).resolve()
        if p is None or not p.exists():
            missing.append(uri)
            return m.group(0)
        return f'filename="{p}"'

    out = re.sub(r'filename="([^"]+)"', repl, text)
    if missing:
        raise RobotFileError(f"{file}: {source.name}: mesh {missing[0]!r} not found"
                             + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    return _RESOLVED.fetch(digest(out), lambda f: atomic_write_text(f, out), name=source.stem)[0]


def _names(t: Table, key: str, required: bool = False) -> tuple[str, ...]:
    v = t.get(key, list, [] if not required else None, required)
    if not all(isinstance(x, str) and x for x in v):
        raise t.err(key, f"must be a list of names, not {v!r}")
    return tuple(v)


def _per_joint(t: Table, key: str, n: int) -> np.ndarray | None:
    if not t.has(key):
        return None
    a = t.floats(key, n)
    if np.any(a <= 0):
        raise t.err(key, f"must be {n} positive numbers, not {a.tolist()}")
    return a


def _gripper(t: Table | None) -> GripperSpec | None:
    if t is None:
        return None
    joints = _names(t, "joints")
    links = _names(t, "links", required=True)
    mode_s = t.get("mode", str, "linear")
    try:
        mode = GripperMode(mode_s)
    except ValueError:
        raise t.err("mode", f"unknown mode {mode_s!r}; modes: linear, measured") from None
    top = t.get("max_opening_m", float, required=True)
    if not 0.0 < top <= 0.5:
        raise t.err("max_opening_m", f"{top} m is outside 0..0.5 m")
    if mode is GripperMode.LINEAR:
        n = len(joints)
        per = t.floats("per_m", n, required=bool(n)) if n else np.zeros(0)
        off = t.floats("offset", n, default=[0.0] * n) if n else np.zeros(0)
        t.done()
        return GripperSpec(joints, mode, links, top, tuple(per), tuple(off))
    tips = _names(t, "fingertips", required=True)
    if len(tips) != 2:
        raise t.err("fingertips", f"must name the 2 fingertip links, not {list(tips)}")
    rng_ = t.floats("range", 2, required=True)
    if not joints:
        raise t.err("joints", "a measured gripper needs its joints")
    t.done()
    return GripperSpec(joints, mode, links, top, fingertips=tips, range=(float(rng_[0]), float(rng_[1])))


def _urdf_source(u: Table, file: Path) -> Path:
    """``[urdf]``: a URDF beside the robot file (``file``), or one of a package (``package`` and ``path``)."""
    if u.has("file") == u.has("package"):
        raise u.err("file", "give either file (a URDF beside the robot file) or package and path")
    if u.has("file"):
        source = (file.parent / u.get("file", str)).resolve()
        if not source.is_file():
            raise u.err("file", f"{source}: no such URDF")
    else:
        source = _package_urdf(u, u.get("package", str), u.get("path", str, required=True))
    u.done()
    return source


def _sample_fixed(co: Table, fixed: dict) -> tuple[str, ...]:
    """``[collision] sample_fixed``: joints of ``[fixed]`` that the self-collision sampling moves too."""
    sample_fixed = _names(co, "sample_fixed")
    for n in sample_fixed:
        if n not in fixed:
            raise co.err("sample_fixed", f"{n!r} is not a joint of [fixed]")
    co.done()
    return sample_fixed


@lru_cache(maxsize=256)
def _file_digest(path: str, mtime_ns: int, size: int) -> str:
    return digest(Path(path).read_bytes())


def _content_digest(robot_file: bytes, source: Path, urdf: Path) -> str:
    """The robot's key for what is cached of it (its self-collision pairs): the content of the robot file,
    of the URDF it names and of every mesh that URDF uses, in order, never where they are, so that the same
    robot installed at another path, or on another machine, has the same key."""
    meshes = re.findall(r'filename="([^"]+)"', urdf.read_text())
    parts = [robot_file, source.read_bytes()]
    for m in meshes:
        st = Path(m).stat()
        parts.append(_file_digest(m, st.st_mtime_ns, st.st_size))
    return digest(*parts, length=16)


def load_robot_file(path: Path | str) -> RobotSpec:
    """The robot of a robot file. Raises :class:`RobotFileError` (an ``InputError``) naming the file and key,
    and the link or joint the URDF lacks."""
    file = Path(path).resolve()
    doc, data = read_toml(file, RobotFileError, "robot file")
    root = Table(doc, file, "", RobotFileError)
    for k in doc:
        if k not in _TOP:
            raise root.err(k, f"unknown table (known: {', '.join(sorted(_TOP))})")
    r = root.sub("robot", required=True)
    name = r.get("name", str, file.stem)
    description = r.get("description", str, "")
    r.done()
    source = _urdf_source(root.sub("urdf", required=True), file)
    a = root.sub("arm", required=True)
    tool = a.get("tool", str, required=True)
    root_link = a.get("root", str, "")
    joints = _names(a, "joints", required=True)
    if not joints:
        raise a.err("joints", "the arm needs at least one joint")
    T_link_tool = sub_pose(a, "tool_offset", identity=True)
    rest = a.floats("rest", len(joints), required=True)
    a.done()
    fx = root.sub("fixed") or Table({}, file, "fixed", RobotFileError)
    fixed = {k: float(fx.get(k, float)) for k in list(fx.data)}
    fx.done()
    gripper = _gripper(root.sub("gripper"))
    lim = root.sub("limits") or Table({}, file, "limits", RobotFileError)
    vel = _per_joint(lim, "velocity_rad_s", len(joints))
    acc = _per_joint(lim, "acceleration_rad_s2", len(joints))
    lim.done()
    ex = root.sub("execution") or Table({}, file, "execution", RobotFileError)
    counter = ex.get("counterbalance", bool, True)
    ex.done()
    sample_fixed = _sample_fixed(root.sub("collision") or Table({}, file, "collision", RobotFileError), fixed)
    urdf = _resolved_urdf(source, file)
    spec = RobotSpec(name=name, file=file, description=description, source=source, urdf=urdf, tool_link=tool, root=root_link,
                     T_link_tool=T_link_tool, arm_joints=joints, rest=rest, fixed=fixed, gripper=gripper,
                     velocity_rad_s=vel, acceleration_rad_s2=acc, counterbalance=counter, sample_fixed=sample_fixed,
                     digest=_content_digest(data, source, urdf))
    kin = _check_names(spec, a, fx, root)
    if root_link:
        spec = replace(spec, T_urdfroot_root=_root_pose(spec, kin, a))
    return spec


def _root_pose(spec: RobotSpec, kin: ArmKinematics, arm: Table) -> np.ndarray:
    """``T_urdfroot_root``: where ``[arm] root`` sits in the URDF's root link; it must not move with the arm.
    In the arm's reduced model a link upstream of the arm hangs from the universe at a fixed placement."""
    m = kin.model
    if not m.existFrame(spec.root):
        raise arm.err("root", f"no link {spec.root!r} in {spec.source.name}")
    f = m.frames[m.getFrameId(spec.root)]
    if f.parentJoint > 0:
        raise arm.err("root", f"{spec.root!r} moves with the arm joint {m.names[f.parentJoint]!r}; the root is where "
                              "the arm is mounted")
    return f.placement.homogeneous.copy()


def _check_names(spec: RobotSpec, arm: Table, fixed: Table, root: Table) -> ArmKinematics:
    """Every named link and joint exists, the arm joints are on the tool's chain and the rest inside the
    limits; returns the arm's kinematics, built for the check."""
    xml = spec.urdf.read_text()
    links = set(re.findall(r'<link\s+name="([^"]+)"', xml))
    joints = set(re.findall(r'<joint\s+name="([^"]+)"', xml))
    where = f"{spec.source.name}"
    if spec.tool_link not in links:
        raise arm.err("tool", f"no link {spec.tool_link!r} in {where}")
    for j in spec.arm_joints:
        if j not in joints:
            raise arm.err("joints", f"no joint {j!r} in {where}")
    for j in spec.fixed:
        if j not in joints:
            raise fixed.err(j, f"no joint {j!r} in {where}")
    if spec.gripper is not None:
        g = root.sub("gripper")
        for j in spec.gripper.joints:
            if j not in joints:
                raise g.err("joints", f"no joint {j!r} in {where}")
        for ln in spec.gripper.links + spec.gripper.fingertips:
            if ln not in links:
                raise g.err("links" if ln in spec.gripper.links else "fingertips", f"no link {ln!r} in {where}")
    try:
        kin = spec.kinematics()
    except RobotFileError as exc:
        msg = str(exc).split(": ", 2)[-1]
        raise arm.err("joints", msg) from None
    lo, hi = kin.lower, kin.upper
    bad = np.flatnonzero(~kin.continuous & ((spec.rest < lo - 1e-9) | (spec.rest > hi + 1e-9)))
    if bad.size:
        k = int(bad[0])
        raise arm.err("rest", f"{spec.arm_joints[k]} = {spec.rest[k]:.3f} rad is outside its limits "
                              f"{lo[k]:.3f}..{hi[k]:.3f}")
    return kin


@lru_cache(maxsize=None)
def _builtin(name: str) -> RobotSpec:
    return load_robot_file(ROBOTS_DIR / f"{name}.toml")


def get_robot(name: str) -> RobotSpec:
    """A built-in robot by name (``robots/<name>.toml``)."""
    if name not in ROBOT_NAMES:
        raise RobotFileError(f"unknown robot {name!r}; robots: {', '.join(ROBOT_NAMES)} (or a robot file's path)")
    return _builtin(name)


@lru_cache(maxsize=32)
def _file(path: str, mtime_ns: int, size: int) -> RobotSpec:
    return load_robot_file(path)


def resolve_robot(name_or_path: str | Path) -> RobotSpec:
    """A built-in robot's name, or the path of a robot file (read once per process while the file is
    unchanged: a task file, its scenes and the command line all ask for it)."""
    s = str(name_or_path)
    if s in ROBOT_NAMES:
        return get_robot(s)
    if s.endswith(".toml") or "/" in s:
        f = Path(s).resolve()
        try:
            st = f.stat()
        except OSError:
            return load_robot_file(f)  # says the file is missing
        return _file(str(f), st.st_mtime_ns, st.st_size)
    return get_robot(s)
