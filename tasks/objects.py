"""The task objects, one dataclass of dimensions each (metres, kilograms), built from convex pieces.

Frames (all right-handed):
- Hub: origin at the centre of the hub's mounting face, z along the axle pointing out of the hub (away from
  the car, towards the robot), y up. Stud k stands at angle ``first_stud_deg + 72 k`` on the bolt circle.
- Stud k: origin where the stud meets the mounting face, axes parallel to the hub's.
- Lug nut: origin at the centre of the bore, z along the bore axis, hex flats facing +-x.
- Wheel: origin at the centre of the mounting face (the face that seats on the hub), z along the axle
  away from the hub; lug holes at the hub's stud angles.
- Shelf: origin at the front-bottom-centre of compartment 0's interior, x into the shelf, z up;
  compartment k is shifted by ``k * (width + board)`` along +y.
- Cup: origin at the centre of its bottom, z up, handle towards -x.
Threads are removed as in the paper: studs are smooth polygonal cylinders.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import translation
from tasks.geometry import Body, box, clip_halfplane, pieces_around_hole, polygon_with_apothem, prism, regular_polygon

__all__ = ["HubDims", "LugNutDims", "WheelDims", "ShelfDims", "CupDims"]


def _cylinder(radius: float, z0: float, z1: float, n: int = 24, center=(0.0, 0.0)) -> np.ndarray:
    """Polygonal cylinder whose inscribed radius is ``radius`` (so it is never thinner than stated)."""
    return prism(polygon_with_apothem(n, radius, 0.0, center), z0, z1)


@dataclass(frozen=True)
class HubDims:
    """Car-corner mock-up: hub with a centre pilot and 5 M12-like studs (threads removed), on a stand."""

    flange_radius: float = 0.075
    flange_thickness: float = 0.012
    body_radius: float = 0.05
    body_length: float = 0.10
    pilot_radius: float = 0.030
    pilot_length: float = 0.015
    stud_radius: float = 0.006  # M12
    stud_length: float = 0.046
    bolt_circle_radius: float = 0.0572  # 5 x 114.3 mm
    n_studs: int = 5
    first_stud_deg: float = 90.0  # stud 0 on top
    stud_sides: int = 24
    stand_width: float = 0.06
    stand_depth: float = 0.10  # from the hub's back to the post
    base_size: float = 0.40

    def stud_angle(self, k: int) -> float:
        return np.radians(self.first_stud_deg + 360.0 / self.n_studs * k)

    def T_hub_stud(self, k: int) -> np.ndarray:
        a = self.stud_angle(k)
        return translation([self.bolt_circle_radius * np.cos(a), self.bolt_circle_radius * np.sin(a), 0.0])

    def body(self, height_above_floor: float) -> Body:
        """Hub, studs and a stand reaching the floor ``height_above_floor`` below the hub axis."""
        f = self
        pieces = [_cylinder(f.flange_radius, -f.flange_thickness, 0.0, 32),
                  _cylinder(f.body_radius, -f.flange_thickness - f.body_length, -f.flange_thickness, 32),
                  _cylinder(f.pilot_radius, 0.0, f.pilot_length, 32)]
        for k in range(f.n_studs):
            c = f.T_hub_stud(k)[:2, 3]
            pieces.append(_cylinder(f.stud_radius, 0.0, f.stud_length, f.stud_sides, c))
        zb = -f.flange_thickness - f.body_length
        w = f.stand_width / 2
        # arm from the hub's back to the post, post down to the floor (-y), base plate on the floor
        pieces.append(box([0, 0, zb - f.stand_depth / 2], [w, w, f.stand_depth / 2]))
        zp = zb - f.stand_depth - w
        h = height_above_floor
        pieces.append(box([0, (w - h) / 2, zp], [w, (h + w) / 2, w]))
        pieces.append(box([0, -h + 0.01, zp], [f.base_size / 2, 0.01, f.base_size / 2]))
        return Body("hub", tuple(pieces), rgba=(0.55, 0.57, 0.62, 1.0))

    @property
    def stud_circumradius(self) -> float:
        """The polygonal stud's largest radius (its inscribed radius is ``stud_radius``)."""
        return self.stud_radius / np.cos(np.pi / self.stud_sides)


@dataclass(frozen=True)
class LugNutDims:
    """Open-ended hex lug nut (19 mm across flats) with a smooth bore 1 mm radial clearance over M12."""

    across_flats: float = 0.019  # m, the hexagon's width between opposite flats
    height: float = 0.026  # m, along the bore
    bore_radius: float = 0.007  # m, the polygonal bore's inscribed radius
    bore_sides: int = 16
    mass_kg: float = 0.05

    def body(self) -> Body:
        hexagon = polygon_with_apothem(6, self.across_flats / 2, 0.0)  # flats facing +-x
        hole = polygon_with_apothem(self.bore_sides, self.bore_radius, 0.0)
        h = self.height / 2
        pieces = [prism(p, -h, h) for p in pieces_around_hole(hexagon, hole, (0.0, 0.0))]
        return Body("lug_nut", tuple(pieces), rgba=(0.85, 0.7, 0.2, 1.0), mass_kg=self.mass_kg)

    def radial_clearance(self, hub: HubDims) -> float:
        """Smallest radial gap between bore and stud (both polygonal: inscribed vs circumscribed radius)."""
        return self.bore_radius - hub.stud_circumradius


@dataclass(frozen=True)
class WheelDims:
    """Wheel-and-tire mock-up (~0.5 m, ~1 kg): mounting plate with 5 lug holes and a centre bore, 5
    spokes, and a rim-and-tire ring of 24 convex segments."""

    plate_radius: float = 0.10
    plate_thickness: float = 0.012
    center_bore_radius: float = 0.0315
    lug_hole_radius: float = 0.0075
    bore_sides: int = 12
    lug_hole_sides: int = 8  # 8 pieces a hole: each check costs ~40 % less than with 12, same clearance
    spoke_width: float = 0.03
    spoke_thickness: float = 0.015
    ring_inner_radius: float = 0.18
    ring_outer_radius: float = 0.24
    ring_z0: float = -0.03
    ring_z1: float = 0.04
    ring_segments: int = 24
    mass_kg: float = 1.0

    def body(self, hub: HubDims) -> Body:
        t = self.plate_thickness
        n = hub.n_studs
        outer = regular_polygon(40, self.plate_radius / np.cos(np.pi / 40))
        # a regular pentagon around the centre bore whose edges face the lug holes, and 5 convex cells
        # (72-degree wedges beyond the pentagon's edges) each holding one lug hole
        apo = hub.bolt_circle_radius - self.lug_hole_radius - 0.008
        pent = polygon_with_apothem(n, apo, hub.stud_angle(0))
        pieces = [prism(p, 0.0, t) for p in
                  pieces_around_hole(pent, polygon_with_apothem(self.bore_sides, self.center_bore_radius, 0.0),
                                     (0.0, 0.0))]
        for k in range(n):
            a = hub.stud_angle(k)
            r0, r1 = pent[k], pent[(k + 1) % n]  # pentagon edge facing stud k goes from vertex k to k+1
            cell = clip_halfplane(outer, np.zeros(2), r0)
            cell = clip_halfplane(cell, r1, np.zeros(2))
            cell = clip_halfplane(cell, r1, r0)  # beyond the pentagon edge (its interior is on the left of r0->r1)
            c = hub.bolt_circle_radius * np.array([np.cos(a), np.sin(a)])
            hole = polygon_with_apothem(self.lug_hole_sides, self.lug_hole_radius, 0.0, c)
            pieces += [prism(p, 0.0, t) for p in pieces_around_hole(cell, hole, c)]
        for k in range(n):  # spokes between the lug holes, from the plate to the ring
            a = hub.stud_angle(k) + np.pi / n
            R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
            r_mid = (self.plate_radius - 0.01 + self.ring_inner_radius + 0.01) / 2
            half_len = (self.ring_inner_radius + 0.01 - self.plate_radius + 0.01) / 2
            pieces.append(box(R @ [r_mid, 0, 0] + [0, 0, self.spoke_thickness / 2],
                              [half_len, self.spoke_width / 2, self.spoke_thickness / 2], R))
        m = self.ring_segments
        for k in range(m):
            a0, a1 = 2 * np.pi * k / m, 2 * np.pi * (k + 1) / m
            ro = self.ring_outer_radius / np.cos(np.pi / m)
            quad = np.array([[self.ring_inner_radius * np.cos(a0), self.ring_inner_radius * np.sin(a0)],
                             [ro * np.cos(a0), ro * np.sin(a0)], [ro * np.cos(a1), ro * np.sin(a1)],
                             [self.ring_inner_radius * np.cos(a1), self.ring_inner_radius * np.sin(a1)]])
            pieces.append(prism(quad, self.ring_z0, self.ring_z1))
        return Body("wheel", tuple(pieces), rgba=(0.3, 0.3, 0.33, 1.0), mass_kg=self.mass_kg)

    def radial_clearance(self, hub: HubDims) -> float:
        """Smallest radial gap: lug holes over the studs, centre bore over the (32-sided) pilot."""
        return min(self.lug_hole_radius - hub.stud_circumradius,
                   self.center_bore_radius - hub.pilot_radius / np.cos(np.pi / 32))


@dataclass(frozen=True)
class CupDims:
    """A mug: polygonal cylinder with a handle towards -x (the handle is what the PR2 grasps)."""

    radius: float = 0.04
    height: float = 0.10
    sides: int = 24
    handle_offset: float = 0.025  # gap between the wall and the handle bar's centre line
    handle_bar: float = 0.012  # square cross-section of the bar
    handle_z0: float = 0.025
    handle_z1: float = 0.08
    mass_kg: float = 0.25

    def body(self) -> Body:
        pieces = [_cylinder(self.radius, 0.0, self.height, self.sides)]
        xb = -(self.radius + self.handle_offset)
        b = self.handle_bar / 2
        zc = (self.handle_z0 + self.handle_z1) / 2
        pieces.append(box([xb, 0, zc], [b, b, (self.handle_z1 - self.handle_z0) / 2 + b]))
        for z in (self.handle_z0, self.handle_z1):  # connectors into the wall
            x0, x1 = xb, -self.radius + 0.004
            pieces.append(box([(x0 + x1) / 2, 0, z], [(x1 - x0) / 2, b, b]))
        return Body("cup", tuple(pieces), rgba=(0.9, 0.9, 0.95, 1.0), mass_kg=self.mass_kg)


@dataclass(frozen=True)
class ShelfDims:
    """A cabinet with a row of compartments just larger than the cup, on a lower cabinet to the floor."""

    width: float = 0.104  # interior: cup 80 mm + 2 x 12 mm
    height: float = 0.116  # interior: cup 100 mm + 1 mm lift + 15 mm above
    depth: float = 0.16
    board: float = 0.015
    n_compartments: int = 3

    def body(self, bottom_above_floor: float) -> Body:
        b, w, h, d = self.board, self.width, self.height, self.depth
        n = self.n_compartments
        y0 = -w / 2 - b
        y1 = (n - 1) * (w + b) + w / 2 + b
        yc, hy = (y0 + y1) / 2, (y1 - y0) / 2
        pieces = []
        pieces.append(box([(d + b) / 2, yc, -b / 2], [(d + b) / 2, hy, b / 2]))  # bottom board
        pieces.append(box([(d + b) / 2, yc, h + b / 2], [(d + b) / 2, hy, b / 2]))  # top board
        pieces.append(box([d + b / 2, yc, h / 2], [b / 2, hy, h / 2]))  # back wall
        for k in range(n + 1):  # side walls and dividers
            y = -w / 2 - b / 2 + k * (w + b)
            pieces.append(box([d / 2, y, h / 2], [d / 2, b / 2, h / 2]))
        # lower cabinet down to the floor and an upper one above (a real shelf unit)
        lo = bottom_above_floor - b
        pieces.append(box([(d + b) / 2, yc, -b - lo / 2], [(d + b) / 2, hy, lo / 2]))
        pieces.append(box([(d + b) / 2, yc, h + b + 0.15], [(d + b) / 2, hy, 0.15]))
        return Body("shelf", tuple(pieces), rgba=(0.62, 0.45, 0.3, 1.0))
