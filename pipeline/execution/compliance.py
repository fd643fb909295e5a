"""Compliance in the passage: an admittance of the held object to contact forces, for execution.

The planned path is collision-free on the planning model; on a real robot the reference body is never
exactly where the model has it, and the object sits a little off its modelled grasp. In a passage whose
clearance is of the order of that error, an arm that follows its positions stiffly pushes the object into the
wall. Here the arm gives way instead: the contact wrench on the held object (the sum of the scene's normal
forces and their moments about the object's origin) drives an offset of the object's commanded pose,

    d(offset)/dt = K (F - (F . d) d, tau - (tau . d) d),

where ``d`` is the direction in which the commanded object moves, so the components of the force and of the
moment along the passage are ignored: the object keeps its progress and does not spin about the passage. The offset is kept when the contact ends (the world's
error does not go away), bounded in size and rate, and turned into joint offsets with the damped
least-squares inverse of the Jacobian of the object's origin, ``dq = J^T (J J^T + lambda^2 I)^-1 offset``
(Nakamura & Hanafusa 1986; Wampler 1986). This is the position-based admittance control of an industrial arm
(Villani & De Schutter, "Force control", Springer Handbook of Robotics, 2008, Sec. 7.3).

On a path planned collision-free the object touches the scene only where the clearance is small, in the
passage, so the admittance acts there and nowhere else.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ComplianceConfig", "Admittance"]


@dataclass(frozen=True)
class ComplianceConfig:
    """Gains and bounds of the admittance. With 50 N of sideways contact (a nut pressed against its stud)
    the object gives way at 20 mm/s, which takes a 1 mm model error up within 0.05 s, the time a jam needs
    to be declared."""

    enabled: bool = True
    admittance_m_per_n_s: float = 4e-4  # offset rate per newton of sideways contact force
    admittance_rad_per_nm_s: float = 0.5  # turning rate per newton-metre of contact moment
    deadband_n: float = 1.0  # summed contact forces below this are ignored
    max_rate_m_s: float = 0.03
    max_rate_rad_s: float = 0.3
    max_offset_m: float = 0.004
    max_offset_rad: float = math.radians(2.0)
    damping: float = 1e-3  # lambda of the damped least-squares inverse (m, rad)
    min_speed_m_s: float = 1e-4  # below this the last direction of motion is kept


def _clip_norm(v: np.ndarray, r: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if n <= r else v * (r / n)


@dataclass
class Admittance:
    """The offset (6,) of the object's commanded pose, rows (translation of its origin; rotation vector),
    in the world frame, and the last direction of the commanded motion."""

    cfg: ComplianceConfig
    offset: np.ndarray = field(default_factory=lambda: np.zeros(6))
    direction: np.ndarray | None = None
    max_offset_m: float = 0.0  # the largest translation the admittance reached
    max_offset_rad: float = 0.0

    def update(self, force_n: np.ndarray, moment_nm: np.ndarray, velocity_m_s: np.ndarray, dt_s: float) -> None:
        """One control step: ``force_n`` and ``moment_nm`` (about the object's origin) are the scene's
        contact wrench on the object, ``velocity_m_s`` the commanded velocity of its origin."""
        c = self.cfg
        speed = float(np.linalg.norm(velocity_m_s))
        if speed > c.min_speed_m_s:
            self.direction = np.asarray(velocity_m_s, dtype=float) / speed
        if not c.enabled or float(np.linalg.norm(force_n)) < c.deadband_n:
            return
        f, m = np.asarray(force_n, dtype=float), np.asarray(moment_nm, dtype=float)
        if self.direction is not None:  # progress along the passage, and no spin about it, are kept
            f = f - float(f @ self.direction) * self.direction
            m = m - float(m @ self.direction) * self.direction
        dp = _clip_norm(c.admittance_m_per_n_s * f, c.max_rate_m_s) * dt_s
        dr = _clip_norm(c.admittance_rad_per_nm_s * m, c.max_rate_rad_s) * dt_s
        self.offset[:3] = _clip_norm(self.offset[:3] + dp, c.max_offset_m)
        self.offset[3:] = _clip_norm(self.offset[3:] + dr, c.max_offset_rad)
        self.max_offset_m = max(self.max_offset_m, float(np.linalg.norm(self.offset[:3])))
        self.max_offset_rad = max(self.max_offset_rad, float(np.linalg.norm(self.offset[3:])))

    @property
    def active(self) -> bool:
        return bool(np.any(self.offset))

    def joint_offset(self, J: np.ndarray) -> np.ndarray:
        """Joint offsets (dof,) that move the object's origin by the offset, with ``J`` (6, dof) the
        world-frame Jacobian of that origin (rows v; w)."""
        lam2 = self.cfg.damping ** 2
        return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), self.offset)
