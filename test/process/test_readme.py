"""The README's promises: its client example runs, its commands and files exist."""

import ast
import re

from process_harness import ANSWER_TIMEOUT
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
    for path in re.findall(r'\]\(((?!http|#)[^)]+)\)', README):
        assert (REPO / path).exists(), path
    makefile = (REPO / 'Makefile').read_text(encoding='utf-8')
    for target in re.findall(r'`make (\w+)`', README):
        assert re.search(rf'^{target}:', makefile, re.M), target
    ci = (REPO / '.ci' / 'run').read_text(encoding='utf-8')
    assert re.search(r'^make test$', ci, re.M), 'CI must run the README test command'
