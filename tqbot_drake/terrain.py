"""Rough ground (SPEC §5): a square tile of anchored box blocks with seeded random heights.

Drake 1.51 has no heightfield shape (drake#16809), so a tile of ``n × n`` square blocks is
``n²`` anchored `Box` collision geometries registered on the world body, centred on the
origin. Anchored geometries live in their own broad-phase tree and anchored–anchored pairs are
never tested, so the blocks cost little beyond the robot's own queries.

New terrain needs no new diagram: `RoughTerrain.set_heights(scene_graph, context, heights)`
reshapes the blocks through `SceneGraph.ChangeShape(context, ...)` (proximity role only; what
Meshcat drew at build time is unchanged). Each block keeps the pose it was registered with —
its centre at `block_centre_z`, below every possible top — and its height sets its top: H = 2
(h − z_c). *Not* its pose: in Drake 1.51.1, `ChangeShape` with a new pose for an anchored
geometry updates the inspector's X_FG but not the world pose the proximity engine and the
plant's contact use (measured 2026-12-22: a box "moved" 20 cm up reports no penetration with a
sphere 10 cm inside it), so until then every Drake env walked on the tile it was built with,
whatever it redrew or scaled (`tests/test_rl.py` holds the fix). What it costs, measured here
(one run each): one call grows with the number of anchored geometries (120 µs per block with
144 blocks, 900 µs with 2304), so redrawing a 48 × 48 tile takes about 2 s. The learning envs
therefore start each episode at a random place and heading on their tile and redraw it every
few episodes (`tqbot_drake.rl.env`). One tile per plant: a second one (a pool of prebuilt
tiles) took the plant's build from 2.6 s to 60 s and its context 14 s to create — the plant
filters collisions between every pair of geometries on the world body (measured).

Block tops are at z = h with h uniform in ``[-height_range, height_range]``, a pure function of
the tile's seed (`block_heights`). The flat ground under and around the tile sits at
``-height_range``, so a block never hides below it.
"""

import dataclasses

import numba
import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import Box, InMemoryMesh, Mesh
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction

BLOCK_DEPTH = 0.5  # [m] each block's height below its top face (any value deeper than 2·range)


def block_centre_z(terrain) -> float:
    """[m] Where every Drake block's centre stays: half a `BLOCK_DEPTH` below the lowest top
    (``-height_range``), so a block of top h is a box of height 2 (h − z_c) ≥ BLOCK_DEPTH."""
    return -terrain.height_range - BLOCK_DEPTH / 2


def _block_box(b: float, top: float, centre_z: float) -> Box:
    if not top > centre_z:
        raise ValueError(f"a block's top {top} m must lie above its centre {centre_z} m "
                         f"(terrain heights below -height_range - BLOCK_DEPTH / 2)")
    return Box(b, b, 2.0 * (top - centre_z))
_SEED_SALT = 0x7E44A1  # separates terrain random streams from other uses of the same seed


def block_heights(terrain, seed) -> np.ndarray:
    """(n, n) block top heights [m] of the terrain drawn with `seed` (an int or a tuple of
    ints); row i is x, column j y."""
    n = terrain.blocks_per_side
    key = [int(k) for k in (seed if isinstance(seed, (tuple, list)) else (seed,))]
    rng = np.random.default_rng([*key, _SEED_SALT])
    return rng.uniform(-terrain.height_range, terrain.height_range, (n, n))


def block_centres(terrain) -> np.ndarray:
    """(n,) block centre coordinates along x (and y) [m]; the tile is centred on the origin."""
    n = terrain.blocks_per_side
    return (np.arange(n) - (n - 1) / 2) * terrain.tile_size / n


def max_height_near(terrain, heights, xy, half_width: float) -> float:
    """[m] The highest block top whose centre lies within `half_width` of the point xy in x
    and in y; where no centre does (blocks wider than the window), the highest block whose
    square overlaps it; the flat ground's height off the tile. (Before 2026-12-22 a window
    between the centres of blocks wider than 1.5 m read as off the tile, and the robot started
    inside them: `tqbot seam-check` on a tile of 4 × 4 blocks found it.)"""
    c = block_centres(terrain)
    near_x = np.abs(c - xy[0]) <= half_width
    near_y = np.abs(c - xy[1]) <= half_width
    if not near_x.any() or not near_y.any():
        reach = half_width + terrain.tile_size / terrain.blocks_per_side / 2
        near_x, near_y = np.abs(c - xy[0]) <= reach, np.abs(c - xy[1]) <= reach
        if not near_x.any() or not near_y.any():
            return -terrain.height_range
    return float(np.max(np.asarray(heights)[np.ix_(near_x, near_y)]))


START_CLEARANCE = 0.005  # [m] on rough ground, the feet start this far above the highest block
FOOTPRINT_HALF_WIDTH = 0.75  # [m] the robot's footprint at any heading, from its centre


def start_lift(scenario, xy=(0.0, 0.0), heights=None) -> float:
    """[m] How far the standing pose starts above z = 0 at xy: on rough ground the highest
    block within the robot's footprint (`FOOTPRINT_HALF_WIDTH`) plus `START_CLEARANCE`, so no
    foot starts inside a block; it drops onto them. `heights` ((n, n)) defaults to those of
    ``terrain.seed``."""
    terrain = scenario.terrain
    if terrain.kind != "rough":
        return 0.0
    heights = block_heights(terrain, terrain.seed) if heights is None else heights
    return max_height_near(terrain, heights, xy, FOOTPRINT_HALF_WIDTH) + START_CLEARANCE


@dataclasses.dataclass
class RoughTerrain:
    """The blocks of the tile in a plant: what `set_heights` and `height_at` need."""

    terrain: object  # the scenario's `Terrain` block
    source_id: object
    geometry_ids: list  # n² ids, row-major (x index, then y index)
    heights: np.ndarray  # (n, n) block top heights [m] as in the Context

    def set_heights(self, scene_graph, root_context, heights) -> None:
        """Moves the blocks to `heights` ((n, n) [m]) in this Context only (about 0.4 µs per
        anchored geometry per block: see the module docstring)."""
        heights = np.asarray(heights, dtype=float)
        n = self.terrain.blocks_per_side
        if heights.shape != (n, n) or not np.all(np.isfinite(heights)):
            raise ValueError(f"terrain heights must be a finite ({n}, {n}) array, "
                             f"got shape {heights.shape}")
        context = scene_graph.GetMyMutableContextFromRoot(root_context)
        b = self.terrain.tile_size / n
        centre = block_centre_z(self.terrain)
        for k, geometry_id in enumerate(self.geometry_ids):
            i, j = divmod(k, n)
            # the shape alone: a new pose would not reach the contact (module docstring)
            scene_graph.ChangeShape(context, self.source_id, geometry_id,
                                    _block_box(b, heights[i, j], centre))
        self.heights = heights

    def height_at(self, xy) -> np.ndarray:
        """Ground height [m] under points xy ((..., 2)); off the tile, the flat ground's. The
        block under a point is the one whose square holds it (`block_centres`' grid); one
        compiled call (the envs ask it for the body and the feet every policy step)."""
        xy = np.asarray(xy, dtype=float)
        flat = np.ascontiguousarray(xy.reshape(-1, 2))
        out = np.empty(flat.shape[0])
        _height_kernel(flat, np.ascontiguousarray(self.heights, dtype=float),
                       float(self.terrain.tile_size), -float(self.terrain.height_range), out)
        return out.reshape(xy.shape[:-1])


@numba.njit(cache=True)
def block_index(x, y, n, tile_size):
    """(i, j) of the block whose square holds the point (x, y) on a tile of n × n blocks
    centred on the origin (`block_centres`' grid; outside 0…n − 1 off the tile)."""
    return (int(np.floor(x * n / tile_size + n / 2)),
            int(np.floor(y * n / tile_size + n / 2)))


@numba.njit(cache=True)
def _height_kernel(xy, heights, tile_size, off_tile, out):
    n = heights.shape[0]
    for k in range(xy.shape[0]):
        if not (np.isfinite(xy[k, 0]) and np.isfinite(xy[k, 1])):
            out[k] = np.nan  # a diverged state: no ground under it
            continue
        i, j = block_index(xy[k, 0], xy[k, 1], n, tile_size)
        out[k] = heights[i, j] if 0 <= i < n and 0 <= j < n else off_tile


VISUAL_BANDS = 5  # height bands of the illustration mesh's colours (lighter stands higher)


def tile_mesh(terrain, heights) -> tuple[str, str]:
    """(OBJ text, MTL text) of the whole tile as one mesh: every block's top, and one wall
    per step between neighbours (and down to the ground at the tile's edge), so no two faces
    overlap; its materials shade the tops in `VISUAL_BANDS` height bands."""
    n, c = terrain.blocks_per_side, block_centres(terrain)
    half = terrain.tile_size / n / 2
    ground, r = -terrain.height_range, terrain.height_range
    vertices, faces = [], {k: [] for k in range(VISUAL_BANDS)}

    def quad(corners, band):
        start = len(vertices) + 1
        vertices.extend(corners)
        faces[band].append((start, start + 1, start + 2, start + 3))

    h = np.asarray(heights, dtype=float)
    bands = np.clip(((h + r) / (2 * r) * VISUAL_BANDS).astype(int), 0, VISUAL_BANDS - 1)
    for i in range(n):
        for j in range(n):
            x0, x1, y0, y1, z = c[i] - half, c[i] + half, c[j] - half, c[j] + half, h[i, j]
            quad([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], bands[i, j])
            # Walls on this block's +x and +y edges (the neighbour's, or the ground's at the
            # tile's edge), facing the lower side; -x and -y edges at the tile's edge only.
            for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1)):
                ni, nj = i + di, j + dj
                inside = 0 <= ni < n and 0 <= nj < n
                if inside and (di < 0 or dj < 0):
                    continue  # drawn from the other block
                other = h[ni, nj] if inside else ground
                low, high = sorted((z, other))
                if high - low < 1e-9:
                    continue
                if di:
                    x = x1 if di > 0 else x0
                    wall = [(x, y0, low), (x, y1, low), (x, y1, high), (x, y0, high)]
                    if (z > other) != (di > 0):
                        wall.reverse()
                else:
                    y = y1 if dj > 0 else y0
                    wall = [(x0, y, low), (x0, y, high), (x1, y, high), (x1, y, low)]
                    if (z > other) != (dj > 0):
                        wall.reverse()
                quad(wall, 0)  # walls in the darkest band
    shade = np.array([0.55, 0.5, 0.45])
    mtl, obj = [], ["mtllib tile.mtl"]
    for k in range(VISUAL_BANDS):
        tone = np.clip(shade * (0.7 + 0.6 * k / max(VISUAL_BANDS - 1, 1)), 0, 1)
        mtl += [f"newmtl band{k}", "Kd {:.3f} {:.3f} {:.3f}".format(*tone), ""]
    obj += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in vertices]
    for k, quads in faces.items():
        if quads:
            obj.append(f"usemtl band{k}")
            obj += [f"f {a} {b} {c_} {d}" for a, b, c_, d in quads]
    return "\n".join(obj) + "\n", "\n".join(mtl)


def add_rough_terrain(plant, terrain, friction: CoulombFriction,
                      visual: bool = True) -> RoughTerrain:
    """Registers the tile's blocks on `plant`'s world body (before Finalize), heights from
    ``terrain.seed``: a collision `Box` per block, and with `visual` one illustration mesh of
    the whole tile (`tile_mesh`) — measured, 2304 separate block boxes kept a rough replay
    from rendering within 3 min in headless Chromium with software GL, where one mesh renders
    in seconds."""
    heights = block_heights(terrain, terrain.seed)
    n, c = terrain.blocks_per_side, block_centres(terrain)
    b = terrain.tile_size / n
    world = plant.world_body()
    ids = []
    for i in range(n):
        for j in range(n):
            h = heights[i, j]
            centre = block_centre_z(terrain)
            X = RigidTransform([c[i], c[j], centre])
            ids.append(plant.RegisterCollisionGeometry(world, X, _block_box(b, h, centre),
                                                       f"block_{i}_{j}", friction))
    if visual:
        obj, mtl = tile_mesh(terrain, heights)
        supporting = {"tile.mtl": MemoryFile(mtl, ".mtl", "tile.mtl")}
        mesh = Mesh(InMemoryMesh(mesh_file=MemoryFile(obj, ".obj", "tile.obj"),
                                 supporting_files=supporting))
        plant.RegisterVisualGeometry(world, RigidTransform(), mesh, "tile_visual",
                                     [0.55, 0.5, 0.45, 1.0])
    return RoughTerrain(terrain, plant.get_source_id(), ids, heights)


__all__ = ["RoughTerrain", "add_rough_terrain", "block_heights", "block_centres", "block_index",
           "tile_mesh", "max_height_near", "BLOCK_DEPTH", "block_centre_z"]


def add_ground(plant, scenario, visual: bool = True):
    """The scenario's ground with its friction; returns the `RoughTerrain` or None (flat).

    Flat: a large box, top face at z = 0 (a box rather than a HalfSpace: Drake warns that
    half-spaces cannot touch deformables). Rough (``terrain.kind``): the tile of blocks of
    `tqbot_drake.terrain`, heights from ``terrain.seed``, on the flat box lowered to the
    blocks' lowest possible top. `visual` false skips the blocks' illustration geometry
    (nothing draws them; learning envs).
    """
    friction = CoulombFriction(scenario.ground.static_friction, scenario.ground.dynamic_friction)
    size = scenario.ground.size
    rough = scenario.terrain.kind == "rough"
    top = -scenario.terrain.height_range if rough else 0.0
    X_WG = RigidTransform([0.0, 0.0, top - 0.5])
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, Box(size, size, 1.0), "ground",
                                    friction)
    plant.RegisterVisualGeometry(plant.world_body(), X_WG, Box(size, size, 1.0), "ground_visual",
                                 [0.85, 0.85, 0.8, 1.0])
    if not rough:
        return None
    return add_rough_terrain(plant, scenario.terrain, friction, visual)
