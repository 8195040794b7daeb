"""
Build the package with colcon and start ``planner`` and ``map_publisher`` as ``ros2 run`` would.

The repository is copied into a temporary workspace (so the build leaves nothing in the source
tree), built with PyPI's colcon without ``--symlink-install``, and the installed tree is checked
file by file (executables, config, notes, maps, the launch file and the RViz config). Then the
executable is located through the ament index, as ``ros2 run apf_dwa_planner planner`` does,
and started with the installed parameter file in the environment that ``source
install/setup.bash`` would give (set here directly, no shell). A probe node waits until the
planner answers on its parameter service, checks that the parameters from the file arrived,
and stops it with SIGINT, as Ctrl-C would. ``map_publisher``, found the same way, publishes
the installed example map (``share/apf_dwa_planner/maps/office.yaml``) to a probe and stops
on SIGINT.
"""

import math
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time

from ament_index_python.packages import get_package_prefix
from ament_index_python.packages import get_package_share_directory
from apf_dwa_planner.ros.client import PlannerProcess
from apf_dwa_planner.ros.qos import MAP_QOS
from nav_msgs.msg import OccupancyGrid
import pytest
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import ListParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import parameter_value_to_python
import yaml

PACKAGE = 'apf_dwa_planner'
NODE_NAME = 'apf_dwa_planner'
EXECUTABLES = ('planner', 'apf-dwa-plan', 'demo', 'map_publisher')
REPO = Path(__file__).resolve().parents[2]

BUILD_TIMEOUT = 240.0  # s, colcon build of this one package (a few seconds normally)
STARTUP_TIMEOUT = 20.0  # s, from start until the planner answers its parameter service
CALL_TIMEOUT = 5.0  # s, one service call, retried until STARTUP_TIMEOUT
SHUTDOWN_TIMEOUT = 10.0  # s, from SIGINT until the process has exited

# Folders that are no source: VCS data, virtual environments, colcon and tool output, caches.
_SKIP_NAMES = {'build', 'install', 'log', 'out', '__pycache__'}
_SKIP_MARKERS = ('COLCON_IGNORE', 'AMENT_IGNORE', 'pyvenv.cfg')


def _ignore_non_source(directory, names):
    """Return the entries of ``directory`` that the workspace copy leaves out."""
    skipped = []
    for name in names:
        path = Path(directory) / name
        if name.startswith('.') or name.endswith('.egg-info'):
            skipped.append(name)
        elif path.is_dir() and (
                name in _SKIP_NAMES
                or any((path / marker).exists() for marker in _SKIP_MARKERS)):
            skipped.append(name)
    return skipped


def _colcon_executable():
    """Return the colcon command installed beside this interpreter, or the one on PATH."""
    beside = Path(sys.executable).with_name('colcon')
    if beside.exists():
        return str(beside)
    found = shutil.which('colcon')
    assert found, 'colcon is not installed (make venv installs colcon-common-extensions)'
    return found


def _ros_parameters(params_file):
    """
    Read the parameters meant for the planner node from a ``--params-file`` YAML file.

    Parameters
    ----------
    params_file : pathlib.Path
        ROS 2 parameter file (``<node name or /**>: {ros__parameters: {...}}``).

    Returns
    -------
    dict
        Parameter name (nested keys joined with '.') to its value as YAML gives it.

    """
    with open(params_file, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    assert isinstance(document, dict), f'{params_file} holds no mapping'
    parameters = {}

    def flatten(prefix, mapping):
        for key, value in mapping.items():
            name = f'{prefix}{key}'
            if isinstance(value, dict):
                flatten(name + '.', value)
            else:
                parameters[name] = value

    for key in (NODE_NAME, '/' + NODE_NAME, '/**'):
        section = document.get(key)
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            flatten('', section['ros__parameters'])
    return parameters


def _same_value(actual, expected):
    """Tell whether a parameter value read from the node equals the value in the YAML file."""
    if isinstance(expected, list):
        return (isinstance(actual, list) and len(actual) == len(expected)
                and all(_same_value(a, e) for a, e in zip(actual, expected)))
    if isinstance(expected, bool) or isinstance(actual, bool):
        return actual is expected
    if isinstance(expected, float) and isinstance(actual, float):
        return actual == expected or (math.isnan(actual) and math.isnan(expected))
    return actual == expected


def _read(path):
    """Return the text of a log file written by the child process."""
    return path.read_text(encoding='utf-8', errors='replace')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build a copy of the repository with colcon; return the workspace folder."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(REPO, ws / 'src' / PACKAGE, ignore=_ignore_non_source)
    env = dict(os.environ, COLCON_HOME=str(ws / 'colcon_home'))
    env.pop('AMENT_PREFIX_PATH', None)
    command = [
        _colcon_executable(), '--log-base', str(ws / 'log'), 'build',
        '--base-paths', str(ws / 'src'),
        '--build-base', str(ws / 'build'),
        '--install-base', str(ws / 'install'),
        '--event-handlers', 'console_cohesion+',
    ]
    done = subprocess.run(
        command, cwd=ws, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, timeout=BUILD_TIMEOUT, check=False)
    assert done.returncode == 0, f'colcon build failed:\n{done.stdout}'
    assert f'Finished <<< {PACKAGE}' in done.stdout, done.stdout
    return ws


def test_colcon_install_layout(workspace):
    """The install tree holds what ``ros2 run``, ``ros2 pkg`` and ``--params-file`` use."""
    prefix = workspace / 'install' / PACKAGE
    lib = prefix / 'lib' / PACKAGE
    for name in EXECUTABLES:
        script = lib / name
        assert script.is_file(), f'{script} missing; installed: {sorted(os.listdir(lib))}'
        assert os.access(script, os.X_OK), f'{script} is not executable'
    share = prefix / 'share'
    marker = share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file(), f'ament index marker {marker} missing'
    for path in (share / PACKAGE / 'package.xml', share / PACKAGE / 'config' / 'planner.yaml'):
        assert path.is_file(), f'{path} was not installed'
    for folder in ('config', 'apf_dwa_msgs_notes', 'launch', 'rviz'):
        source = sorted(p.name for p in (REPO / folder).iterdir() if p.is_file())
        assert source, f'{folder}/ holds no file in the source tree'
        installed = share / PACKAGE / folder
        assert installed.is_dir(), f'{installed} missing'
        assert sorted(p.name for p in installed.iterdir()) == source
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}'
    assert (site / 'site-packages' / PACKAGE / '__init__.py').is_file()
    # The example map: in the package (apf-dwa-plan --map example) and in share/ (map_server).
    maps = sorted(p.name for p in (REPO / PACKAGE / 'tools' / 'data').iterdir())
    assert maps == ['office.pgm', 'office.yaml']
    for folder in (site / 'site-packages' / PACKAGE / 'tools' / 'data', share / PACKAGE / 'maps'):
        assert sorted(p.name for p in folder.iterdir()) == maps, f'{folder} lacks the map'


def _site_packages(prefix):
    """Return the install prefix's site-packages folder."""
    return (prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}'
            / 'site-packages')


def _ros2_run_executable(prefix, name, monkeypatch):
    """
    Find an executable as ``ros2 run apf_dwa_planner <name>`` does.

    The prefix comes from the ament index (``AMENT_PREFIX_PATH`` set to ``prefix`` alone),
    then the executable file of that name in ``<prefix>/lib/<package>``.
    """
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    found_prefix = Path(get_package_prefix(PACKAGE))
    assert found_prefix == prefix
    assert Path(get_package_share_directory(PACKAGE)) == prefix / 'share' / PACKAGE
    candidates = [
        path for path in (found_prefix / 'lib' / PACKAGE).iterdir()
        if path.is_file() and os.access(path, os.X_OK)]
    matches = [path for path in candidates if path.name == name]
    assert len(matches) == 1, f'executables found: {sorted(p.name for p in candidates)}'
    return matches[0]


def _sourced_env(prefix):
    """Return what ``source install/setup.bash`` changes in the environment, without a shell."""
    def prepend(first, variable):
        rest = os.environ.get(variable, '').split(os.pathsep)
        return os.pathsep.join([first] + [p for p in rest if p and p != first])

    return {'AMENT_PREFIX_PATH': prepend(str(prefix), 'AMENT_PREFIX_PATH'),
            'PYTHONPATH': prepend(str(_site_packages(prefix)), 'PYTHONPATH')}


def test_ros2_run_planner_with_params_file(workspace, tmp_path, monkeypatch):
    """``planner`` found through the ament index starts, loads the YAML and stops on SIGINT."""
    prefix = workspace / 'install' / PACKAGE
    site = _site_packages(prefix)
    params_file = prefix / 'share' / PACKAGE / 'config' / 'planner.yaml'
    assert params_file.is_file(), f'{params_file} was not installed'
    expected = _ros_parameters(params_file)
    assert expected, f'{params_file} sets no parameter of {NODE_NAME}'

    executable = _ros2_run_executable(prefix, 'planner', monkeypatch)
    domain_id = random.randint(1, 101)
    env = dict(os.environ, **_sourced_env(prefix), ROS_DOMAIN_ID=str(domain_id),
               PYTHONUNBUFFERED='1')

    # The installed copy, not the source tree, is what runs.
    where = subprocess.run(
        [sys.executable, '-c', 'import apf_dwa_planner.ros.node as m; print(m.__file__)'],
        cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=60, check=False)
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()).resolve().is_relative_to(site.resolve()), where.stdout

    stdout_path = tmp_path / 'planner.stdout'
    stderr_path = tmp_path / 'planner.stderr'
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = rclpy.create_node('layout_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        with open(stdout_path, 'w') as out, open(stderr_path, 'w') as err:
            process = subprocess.Popen(
                [str(executable), '--ros-args', '--params-file', str(params_file)],
                cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=err)
        try:
            values, declared = _wait_for_parameters(
                probe, executor, process, list(expected), stderr_path)
            missing = sorted(set(expected) - set(declared))
            assert not missing, f'{NODE_NAME} does not declare {missing} from {params_file}'
            differing = {
                name: (value, expected[name]) for name, value in zip(expected, values)
                if not _same_value(value, expected[name])}
            assert not differing, f'node value vs. file value: {differing}'

            process.send_signal(signal.SIGINT)
            returncode = process.wait(timeout=SHUTDOWN_TIMEOUT)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait(timeout=SHUTDOWN_TIMEOUT)
        stderr = _read(stderr_path)
        stdout = _read(stdout_path)
        assert returncode == 0, f'exit code {returncode} after SIGINT\n{stderr}\n{stdout}'
        assert 'Traceback' not in stderr + stdout, stderr + stdout
    finally:
        rclpy.shutdown(context=context)


def test_ros2_run_map_publisher_with_the_installed_map(workspace, tmp_path, monkeypatch):
    """``map_publisher`` found as ``ros2 run`` finds it latches the installed office map."""
    prefix = workspace / 'install' / PACKAGE
    executable = _ros2_run_executable(prefix, 'map_publisher', monkeypatch)
    office = prefix / 'share' / PACKAGE / 'maps' / 'office.yaml'
    domain_id = random.randint(1, 101)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = rclpy.create_node('layout_map_probe', context=context)
        got = []
        probe.create_subscription(OccupancyGrid, 'map', got.append, MAP_QOS)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        with PlannerProcess('-p', f'yaml_filename:={office}', domain=domain_id,
                            workdir=tmp_path, command=[str(executable)],
                            env=_sourced_env(prefix)) as process:
            deadline = time.monotonic() + STARTUP_TIMEOUT
            while not got and process.poll() is None and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            returncode, output = process.stop(signal.SIGINT, SHUTDOWN_TIMEOUT)
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)
    assert got, f'no map from {executable} within {STARTUP_TIMEOUT} s:\n{output}'
    assert returncode == 0 and 'Traceback' not in output, output
    assert f'from {office} on /map' in output, output
    msg = got[0]
    assert msg.header.frame_id == 'map' and (msg.info.width, msg.info.height) == (640, 440)


def _wait_for_parameters(probe, executor, process, names, stderr_path):
    """
    Wait until the planner node answers on its parameter services; read ``names``.

    Parameters
    ----------
    probe : rclpy.node.Node
        Test node on the planner's domain.
    executor : rclpy.executors.Executor
        Executor that spins ``probe``.
    process : subprocess.Popen
        The planner process; it must keep running meanwhile.
    names : list of str
        Parameters to read.
    stderr_path : pathlib.Path
        Where the process writes its standard error (shown when it fails).

    Returns
    -------
    tuple of (list, list of str)
        The values of ``names`` as Python values (empty when one of them is not declared) and
        the names of all parameters that the node declares.

    """
    deadline = time.monotonic() + STARTUP_TIMEOUT
    get_client = probe.create_client(GetParameters, f'/{NODE_NAME}/get_parameters')
    list_client = probe.create_client(ListParameters, f'/{NODE_NAME}/list_parameters')

    def check_alive():
        code = process.poll()
        assert code is None, f'planner exited with {code} during start:\n{_read(stderr_path)}'
        assert time.monotonic() < deadline, (
            f'{NODE_NAME} did not answer within {STARTUP_TIMEOUT} s; nodes seen: '
            f'{probe.get_node_names()}\n{_read(stderr_path)}')

    while not (NODE_NAME in probe.get_node_names() and get_client.service_is_ready()
               and list_client.service_is_ready()):
        check_alive()
        executor.spin_once(timeout_sec=0.1)

    def call(client, request):
        while True:
            future = client.call_async(request)
            call_deadline = time.monotonic() + CALL_TIMEOUT
            while not future.done() and time.monotonic() < call_deadline:
                check_alive()
                executor.spin_once(timeout_sec=0.1)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            check_alive()

    listed = call(list_client, ListParameters.Request())
    declared = list(listed.result.names)
    answer = call(get_client, GetParameters.Request(names=names))
    values = [parameter_value_to_python(value) for value in answer.values]
    return values, declared
