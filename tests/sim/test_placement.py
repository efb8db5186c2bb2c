"""Wall snapping: known walls on synthetic grids, rotated walls drawn with cv2, corners, a real map."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy import ndimage

from navigation.grid import FREE, OCCUPIED, OccupancyGrid
from sim.placement import WallField, wall_mount

RES = 0.05
STANDOFF = 0.003
WIDTH = 0.30
MAPS = Path(__file__).parents[2].parent / "shared" / "maps"


def angle_deg(a, b) -> float:
    """Angle between two 2-D directions, degrees."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def assert_flat_on_wall(grid: OccupancyGrid, m, *, behind: float, width: float = WIDTH) -> None:
    """The object (a ``width`` segment through the mount, across the normal) is in free space and
    has wall right behind it (within ``behind`` m) along its whole width."""
    tx, ty = -m.ny, m.nx
    for s in np.linspace(-width / 2 + 1e-6, width / 2 - 1e-6, 13):
        px, py = m.x + s * tx, m.y + s * ty
        assert grid.value_at(px, py) != OCCUPIED, f"object point {s:+.3f} is inside a wall"
        depths = np.linspace(0.0, behind, 12)
        hit = [grid.value_at(px - d * m.nx, py - d * m.ny) == OCCUPIED for d in depths]
        assert any(hit), f"no wall within {behind} m behind object point {s:+.3f}"


# ---------------------------------------------------------------------------------- axis-aligned


def room(origin=(0.013, -0.027, 0.0), rows=60, cols=80, thick=3) -> OccupancyGrid:
    data = np.full((rows, cols), OCCUPIED, np.int8)
    data[thick:rows - thick, thick:cols - thick] = FREE
    return OccupancyGrid(data, RES, origin)


def room_surfaces(g: OccupancyGrid, thick=3):
    """World (point on the surface, inward normal) at the middle of each of the four inner walls."""
    lo_c, hi_c = thick, g.cols - thick  # free columns [lo_c, hi_c)
    lo_r, hi_r = thick, g.rows - thick
    mid_r, mid_c = (lo_r + hi_r) / 2, (lo_c + hi_c) / 2
    out = []
    for (r, c), (r_in, c_in) in [((mid_r, lo_c), (0, 1)), ((mid_r, hi_c), (0, -1)),
                                 ((lo_r, mid_c), (1, 0)), ((hi_r, mid_c), (-1, 0))]:
        p = np.array(g.grid_to_world_continuous(r, c), float)
        q = np.array(g.grid_to_world_continuous(r + r_in, c + c_in), float)
        n = (q - p) / np.linalg.norm(q - p)
        out.append((p, n))
    return out


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, math.pi, -math.pi / 2])
@pytest.mark.parametrize("d", [0.05, 0.12, 0.3, 0.61, 0.8])
def test_axis_aligned_walls_mount_on_surface(yaw, d):
    g = room(origin=(0.013, -0.027, yaw))
    field = WallField.from_grid(g)
    for p, n in room_surfaces(g):
        t = np.array([-n[1], n[0]])
        for along in (-0.4, 0.0, 0.27):
            at = p + n * d + t * along
            m = wall_mount(g, tuple(at), field)
            assert (m.nx, m.ny) == pytest.approx(tuple(n), abs=1e-9)
            expect = p + t * along + n * STANDOFF
            assert (m.x, m.y) == pytest.approx(tuple(expect), abs=1e-9)
            assert m.wall_distance == pytest.approx(d - STANDOFF, abs=1e-9)
            assert_flat_on_wall(g, m, behind=STANDOFF + 1e-3)


def test_field_is_optional_and_same():
    g = room()
    for at in [(0.5, 0.3), (1.0, 2.5), (3.8, 1.0)]:
        assert wall_mount(g, at) == wall_mount(g, at, WallField.from_grid(g))


def test_no_wall_or_outside_gives_infinite_distance():
    g = OccupancyGrid(np.zeros((10, 10), np.int8), RES)
    assert math.isinf(wall_mount(g, (0.2, 0.2)).wall_distance)
    assert math.isinf(wall_mount(room(), (-5.0, -5.0)).wall_distance)


# ---------------------------------------------------------------------------------- rotated walls


def rotated_room(theta_deg: float, *, size=(3.0, 2.2), canvas=5.0):
    """A rectangular room rotated by theta, rasterised with cv2.fillPoly (sub-pixel vertices) into
    an occupied canvas. Returns the grid, and per side (midpoint, unit direction, inward normal)."""
    n = int(round(canvas / RES))
    g0 = OccupancyGrid(np.zeros((n, n), np.int8), RES, (-canvas / 2, -canvas / 2, 0.0))
    th = math.radians(theta_deg)
    u = np.array([math.cos(th), math.sin(th)])
    v = np.array([-math.sin(th), math.cos(th)])
    hw, hh = size[0] / 2, size[1] / 2
    corners = [u * hw + v * hh, -u * hw + v * hh, -u * hw - v * hh, u * hw - v * hh]
    rows, cols = g0.world_to_grid_continuous(np.array([c[0] for c in corners]), np.array([c[1] for c in corners]))
    shift = 8
    pts = np.round(np.stack([cols - 0.5, rows - 0.5], axis=1) * (1 << shift)).astype(np.int32)
    img = np.zeros((n, n), np.uint8)
    cv2.fillPoly(img, [pts], 1, lineType=cv2.LINE_8, shift=shift)
    data = np.where(img > 0, FREE, OCCUPIED).astype(np.int8)
    grid = OccupancyGrid(data, RES, g0.origin)
    sides = []
    for a, b in zip(corners, corners[1:] + corners[:1]):
        mid = (a + b) / 2
        direction = (b - a) / np.linalg.norm(b - a)
        inward = -mid / np.linalg.norm(mid)  # the room's centre is the origin
        normal = np.array([-direction[1], direction[0]])
        if normal @ inward < 0:
            normal = -normal
        sides.append((mid, direction, normal))
    return grid, sides


@pytest.mark.parametrize("theta", [5.0, 7.5, 10.0, 12.5, 15.0])
def test_rotated_walls_normal_within_3_degrees(theta):
    grid, sides = rotated_room(theta)
    field = WallField.from_grid(grid)
    worst = 0.0
    for mid, direction, normal in sides:
        for along in (-0.5, 0.0, 0.45):
            for d in (0.2, 0.45):
                at = mid + direction * along + normal * d
                m = wall_mount(grid, tuple(at), field)
                err = angle_deg((m.nx, m.ny), normal)
                worst = max(worst, err)
                assert err <= 3.0, f"side at {mid}, along {along}, d {d}: normal off by {err:.2f} deg"
                # the mount sits on the rasterised wall: within a cell of the true line, in front of it
                off = float((np.array([m.x, m.y]) - mid) @ normal)
                assert -1.0 * RES <= off <= 1.5 * RES
                assert_flat_on_wall(grid, m, behind=STANDOFF + 1.5 * RES)
                assert m.wall_distance == pytest.approx(d - off, abs=0.01)
    assert worst > 0.0  # the walls really are staircases


def test_thin_rotated_wall_both_sides():
    """A 2-cell wall drawn with cv2.line at 8 deg across a room: each side faces its own half."""
    n = 100
    g0 = OccupancyGrid(np.zeros((n, n), np.int8), RES, (-2.5, -2.5, 0.0))
    img = np.zeros((n, n), np.uint8)
    img[:3, :] = img[-3:, :] = 1
    img[:, :3] = img[:, -3:] = 1
    th = math.radians(8.0)
    ends = np.array([[-2.0 * math.cos(th), -2.0 * math.sin(th)], [2.0 * math.cos(th), 2.0 * math.sin(th)]])
    r, c = g0.world_to_grid_continuous(ends[:, 0], ends[:, 1])
    shift = 8
    p = np.round(np.stack([c - 0.5, r - 0.5], axis=1) * (1 << shift)).astype(np.int32)
    cv2.line(img, tuple(p[0]), tuple(p[1]), 1, thickness=2, lineType=cv2.LINE_8, shift=shift)
    grid = OccupancyGrid(np.where(img > 0, OCCUPIED, FREE).astype(np.int8), RES, g0.origin)
    up = np.array([-math.sin(th), math.cos(th)])
    along = np.array([math.cos(th), math.sin(th)])
    for sign in (1.0, -1.0):
        for s in (-1.0, 0.0, 0.8):
            at = along * s + sign * up * 0.3
            m = wall_mount(grid, tuple(at))
            assert angle_deg((m.nx, m.ny), sign * up) <= 3.0
            assert_flat_on_wall(grid, m, behind=STANDOFF + 1.5 * RES)


# ---------------------------------------------------------------------------------- corners


def corner_cases(g: OccupancyGrid):
    """(inner corner point, inward unit vectors along its two walls) of the room's four corners."""
    surf = room_surfaces(g)
    (pw, nw), (pe, ne), (pn, nn), (ps, ns) = surf  # west/east (normals +-x), top/bottom (normals +-y)
    xs = {"w": pw[0], "e": pe[0]}
    ys = {"n": pn[1], "s": ps[1]}
    out = []
    for kx, nx in (("w", nw), ("e", ne)):
        for ky, ny in (("n", nn), ("s", ns)):
            out.append((np.array([xs[kx], ys[ky]]), nx, ny))
    return out


@pytest.mark.parametrize("offsets", [(0.1, 0.25), (0.25, 0.1), (0.1, 0.1), (0.2, 0.2), (0.05, 0.12), (0.3, 0.02)])
def test_concave_corners(offsets):
    """Near a room corner the object snaps to the nearer wall, axis-aligned, and slides along it
    just enough to clear the other wall."""
    g = room(origin=(0.0, 0.0, 0.0))
    field = WallField.from_grid(g)
    a, b = offsets
    for corner, n1, n2 in corner_cases(g):
        at = corner + n1 * a + n2 * b
        m = wall_mount(g, tuple(at), field)
        normal = np.array([m.nx, m.ny])
        # one of the two walls' normals, exactly (an axis-aligned room)
        assert min(angle_deg(normal, n1), angle_deg(normal, n2)) < 1e-6
        if a != b:  # the nearer wall wins
            nearer = n1 if a < b else n2
            assert angle_deg(normal, nearer) < 1e-6
        other = n2 if angle_deg(normal, n1) < 1e-6 else n1
        # on the surface of its wall, 3 mm proud
        assert float((np.array([m.x, m.y]) - corner) @ normal) == pytest.approx(STANDOFF, abs=1e-9)
        # clear of the other wall by half the object's width, and slid no more than needed
        gap = float((np.array([m.x, m.y]) - corner) @ other)
        assert gap >= WIDTH / 2 - 1e-9
        assert gap <= max(WIDTH / 2, float((at - corner) @ other)) + RES
        assert_flat_on_wall(g, m, behind=STANDOFF + 1e-3)


def stub_room():
    """The room with a 2-cell-thick wall stub from the west wall to x = 2.0, at y in [1.45, 1.55]."""
    g = room(origin=(0.0, 0.0, 0.0))
    data = np.array(g.data)
    r_top, c_end = g.world_to_cell(0.01, 1.5499)[0], g.world_to_cell(1.999, 0.0)[1]
    data[r_top:r_top + 2, :c_end + 1] = OCCUPIED
    grid = OccupancyGrid(data, RES, g.origin)
    assert grid.value_at(1.99, 1.46) == OCCUPIED and grid.value_at(2.01, 1.5) == FREE
    assert grid.value_at(1.0, 1.56) == FREE and grid.value_at(1.0, 1.44) == FREE
    return grid


@pytest.mark.parametrize("at, normal", [
    ((1.0, 1.8), (0.0, 1.0)),  # above the stub, well inside its length
    ((2.1, 1.8), (0.0, 1.0)),  # above and past the end: slides back onto the stub
    ((2.25, 1.75), (0.0, 1.0)),  # diagonal from the end: the long face, not the end cap
    ((1.9, 1.2), (0.0, -1.0)),  # below, near the end
    ((2.2, 1.3), (0.0, -1.0)),
])
def test_convex_corner_at_a_wall_end(at, normal):
    grid = stub_room()
    m = wall_mount(grid, at)
    assert angle_deg((m.nx, m.ny), normal) < 1e-6
    surface = 1.55 if normal[1] > 0 else 1.45
    assert m.y == pytest.approx(surface + normal[1] * STANDOFF, abs=1e-9)
    assert m.x + WIDTH / 2 <= 2.0 + 1e-9  # entirely on the stub
    assert m.x >= min(at[0], 2.0 - WIDTH / 2) - RES  # and slid no farther than needed
    assert_flat_on_wall(grid, m, behind=STANDOFF + 1e-3)


def test_end_cap_too_narrow_falls_back_to_nearest_cell():
    """Straight in front of a 10 cm wall end nothing 30 cm wide fits: the object sits on the end
    cap, facing the point, rather than floating in the air."""
    grid = stub_room()
    m = wall_mount(grid, (2.2, 1.5))
    assert angle_deg((m.nx, m.ny), (1.0, 0.0)) < 10.0
    assert m.x == pytest.approx(2.0 + STANDOFF, abs=0.01)
    assert grid.value_at(m.x - 2 * STANDOFF * m.nx, m.y - 2 * STANDOFF * m.ny) == OCCUPIED


# ---------------------------------------------------------------------------------- real map


@pytest.fixture(scope="module")
def turtlebot3():
    if not (MAPS / "turtlebot3_world.yaml").is_file():
        pytest.skip(f"shared maps not found at {MAPS}")
    return OccupancyGrid.from_map_server(MAPS / "turtlebot3_world.yaml")


def fit_wall_normal(grid: OccupancyGrid, at, radius=0.3):
    """Independent estimate: total-least-squares line through the wall cells within ``radius`` of
    the wall cell nearest ``at`` (brute force); the normal on ``at``'s side, and the fit's RMS."""
    rr, cc = np.nonzero(grid.occupied)
    xs, ys = grid.cell_to_world(rr, cc)
    pts = np.stack([xs, ys], axis=1)
    near = pts[np.argmin(np.hypot(*(pts - at).T))]
    sel = pts[np.hypot(*(pts - near).T) <= radius]
    centred = sel - sel.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    normal = vt[1]
    if normal @ (np.asarray(at) - sel.mean(axis=0)) < 0:
        normal = -normal
    rms = float(sv[1] / math.sqrt(len(sel)))
    return normal, rms


def test_turtlebot3_outer_wall_normals_within_10_degrees(turtlebot3):
    """Points 0.25 m inside the hexagon's outer wall, every 15 degrees round the arena; straight
    stretches (checked by the independent fit) must get normals within 10 degrees of the fit."""
    g = turtlebot3
    field = WallField.from_grid(g)
    centre = np.array(g.cell_to_world(*np.argwhere(g.free).mean(axis=0)))
    tested = 0
    for deg in range(0, 360, 15):
        ray = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
        # walk out from r = 1.9 m (outside the pillars) to the outer wall
        hit = next((r for r in np.arange(1.9, 4.0, RES / 4) if g.value_at(*(centre + ray * r)) == OCCUPIED), None)
        assert hit is not None
        at = centre + ray * (hit - 0.25)
        assert g.is_free(*at)
        normal, rms = fit_wall_normal(g, at)
        if rms > 0.6 * RES:  # a corner of the hexagon or a ragged stretch: no single wall direction
            continue
        m = wall_mount(g, tuple(at), field)
        err = angle_deg((m.nx, m.ny), normal)
        assert err <= 10.0, f"{deg} deg round: normal off by {err:.1f} deg"
        assert m.wall_distance < 0.4
        assert g.value_at(m.x, m.y) != OCCUPIED
        tested += 1
    assert tested >= 12


def test_turtlebot3_faces_on_pillars_stay_on_their_pillar(turtlebot3):
    """The nine pillars are ragged blobs about 0.35 m across (no wall direction worth the name):
    a face placed next to one, all round it, stays on that pillar, within a cell of its cells, in
    free space, and looks out to the side it was placed from."""
    g = turtlebot3
    labels, n = ndimage.label(g.occupied, structure=np.ones((3, 3)))
    sizes = ndimage.sum(np.ones_like(labels), labels, index=np.arange(1, n + 1))
    outer = int(np.argmax(sizes)) + 1
    pillars = [k for k in range(1, n + 1) if k != outer and sizes[k - 1] >= 10]
    assert len(pillars) == 9
    field = WallField.from_grid(g)
    placed = 0
    for k in pillars:
        rr, cc = np.nonzero(labels == k)
        cx, cy = g.cell_to_world(rr, cc)
        centre = np.array([cx.mean(), cy.mean()])
        radius = float(np.max(np.hypot(cx - centre[0], cy - centre[1])))
        for deg in range(0, 360, 30):
            ray = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
            at = centre + ray * (radius + 0.25)
            if not g.is_free(*at):
                continue
            m = wall_mount(g, tuple(at), field)
            to_pillar = np.min(np.hypot(cx - m.x, cy - m.y)) - RES / 2  # to the nearest cell's centre, less half a cell
            assert to_pillar <= 1.5 * RES, f"pillar {k}, {deg} deg: mount {to_pillar:.3f} m off the pillar"
            assert g.value_at(m.x, m.y) != OCCUPIED
            assert (m.nx * (at[0] - m.x) + m.ny * (at[1] - m.y)) > 0
            assert angle_deg((m.nx, m.ny), ray) < 90.0
            placed += 1
    assert placed >= 80


@pytest.mark.parametrize("radius,angle", [(4.0, 30.0), (4.5, 45.0), (5.5, 60.0), (3.5, 15.0)])
def test_a_picture_on_a_round_post_stands_in_front_of_every_corner_behind_it(radius, angle):
    """A round post of ``radius`` cells (staircased, as a map draws it) and a face put on it at
    ``angle`` degrees: the cell corners of the post's staircase lie between the placement's
    surface columns (res/2 apart). The picture plane must be in front of every corner behind its
    width, or the post's edge shows through the face (seen in a generated --hard arena: a grey
    seam down Gargamel's face on a post, who was then never named)."""
    d = np.full((60, 80), FREE, np.int8)
    d[:3, :] = d[-3:, :] = d[:, :3] = d[:, -3:] = OCCUPIED
    rr, cc = np.mgrid[0:60, 0:80]
    post = np.hypot(rr + 0.5 - 30.0, cc + 0.5 - 40.0) < radius
    d[post] = OCCUPIED
    g = OccupancyGrid(d, 0.05, (0.0, 0.0, 0.0))
    cx, cy = g.grid_to_world_continuous(30.0, 40.0)
    a = math.radians(angle)
    out = radius * 0.05 + 0.15
    m = wall_mount(g, (float(cx) + out * math.cos(a), float(cy) + out * math.sin(a)))
    n = np.array([m.nx, m.ny])
    t = np.array([-n[1], n[0]])
    pr, pc = np.nonzero(post)
    corners = np.array([[float(v) for v in g.grid_to_world_continuous(r + dr, c + dc)]
                        for dr in (0, 1) for dc in (0, 1) for r, c in zip(pr, pc)])
    pts = corners - np.array([m.x, m.y])
    behind = np.abs(pts @ t) < 0.15 - 1e-4  # within the picture's width
    assert behind.any()
    # every such corner lies behind the plane by the standoff at least (float error allowed)
    assert float((pts[behind] @ n).max()) <= -STANDOFF + 1e-9
