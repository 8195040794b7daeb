"""
The demo's map scenes: occupancy maps planned on like the circle scenes, over ROS or not.

* ``map_office``: the example map shipped with the package (``tools/data/office.yaml``, a
  map_server YAML and PGM read by :mod:`~apf_dwa_planner.tools.map_io`): rooms off a
  corridor, furniture, unknown space around; from a room in the east to one in the west.
* ``map_room_door``: :func:`~apf_dwa_planner.tools.maps.room_with_door`, a room whose door
  faces away from the start outside it, so that APF walks into the back wall.

Over ROS the map goes to the node as a ``nav_msgs/OccupancyGrid`` on ``map``; the node keeps
a map until the next one, so the demo plans the map scenes after the circle scenes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import example_map_path
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_io import MapFile
from apf_dwa_planner.tools.map_layer import MapLayer
from apf_dwa_planner.tools.maps import room_with_door
from apf_dwa_planner.tools.scenes import Scene

MapRule = Tuple[int, bool]
"""How map cells become obstacles: ``(occupied_threshold, unknown_is_obstacle)``."""

DEFAULT_RULE: MapRule = (DEFAULT_OCCUPIED_THRESHOLD, True)
"""The node's defaults."""


@dataclass(frozen=True)
class DemoMap:
    """
    A map scene of the demo.

    ``scene`` gives the start and the goal (no circles, no world bounds: the map bounds the
    world), ``map_file`` the OccupancyGrid values, resolution and origin sent to the node,
    ``source`` where the map comes from (for the printed summary).
    """

    scene: Scene
    map_file: MapFile
    source: str

    def prepared(self, rule: MapRule) -> PreparedMap:
        """Return the core's map with the node's rule, ready to plan on."""
        return PreparedMap(self.map_file.occupancy(*rule))

    def layer(self, rule: MapRule) -> MapLayer:
        """Return the map as the picture draws it."""
        return MapLayer.from_values(self.map_file.values, self.map_file.resolution,
                                    self.map_file.origin, *rule)

    def summary(self, rule: MapRule) -> str:
        """One line: the scene, the map and the rule."""
        unknown = ' and unknown cells' if rule[1] else ' (unknown cells free)'
        return (f'{self.scene.name}: {self.map_file.details()}; from {self.source}; '
                f'obstacles: values >= {rule[0]}{unknown}')


def _office() -> DemoMap:
    path = example_map_path()
    map_file = load_map(path)
    scene = Scene('map_office', 'The example office map (map_server YAML and PGM shipped with '
                  'the package): rooms off a corridor, furniture, unknown space around',
                  EXAMPLE_START, EXAMPLE_GOAL, (), world_bounds=())
    return DemoMap(scene, map_file, str(path))


def _room_door() -> DemoMap:
    drawn = room_with_door()
    map_file = MapFile(drawn.values, drawn.resolution, drawn.origin, 'room_door')
    scene = Scene('map_room_door', 'A room whose door faces away from the robot: APF walks '
                  'into the back wall, the escape takes it round to the door',
                  drawn.start, drawn.goal, (), world_bounds=())
    return DemoMap(scene, map_file, 'tools.maps.room_with_door()')


MAP_SCENES: Dict[str, Callable[[], DemoMap]] = {
    'map_office': _office,
    'map_room_door': _room_door,
}
"""The demo's map scenes by name, each built when it is used."""


def demo_map(name: str) -> Optional[DemoMap]:
    """Return the map scene of that name, None for another name."""
    build = MAP_SCENES.get(name)
    return None if build is None else build()
