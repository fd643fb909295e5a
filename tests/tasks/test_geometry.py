import numpy as np
import pybullet as pb
from scipy.spatial import ConvexHull

from tasks.objects import CupDims, HubDims, LugNutDims, ShelfDims, WheelDims
from tasks.geometry import (create_body, pieces_around_hole, polygon_area, polygon_with_apothem,
                            regular_polygon)

CUP, HUB, NUT, SHELF, WHEEL = CupDims(), HubDims(), LugNutDims(), ShelfDims(), WheelDims()


def _is_convex(poly):
    d = np.roll(poly, -1, axis=0) - poly
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return np.all(cross >= -1e-12) or np.all(cross <= 1e-12)


def test_pieces_around_hole_are_convex_and_tile_the_ring():
    outer = polygon_with_apothem(6, 0.0095)
    hole = polygon_with_apothem(16, 0.007)
    pieces = pieces_around_hole(outer, hole, (0, 0))
    assert len(pieces) == 16
    assert all(_is_convex(p) for p in pieces)
    assert np.isclose(sum(abs(polygon_area(p)) for p in pieces), polygon_area(outer) - polygon_area(hole), rtol=1e-9)


def test_off_centre_hole_in_a_cell():
    outer = regular_polygon(5, 0.05)
    hole = polygon_with_apothem(12, 0.006, 0.0, (0.01, 0.005))
    pieces = pieces_around_hole(outer, hole, (0.01, 0.005))
    assert all(_is_convex(p) for p in pieces)
    assert np.isclose(sum(abs(polygon_area(p)) for p in pieces), polygon_area(outer) - polygon_area(hole), rtol=1e-9)


def test_clearances_are_what_the_issue_asks():
    assert 0.0009 < NUT.radial_clearance(HUB) <= 0.001  # ~1 mm radial over the stud
    assert 0.001 < WHEEL.radial_clearance(HUB) <= 0.002  # <= 2 mm over studs and pilot
    assert (SHELF.width - 2 * CUP.radius) / 2 <= 0.015  # <= 1.5 cm free around the cup
    assert SHELF.height - CUP.height <= 0.02  # <= 2 cm above it
    assert 0.03 <= HUB.stud_length <= 0.05 and np.isclose(HUB.stud_radius, 0.006)


def test_every_piece_of_every_body_is_a_proper_convex_solid():
    for body in (NUT.body(), WHEEL.body(HUB), HUB.body(0.7), CUP.body(), SHELF.body(0.7)):
        for pts in body.pieces:
            assert ConvexHull(pts).volume > 1e-10, body.name


def test_compound_collision_is_exact_with_zero_margin(client):
    """PyBullet's default 1 mm hull margin would close the nut's bore; the bodies must be exact."""
    nut = create_body(client, NUT.body(), np.eye(4))
    sph = pb.createMultiBody(1.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.0005, physicsClientId=client),
                             physicsClientId=client)
    for x, expect in ((0.0, 0.0065), (0.006, 0.0005), (0.0068, -0.0003)):
        pb.resetBasePositionAndOrientation(sph, [x, 0, 0], [0, 0, 0, 1], physicsClientId=client)
        d = min(c[8] for c in pb.getClosestPoints(sph, nut, 0.02, physicsClientId=client))
        assert abs(d - expect) < 5e-5, (x, d)


def test_piece_groups_partition_the_pieces_into_sides():
    """The wheel's pieces in 8 groups, each facing one way: every piece in exactly one group, and a group's
    centroid directions spread less than the wheel's. A body of few pieces stays one group."""
    from tasks.geometry import piece_groups

    wheel = WHEEL.body(HUB)
    groups = piece_groups(wheel.pieces)
    assert len(groups) == 8
    assert sorted(i for g in groups for i in g) == list(range(len(wheel.pieces)))
    c = np.array([p.mean(axis=0) for p in wheel.pieces])
    d = c - np.concatenate(wheel.pieces).mean(axis=0)
    d /= np.linalg.norm(d, axis=1)[:, None]

    def spread(idx):
        m = d[idx].mean(axis=0)
        return float(np.mean(np.linalg.norm(d[idx] - m, axis=1)))

    assert max(spread(g) for g in groups) < 0.6 * spread(list(range(len(d))))
    assert piece_groups(NUT.body().pieces[:7]) == [list(range(7))]
    assert piece_groups(wheel.pieces) == groups  # seeded: the same groups every time


def test_piece_groups_of_pieces_facing_two_ways_are_two_groups():
    """Ten pieces on each side of the centre: two groups, whatever the group count asked (k-means++ would
    divide by zero with more groups than directions)."""
    import warnings

    from tasks.geometry import piece_groups

    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) * 0.1
    pieces = [cube + [1, 0, 0]] * 10 + [cube - [1, 0, 0]] * 10
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        groups = piece_groups(pieces)
    assert sorted(map(sorted, groups)) == [list(range(10)), list(range(10, 20))]
