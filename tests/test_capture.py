"""Tests for siege_mj.task.capture: the capture condition (eq. 2) and its geometry helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from siege_mj.task.capture import (
    CaptureHold,
    bearing_order,
    bearings,
    ideal_capture_positions,
    is_captured,
    neighbour_angles,
    pair_indices,
    pursuer_pair_distances,
    pursuer_target_distances,
    target_inside_polygon,
)

ORIGIN = (0.0, 0.0)
PAPER_T = (0.51, 0.48)  # the paper scenario's target start (Fig. 8)
R_MID = 0.266  # middle of the default capture band (0.232, 0.3)


def ring(target, radii, bearings_deg):
    """Pursuers at the given distances and bearings (degrees) around target.

    Bearings that are multiples of 90 degrees are placed exactly on the axes, so that a distance
    such as 0.232 is represented exactly (relative to a target at the origin).
    """
    t = np.asarray(target, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(bearings_deg),))
    pts = []
    for r, b in zip(radii, bearings_deg, strict=True):
        quarter = round(b / 90.0)
        if b == 90.0 * quarter:
            ux, uy = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][quarter % 4]
        else:
            ux, uy = math.cos(math.radians(b)), math.sin(math.radians(b))
        pts.append((t[0] + r * ux, t[1] + r * uy))
    return t, np.array(pts)


def gaps_to_bearings(gaps_deg, start_deg=0.0):
    """Bearings (degrees) whose successive counter-clockwise gaps are gaps_deg[:-1]."""
    return [start_deg + float(np.sum(gaps_deg[:k])) for k in range(len(gaps_deg))]


def _case(id_, target, radii, bearings_deg, expected, **kwargs):
    t, p = ring(target, radii, bearings_deg)
    return pytest.param(t, p, kwargs, expected, id=id_)


def _pursuer_at(d, k):
    """n=3 ideal ring around the origin with pursuer k alone at distance d, on the +x axis."""
    radii = [R_MID] * 3
    radii[k] = d
    bearings_deg = [(120.0 * (i - k)) % 360.0 for i in range(3)]
    return radii, bearings_deg


CAPTURE_TABLE = [
    _case("n3_ideal_r0.266", ORIGIN, R_MID, [0, 120, 240], True),
    _case("n3_ideal_rotated_offset", PAPER_T, R_MID, [200, 320, 80], True),
    *[_case(f"n3_p{k}_at_exactly_d_min", ORIGIN, *_pursuer_at(0.232, k), False) for k in range(3)],
    *[_case(f"n3_p{k}_at_exactly_d_max", ORIGIN, *_pursuer_at(0.3, k), False) for k in range(3)],
    _case("n3_just_inside_d_min", ORIGIN, 0.232 + 1e-6, [0, 120, 240], True),
    _case("n3_just_inside_d_max", ORIGIN, 0.3 - 1e-6, [0, 120, 240], True),
    _case("n3_one_too_close", ORIGIN, [R_MID, 0.2, R_MID], [0, 120, 240], False),
    _case("n3_gap_exactly_110", ORIGIN, R_MID, gaps_to_bearings([110, 125, 125]), True),
    _case("n3_gap_exactly_130", ORIGIN, R_MID, gaps_to_bearings([130, 115, 115]), True),
    _case("n3_gap_109.9", ORIGIN, R_MID, gaps_to_bearings([109.9, 125.05, 125.05]), False),
    _case("n3_gap_130.1", ORIGIN, R_MID, gaps_to_bearings([130.1, 114.95, 114.95]), False),
    _case("n3_all_on_one_side", ORIGIN, R_MID, [0, 30, 60], False),
    _case("n3_target_on_edge", ORIGIN, R_MID, [0, 90, 180], False),
    # with a 60 degree tolerance the angles alone would pass: only the polygon test rejects these
    _case("n3_on_edge_tol60", ORIGIN, R_MID, [0, 90, 180], False, angle_tol_deg=60.0),
    _case(
        "n3_outside_tol61",
        ORIGIN,
        R_MID,
        gaps_to_bearings([181, 89.5, 89.5]),
        False,
        angle_tol_deg=61.0,
    ),
    _case(
        "n3_inside_tol60",
        ORIGIN,
        R_MID,
        gaps_to_bearings([179, 90.5, 90.5]),
        True,
        angle_tol_deg=60.0,
    ),
    _case("n4_ideal_square", PAPER_T, R_MID, [45, 135, 225, 315], True),
    _case("n4_gap_100", ORIGIN, R_MID, gaps_to_bearings([100, 260 / 3, 260 / 3, 260 / 3]), True),
    _case("n4_gap_101", ORIGIN, R_MID, gaps_to_bearings([101, 259 / 3, 259 / 3, 259 / 3]), False),
    _case("n5_ideal", PAPER_T, R_MID, [10, 82, 154, 226, 298], True),
    _case(
        "n5_one_too_far",
        PAPER_T,
        [R_MID, R_MID, 0.31, R_MID, R_MID],
        [10, 82, 154, 226, 298],
        False,
    ),
    _case(
        "n3_gap_135_tol20",
        ORIGIN,
        R_MID,
        gaps_to_bearings([135, 112.5, 112.5]),
        True,
        angle_tol_deg=20.0,
    ),
    _case("n3_gap_135_default_tol", ORIGIN, R_MID, gaps_to_bearings([135, 112.5, 112.5]), False),
    _case("n3_wide_band_custom", ORIGIN, 0.35, [0, 120, 240], True, d_min=0.1, d_max=0.4),
    _case(
        "n3_ideal_outside_custom_band", ORIGIN, R_MID, [0, 120, 240], False, d_min=0.27, d_max=0.4
    ),
]


@pytest.mark.parametrize(("target", "pursuers", "kwargs", "expected"), CAPTURE_TABLE)
def test_is_captured_table(target, pursuers, kwargs, expected):
    result = is_captured(target, pursuers, **kwargs)
    assert isinstance(result, bool)
    assert result is expected


def test_capture_table_is_large_enough():
    assert len(CAPTURE_TABLE) >= 18


def _random_config(rng, valid):
    """A random n-pursuer configuration, well inside (valid) or clearly outside the capture set."""
    n = int(rng.integers(3, 7))
    u = rng.uniform(-4.5, 4.5, size=n)
    gaps = 360.0 / n + (u - u.mean())  # each within 360/n ± 9 degrees, summing to 360
    radii = rng.uniform(0.24, 0.29, size=n)
    if not valid:
        k = int(rng.integers(n))
        if rng.random() < 0.5:
            radii[k] = rng.choice([rng.uniform(0.1, 0.225), rng.uniform(0.31, 1.0)])
        else:
            gaps[0] = 360.0 / n + rng.uniform(11.0, 20.0)
            gaps[1:] = (360.0 - gaps[0]) / (n - 1)
    target = rng.uniform(-2.0, 2.0, size=2)
    return ring(target, radii, gaps_to_bearings(gaps, start_deg=rng.uniform(0, 360)))


@pytest.mark.parametrize("valid", [True, False], ids=["valid", "invalid"])
def test_is_captured_invariant_under_rotation_translation_and_permutation(valid):
    rng = np.random.default_rng(20240613 + int(valid))
    for _ in range(40):
        t, p = _random_config(rng, valid)
        assert is_captured(t, p) is valid
        angle = rng.uniform(0.0, 2.0 * math.pi)
        rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        shift = rng.uniform(-3.0, 3.0, size=2)
        perm = rng.permutation(len(p))
        t2 = rot @ t + shift
        p2 = (p @ rot.T + shift)[perm]
        assert is_captured(t2, p2) is valid
        np.testing.assert_allclose(
            np.sort(neighbour_angles(t2, p2)), np.sort(neighbour_angles(t, p)), atol=1e-9
        )


# ---------------------------------------------------------------- distances and pair order


def test_pursuer_target_distances():
    t = (1.0, 2.0)
    p = [(4.0, 6.0), (1.0, 2.5), (1.0, 2.0)]
    np.testing.assert_allclose(pursuer_target_distances(t, p), [5.0, 0.5, 0.0])


def test_pair_indices_order():
    assert pair_indices(4) == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    assert pair_indices(3) == [(0, 1), (0, 2), (1, 2)]
    assert pair_indices(1) == []


def test_pursuer_pair_distances_order():
    p = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (4.0, 3.0)])
    expected = [np.hypot(*(p[i] - p[j])) for i, j in pair_indices(4)]
    d = pursuer_pair_distances(p)
    assert d.shape == (6,)
    np.testing.assert_allclose(d, [1.0, 2.0, 5.0, math.sqrt(5.0), math.sqrt(18.0), math.sqrt(17.0)])
    np.testing.assert_allclose(d, expected)


# ---------------------------------------------------------------- bearings and neighbours


def test_bearings_values_and_half_open_range():
    t = (1.0, 1.0)
    p = [(2.0, 1.0), (1.0, 2.0), (0.0, 1.0), (1.0, 0.0), (2.0, 2.0)]
    b = bearings(t, p)
    np.testing.assert_allclose(b, [0.0, math.pi / 2, -math.pi, -math.pi / 2, math.pi / 4])
    assert np.all(b >= -math.pi) and np.all(b < math.pi)


def test_bearing_order_ccw_and_stable_ties():
    t = ORIGIN
    # bearings: 0, 200 (= -160), 90, 90 (tie with index 2, farther away), -pi
    p = [
        (1.0, 0.0),
        (math.cos(math.radians(200)), math.sin(math.radians(200))),
        (0.0, 1.0),
        (0.0, 3.0),
        (-1.0, 0.0),
    ]
    assert bearing_order(t, p).tolist() == [4, 1, 0, 2, 3]
    # swapping the tied pursuers' indices swaps them in the order, too (ties follow index)
    p_swapped = [p[0], p[1], p[3], p[2], p[4]]
    assert bearing_order(t, p_swapped).tolist() == [4, 1, 0, 2, 3]


def test_neighbour_angles_indexed_by_pursuer():
    t, p = ring(ORIGIN, 1.0, [0, 200, 90])  # sorted CCW: p1 (-160), p0 (0), p2 (90)
    a = np.degrees(neighbour_angles(t, p))
    np.testing.assert_allclose(a, [90.0, 160.0, 110.0], atol=1e-9)


def test_neighbour_angles_sum_to_two_pi():
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 5, 9):
        t = rng.normal(size=2)
        p = t + rng.normal(size=(n, 2))
        a = neighbour_angles(t, p)
        assert a.shape == (n,)
        assert np.all(a >= 0.0) and np.all(a < 2 * math.pi + 1e-12)
        assert math.isclose(float(a.sum()), 2 * math.pi, rel_tol=0.0, abs_tol=1e-12)


def test_neighbour_angles_tied_bearing_gives_zero():
    t, p = ring(ORIGIN, [1.0, 2.0, 1.0], [0, 0, 180])
    np.testing.assert_allclose(np.degrees(neighbour_angles(t, p)), [0.0, 180.0, 180.0], atol=1e-9)


# ---------------------------------------------------------------- polygon


@pytest.mark.parametrize(
    ("bearings_deg", "radii", "expected"),
    [
        pytest.param([0, 120, 240], 1.0, True, id="triangle_inside"),
        pytest.param([0, 10, 300], 1.0, False, id="triangle_outside"),
        pytest.param([0, 90, 180], 1.0, False, id="on_edge"),
        pytest.param([0, 170, 185], [1.0, 5.0, 0.1], True, id="inside_skewed"),
        pytest.param([10, 80, 190, 300], [1.0, 0.2, 3.0, 0.5], True, id="n4_nonconvex_inside"),
        pytest.param([0, 60, 120, 170], 1.0, False, id="n4_outside"),
        pytest.param([0, 0, 120, 240], [1.0, 2.0, 1.0, 1.0], True, id="n4_tied_bearing_inside"),
    ],
)
def test_target_inside_polygon(bearings_deg, radii, expected):
    t, p = ring(PAPER_T, radii, bearings_deg)
    assert target_inside_polygon(t, p) is expected


def test_target_on_edge_off_axis():
    p = np.array([(0.3, 0.1), (-0.2, 0.7), (-0.5, -0.4)])
    t = 0.5 * (p[0] + p[1])
    assert target_inside_polygon(t, p) is False
    assert target_inside_polygon(t + np.array([-0.01, -0.01]), p) is True


def test_target_on_vertex_is_not_inside():
    p = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    assert target_inside_polygon((0.0, 0.0), p) is False
    assert target_inside_polygon((0.2, 0.2), p) is True
    # the other two pursuers at bearings 150 and 210 degrees: the coincident pursuer's nominal
    # bearing (0) would split the 300 degree gap into two gaps below 180 degrees
    p2 = np.array([(0.0, 0.0), (-1.0, 0.5), (-1.0, -0.5)])
    assert target_inside_polygon((0.0, 0.0), p2) is False
    assert target_inside_polygon((-0.5, 0.0), p2) is True


# ---------------------------------------------------------------- hold


def test_capture_hold_one():
    h = CaptureHold()
    assert [h.update(x) for x in (False, True, False, True, True)] == [
        False,
        True,
        False,
        True,
        True,
    ]


def test_capture_hold_three_interrupted_streak_resets():
    h = CaptureHold(hold_steps=3)
    seq = [True, True, False, True, True, True, True, False, True]
    assert [h.update(x) for x in seq] == [
        False,
        False,
        False,
        False,
        False,
        True,
        True,
        False,
        False,
    ]
    h.update(True)
    h.reset()
    assert h.update(True) is False
    assert h.update(True) is False
    assert h.update(True) is True


@pytest.mark.parametrize("bad", [0, -1])
def test_capture_hold_rejects_bad_hold(bad):
    with pytest.raises(ValueError, match="hold_steps"):
        CaptureHold(hold_steps=bad)


# ---------------------------------------------------------------- ideal circle


@pytest.mark.parametrize("n", [3, 4, 5, 8])
@pytest.mark.parametrize("first_bearing_rad", [0.0, 0.7, -2.5])
def test_ideal_capture_positions(n, first_bearing_rad):
    p = ideal_capture_positions(PAPER_T, R_MID, n, first_bearing_rad)
    assert p.shape == (n, 2)
    np.testing.assert_allclose(pursuer_target_distances(PAPER_T, p), R_MID, rtol=1e-12)
    np.testing.assert_allclose(neighbour_angles(PAPER_T, p), 2 * math.pi / n, atol=1e-12)
    b0 = bearings(PAPER_T, p)[0]
    d = (b0 - first_bearing_rad + math.pi) % (2 * math.pi) - math.pi
    assert abs(d) < 1e-12
    # row k+1 is counter-clockwise of row k
    rel = p - np.asarray(PAPER_T)
    cross = rel[:-1, 0] * rel[1:, 1] - rel[:-1, 1] * rel[1:, 0]
    assert np.all(cross > 0)
    assert is_captured(PAPER_T, p) is True
    assert (
        is_captured(PAPER_T, ideal_capture_positions(PAPER_T, 0.31, n, first_bearing_rad)) is False
    )


def test_ideal_capture_positions_match_paper_n3():
    xt, yt = PAPER_T
    d, a = 0.27, math.radians(35.0)
    r120, r60 = math.radians(120.0), math.radians(60.0)
    paper_p1 = (xt + d * math.cos(a), yt + d * math.sin(a))
    paper_p2 = (xt + d * math.cos(r120 - a), yt - d * math.sin(r120 - a))
    paper_p3 = (xt - d * math.cos(a - r60), yt - d * math.sin(a - r60))
    p = ideal_capture_positions(PAPER_T, d, 3, a)
    np.testing.assert_allclose(p, [paper_p1, paper_p3, paper_p2], atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param({"radius_m": 0.0}, "radius_m", id="zero_radius"),
        pytest.param({"radius_m": float("nan")}, "radius_m", id="nan_radius"),
        pytest.param({"n": 2}, "n must", id="n2"),
        pytest.param({"first_bearing_rad": float("inf")}, "first_bearing_rad", id="inf_bearing"),
        pytest.param({"target_xy": (0.0, 0.0, 0.0)}, "target_xy", id="bad_target"),
    ],
)
def test_ideal_capture_positions_errors(kwargs, match):
    args = {"target_xy": ORIGIN, "radius_m": R_MID, "n": 3, "first_bearing_rad": 0.0} | kwargs
    with pytest.raises(ValueError, match=match):
        ideal_capture_positions(**args)


# ---------------------------------------------------------------- errors


_GOOD_T, _GOOD_P = ring(ORIGIN, R_MID, [0, 120, 240])


@pytest.mark.parametrize(
    ("target", "pursuers", "kwargs", "match"),
    [
        pytest.param(_GOOD_T, _GOOD_P[:2], {}, "pursuers_xy", id="n2"),
        pytest.param(_GOOD_T, _GOOD_P[:0], {}, "pursuers_xy", id="n0"),
        pytest.param((float("nan"), 0.0), _GOOD_P, {}, "target_xy", id="nan_target"),
        pytest.param(
            _GOOD_T,
            np.where(np.eye(3, 2) > 0, np.nan, _GOOD_P),
            {},
            "pursuers_xy",
            id="nan_pursuer",
        ),
        pytest.param(
            _GOOD_T,
            np.where(np.eye(3, 2) > 0, np.inf, _GOOD_P),
            {},
            "pursuers_xy",
            id="inf_pursuer",
        ),
        pytest.param((0.0, 0.0, 0.0), _GOOD_P, {}, "target_xy", id="target_shape_3"),
        pytest.param(np.zeros((1, 2)), _GOOD_P, {}, "target_xy", id="target_shape_1x2"),
        pytest.param(_GOOD_T, np.zeros((3, 3)), {}, "pursuers_xy", id="pursuers_shape_3x3"),
        pytest.param(_GOOD_T, np.zeros(6), {}, "pursuers_xy", id="pursuers_flat"),
        pytest.param(_GOOD_T, _GOOD_P, {"d_min": 0.3, "d_max": 0.3}, "d_min", id="d_min_eq_d_max"),
        pytest.param(_GOOD_T, _GOOD_P, {"d_min": 0.4, "d_max": 0.3}, "d_min", id="d_min_gt_d_max"),
        pytest.param(_GOOD_T, _GOOD_P, {"d_min": -0.1}, "d_min", id="d_min_negative"),
        pytest.param(_GOOD_T, _GOOD_P, {"d_max": float("nan")}, "d_max", id="d_max_nan"),
        pytest.param(_GOOD_T, _GOOD_P, {"angle_tol_deg": -1.0}, "angle_tol_deg", id="tol_negative"),
        pytest.param(
            _GOOD_T, _GOOD_P, {"angle_tol_deg": float("nan")}, "angle_tol_deg", id="tol_nan"
        ),
    ],
)
def test_is_captured_errors(target, pursuers, kwargs, match):
    assert is_captured(_GOOD_T, _GOOD_P) is True  # the unmodified configuration is valid
    with pytest.raises(ValueError, match=match):
        is_captured(target, pursuers, **kwargs)


def test_other_functions_validate_inputs():
    with pytest.raises(ValueError, match="pursuers_xy"):
        target_inside_polygon(ORIGIN, [(1.0, 0.0), (-1.0, 0.0)])
    with pytest.raises(ValueError, match="target_xy"):
        neighbour_angles((np.nan, 0.0), _GOOD_P)
    with pytest.raises(ValueError, match="pursuers_xy"):
        bearings(ORIGIN, [1.0, 2.0])
    with pytest.raises(ValueError, match="pursuers_xy"):
        pursuer_pair_distances([(0.0, 0.0), (np.inf, 0.0)])
    with pytest.raises(ValueError, match="target_xy"):
        pursuer_target_distances((0.0,), _GOOD_P)


def test_encircled_ignores_the_distance_band_but_not_the_angles():
    from siege_mj.task.capture import encircled

    far = ideal_capture_positions([0.0, 0.0], 1.0, 3, 0.3)
    assert encircled([0.0, 0.0], far) and not is_captured([0.0, 0.0], far)
    lopsided = np.array([[1.0, 0.0], [np.cos(2.0), np.sin(2.0)], [np.cos(4.5), np.sin(4.5)]])
    assert not encircled([0.0, 0.0], lopsided)
