"""OccupancyGrid: conversions, map_server loading, inline grids, PGM round trips, real maps."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import ndimage

from navigation.grid import FREE, OCCUPIED, UNKNOWN, MapError, OccupancyGrid, grey_to_occupancy, read_grey_image

MAPS = Path(__file__).parents[2].parent / "shared" / "maps"
REAL_MAPS = ("turtlebot3_world", "lse_arena", "willow_garage")

O, F, U = OCCUPIED, FREE, UNKNOWN

# 3 rows x 4 cols at 0.5 m, lower-left corner at (1, 2): x in [1, 3], y in [2, 3.5]
TINY = np.array([[O, O, O, O],
                 [O, F, U, O],
                 [O, F, F, O]], dtype=np.int8)


def tiny(origin=(1.0, 2.0, 0.0)) -> OccupancyGrid:
    return OccupancyGrid(TINY, 0.5, origin)


# ---------------------------------------------------------------------------------- conversions


def test_shape_and_masks():
    g = tiny()
    assert g.shape == (3, 4) and g.rows == 3 and g.cols == 4
    assert g.data.dtype == np.int8 and not g.data.flags.writeable
    assert g.occupied.sum() == 8 and g.free.sum() == 3 and g.unknown.sum() == 1
    assert g.width_m == 2.0 and g.height_m == 1.5


def test_cell_centres_row_zero_is_largest_y():
    g = tiny()
    assert g.cell_to_world(0, 0) == pytest.approx((1.25, 3.25))
    assert g.cell_to_world(2, 0) == pytest.approx((1.25, 2.25))
    assert g.cell_to_world(2, 3) == pytest.approx((2.75, 2.25))
    assert g.cell_to_world(1, 2) == pytest.approx((2.25, 2.75))
    xs, ys = g.cell_to_world(np.array([0, 2]), np.array([0, 3]))
    np.testing.assert_allclose(xs, [1.25, 2.75])
    np.testing.assert_allclose(ys, [3.25, 2.25])


def test_world_to_cell():
    g = tiny()
    assert g.world_to_cell(1.25, 3.25) == (0, 0)
    assert g.world_to_cell(1.01, 2.01) == (2, 0)  # just inside the lower-left corner
    assert g.world_to_cell(2.99, 3.49) == (0, 3)  # just inside the upper-right corner
    # on cell edges: x belongs to the cell on its right, y to the row below (rows grow downwards,
    # as image rows do): a cell holds its upper-left corner
    assert g.world_to_cell(1.5, 3.0) == (1, 1)
    assert g.world_to_cell(1.5, 2.5) == (2, 1)
    assert g.world_to_cell(0.9, 2.1) == (2, -1)  # outside: still a cell index, out of bounds
    assert g.world_to_cell(1.1, 3.6) == (-1, 0)
    rows, cols = g.world_to_cell(np.array([1.25, 2.75]), np.array([3.25, 2.25]))
    assert rows.tolist() == [0, 2] and cols.tolist() == [0, 3]


def test_continuous_conversions_are_inverse():
    g = tiny()
    assert g.world_to_grid_continuous(1.0, 3.5) == pytest.approx((0.0, 0.0))  # top-left corner of the image
    assert g.world_to_grid_continuous(3.0, 2.0) == pytest.approx((3.0, 4.0))
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 4, 50), rng.uniform(1, 4, 50)
    r, c = g.world_to_grid_continuous(x, y)
    x2, y2 = g.grid_to_world_continuous(r, c)
    np.testing.assert_allclose(x2, x)
    np.testing.assert_allclose(y2, y)


def test_values_in_bounds_and_outside():
    g = tiny()
    assert g.value_at(1.75, 2.75) == FREE and g.is_free(1.75, 2.75)
    assert g.value_at(2.25, 2.75) == UNKNOWN and not g.is_free(2.25, 2.75)
    assert g.value_at(1.25, 3.25) == OCCUPIED
    assert g.value_at(-5.0, 0.0) == UNKNOWN  # outside the grid
    assert g.in_bounds(0, 0) and not g.in_bounds(3, 0) and not g.in_bounds(0, -1)
    assert g.in_bounds(np.array([0, 3]), np.array([3, 3])).tolist() == [True, False]


def test_rotated_origin_quarter_turn():
    # yaw = 90 deg: the grid's column axis points to world +y, its "up" (decreasing row) to world -x
    g = OccupancyGrid(TINY, 0.5, (0.0, 0.0, math.pi / 2))
    assert g.cell_to_world(2, 0) == pytest.approx((-0.25, 0.25))  # lower-left cell, next to the origin
    assert g.cell_to_world(0, 0) == pytest.approx((-1.25, 0.25))
    assert g.cell_to_world(2, 3) == pytest.approx((-0.25, 1.75))
    assert g.world_to_cell(-1.25, 0.25) == (0, 0)
    assert g.world_to_cell(-0.25, 1.75) == (2, 3)
    assert g.extent() == pytest.approx((-1.5, 0.0, 0.0, 2.0))
    assert g.value_at(-0.75, 0.75) == FREE  # cell (1, 1)
    assert g.value_at(-0.75, 1.25) == UNKNOWN  # cell (1, 2)


def test_rotated_origin_round_trip_every_cell():
    g = OccupancyGrid(TINY, 0.5, (0.3, -0.7, math.radians(30)))
    # the lower-left cell centre: (0.25, 0.25) in the grid frame, rotated by 30 deg, plus the origin
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert g.cell_to_world(2, 0) == pytest.approx((0.3 + 0.25 * c - 0.25 * s, -0.7 + 0.25 * s + 0.25 * c))
    for r in range(g.rows):
        for col in range(g.cols):
            assert g.world_to_cell(*g.cell_to_world(r, col)) == (r, col)
    # extent: the axis-aligned box around the rotated 2 x 1.5 m rectangle
    corners = np.array([[0, 0], [2, 0], [0, 1.5], [2, 1.5]])
    wx = 0.3 + corners[:, 0] * c - corners[:, 1] * s
    wy = -0.7 + corners[:, 0] * s + corners[:, 1] * c
    assert g.extent() == pytest.approx((wx.min(), wx.max(), wy.min(), wy.max()))


def test_extent_unrotated():
    assert tiny().extent() == pytest.approx((1.0, 3.0, 2.0, 3.5))
    g = OccupancyGrid(np.zeros((384, 384), np.int8), 0.05, (-10.0, -10.0, 0.0))
    assert g.extent() == pytest.approx((-10.0, 9.2, -10.0, 9.2))


@pytest.mark.parametrize("data, res", [(np.zeros((0, 3)), 0.05), (np.zeros(5), 0.05), (np.zeros((2, 2)), 0.0),
                                       (np.zeros((2, 2)), -1.0), (np.zeros((2, 2)), float("inf"))])
def test_bad_grids_raise_map_error(data, res):
    with pytest.raises(MapError):
        OccupancyGrid(data, res)


# ---------------------------------------------------------------------------------- inline grids


def test_from_rows_text_and_list():
    text = "\n####\n#.?#\n#..#\n\n"
    g = OccupancyGrid.from_rows(text, resolution=0.5, origin=(1.0, 2.0, 0.0))
    np.testing.assert_array_equal(g.data, TINY)
    assert g.resolution == 0.5 and g.origin == (1.0, 2.0, 0.0)
    g2 = OccupancyGrid.from_rows(["####", "#.?#", "#..#"], resolution=0.5, origin=(1, 2, 0))
    np.testing.assert_array_equal(g2.data, TINY)
    assert g2.value_at(1.75, 2.25) == FREE  # first line = largest y: the last line is the bottom


@pytest.mark.parametrize("rows, message", [
    ("##\n#", "row 2 has 1 cells, expected 2"),
    ("##\n#x", "row 2, column 2: unexpected 'x'"),
    ("\n \n", "at least one row"),
    ("## \n##", "row 1, column 3: unexpected ' '"),
])
def test_from_rows_errors(rows, message):
    with pytest.raises(MapError, match=None) as exc:
        OccupancyGrid.from_rows(rows, resolution=0.05, source="here")
    assert str(exc.value).startswith("here: ") and message in str(exc.value)


def test_from_rows_crlf_lines():
    g = OccupancyGrid.from_rows("##\r\n#.\r\n", resolution=1.0)
    assert g.data.tolist() == [[O, O], [O, F]]


# ---------------------------------------------------------------------------------- map_server


def write_pgm_p5(path: Path, img: np.ndarray, maxval: int = 255, comment: str = "") -> None:
    h, w = img.shape
    head = f"P5\n{'# ' + comment + chr(10) if comment else ''}{w} {h}\n{maxval}\n".encode()
    body = img.astype(">u2").tobytes() if maxval > 255 else img.astype(np.uint8).tobytes()
    path.write_bytes(head + body)


def write_pgm_p2(path: Path, img: np.ndarray, maxval: int = 255) -> None:
    h, w = img.shape
    lines = [f"P2", "# written by a test", f"{w} {h}", str(maxval)]
    lines += [" ".join(str(int(v)) for v in row) for row in img]
    path.write_text("\n".join(lines) + "\n")


def write_map_yaml(path: Path, image: str, *, resolution=0.1, origin=(0.0, 0.0, 0.0), **extra) -> Path:
    meta = {"image": image, "resolution": resolution, "origin": list(origin), **extra}
    path.write_text(yaml.safe_dump(meta))
    return path


# grey levels and what map_server makes of them with the default thresholds (0.65, 0.196):
# p = (255 - v) / 255; occupied if p > 0.65 (v <= 89), free if p < 0.196 (v >= 206), else unknown
GREYS = np.array([[0, 50, 89, 90, 150, 205, 206, 254, 255]], dtype=np.uint8)
TRINARY = [[O, O, O, U, U, U, F, F, F]]
# negate: p = v / 255; occupied if v >= 166, free if v <= 49
NEGATED = [[F, U, U, U, U, O, O, O, O]]


def test_grey_to_occupancy_thresholds():
    assert grey_to_occupancy(GREYS).tolist() == TRINARY
    assert grey_to_occupancy(GREYS, negate=True).tolist() == NEGATED
    out = grey_to_occupancy(GREYS, occupied_thresh=0.9, free_thresh=0.5)
    assert out.tolist() == [[O, U, U, U, F, F, F, F, F]]


@pytest.mark.parametrize("kind", ["p5", "p2", "p5-16bit", "p2-16bit", "png"])
@pytest.mark.parametrize("negate", [0, 1])
def test_map_server_trinary_all_encodings(tmp_path, kind, negate):
    img = np.vstack([GREYS, np.full_like(GREYS, 254)])  # 2 rows: the bottom row free
    if kind == "p5":
        write_pgm_p5(tmp_path / "m.pgm", img, comment="CREATOR: test")
    elif kind == "p2":
        write_pgm_p2(tmp_path / "m.pgm", img)
    elif kind == "p5-16bit":
        write_pgm_p5(tmp_path / "m.pgm", img.astype(np.uint32) * 257, maxval=65535)
    elif kind == "p2-16bit":
        write_pgm_p2(tmp_path / "m.pgm", img.astype(np.uint32) * 257, maxval=65535)
    else:
        import cv2

        cv2.imwrite(str(tmp_path / "m.png"), img)
    name = "m.png" if kind == "png" else "m.pgm"
    g = OccupancyGrid.from_map_server(write_map_yaml(tmp_path / "m.yaml", name, negate=negate))
    expected = NEGATED if negate else TRINARY
    assert g.shape == (2, 9)
    assert g.data[:1].tolist() == expected
    assert g.data[1].tolist() == [O if negate else F] * 9
    # row 0 of the image is the largest y: the top row is at y in [0.1, 0.2]
    assert g.value_at(0.05, 0.15) == expected[0][0] and g.value_at(0.85, 0.15) == expected[0][8]


def test_map_server_16bit_scales_to_8bit(tmp_path):
    # maxval 1000: v = 1000 is white (free), 0 black (occupied), 500 ~ 127 (unknown)
    write_pgm_p5(tmp_path / "m.pgm", np.array([[0, 500, 1000]]), maxval=1000)
    assert read_grey_image(tmp_path / "m.pgm").tolist() == [[0, 128, 255]]
    g = OccupancyGrid.from_map_server(write_map_yaml(tmp_path / "m.yaml", "m.pgm"))
    assert g.data.tolist() == [[O, U, F]]


def test_map_server_rgb_png_averages_channels(tmp_path):
    import cv2

    img = np.zeros((1, 3, 3), np.uint8)
    img[0, 0] = (0, 0, 0)
    img[0, 1] = (255, 255, 0)  # mean 170: p = 0.33 -> unknown
    img[0, 2] = (254, 254, 254)
    cv2.imwrite(str(tmp_path / "m.png"), img)
    g = OccupancyGrid.from_map_server(write_map_yaml(tmp_path / "m.yaml", "m.png"))
    assert g.data.tolist() == [[O, U, F]]


def test_map_server_custom_thresholds_and_origin(tmp_path):
    write_pgm_p5(tmp_path / "m.pgm", GREYS)
    path = write_map_yaml(tmp_path / "m.yaml", "m.pgm", resolution=0.25, origin=(-1.0, 0.5, 0.2),
                          occupied_thresh=0.9, free_thresh=0.5)
    g = OccupancyGrid.from_map_server(path)
    assert g.data.tolist() == [[O, U, U, U, F, F, F, F, F]]
    assert g.resolution == 0.25 and g.origin == pytest.approx((-1.0, 0.5, 0.2))


def test_map_server_image_path_relative_to_yaml(tmp_path):
    (tmp_path / "maps").mkdir()
    write_pgm_p5(tmp_path / "maps" / "m.pgm", GREYS)
    g = OccupancyGrid.from_map_server(write_map_yaml(tmp_path / "maps" / "m.yaml", "m.pgm"))
    assert g.shape == (1, 9)
    # and an absolute image path is taken as is
    g = OccupancyGrid.from_map_server(write_map_yaml(tmp_path / "abs.yaml", str(tmp_path / "maps" / "m.pgm")))
    assert g.shape == (1, 9)


def test_pgm_header_with_comments_everywhere(tmp_path):
    raw = b"P5\n# one\n3 # width\n# two\n1\n255\n" + bytes([0, 205, 254])
    (tmp_path / "m.pgm").write_bytes(raw)
    assert read_grey_image(tmp_path / "m.pgm").tolist() == [[0, 205, 254]]


@pytest.mark.parametrize("raw, message", [
    (b"P5\n3 1\n255\n\x00", "expected 3 bytes of pixels"),
    (b"P5\n3 one\n255\n\x00\x00\x00", "must be integers"),
    (b"P5\n0 1\n255\n", "width 0"),
    (b"P5\n3 1\n70000\n\x00\x00\x00", "maxval 70000"),
    (b"P5\n3 1\n", "expected width, height and maxval"),
    (b"P2\n3 1\n255\n1 2\n", "expected 3 pixel values, found 2"),
    (b"", "empty"),
    (b"not an image at all", "not a readable PGM or PNG"),
])
def test_corrupt_images(tmp_path, raw, message):
    (tmp_path / "m.pgm").write_bytes(raw)
    with pytest.raises(MapError) as exc:
        read_grey_image(tmp_path / "m.pgm")
    assert str(exc.value).startswith(str(tmp_path / "m.pgm")) and message in str(exc.value)


def test_map_server_yaml_errors_name_the_key(tmp_path):
    write_pgm_p5(tmp_path / "m.pgm", GREYS)
    (tmp_path / "a.yaml").write_text("image: m.pgm\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match=r"a\.yaml: resolution: missing required key"):
        OccupancyGrid.from_map_server(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match=r"b\.yaml: image: .*gone\.pgm: map image not found"):
        OccupancyGrid.from_map_server(tmp_path / "b.yaml")
    (tmp_path / "c.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n")
    with pytest.raises(MapError, match=r"c\.yaml: origin: expected \[x, y, yaw\]"):
        OccupancyGrid.from_map_server(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: scale\n")
    with pytest.raises(MapError, match=r"d\.yaml: mode: only 'trinary'"):
        OccupancyGrid.from_map_server(tmp_path / "d.yaml")
    (tmp_path / "e.yaml").write_text("- just\n- a list\n")
    with pytest.raises(MapError, match=r"e\.yaml: expected a mapping"):
        OccupancyGrid.from_map_server(tmp_path / "e.yaml")
    with pytest.raises(MapError, match="map file not found"):
        OccupancyGrid.from_map_server(tmp_path / "none.yaml")


# ---------------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (-3.25, 1.5, 0.0), (0.1, -0.2, 0.3)])
def test_to_pgm_and_map_server_yaml_round_trip(tmp_path, origin):
    rng = np.random.default_rng(7)
    data = rng.choice(np.array([O, F, U], dtype=np.int8), size=(13, 17))
    g = OccupancyGrid(data, 0.05, origin)
    g.to_pgm(tmp_path / "rt.pgm")
    (tmp_path / "rt.yaml").write_text(g.map_server_yaml("rt.pgm"))
    raw = (tmp_path / "rt.pgm").read_bytes()
    assert raw.startswith(b"P5\n17 13\n255\n") and len(raw) == len(b"P5\n17 13\n255\n") + 13 * 17
    pixels = np.frombuffer(raw[-13 * 17:], np.uint8).reshape(13, 17)
    np.testing.assert_array_equal(pixels[data == O], 0)
    np.testing.assert_array_equal(pixels[data == F], 254)
    np.testing.assert_array_equal(pixels[data == U], 205)
    g2 = OccupancyGrid.from_map_server(tmp_path / "rt.yaml")
    np.testing.assert_array_equal(g2.data, g.data)
    assert g2.resolution == g.resolution
    assert g2.origin == pytest.approx(g.origin, abs=1e-6)


# ---------------------------------------------------------------------------------- real maps


def _require_maps():
    if not (MAPS / "turtlebot3_world.yaml").is_file():
        pytest.skip(f"shared maps not found at {MAPS}")


def _read_pgm_by_hand(path: Path) -> np.ndarray:
    """The pixels of an 8-bit binary PGM, parsed here without navigation.grid."""
    tokens, raw, i = [], path.read_bytes(), 2
    assert raw[:2] == b"P5"
    while len(tokens) < 3:
        while raw[i:i + 1].isspace():
            i += 1
        if raw[i:i + 1] == b"#":
            i = raw.index(b"\n", i)
            continue
        j = i
        while not raw[j:j + 1].isspace():
            j += 1
        tokens.append(int(raw[i:j]))
        i = j
    width, height, maxval = tokens
    assert maxval == 255
    return np.frombuffer(raw[i + 1:i + 1 + width * height], np.uint8).reshape(height, width)


@pytest.fixture(scope="module")
def real_grids():
    _require_maps()
    return {name: OccupancyGrid.from_map_server(MAPS / f"{name}.yaml") for name in REAL_MAPS}


@pytest.mark.parametrize("name", REAL_MAPS)
def test_real_map_loads_with_header_shape_and_extent(real_grids, name):
    g = real_grids[name]
    meta = yaml.safe_load((MAPS / f"{name}.yaml").read_text())
    pixels = _read_pgm_by_hand(MAPS / meta["image"])
    height, width = pixels.shape
    assert g.shape == (height, width)
    assert g.resolution == meta["resolution"]
    ox, oy, _ = meta["origin"]
    assert g.extent() == pytest.approx((ox, ox + width * meta["resolution"], oy, oy + height * meta["resolution"]))
    # map_server's trinary rule applied by hand (real maps have some anti-aliased grey levels too)
    p = (255.0 - pixels) / 255.0
    np.testing.assert_array_equal(g.occupied, p > meta["occupied_thresh"])
    np.testing.assert_array_equal(g.free, p < meta["free_thresh"])
    assert g.free.any() and g.occupied.any()
    # image row 0 is the largest y: the top-left pixel is the cell just below (ox, oy + height*res)
    assert g.world_to_cell(ox + 0.01, oy + height * meta["resolution"] - 0.01) == (0, 0)


def test_real_map_sizes_from_readme(real_grids):
    assert real_grids["turtlebot3_world"].shape == (384, 384)
    assert real_grids["turtlebot3_world"].extent() == pytest.approx((-10.0, 9.2, -10.0, 9.2))
    assert real_grids["lse_arena"].shape == (60, 80)
    assert real_grids["lse_arena"].extent() == pytest.approx((0.0, 4.0, 0.0, 3.0))
    assert real_grids["willow_garage"].shape == (945, 1165)
    assert real_grids["willow_garage"].extent() == pytest.approx((0.0, 58.25, 0.0, 47.25))


def place_world(grid: OccupancyGrid, map_path: Path, *, seed: int = 0) -> dict:
    """A world on a real map, placed programmatically: wall objects 0.2-0.35 m from a wall (and
    farther from unknown space), cylinders in open space, everything spaced apart."""
    from sim.placement import WallField, wall_mount

    res = grid.resolution
    d_wall = ndimage.distance_transform_edt(~grid.occupied) * res
    d_known = ndimage.distance_transform_edt(grid.free) * res  # distance to anything not free
    rng = np.random.default_rng(seed)
    field = WallField.from_grid(grid)
    taken: list[tuple[float, float, float]] = []  # (x, y, radius) of what is placed

    def clear(x, y, r, gap):
        return all(math.hypot(x - a, y - b) >= r + rb + gap for a, b, rb in taken)

    def cells(mask):
        idx = np.argwhere(mask)
        return idx[rng.permutation(len(idx))]

    wall_band = grid.free & (d_wall > 0.2) & (d_wall < 0.35) & (d_known >= d_wall - 1e-9)
    wall_spots = []
    for r, c in cells(wall_band):
        at = grid.cell_to_world(int(r), int(c))
        m = wall_mount(grid, at, field)
        if m.wall_distance < 1.0 and clear(m.x, m.y, 0.2, 0.3) and clear(at[0], at[1], 0.2, 0.3):
            taken.append((m.x, m.y, 0.2))
            wall_spots.append(at)
            if len(wall_spots) == 6:
                break
    wells = []
    for r, c in cells(grid.free & (d_wall > 0.12 + 0.5 + 0.08) & (d_known > 0.7)):
        at = grid.cell_to_world(int(r), int(c))
        if clear(*at, 0.12, 0.6):
            taken.append((*at, 0.12))
            wells.append(at)
            if len(wells) == 2:
                break
    start = None
    for r, c in cells(grid.free & (d_wall > 0.3) & (d_known > 0.3)):
        at = grid.cell_to_world(int(r), int(c))
        if clear(*at, 0.18, 0.3):
            start = at
            break
    assert len(wall_spots) == 6 and wells and start is not None

    def pt(p):
        return {"x": round(float(p[0]), 4), "y": round(float(p[1]), 4)}

    return {
        "format": 1, "name": f"on-{map_path.stem}", "map": str(map_path),
        "robot": {"start": {**pt(start), "yaw": 0.3}},
        "people": [
            {"name": "gargamel", "face": 0, "at": pt(wall_spots[0]), "role": "gargamel",
             "prefers": {"hair_length": "long", "hair_colour": "dark"}},
            {"name": "anna", "face": 1, "at": pt(wall_spots[1]), "hair": {"length": "long", "colour": "dark"},
             "favourite_colour": "red", "will_marry": True},
            {"name": "bea", "face": 2, "at": pt(wall_spots[2]), "hair": {"length": "short", "colour": "bright"},
             "favourite_colour": "blue", "will_marry": False},
        ],
        "rings": [{"colour": "red", "at": pt(wall_spots[3])}, {"colour": "white", "at": pt(wall_spots[4])}],
        "posters": [{"image": "ring:blue", "at": pt(wall_spots[5])}],
        "cylinders": [{"colour": c, "at": pt(p)} for c, p in zip(("red", "white"), wells)],
    }


@pytest.mark.parametrize("name", REAL_MAPS)
def test_world_placed_on_real_map_validates(real_grids, name, tmp_path, capsys):
    from mission.cli import main
    from sim.world_file import load_world

    doc = place_world(real_grids[name], MAPS / f"{name}.yaml")
    path = tmp_path / "world.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert main(["world", "validate", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    g = real_grids[name]
    assert f"valid ({g.cols}x{g.rows} cells at 0.05 m; 3 people, 2 rings" in out
    world = load_world(path)
    np.testing.assert_array_equal(world.grid.data, g.data)
    for p in world.people:
        m = world.wall_mount(p.at)
        assert 0.0 < m.wall_distance < 1.0 and world.grid.is_free(m.x, m.y)
