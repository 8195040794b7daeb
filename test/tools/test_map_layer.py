"""Pictures of map scenes: the grid under the paths, turned by the origin's yaw, walls kept."""

import math
from types import SimpleNamespace

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.map_io import MapFile
from apf_dwa_planner.tools.map_layer import as_layer
from apf_dwa_planner.tools.map_layer import FREE
from apf_dwa_planner.tools.map_layer import MapLayer
from apf_dwa_planner.tools.map_layer import OCCUPIED
from apf_dwa_planner.tools.map_layer import reduce_classes
from apf_dwa_planner.tools.map_layer import UNKNOWN
from apf_dwa_planner.tools.plotting import plot_scene
from apf_dwa_planner.tools.plotting import scene_figure
from apf_dwa_planner.tools.scenes import Scene
from matplotlib.image import AxesImage
from matplotlib.image import imread
import numpy as np
import pytest

ORIGIN = (2.0, 1.0, 0.7)


def legend_texts(figure):
    """Return the texts of the figure's legends."""
    return [t.get_text() for legend in figure.legends for t in legend.get_texts()]


def blocks_map():
    """Return a 6 x 4 m map at 0.1 m: an occupied block, an unknown block, the rest free."""
    values = np.zeros((40, 60), dtype=np.int8)
    values[5:15, 5:25] = 100          # map frame x 0.5..2.5, y 0.5..1.5
    values[25:35, 35:55] = -1         # map frame x 3.5..5.5, y 2.5..3.5
    return MapFile(values, 0.1, ORIGIN, 'blocks')


def world(point):
    """Return a map-frame point of :func:`blocks_map` in the world frame."""
    x, y, yaw = ORIGIN
    z = complex(*point) * complex(math.cos(yaw), math.sin(yaw)) + complex(x, y)
    return z.real, z.imag


def test_classes_follow_the_rule():
    """Values at or above the threshold are occupied, -1 unknown, the rest free."""
    layer = MapLayer.from_values([[-1, 0, 64, 65, 100]], 0.1, (0.0, 0.0, 0.0))
    assert layer.classes.tolist() == [[UNKNOWN, FREE, FREE, OCCUPIED, OCCUPIED]]
    assert MapLayer.from_values([[50]], 0.1, occupied_threshold=50).classes[0, 0] == OCCUPIED
    grid = blocks_map()
    assert as_layer(grid, 65, False).unknown_is_obstacle is False
    core = as_layer(grid.occupancy())
    assert set(np.unique(core.classes)) == {FREE, OCCUPIED}  # the core keeps no unknown
    assert core.origin == ORIGIN and core.resolution == 0.1
    assert as_layer(core) is core


def test_corners_turn_with_the_yaw():
    """The layer's corners are the core map's corners."""
    layer = as_layer(blocks_map())
    grid = OccupancyMap(np.zeros((40, 60), dtype=bool), 0.1, ORIGIN)
    expected = [grid.to_world(c) for c in (0j, 6 + 0j, 6 + 4j, 4j)]
    np.testing.assert_allclose(layer.corners(), [[c.real, c.imag] for c in expected])


def test_reduction_keeps_thin_walls():
    """A one-cell wall in a map too big to draw survives the reduction by blocks."""
    classes = np.zeros((3001, 50), dtype=np.uint8)
    classes[:, 17] = OCCUPIED
    classes[1500, :] = UNKNOWN
    reduced, block = reduce_classes(classes, limit=1000)
    assert block == 4 and reduced.shape == (751, 13)
    assert (reduced[:, 17 // 4] == OCCUPIED).all()
    assert reduced[1500 // 4, 0] == UNKNOWN and reduced[1500 // 4, 17 // 4] == OCCUPIED
    same, one = reduce_classes(classes[:100], limit=1000)
    assert one == 1 and same is not None and same.shape == (100, 50)


def test_grid_pixels_are_where_the_cells_are(tmp_path):
    """Occupied dark, unknown grey, free white at the cells' world places (yaw honoured)."""
    grid = blocks_map()
    start, goal = world((0.5, 3.0)), world((5.5, 0.5))
    scene = Scene('blocks', 'blocks', start, goal, (), world_bounds=())
    figure = scene_figure(scene, None, None, grid=grid)
    axes = figure.axes[0]
    assert any(isinstance(artist, AxesImage) for artist in axes.get_children())
    texts = legend_texts(figure)
    assert 'occupied cells' in texts and 'unknown cells (obstacles)' in texts
    figure.canvas.draw()
    pixels = np.asarray(figure.canvas.buffer_rgba())[..., :3] / 255.0
    height = pixels.shape[0]

    def colour(point):
        px, py = axes.transData.transform(world(point))
        return pixels[int(round(height - py)), int(round(px))]

    assert colour((1.5, 1.0)).max() < 0.3                       # occupied: dark
    assert np.allclose(colour((4.5, 3.0)), 0.62, atol=0.03)      # unknown: grey
    assert colour((4.5, 1.0)).min() > 0.95                       # free: white
    assert colour((1.5, 3.0)).min() > 0.95
    # Without the yaw the occupied block would lie elsewhere: the yaw is what placed it.
    x, y, _ = ORIGIN
    unturned = axes.transData.transform((x + 1.5, y + 1.0))
    assert pixels[int(round(height - unturned[1])), int(round(unturned[0]))].min() > 0.8
    xmin, xmax = axes.get_xlim()
    corners = as_layer(grid).corners()
    assert xmin <= corners[:, 0].min() and xmax >= corners[:, 0].max()


def test_unknown_free_is_lighter():
    """With unknown cells free the legend says so and they are drawn lighter."""
    grid = blocks_map()
    scene = Scene('blocks', '', world((0.5, 3.0)), world((5.5, 0.5)), (), world_bounds=())
    figure = scene_figure(scene, None, None, grid=as_layer(grid, 65, False))
    assert 'unknown cells (free)' in legend_texts(figure)


def test_map_plan_picture(tmp_path):
    """A plan on the room with a door: the grid, both paths, the escapes, a real PNG."""
    room = maps.room_with_door()
    grid = MapFile(room.values, room.resolution, room.origin, 'room')
    scene = Scene('room', 'door behind the robot', room.start, room.goal, (),
                  world_bounds=())
    prepared = grid.occupancy()
    classic = plan(room.start, room.goal, (), PlannerConfig(), 'classic', grid=prepared)
    improved = plan(room.start, room.goal, (), PlannerConfig(), 'improved', grid=prepared)
    assert improved.success and improved.escapes
    figure = scene_figure(scene, classic, improved, grid=grid)
    texts = legend_texts(figure)
    assert any(t.startswith('escape (') for t in texts)
    assert any(t.startswith('local minima: ') for t in texts)
    assert any(t.startswith('shortened, taut: ') for t in texts)
    assert 'classic APF: NO_VALID_PATH' in texts
    written = plot_scene(scene, classic, improved, tmp_path / 'room.png', grid=grid)
    image = imread(written)[..., :3]
    assert min(image.shape[:2]) > 300
    assert (image.max(axis=2) < 0.3).mean() > 0.01      # the walls


def test_escapes_of_other_kinds_are_drawn():
    """Escapes without a hit point or with another route draw; bad indices are skipped."""
    room = maps.room_with_door()
    result = plan(room.start, room.goal, (), PlannerConfig(), 'improved',
                  grid=MapFile(room.values, room.resolution).occupancy())
    assert result.success
    odd = SimpleNamespace(point=tuple(result.raw_path[3]), start_index=3, end_index=40,
                          escaped=True, route='navigation')                   # no hit_index
    stray = SimpleNamespace(point=tuple(result.raw_path[5]), start_index=5, end_index=9,
                            escaped=False, hit_index=10 ** 6, route='some_new_route')
    boundary = SimpleNamespace(point=tuple(result.raw_path[1]), start_index=1, end_index=8,
                               escaped=True, hit_index=4)                     # no route
    fake = type(result)(**{**{f: getattr(result, f) for f in result.__dataclass_fields__},
                           'escapes': (odd, stray, boundary)})
    scene = Scene('room', '', room.start, room.goal, (), world_bounds=())
    texts = legend_texts(scene_figure(scene, None, fake, grid=MapFile(room.values, 0.05)))
    assert 'escape (navigation function)' in texts
    assert 'escape (some_new_route)' in texts
    assert 'escape (boundary following)' in texts
    assert 'hit points (boundary met)' in texts
    assert 'local minima: 3, escaped: 2' in texts


@pytest.mark.parametrize('kind', ['map_file', 'occupancy', 'layer'])
def test_plot_scene_takes_every_map_kind(tmp_path, kind):
    """plot_scene takes a MapFile, a core OccupancyMap or a MapLayer."""
    grid = blocks_map()
    given = {'map_file': grid, 'occupancy': grid.occupancy(), 'layer': as_layer(grid)}[kind]
    scene = Scene('blocks', '', world((0.5, 3.0)), world((5.5, 0.5)), (), world_bounds=())
    assert plot_scene(scene, None, None, tmp_path / f'{kind}.png', grid=given).is_file()
