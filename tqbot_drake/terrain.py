"""Rough ground (SPEC §5): a square tile of anchored box blocks with seeded random heights.

Drake 1.51 has no heightfield shape (drake#16809), so a tile of ``n × n`` square blocks is
``n²`` anchored `Box` collision geometries registered on the world body. Anchored geometries
live in their own broad-phase tree and anchored–anchored pairs are never tested, so the blocks
cost little beyond the robot's own queries.

New terrain needs no new diagram: `RoughTerrain.set_heights(scene_graph, context, tile,
heights)` moves a tile's blocks through `SceneGraph.ChangeShape(context, ...)` (proximity role
only; what Meshcat drew at build time is unchanged). What it costs, measured here (one run
each): one call grows with the number of anchored geometries (120 µs per block with 144 blocks,
900 µs with 2304), so redrawing a 48 × 48 tile takes about 2 s. The learning envs therefore
start each episode at a random place and heading on their tile and redraw the tile every few
episodes (`tqbot_drake.rl.env`).

``terrain.pool_size`` lays several tiles side by side along x (tile k centred at
`RoughTerrain.tile_centre`). Their cost grows faster than the block count — the plant filters
collisions between every pair of geometries on the world body — so keep it small: building
one tile's plant took 2.6 s, two tiles' 60 s, and a context of two tiles 14 s (measured).

Block tops are at z = h with h uniform in ``[-height_range, height_range]``, a pure function of
the tile's seed (`block_heights`); tile k of the pool has seed ``terrain.seed + k``. The flat
ground under and around the tiles sits at ``-height_range``, so a block never hides below it.
"""

import dataclasses

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction

BLOCK_DEPTH = 0.5  # [m] each block's height below its top face (any value deeper than 2·range)
_SEED_SALT = 0x7E44A1  # separates terrain random streams from other uses of the same seed


def block_heights(terrain, seed) -> np.ndarray:
    """(n, n) block top heights [m] of the terrain drawn with `seed` (an int or a tuple of
    ints); row i is x, column j y."""
    n = terrain.blocks_per_side
    key = [int(k) for k in (seed if isinstance(seed, (tuple, list)) else (seed,))]
    rng = np.random.default_rng([*key, _SEED_SALT])
    return rng.uniform(-terrain.height_range, terrain.height_range, (n, n))


@dataclasses.dataclass
class RoughTerrain:
    """The blocks of one tile in a plant: what `set_heights` and `height_at` need."""

    terrain: object  # the scenario's `Terrain` block
    source_id: object
    geometry_ids: list  # per tile, n² ids, row-major (x index, then y index)
    heights: list  # per tile, (n, n) block top heights [m] as in the Context

    @property
    def block_size(self) -> float:
        return self.terrain.tile_size / self.terrain.blocks_per_side

    @property
    def pool_size(self) -> int:
        return len(self.heights)

    def tile_centre(self, tile: int) -> np.ndarray:
        """(x, y) [m] of tile `tile`'s centre; the pool is centred on the origin."""
        return np.array([(tile - (self.pool_size - 1) / 2) * self.terrain.tile_size, 0.0])

    def centres(self, tile: int = 0):
        """Block centre coordinates (x (n,), y (n,)) [m] of a tile."""
        n, b = self.terrain.blocks_per_side, self.block_size
        local = (np.arange(n) - (n - 1) / 2) * b
        x0, y0 = self.tile_centre(tile)
        return local + x0, local + y0

    def set_heights(self, scene_graph, root_context, tile: int, heights) -> None:
        """Moves tile `tile`'s blocks to `heights` ((n, n) [m]) in this Context only (about
        0.4 µs per anchored geometry per block: see the module docstring)."""
        heights = np.asarray(heights, dtype=float)
        n = self.terrain.blocks_per_side
        if heights.shape != (n, n) or not np.all(np.isfinite(heights)):
            raise ValueError(f"terrain heights must be a finite ({n}, {n}) array, "
                             f"got shape {heights.shape}")
        context = scene_graph.GetMyMutableContextFromRoot(root_context)
        b = self.block_size
        box = Box(b, b, BLOCK_DEPTH)
        cx, cy = self.centres(tile)
        for k, geometry_id in enumerate(self.geometry_ids[tile]):
            i, j = divmod(k, n)
            scene_graph.ChangeShape(context, self.source_id, geometry_id, box, RigidTransform(
                [cx[i], cy[j], heights[i, j] - BLOCK_DEPTH / 2]))
        self.heights[tile] = heights

    def max_height_near(self, xy, half_width: float) -> float:
        """[m] The highest ground within the square of `half_width` around a point."""
        offsets = np.linspace(-half_width, half_width, int(2 * half_width / self.block_size) + 2)
        grid = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(-1, 2) + np.asarray(xy)
        return float(np.max(self.height_at(grid)))

    def height_at(self, xy) -> np.ndarray:
        """Ground height [m] under points xy ((..., 2)); off the tiles, the flat ground's."""
        xy = np.asarray(xy, dtype=float)
        n, b = self.terrain.blocks_per_side, self.block_size
        out = np.full(xy.shape[:-1], -self.terrain.height_range)
        for tile, heights in enumerate(self.heights):
            local = (xy - self.tile_centre(tile)) / b + n / 2
            index = np.floor(local).astype(int)
            inside = np.all((index >= 0) & (index < n), axis=-1)
            index = np.clip(index, 0, n - 1)
            out = np.where(inside, heights[index[..., 0], index[..., 1]], out)
        return out


def tile_seeds(terrain) -> list[int]:
    """The seeds of the pool's tiles: ``terrain.seed + k``."""
    return [terrain.seed + k for k in range(terrain.pool_size)]


def add_rough_terrain(plant, terrain, friction: CoulombFriction,
                      visual: bool = True) -> RoughTerrain:
    """Registers the pool's blocks on `plant`'s world body (before Finalize), heights from the
    tile seeds. With `visual` each block also gets an illustration box (for Meshcat)."""
    result = RoughTerrain(terrain, plant.get_source_id(), [],
                          [block_heights(terrain, seed) for seed in tile_seeds(terrain)])
    b, n = result.block_size, terrain.blocks_per_side
    world = plant.world_body()
    shade = np.array([0.55, 0.5, 0.45])
    for tile, heights in enumerate(result.heights):
        cx, cy = result.centres(tile)
        ids = []
        for i in range(n):
            for j in range(n):
                h = heights[i, j]
                X = RigidTransform([cx[i], cy[j], h - BLOCK_DEPTH / 2])
                name = f"block_{tile}_{i}_{j}"
                ids.append(plant.RegisterCollisionGeometry(world, X, Box(b, b, BLOCK_DEPTH),
                                                           name, friction))
                if visual:
                    tone = 0.8 + 2.0 * h  # lighter blocks stand higher
                    plant.RegisterVisualGeometry(world, X, Box(b, b, BLOCK_DEPTH),
                                                 f"{name}_visual",
                                                 [*np.clip(shade * tone, 0, 1), 1.0])
        result.geometry_ids.append(ids)
    return result


__all__ = ["RoughTerrain", "add_rough_terrain", "block_heights", "tile_seeds", "BLOCK_DEPTH"]
