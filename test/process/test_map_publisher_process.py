"""
The ``map_publisher`` executable as a process, giving the real planner process its map.

Without a system ROS there is no map_server: a venv user runs ``map_publisher --map example``
(or their own YAML) beside ``planner``. Here both run as child processes in a ROS domain of
their own and a probe (the project's client) drives the planner: the map reaches it (the
``map`` field of ``planning_status``), a plan on the office succeeds, and SIGINT or SIGTERM
end the publisher with exit code 0. A bad YAML (a missing file, a missing key, a broken
image) ends it at once with exactly one error line and exit code 2. The executable is the
console script beside this interpreter (``make venv`` links it there, as ``SCRIPTS`` says);
``test/process/test_layout.py`` runs the one colcon installs, found as ``ros2 run`` finds it.
"""

from pathlib import Path
import signal
import sys

from apf_dwa_planner.ros.client import PlannerProcess as ChildProcess
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_save import save_map
from map_harness import assert_path_clear_of_map
from nav_msgs.msg import OccupancyGrid
import numpy as np
from process_harness import ANSWER_TIMEOUT
from process_harness import assert_one_error_line
from process_harness import EXIT_TIMEOUT
from process_harness import other_domain
from process_harness import PlannerProcess
from process_harness import probe_in
from process_harness import STARTUP_TIMEOUT
from process_harness import watch
import pytest
from ros_harness import PARAMS_FILE

EXECUTABLE = Path(sys.executable).with_name('map_publisher')
OFFICE = '640 x 440 cells at 0.05 m'  # the example office as the planner's status names it

domain = pytest.fixture(scope='module', name='domain')(other_domain)
probe = pytest.fixture(name='probe')(probe_in)


def map_publisher(tmp_path, domain, *args):
    """Start ``map_publisher`` with ``args`` (``--map ...``, ``--ros-args ...``)."""
    assert EXECUTABLE.is_file(), f'{EXECUTABLE} is missing: make venv installs it'
    split = args.index('--ros-args') if '--ros-args' in args else len(args)
    return ChildProcess(*args[split + 1:], domain=domain, workdir=tmp_path,
                        command=[str(EXECUTABLE), *args[:split]])


def stop(proc, signum):
    """Stop a child with ``signum``; check exit code 0 and no traceback; return the output."""
    code, text = proc.stop(signum, EXIT_TIMEOUT)
    assert code == 0, text
    assert 'Traceback' not in text, text
    return text


def test_the_planner_plans_on_the_example_office_from_map_publisher(tmp_path, domain, probe):
    start = ('-p', f'start:=[{EXAMPLE_START[0]}, {EXAMPLE_START[1]}]')
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE), *start) as proc, \
            map_publisher(tmp_path, domain, '--map', 'example') as publisher:
        assert publisher.wait_for_output('publishing map office', STARTUP_TIMEOUT), \
            publisher.output()
        watch(probe, proc)
        stamp = probe.send_goal(*EXAMPLE_GOAL)
        # The goal may overtake the map; the planner then replans with the goal's stamp.
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT,
                                       lambda a: a.values['map'] == OFFICE)
        assert answer.status == 'SUCCESS', answer.message
        grid = load_map('example').occupancy()
        for path in (answer.raw, answer.optimized):
            assert_path_clear_of_map(path, EXAMPLE_START, EXAMPLE_GOAL, grid)
        text = stop(publisher, signal.SIGINT)
        proc.interrupt()
    assert '/map' in text and "frame 'map'" in text, text


def test_map_publisher_started_with_sigint_ignored_still_stops_on_sigint(tmp_path, domain):
    # As the planner (test_node_process.py): a background job starts with SIGINT ignored.
    ignore = ('import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); '
              'os.execvp(sys.argv[1], sys.argv[1:])')
    with ChildProcess(domain=domain, workdir=tmp_path,
                      command=[sys.executable, '-c', ignore, str(EXECUTABLE), '--map',
                               'example']) as publisher:
        assert publisher.wait_for_output('publishing map office', STARTUP_TIMEOUT), \
            publisher.output()
        stop(publisher, signal.SIGINT)


def test_own_map_by_parameters_in_another_frame_and_topic_ends_on_sigterm(tmp_path, domain,
                                                                          probe):
    """map_server's parameter names (yaml_filename, frame_id) and a remapped topic."""
    room = maps.room_with_door()
    path = tmp_path / 'room.yaml'
    save_map(path, room.values, resolution=room.resolution, origin=room.origin)
    got = []
    probe.node.create_subscription(OccupancyGrid, 'robot1/map', got.append, MAP_QOS)
    with map_publisher(tmp_path, domain, '--ros-args', '-p', f'yaml_filename:={path}',
                       '-p', 'frame_id:=odom', '-r', 'map:=robot1/map') as publisher:
        probe.process = publisher
        probe.spin_until(lambda: got, STARTUP_TIMEOUT, 'the map on robot1/map')
        stop(publisher, signal.SIGTERM)
    msg = got[0]
    assert msg.header.frame_id == 'odom'
    assert (msg.info.width, msg.info.height) == (240, 200)
    np.testing.assert_array_equal(np.asarray(msg.data, dtype=np.int8).reshape(200, 240),
                                  load_map(path).values)


def broken_image(folder):
    """Write a map YAML whose PGM ends in the middle of its pixels; return the YAML."""
    (folder / 'broken.pgm').write_bytes(b'P5\n40 30\n255\n' + bytes(100))
    yaml_file = folder / 'broken.yaml'
    yaml_file.write_text('image: broken.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n'
                         'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return yaml_file


def missing_key(folder):
    """Write a map YAML without ``resolution``; return it."""
    yaml_file = folder / 'no_resolution.yaml'
    yaml_file.write_text('image: office.pgm\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n'
                         'occupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return yaml_file


@pytest.mark.parametrize('make, words', [
    (lambda folder: folder / 'absent.yaml', ['absent.yaml', 'cannot read']),
    (missing_key, ['no_resolution.yaml', 'resolution']),
    (broken_image, []),
])
def test_a_bad_yaml_gives_one_error_line_and_exit_code_2(tmp_path, domain, make, words):
    yaml_file = make(tmp_path)
    with map_publisher(tmp_path, domain, '--map', str(yaml_file)) as publisher:
        code = publisher.wait(EXIT_TIMEOUT)
        text = publisher.output()
    assert code == 2, text
    assert_one_error_line(text, ['cannot publish a map', *words])
