"""
Tests of the taut pull on chains of discs (a map's cells): apf_dwa_planner.core.taut.

The scene is one from the map bench (a 15 x 12 maze of 0.04 m cells): the seed polyline
that the farthest pass made and the discs of the boundary cells round it, stored in
``data/taut_chain_maze.npz``. Its string passes from a wall's end to the far side of a
corridor, where the first disc a tangent meets is not the one the string touches.
"""

from pathlib import Path

from apf_dwa_planner.core import taut
from apf_dwa_planner.core.geometry import segments_clear
import numpy as np
import pytest

DATA = Path(__file__).parent / 'data' / 'taut_chain_maze.npz'


@pytest.fixture(scope='module')
def scene():
    data = np.load(DATA)
    seed = data['seed'].tolist()
    discs = list(zip(data['centres'].tolist(), data['radii'].tolist()))
    return seed, discs, float(data['margin'])


def rounds_and_path(seed, discs, margin, chains):
    """Run the pull and count its rounds (looks for the deepest cut)."""
    count = [0]
    original = taut._deepest_cut

    def counted(*args, **kwargs):
        count[0] += 1
        return original(*args, **kwargs)

    taut._deepest_cut = counted
    try:
        path = taut.taut_path(seed, discs, margin, None, chains)
    finally:
        taut._deepest_cut = original
    return count[0], path


def length(path):
    return sum(abs(b - a) for a, b in zip(path, path[1:]))


def test_on_chains_the_string_settles_where_the_disc_by_disc_pull_does(scene):
    seed, discs, margin = scene
    _, chained = rounds_and_path(seed, discs, margin, True)
    _, plain = rounds_and_path(seed, discs, margin, False)
    assert chained is not None and plain is not None
    assert length(chained) == pytest.approx(length(plain), abs=1e-9)
    assert length(chained) < length(seed)
    assert chained[0] == seed[0] and chained[-1] == seed[-1]
    points = np.array([[p.real, p.imag] for p in chained])
    circles = np.array([[c.real, c.imag, r] for c, r in discs])
    assert segments_clear(points[:-1], points[1:], circles, margin).all()


def test_on_chains_a_tangent_wraps_the_disc_the_string_touches_not_the_first_it_meets(scene):
    # The disc-by-disc pull takes 100 rounds here, and taking the disc of a cut tangent
    # that turns farthest (without following the tangent on) 84: the string crept along
    # the corridor's wall a cell a round. Following the tangent to the disc it touches
    # settles in 18.
    seed, discs, margin = scene
    chained, _ = rounds_and_path(seed, discs, margin, True)
    plain, _ = rounds_and_path(seed, discs, margin, False)
    assert chained <= 24 < plain
