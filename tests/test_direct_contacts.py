"""The direct solver with many contacts: segments at all of them, rows only near the path."""

import numpy as np
import pytest

from pontryagin_cov.exceptions import ConvergenceWarning
from pontryagin_cov.ocp import direct
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.problem import Circle, SliceProblem
from pontryagin_cov.ocp.transcription import DirectTranscription, Mesh


def disc_slice(k):
    """benchmarks/bench_scaling.py --part discs: k discs across the middle of one corridor."""
    discs = [Circle(10.0 * (i + 0.5) / k, 0.5 + (0.1 if i % 2 == 0 else -0.1), 0.12)
             for i in range(k)]
    return SliceProblem([0.0, 0.5, 1.0, 0.0], [10.0, 0.5, 1.0, 0.0], 0.5, corridor=(0.0, 1.0),
                        obstacles=discs)


def test_eight_contacts_are_eight_segment_junctions():
    """k = 8 discs: the cold direct solve passes each disc on its nearer side, 8
    contacts, with a segment between each pair, and reaches that structure's
    verified indirect J, 3.67226530 (the route's extremal until the lateral
    relaxation's sides found a cheaper one, 3.54927004 with 3 contacts:
    benchmarks/bench_scaling_discs.txt). Before: more contacts than
    MAX_CONTACTS = 6 fell back to one interval, status 2 with J 3.67110961,
    4.9e-4 inside a disc. Seeded by the warm check's 16 nodes at the route's
    contacts, the direct J is the route's."""
    p = disc_slice(8)
    res = solve_direct(p)
    assert res.success and res.n_segments == 9
    assert res.cost == pytest.approx(3.67226530, rel=1e-8)
    exact = solve_indirect(p)
    assert exact.success
    warm = solve_direct(p, 16, guess=exact, contacts="guess")
    assert warm.success and warm.cost == pytest.approx(exact.cost, rel=1e-9)


# Slice 118 of the 40 x 40 field of bench_scaling.py --part fields: 8 touches,
# obstacles 8 and 4 touched 0.119 apart (0.0083 tf).
SLICE_118 = SliceProblem(
    [0.0, 0.0, 1.0, 0.0], [40.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
    obstacles=[Circle(4.528884336912931, -0.1003523455912827, 0.2340199449548335),
               Circle(33.92231756120859, -0.01768626811097107, 0.012818346625399303),
               Circle(17.212682965788566, 0.05487107106913314, 0.19388240700276343),
               Circle(32.16313988173023, -0.13026726043987225, 0.20018332681390094),
               Circle(19.400335890408595, -0.09190994625166482, 0.1901865776401347),
               Circle(26.52114461653753, 0.1502988286284399, 0.2427132039513047),
               Circle(21.029135151179013, -0.10118894834584324, 0.24458253736591562),
               Circle(31.265674638808807, 0.18338909006208226, 0.15322410197056624),
               Circle(18.93707263501643, 0.24305784479741632, 0.20209200759607676),
               Circle(33.2151713922201, 0.20482825902684, 0.10365211650024131),
               Circle(20.191124290085874, -0.028666986911634496, 0.11412287616568192)],
    x1_bounds=(0.0, 40.0))


def test_warm_check_keeps_contacts_closer_than_the_coarse_gap():
    """The warm cross-check takes the exact extremal's contacts as they are: two
    touches 0.0083 tf apart are two junctions (before: BREAK_GAP = 0.01 tf merged
    them, every round dipped into the dropped disc, and the check failed with
    'Positive directional derivative' on one interval)."""
    exact = solve_indirect(SLICE_118)
    assert exact.success
    touches = sorted(a.t_start for a in exact.arcs if a.kind == "touch")
    assert len(touches) == 8 and np.min(np.diff(touches)) < direct.BREAK_GAP * exact.tf
    res = solve_direct(SLICE_118, 16, guess=exact, contacts="guess")
    assert res.success and res.n_segments == 9
    assert res.cost == pytest.approx(exact.cost, rel=1e-9)
    np.testing.assert_allclose(res.breaks, touches, atol=1e-4)


def test_rows_of_a_disc_only_near_the_path():
    """`near` keeps a disc's rows only at the row times inside its intervals; the
    others are dropped from the inequalities and their Jacobian alike."""
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5,
                     obstacles=[Circle(5.0, 0.05, 0.3), Circle(8.0, 3.0, 0.2)])
    full = DirectTranscription(p, Mesh([10, 12], [0.4, 0.6], free_breaks=True), 1)
    part = DirectTranscription(p, Mesh([10, 12], [0.4, 0.6], free_breaks=True), 1,
                               near=[[(0.3, 0.5)], np.zeros((0, 2))])
    sigma = full.row_times(full.fractions)
    inside = (sigma >= 0.3) & (sigma <= 0.5)
    assert full.n_keepout == 2 * sigma.size
    assert part.n_keepout == int(inside.sum()) and 0 < inside.sum() < sigma.size
    z = full.guess_from(lambda t: np.vstack([t, 0 * t, 1 + 0 * t, 0 * t]),
                        lambda t: np.zeros((2, np.size(t))), [4.0, 6.0])
    np.testing.assert_allclose(part.keepout(z), full.keepout(z)[:sigma.size][inside])
    np.testing.assert_allclose(part.keepout_jac(z), full.keepout_jac(z)[:sigma.size][inside])
    with pytest.raises(ValueError, match="`near`"):
        DirectTranscription(p, Mesh([10, 12]), 1, near=[[(0.3, 0.5)]])


def test_near_path_holds_every_disc_the_guess_enters_or_passes():
    """A disc the guess passes through, or by within 2 radii plus 2 % of its
    length, has an interval round that stretch; a far disc has none."""
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5,
                     obstacles=[Circle(5.0, 0.05, 0.3), Circle(2.0, 0.75, 0.2), Circle(8.0, 3.0, 0.2)])
    line = lambda t: np.vstack([t, 0 * t, 1 + 0 * t, 0 * t])  # noqa: E731
    through, by, far = direct._near_path(p, line, 10.0)
    # through: |x - 5| < sqrt((0.6 + 0.2 + 0.3)^2 - 0.05^2) ~ 1.0989, widened by 0.02
    assert through.shape == (1, 2)
    np.testing.assert_allclose(through[0], [0.5 - 0.10989 - 0.02, 0.5 + 0.10989 + 0.02], atol=1e-3)
    assert by.shape == (1, 2) and by[0, 0] < 0.2 < by[0, 1]
    assert far.shape == (0, 2)


def test_contacts_that_did_not_settle_are_no_success(monkeypatch):
    """Segments whose contacts were still moving when the rounds ran out (a
    break at its window's edge, or contacts re-placed) are no optimum of the
    direct problem: the result says so and is not converged, although SLSQP
    converged on its last NLP (before: reported as a success; measured on the
    discs benchmark at k = 16 with a fixed window, J 2.6e-4 above the settled
    5.05485218)."""
    trials = direct._segment_trials

    def unsettled(*args):
        tr, res, solved, _, nit, nref = trials(*args)
        return tr, res, solved, False, nit, nref
    monkeypatch.setattr(direct, "_segment_trials", unsettled)
    with pytest.warns(ConvergenceWarning, match="did not settle"):
        res = solve_direct(disc_slice(2))
    assert res.nlp.success and res.n_segments == 3
    assert not res.success and res.status == 1
    assert "did not settle" in res.message
    # the path itself is the settled one (only the verdict is withheld here)
    assert res.cost == pytest.approx(3.44257937, rel=1e-8)


def test_a_fall_back_to_one_interval_says_so(monkeypatch):
    """``segments='auto'`` whose segments at the contacts all fail falls back to
    one interval; the result says so in its message (before: only ``1 segment``,
    as if one interval had been asked for), and it is the one-interval solve
    (J as ``segments=1`` gives it, above the segmented 3.44257937)."""
    trials = direct._segment_trials

    def failed(*args):
        tr, res, _, _, nit, nref = trials(*args)
        return tr, res, False, False, nit, nref
    monkeypatch.setattr(direct, "_segment_trials", failed)
    res = solve_direct(disc_slice(2))
    assert res.success and res.n_segments == 1
    # the trial converged and was refused: by its dips (here, made up)
    assert ", as the segments at the contacts failed: it dipped into a constraint" in res.message
    monkeypatch.undo()
    one = solve_direct(disc_slice(2), segments=1)
    assert one.success and "failed" not in one.message
    assert res.cost == pytest.approx(one.cost, rel=1e-7)
    assert res.cost > 3.44257937
