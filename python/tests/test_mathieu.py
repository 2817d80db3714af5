"""The tongues of the undamped Mathieu equation, found by the diagram of the parametrically
excited Duffing oscillator ``x'' + (1 + 0.4 cos(Omega t)) x + 0.1 x^3 = 0`` over
0.45 <= Omega <= 2.6 (the trivial orbit's stability is Mathieu's), against the characteristic
values of scipy.special: with ``tau = Omega t / 2`` the equation is Mathieu's
``y'' + (a - 2 q cos 2 tau) y = 0`` with ``a = 4 / Omega^2`` and ``q = -0.8 / Omega^2``, whose
tongue ``n`` is bounded where ``a = a_n(|q|)`` and ``a = b_n(|q|)`` (the sign of ``q`` swaps the
two for odd ``n``, leaving the pair). Odd tongues are period doublings (multipliers -1), even
ones a multiplier +1 of the trivial orbit: a branch point."""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import mathieu_a, mathieu_b

import hbcont

MODEL = {
    "schema": "hbcont.model",
    "schema_version": 1,
    "dofs": ["x"],
    "mass": {"dense": [[1.0]]},
    "damping": {"dense": [[0.0]]},
    "stiffness": {"dense": [[0.0]]},
    "elements": [
        {
            "type": "linear_spring",
            "direction": {"x": 1.0},
            "stiffness": 1.0,
            "modulation": [{"k": 1, "cos": 0.4}],
        },
        {"type": "cubic_spring", "direction": {"x": 1.0}, "stiffness": 0.1},
    ],
    "omega": {"min": 0.45, "max": 2.6},
}


def tongue_edges(n):
    """The two edges in Omega of tongue ``n`` within the range."""
    edges = []
    for char in (mathieu_a, mathieu_b):
        g = lambda w: 4.0 / w**2 - char(n, 0.8 / w**2)
        grid = np.linspace(0.45, 2.6, 4001)
        values = [g(w) for w in grid]
        for w0, w1, g0, g1 in zip(grid, grid[1:], values, values[1:]):
            if g0 * g1 < 0:
                edges.append(brentq(g, w0, w1, xtol=1e-14))
    return sorted(edges)


def test_every_tongue_edge_and_no_neimark_sacker_point():
    d = hbcont.branches(hbcont.Model(MODEL), max_period=1)
    found = sorted(
        (s for s in d.special_points if s.branch == "p1"), key=lambda s: s.parameter
    )
    assert all(s.kind != "ns" for s in d.special_points), d.special_points
    expected = []
    for n in range(1, 6):
        kind = "pd" if n % 2 else "bp"
        expected += [(w, kind, n) for w in tongue_edges(n)]
    expected.sort()
    # Tongues 1 to 4 lie in the range (tongue 5 starts at 0.3955).
    assert [n for _, _, n in expected] == [4, 4, 3, 3, 2, 2, 1, 1]
    assert [s.kind for s in found] == [k for _, k, _ in expected], found
    for s, (w, _, n) in zip(found, expected):
        # The location tolerance (1e-8 here), or the branch point's error bar: where the
        # balance's Jacobian is singular against where a multiplier is +1.
        bar = max(s.parameter_error or 0.0, 1e-8)
        assert s.parameter == pytest.approx(w, abs=bar), (s, w, n)
        assert bar <= 1e-6, (s, bar)
