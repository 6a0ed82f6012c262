"""Formations, gains and the Routh–Hurwitz check."""

import math

import numpy as np
import pytest

from quadform_env.control.formation import Formation
from quadform_env.control.gains import FollowerGains, LeaderGains, NotHurwitzError, is_hurwitz, routh_first_column


def test_paper_formation():
    f = Formation.paper()
    np.testing.assert_array_equal(f.offsets, [[0, 1, 0], [1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1]])
    np.testing.assert_array_equal(f.relative(0, 1), [-1, 1, 0])
    assert f.min_separation() == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["line", "wedge", "circle", "grid"])
@pytest.mark.parametrize("n", [1, 2, 7, 30])
def test_shapes_have_distinct_slots(name, n):
    f = Formation.named(name, n, spacing=1.5)
    assert f.offsets.shape == (n, 3)
    assert f.min_separation() > 0.2


@pytest.mark.parametrize(
    "offsets, message",
    [
        (np.zeros((3, 2)), r"shape \(N, 3\)"),
        (np.zeros((0, 3)), r"shape \(N, 3\)"),
        ([[0, 1, 0], [np.nan, 0, 0]], "finite"),
        ([[0, 1, 0], [0, 1, 0]], "distinct"),
        ([[0, 0, 0], [0, 1, 0]], "sit on the leader"),
    ],
)
def test_invalid_formations(offsets, message):
    with pytest.raises(ValueError, match=message):
        Formation(offsets)


def test_invalid_shape_arguments():
    with pytest.raises(ValueError, match="spacing"):
        Formation.line(3, spacing=-1)
    with pytest.raises(ValueError, match="axis"):
        Formation.line(3, axis="w")
    with pytest.raises(ValueError, match="plane"):
        Formation.circle(3, plane="xx")
    with pytest.raises(ValueError, match="unknown formation"):
        Formation.named("blob", 3)
    with pytest.raises(ValueError, match="6 followers"):
        Formation.named("paper", 4)


def test_paper_gains_are_hurwitz_with_the_documented_poles():
    gains = FollowerGains()
    roots = np.sort(np.roots([1, *gains.position[::-1]]).real)
    np.testing.assert_allclose(roots, [-1.0, -0.75, -0.5, -0.25], atol=2e-3)
    np.testing.assert_allclose(np.sort(np.roots([1, *gains.yaw[::-1]]).real), [-0.8, -0.5])
    leader = LeaderGains()
    assert np.roots([1, *leader.altitude[::-1]]).real.max() == pytest.approx(-0.1749, abs=1e-3)


def test_routh_agrees_with_roots():
    rng = np.random.default_rng(0)
    for n in range(1, 7):
        for _ in range(300):
            c = rng.uniform(-0.5, 3.0, n)
            assert is_hurwitz(c) == (np.roots([1, *c[::-1]]).real.max() < 0)
    np.testing.assert_allclose(routh_first_column([1, 2, 3]), [1, 2, 3])


def test_non_hurwitz_gains_name_the_polynomial():
    with pytest.raises(NotHurwitzError, match=r"alpha_p.*s\^4 \+ 2.5 s\^3 \+ 0.1 s\^2.*not Hurwitz"):
        FollowerGains(position=(0.0938, 0.7813, 0.1, 2.5))
    with pytest.raises(NotHurwitzError, match="alpha_psi"):
        FollowerGains(yaw=(0.4, -1.3))
    with pytest.raises(NotHurwitzError, match="lambda_z"):
        LeaderGains(altitude=(0.0, 0.0797, 0.4475, 1.1))
    with pytest.raises(ValueError, match="4 gains"):
        FollowerGains(position=(1.0, 2.0))
    with pytest.raises(ValueError, match="finite"):
        FollowerGains(yaw=(math.nan, 1.0))
