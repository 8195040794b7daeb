"""
``make demo``'s exploration scene end to end: the planner process, the simulated robot, pictures.

``demo --scenes explore`` starts the node as its own process, drives the simulated robot to
the goal of the example office it has never seen (:mod:`apf_dwa_planner.tools.demo_explore`)
and writes ``explore.png`` and ``explore.gif``; ``--no-ros`` skips it with a line that says
why.
"""

import os
from pathlib import Path
import subprocess
import sys

from apf_dwa_planner.tools.demo import main
from matplotlib.image import imread

REPO = Path(__file__).resolve().parents[2]


def test_the_exploration_scene_drives_to_the_goal_and_draws_it(tmp_path):
    env = dict(os.environ, MPLBACKEND='Agg')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO), env.get('PYTHONPATH', '')])
    out = tmp_path / 'pictures'
    done = subprocess.run([sys.executable, '-m', 'apf_dwa_planner.tools.demo', '--scenes',
                           'explore', '--out', str(out)], capture_output=True, text=True,
                          timeout=400, cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    line = next(ln for ln in done.stdout.splitlines()
                if ln.startswith('[demo] explore: ARRIVED'))
    assert 'maps' in line and 'replans' in line and 'explore.png' in line
    image = imread(out / 'explore.png')
    assert min(image.shape[:2]) > 400 and image.std() > 0.05
    gif = out / 'explore.gif'
    assert gif.read_bytes()[:6] in (b'GIF87a', b'GIF89a')
    assert (out / 'planner_explore.log').read_text().count('replan') > 3


def test_without_ros_the_exploration_is_skipped_with_a_reason(tmp_path, capsys):
    assert main(['--no-ros', '--out', str(tmp_path), '--scenes', 'explore']) == 0
    assert 'explore: skipped (it needs ROS' in capsys.readouterr().out
    assert not (tmp_path / 'explore.png').exists()
