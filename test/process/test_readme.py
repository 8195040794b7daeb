"""The README's promises: its client example runs, its commands and files exist."""

import ast
import math
from pathlib import Path
import re
import shlex
import signal
import sys

from apf_dwa_planner.ros.client import PlannerProcess as ChildProcess
from process_harness import ANSWER_TIMEOUT
from process_harness import EXIT_TIMEOUT
from process_harness import other_domain
from process_harness import PlannerProcess
from process_harness import run_client
from process_harness import STARTUP_TIMEOUT
from ros_harness import PARAMS_FILE
from ros_harness import REPO

README = (REPO / 'README.md').read_text(encoding='utf-8')


def readme_example():
    """Return the Python code between the README's example markers."""
    match = re.search(r'<!-- example:begin -->\n```python\n(.*?)```\n<!-- example:end -->',
                      README, re.S)
    assert match, 'README.md lost its example markers'
    return match.group(1)


def test_readme_client_example_plans_around_the_obstacle(tmp_path, ros_domain_id):
    """The 'Driving it from your own node' example gets a plan from a real planner process."""
    script = tmp_path / 'example.py'
    script.write_text(readme_example(), encoding='utf-8')
    # A domain of its own, apart from the in-process tests of this run.
    domain = other_domain(ros_domain_id)
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        example = run_client(script, domain, STARTUP_TIMEOUT + ANSWER_TIMEOUT)
        code, text = proc.finish()
    assert example.returncode == 0, example.stdout + example.stderr
    first, second = example.stdout.splitlines()[:2]
    assert first.startswith('SUCCESS reached the goal (6.000, 0.000)'), example.stdout
    points = ast.literal_eval(second)  # the printed list of (x, y) tuples
    assert points[0] == (0.0, 0.0) and points[-1] == (6.0, 0.0)
    # The path went around the rock at (3, 0) with radius 0.5 m, so it left the x axis.
    assert max(abs(y) for _, y in points) > 0.5, points
    assert code == 0 and 'Traceback' not in text


def test_readme_names_files_and_commands_that_exist():
    """Every repository path and make target the README names is there."""
    for link in re.findall(r'\]\(((?!http|#)[^)]+)\)', README):
        path, _, anchor = link.partition('#')
        assert (REPO / path).exists(), path
        if anchor:                                   # a heading of that page, as GitHub slugs it
            headings = re.findall(r'^#+ (.*)$', (REPO / path).read_text(encoding='utf-8'), re.M)
            slugs = {re.sub(r'[^a-z0-9 _-]', '', h.lower()).replace(' ', '-') for h in headings}
            assert anchor in slugs, link
    makefile = (REPO / 'Makefile').read_text(encoding='utf-8')
    for target in re.findall(r'`make (\w+)`', README):
        assert re.search(rf'^{target}:', makefile, re.M), target
    ci = (REPO / '.ci' / 'run').read_text(encoding='utf-8')
    assert re.search(r'^make test$', ci, re.M), 'CI must run the README test command'


def robot_section():
    """Return the README's robot commands (bash lines) and its robot.py, between markers."""
    match = re.search(r'<!-- robot:begin -->\n```bash\n(.*?)```\n\n```python\n(.*?)```\n'
                      r'<!-- robot:end -->', README, re.S)
    assert match, 'README.md lost its robot markers'
    commands = [shlex.split(line.split('#')[0]) for line in match.group(1).splitlines()]
    return [c for c in commands if c], match.group(2)


def test_readme_robot_commands_plan_on_the_example_office(tmp_path, ros_domain_id):
    """The README's map publisher, planner and robot.py, run as they stand."""
    commands, robot = robot_section()
    by_program = {c[0]: c[1:] for c in commands}
    publisher_args = [a for a in by_program['.venv/bin/map_publisher'] if a != '&']
    planner_args = [a for a in by_program['.venv/bin/planner'] if a != '&']
    assert by_program['.venv/bin/python'] == ['robot.py']
    assert by_program['kill'] == ['%1', '%2']
    assert planner_args[0] == '--ros-args'
    ros_args = [str(REPO / a) if a == 'config/planner.yaml' else a for a in planner_args[1:]]
    script = tmp_path / 'robot.py'
    script.write_text(robot, encoding='utf-8')
    domain = other_domain(ros_domain_id)
    executable = Path(sys.executable).with_name('map_publisher')
    with ChildProcess(domain=domain, workdir=tmp_path,
                      command=[str(executable), *publisher_args]) as publisher, \
            PlannerProcess(tmp_path, domain, *ros_args) as planner:
        run = run_client(script, domain, STARTUP_TIMEOUT + 3 * ANSWER_TIMEOUT)
        planner_code, planner_text = planner.finish(signal.SIGTERM)
        publisher_code, publisher_text = publisher.stop(signal.SIGTERM, EXIT_TIMEOUT)
    assert run.returncode == 0, run.stdout + run.stderr
    result, length, unit, poses, word = run.stdout.split()
    assert result == 'SUCCESS' and unit == 'm,' and word == 'poses', run.stdout
    assert float(length) > math.dist((28.6, 15.7), (12.1, 18.8)) and int(poses) >= 3
    assert planner_code == 0 and 'Traceback' not in planner_text, planner_text
    assert publisher_code == 0 and 'Traceback' not in publisher_text, publisher_text
