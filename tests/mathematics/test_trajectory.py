"""t3nwr.trajectory: the reference robot's pose, twist and their derivatives, against finite
differences and the shapes' definitions."""
import math

import numpy as np
import pytest

from t3nwr.trajectory import Circle, FigureEight, Lane, Stopping, curve, state_from_derivatives

SHAPES = [Circle(), FigureEight(), Lane(), Circle(radius=0.7, speed=1.3),
          FigureEight(size=5.0, period=17.0), Lane(amplitude=1.2, wavelength=2.5, speed=2.0)]
TIMES = [0.0, 0.3, 4.1, 9.95, 17.2, 33.0]


def rate(f, t, h=1e-4, angle=False):
    """df/dt by central differences, Richardson-extrapolated (error of order h^4); an angle's
    differences are taken through its wrap at +-pi."""
    def central(step):
        change = f(t + step) - f(t - step)
        return (math.remainder(change, 2 * math.pi) if angle else change) / (2 * step)
    return (4 * central(h / 2) - central(h)) / 3


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_derivatives_are_the_rates_of_the_curve(shape):
    h = 1e-4
    for t in TIMES:
        ahead, back = shape.derivatives(t + h), shape.derivatives(t - h)
        for k in range(4):
            numeric = [(a - b) / (2 * h) for a, b in zip(ahead[k], back[k])]
            scale = 1 + max(abs(v) for v in shape.derivatives(t)[k + 1])
            np.testing.assert_allclose(shape.derivatives(t)[k + 1], numeric, rtol=0,
                                       atol=1e-6 * scale)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_twist_and_its_derivatives_are_the_rates_of_the_pose(shape):
    at = shape.state
    for t in TIMES:
        s = at(t)
        assert s.omega == pytest.approx(rate(lambda u: at(u).theta, t, angle=True), rel=1e-7,
                                        abs=1e-9)
        assert s.dv == pytest.approx(rate(lambda u: at(u).v, t), rel=1e-7, abs=1e-9)
        assert s.domega == pytest.approx(rate(lambda u: at(u).omega, t), rel=1e-7, abs=1e-9)
        assert s.ddomega == pytest.approx(rate(lambda u: at(u).domega, t), rel=1e-7, abs=1e-6)
        # the position moves along the heading at speed v
        velocity = (rate(lambda u: at(u).x, t), rate(lambda u: at(u).y, t))
        assert velocity == pytest.approx((s.v * math.cos(s.theta), s.v * math.sin(s.theta)),
                                         rel=1e-7, abs=1e-9)
        assert -math.pi < s.theta <= math.pi


def test_circle_starts_at_radius_heading_up_and_keeps_its_radius():
    c = Circle()
    s = c.state(0.0)
    assert (s.x, s.y, s.theta, s.v, s.omega) == pytest.approx((2.0, 0.0, math.pi / 2, 0.5, 0.25))
    for t in TIMES:
        st = c.state(t)
        assert math.hypot(st.x, st.y) == pytest.approx(2.0)
        assert (st.v, st.omega, st.dv, st.domega, st.ddomega) == pytest.approx(
            (0.5, 0.25, 0.0, 0.0, 0.0), abs=1e-12)


def test_figure_eight_is_a_gerono_lemniscate_of_one_loop_per_period():
    f = FigureEight()
    for t in TIMES:
        s = f.state(t)
        assert s.y ** 2 == pytest.approx(s.x ** 2 - s.x ** 4 / 4.0, abs=1e-12)   # a = 2
    start, loop = f.state(0.0), f.state(40.0)
    assert (loop.x, loop.y, loop.theta) == pytest.approx((start.x, start.y, start.theta),
                                                         abs=1e-12)
    assert start.theta == pytest.approx(math.pi / 4)
    omegas = [f.state(t).omega for t in np.linspace(0, 40, 401)]
    assert min(omegas) < 0 < max(omegas)            # the turn rate changes sign


def test_lane_follows_its_sine_at_constant_speed_along_x():
    lane = Lane()
    for t in TIMES:
        s = lane.state(t)
        assert s.x == pytest.approx(0.5 * t)
        assert s.y == pytest.approx(0.5 * math.sin(2 * math.pi * s.x / 4.0), abs=1e-12)
        assert s.v * math.cos(s.theta) == pytest.approx(0.5)
    omegas = [lane.state(t).omega for t in np.linspace(0, 16, 321)]
    assert min(omegas) < 0 < max(omegas)


@pytest.mark.parametrize("make, bad", [(Circle, dict(radius=0.0)), (Circle, dict(speed=-1.0)),
                                       (FigureEight, dict(period=math.inf)),
                                       (Lane, dict(wavelength=math.nan))])
def test_a_bad_size_or_speed_is_refused_by_name(make, bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        make(**bad)


def test_a_curve_that_stops_has_no_heading():
    with pytest.raises(ValueError, match="v = 0"):
        state_from_derivatives((1.0, 2.0), (0.0, 0.0), (1.0, 0.0), (0.0, 0.0), (0.0, 0.0))


# --- Stopping and curve --------------------------------------------------------------------
@pytest.mark.parametrize("shape, at", [(Circle(), 3.0), (FigureEight(), 11.7),
                                       (Lane(amplitude=1.2), 0.0)], ids=repr)
def test_stopping_is_the_curve_until_at_and_at_rest_from_then_on(shape, at):
    stopping = Stopping(shape, at)
    for t in [at - 5.0, at - 1e-9, at - 1e-12]:
        if t >= 0.0:
            assert stopping.state(t) == shape.state(t)
    there = shape.state(at)
    for t in [at, at + 1e-12, at + 0.4, at + 1e3]:
        s = stopping.state(t)
        assert (s.x, s.y, s.theta) == (there.x, there.y, there.theta)
        assert (s.v, s.omega, s.dv, s.domega, s.ddomega) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert there.v > 0                      # it did stop a moving reference


@pytest.mark.parametrize("args, expected", [
    ((0,), Circle()), ((1,), FigureEight()), ((2,), Lane()),
    ((0, 1.5, 0.7), Circle(radius=1.5, speed=0.7)),
    ((0, None, 0.9, 99.0), Circle(speed=0.9)),                 # a circle has no period
    ((1, 3.0, 9.0, 20.0), FigureEight(size=3.0, period=20.0)),  # an eight has no speed
    ((1, None, None, 25.0), FigureEight(period=25.0)),
    ((2, 0.8, 1.1, 7.0), Lane(amplitude=0.8, speed=1.1)),
    ((2, None, None, None), Lane())],
    ids=["circle", "eight", "lane", "circle-sized", "circle-speed", "eight-sized",
         "eight-period", "lane-sized", "lane-nones"])
def test_curve_gives_the_shape_with_its_size_speed_and_period(args, expected):
    made = curve(*args)
    assert type(made) is type(expected) and made == expected


@pytest.mark.parametrize("shape", [3, -1, "0", None, 0.5])
def test_curve_refuses_an_unknown_shape_by_name(shape):
    with pytest.raises(ValueError, match="shape"):
        curve(shape)


@pytest.mark.parametrize("args, name", [((0, 0.0), "radius"), ((1, -2.0), "size"),
                                        ((2, 0.0), "amplitude"), ((0, None, -1.0), "speed"),
                                        ((1, None, None, 0.0), "period")])
def test_curve_refuses_a_bad_size_speed_or_period_by_name(args, name):
    with pytest.raises(ValueError, match=name):
        curve(*args)
