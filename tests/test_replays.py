"""Replays a person can watch: the rough tile is one illustration mesh (not 2304 boxes), the
camera frames the walk's whole path, and both replays render in headless Chromium."""

import shutil

import numpy as np
import pytest

from tqbot_drake.scenario import load_scenario
from tqbot_drake.terrain import block_heights, tile_mesh


def test_tile_mesh_has_every_top_and_one_wall_per_step():
    terrain = load_scenario(data="terrain: {kind: rough, blocks_per_side: 6, tile_size: 1.5}"
                            ).terrain
    heights = block_heights(terrain, 3)
    obj, mtl = tile_mesh(terrain, heights)
    vertices = np.array([list(map(float, line.split()[1:])) for line in obj.splitlines()
                         if line.startswith("v ")])
    faces = [line for line in obj.splitlines() if line.startswith("f ")]
    n = terrain.blocks_per_side
    steps = np.count_nonzero(np.diff(heights, axis=0)) + np.count_nonzero(np.diff(heights,
                                                                                    axis=1))
    assert len(faces) == n * n + steps + 4 * n  # tops, inner walls, the edge walls
    assert len(vertices) == 4 * len(faces)
    # The tops sit at the blocks' heights, the walls reach down to the ground at the edge.
    assert vertices[:, 2].max() == pytest.approx(heights.max(), abs=1e-5)  # 5 decimals
    assert vertices[:, 2].min() == pytest.approx(-terrain.height_range, abs=1e-5)
    assert mtl.count("newmtl") == 5 and obj.startswith("mtllib tile.mtl")


def test_rough_station_draws_one_tile_mesh(tmp_path):
    from tqbot_drake.station import make_meshcat, make_station
    scenario = load_scenario(data="terrain: {kind: rough, blocks_per_side: 8, tile_size: 2.0}")
    station = make_station(scenario, meshcat=make_meshcat())
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    from pydrake.geometry import Role
    names = [inspector.GetName(g) for g in inspector.GetGeometries(
        inspector.world_frame_id(), Role.kIllustration)]
    assert sum("tile_visual" in name for name in names) == 1
    assert not any("block_" in name for name in names)


def test_camera_frames_the_whole_path():
    from tqbot_drake.station import frame_path

    class Camera:
        def SetCameraPose(self, position, target):  # noqa: N802 — Meshcat's name
            self.position, self.target = np.asarray(position), np.asarray(target)

    camera = Camera()
    path = np.column_stack([np.linspace(0, 4, 50), np.zeros(50), np.full(50, 0.3)])
    frame_path(camera, path)
    assert camera.target[:2] == pytest.approx([2.0, 0.0])  # the middle of the path
    # Far enough back that both ends lie within 30° of the view axis (Meshcat's camera sees
    # 37.5° up and down of it, more to the sides).
    axis = (camera.target - camera.position) / np.linalg.norm(camera.target - camera.position)
    for end in (path[0], path[-1]):
        ray = (end - camera.position) / np.linalg.norm(end - camera.position)
        assert np.degrees(np.arccos(np.clip(ray @ axis, -1, 1))) < 30


@pytest.mark.skipif(shutil.which("chromium") is None or shutil.which("chromedriver") is None,
                    reason="no Chromium or chromedriver (apt-get install chromium "
                    "chromium-driver; .ci/run installs them)")
def test_flat_and_rough_replays_render_in_headless_chromium(tmp_path):
    """A flat trot and a rough-ground walk (a 12 × 12 tile here) recorded as `tqbot walk
    --html` does, opened in headless Chromium with software GL: both render."""
    pytest.importorskip("selenium")
    from PIL import Image

    from tqbot_drake.figures import screenshot_replay
    from tqbot_drake.station import make_meshcat
    from tqbot_drake.walking import run_walk
    for name, data in (("flat", ""), ("rough", "terrain: {kind: rough, seed: 7, "
                                               "blocks_per_side: 12, tile_size: 3.0}")):
        meshcat = make_meshcat()
        run_walk(load_scenario(data=data or None), "trot", 1.0, meshcat)
        html = tmp_path / f"{name}.html"
        html.write_text(meshcat.StaticHtml())
        png = tmp_path / f"{name}.png"
        assert screenshot_replay(html, png, seconds=1.0, timeout=120) < 120
        image = np.asarray(Image.open(png).convert("L"), dtype=float)
        assert image.std() > 5, name  # a scene, not a blank page
