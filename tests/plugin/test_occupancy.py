"""OccupancyMap: frames, loaders (array, image, ROS YAML, Moving AI), distance field, collisions."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from plugin.world.occupancy import DEFAULT_RESOLUTION, OccupancyMap


def _room(h: int = 40, w: int = 60) -> np.ndarray:
    free = np.ones((h, w), dtype=bool)
    free[10:20, 30:35] = False  # a block
    return free


def test_frames_cell_centres_and_round_trip() -> None:
    m = OccupancyMap(_room(), resolution=0.1, origin=(2.0, -1.0))
    h, _ = m.shape
    # lower-left cell (0, H-1) centre is half a cell from the origin
    np.testing.assert_allclose(m.grid_to_world([0, h - 1]), [2.05, -0.95])
    # top-left cell (0, 0) centre sits near the top edge
    np.testing.assert_allclose(m.grid_to_world([0, 0]), [2.05, -1.0 + 0.1 * h - 0.05])
    rng = np.random.default_rng(0)
    cells = rng.uniform(-5, 65, size=(100, 2))
    np.testing.assert_allclose(m.world_to_grid(m.grid_to_world(cells)), cells, atol=1e-9)
    xy = rng.uniform(-3, 9, size=(7, 5, 2))
    np.testing.assert_allclose(m.grid_to_world(m.world_to_grid(xy)), xy, atol=1e-9)
    assert m.world_to_cell(m.grid_to_world([[3, 4]])).tolist() == [[3, 4]]


def test_defaults_and_extent() -> None:
    m = OccupancyMap(np.ones((300, 300), dtype=bool))
    assert m.resolution == DEFAULT_RESOLUTION == 0.054
    assert m.width_m == pytest.approx(16.2)
    assert m.bounds_m == pytest.approx((0.0, 16.2, 0.0, 16.2))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"free": np.ones(5, dtype=bool)}, "free"),
        ({"free": np.full((3, 3), 2)}, "free"),
        ({"free": np.ones((3, 3), bool), "resolution": 0.0}, "resolution"),
        ({"free": np.ones((3, 3), bool), "resolution": "fine"}, "resolution"),
        ({"free": np.ones((3, 3), bool), "origin": (0.0, np.nan)}, "origin"),
        ({"free": np.ones((3, 3), bool), "origin": (0.0, 0.0, 0.5)}, "yaw"),
    ],
)
def test_constructor_rejects_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        OccupancyMap(**kwargs)


def test_free_is_a_read_only_copy() -> None:
    grid = _room()
    m = OccupancyMap(grid)
    grid[:] = False
    assert m.free.all(axis=0).any()
    with pytest.raises(ValueError):
        m.free[0, 0] = False


def test_distance_field_matches_geometry() -> None:
    free = np.ones((50, 50), dtype=bool)
    free[:, 30:] = False  # wall from column 30 on
    m = OccupancyMap(free, resolution=0.1)
    # cell column 20: 10 cells from the first wall cell centre -> 9.5 cells to its edge
    # (the map border on the left is 20.5 cells away, farther)
    xy = m.grid_to_world([20, 25])
    assert m.distance_m(xy) == pytest.approx(0.95, abs=1e-6)
    # the map border counts as an obstacle: column 0 is half a cell from it
    assert m.distance_m(m.grid_to_world([0, 25])) == pytest.approx(0.05, abs=1e-6)
    # bilinear between two cell centres on a linear field
    mid = m.grid_to_world([20.5, 25])
    assert m.distance_m(mid) == pytest.approx(0.90, abs=1e-6)
    assert m.distance_m(m.grid_to_world([35, 25])) == 0.0  # inside the wall
    assert m.distance_m([-1.0, 2.0]) == 0.0  # off the map
    assert m.distance_m(np.zeros((4, 3, 2))).shape == (4, 3)


def test_is_free_m_vectorised_with_radius() -> None:
    free = np.ones((50, 50), dtype=bool)
    free[:, 30:] = False
    m = OccupancyMap(free, resolution=0.1)
    xy = m.grid_to_world(np.array([[20, 25], [29, 25], [31, 25], [-3, 25]]))
    assert m.is_free_m(xy).tolist() == [True, True, False, False]
    assert m.is_free_m(xy, radius=0.9).tolist() == [True, False, False, False]
    assert m.is_free_m(xy, radius=1.0).tolist() == [False, False, False, False]
    with pytest.raises(ValueError, match="radius"):
        m.is_free_m(xy, radius=-1.0)


def test_segment_and_path_checks() -> None:
    free = np.ones((40, 40), dtype=bool)
    free[0:30, 20] = False  # a thin wall with a gap at the bottom (rows 30-39)
    m = OccupancyMap(free, resolution=0.1)
    a = m.grid_to_world(np.array([[10, 10], [10, 35], [10, 10]]))
    b = m.grid_to_world(np.array([[30, 10], [30, 35], [15, 10]]))
    assert m.segment_free_m(a, b).tolist() == [False, True, True]
    # through the gap with a disc wider than the gap's margin
    assert not m.segment_free_m(a[1], b[1], radius=0.6)
    assert m.segment_free_m(a[1], b[1], radius=0.3)
    pts = np.stack([a, b], axis=1)  # (K, 2, 2): only the ends
    assert m.path_free_m(pts).tolist() == [True, True, True]
    with pytest.raises(ValueError, match="same shape"):
        m.segment_free_m(a, b[:2])


def test_segment_groups_sample_each_group_like_one_segment_free_call() -> None:
    """Each group is sampled at ``np.linspace(0, 1, n)``, ``n`` from its longest segment, the
    samples of a :meth:`segment_free_m` call on that group alone (which uses the grouped test)."""
    rng = np.random.default_rng(3)
    free = rng.random((120, 160)) > 0.03  # scattered obstacle cells: sampling density matters
    m = OccupancyMap(free, resolution=0.05)
    for step in (0.05, 0.4, 1.5):
        a = rng.uniform(0.0, 6.0, (200, 2))
        b = a + rng.normal(0.0, 1.5, (200, 2))
        starts = np.sort(rng.choice(np.arange(1, 200), 30, replace=False))
        starts = np.concatenate([[0], starts])
        grouped = m.segment_groups_free_m(a, b, starts, 0.1, step)
        for lo, hi in zip(starts, [*starts[1:], 200]):
            length = np.hypot(*(b[lo:hi] - a[lo:hi]).T)
            t = np.linspace(0.0, 1.0, max(int(np.ceil(length.max() / step)) + 1, 2))
            pts = a[lo:hi, None, :] + t[None, :, None] * (b[lo:hi] - a[lo:hi])[:, None, :]
            expected = m.is_free_m(pts, 0.1).all(axis=1)
            np.testing.assert_array_equal(grouped[lo:hi], expected)
            np.testing.assert_array_equal(m.segment_free_m(a[lo:hi], b[lo:hi], 0.1, step=step), expected)


def test_png_round_trip(tmp_path: Path) -> None:
    m = OccupancyMap(_room(), resolution=0.05, origin=(1.0, 2.0))
    m.save_png(tmp_path / "room.png")
    back = OccupancyMap.from_image(tmp_path / "room.png", resolution=0.05, origin=(1.0, 2.0))
    np.testing.assert_array_equal(back.free, m.free)


def test_image_trinary_semantics(tmp_path: Path) -> None:
    img = np.array([[255, 0, 205, 254, 100]], dtype=np.uint8)  # free, occ, unknown, free, occ
    cv2.imwrite(str(tmp_path / "t.pgm"), img)
    m = OccupancyMap.from_image(tmp_path / "t.pgm")
    assert m.free.tolist() == [[True, False, False, True, False]]  # unknown -> occupied
    neg = OccupancyMap.from_image(tmp_path / "t.pgm", negate=True)
    assert neg.free.tolist() == [[False, True, False, False, False]]
    colour = np.repeat(img[..., None], 3, axis=2)
    cv2.imwrite(str(tmp_path / "c.png"), colour)
    np.testing.assert_array_equal(OccupancyMap.from_image(tmp_path / "c.png").free, m.free)


def test_image_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        OccupancyMap.from_image(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_text("not an image")
    with pytest.raises(ValueError, match="cannot read"):
        OccupancyMap.from_image(tmp_path / "junk.png")
    cv2.imwrite(str(tmp_path / "ok.png"), np.zeros((2, 2), np.uint8))
    with pytest.raises(ValueError, match="free_thresh"):
        OccupancyMap.from_image(tmp_path / "ok.png", free_thresh=0.9, occupied_thresh=0.5)


def test_ros_yaml_round_trip(tmp_path: Path) -> None:
    m = OccupancyMap(_room(), resolution=0.054, origin=(-3.5, 1.25))
    image = m.save_ros_yaml(tmp_path / "map.yaml")
    assert image == tmp_path / "map.pgm" and image.is_file()
    back = OccupancyMap.from_ros_yaml(tmp_path / "map.yaml")
    np.testing.assert_array_equal(back.free, m.free)
    assert back.resolution == m.resolution and back.origin == m.origin


def test_ros_yaml_reads_map_server_files(tmp_path: Path) -> None:
    img = np.full((4, 6), 254, dtype=np.uint8)
    img[1, 2] = 0
    img[3, 5] = 205  # unknown
    cv2.imwrite(str(tmp_path / "scan.png"), img)
    (tmp_path / "m.yaml").write_text(
        "# written by hand\nimage: scan.png\nresolution: 0.1\norigin: [-1.0, -2.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    m = OccupancyMap.from_ros_yaml(tmp_path / "m.yaml")
    assert m.free.sum() == 22 and not m.free[1, 2] and not m.free[3, 5]
    assert m.origin == (-1.0, -2.0) and m.resolution == 0.1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("resolution: 0.1\norigin: [0, 0, 0]\n", "image"),
        ("image: scan.png\norigin: [0, 0, 0]\n", "resolution"),
        ("image: scan.png\nresolution: 0.1\norigin: 5\n", "origin"),
        ("image: scan.png\nresolution: -0.1\norigin: [0, 0, 0]\n", "resolution"),
        ("image: scan.png\nresolution: 0.1\norigin: [0, 0, 1.0]\n", "yaw"),
        ("image: scan.png\nresolution: 0.1\norigin: [0, 0, 0]\nmode: raw\n", "mode"),
        ("- just\n- a list\n", "mapping"),
    ],
)
def test_ros_yaml_errors_name_the_key(tmp_path: Path, text: str, match: str) -> None:
    cv2.imwrite(str(tmp_path / "scan.png"), np.full((3, 3), 254, np.uint8))
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(ValueError, match=match):
        OccupancyMap.from_ros_yaml(tmp_path / "m.yaml")


def test_ros_yaml_missing_image(tmp_path: Path) -> None:
    (tmp_path / "m.yaml").write_text("image: nope.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(FileNotFoundError, match="nope.pgm"):
        OccupancyMap.from_ros_yaml(tmp_path / "m.yaml")


def test_movingai(tmp_path: Path) -> None:
    (tmp_path / "a.map").write_text("type octile\nheight 3\nwidth 4\nmap\n.G@T\nSOW.\n....\n")
    m = OccupancyMap.from_movingai(tmp_path / "a.map", resolution=0.5)
    assert m.free.tolist() == [
        [True, True, False, False],
        [True, False, False, True],
        [True, True, True, True],
    ]
    assert m.width_m == 2.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", ":6:"),
        ("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", "3 rows"),
        ("type octile\nwidth 3\nmap\n...\n", "height"),
        ("type octile\nheight x\nwidth 3\nmap\n...\n", "integers"),
        ("type octile\nheight 1\nwidth 3\n...\n", ":4:"),
    ],
)
def test_movingai_errors(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "b.map").write_text(text)
    with pytest.raises(ValueError, match=match):
        OccupancyMap.from_movingai(tmp_path / "b.map")


def test_sample_free_respects_clearance() -> None:
    m = OccupancyMap(_room(), resolution=0.05)
    xy = m.sample_free_m(np.random.default_rng(3), 500, radius=0.2)
    assert xy.shape == (500, 2)
    assert m.is_free_m(xy, radius=0.2).all()
    again = m.sample_free_m(np.random.default_rng(3), 500, radius=0.2)
    np.testing.assert_array_equal(xy, again)
    with pytest.raises(ValueError, match="clearance"):
        m.sample_free_m(np.random.default_rng(0), 1, radius=100.0)


def test_distance_field_against_brute_force_square_edges() -> None:
    """Within 0.21 cell of the exact distance from each free cell centre to the nearest obstacle
    square (the map border counting as obstacle squares), and never more than 0.21 cell above."""
    rng = np.random.default_rng(5)
    for _ in range(5):
        free = rng.random((14, 17)) > 0.15
        m = OccupancyMap(free, resolution=1.0)
        padded = np.pad(free, 1, constant_values=False)
        obs_r, obs_c = np.nonzero(~padded)
        obs = np.stack([obs_c - 1, obs_r - 1], axis=1).astype(float)  # (c, r) in map cells
        rows, cols = np.nonzero(free)
        centres = np.stack([cols, rows], axis=1).astype(float)
        gap = np.maximum(np.abs(centres[:, None, :] - obs[None]) - 0.5, 0.0)  # to each square's edge
        exact = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1)
        field = m.distance_field_m[rows, cols]
        assert np.all(field >= exact - 1e-5)
        assert np.all(field <= exact + 0.21)
        assert (m.distance_field_m[~free] == 0).all()
