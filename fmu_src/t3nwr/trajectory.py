"""Reference trajectories of a wheeled robot: the reference pose and twist, with exact
derivatives.

A trajectory is a planar curve p(t) = (x(t), y(t)) [m] given with its first four time
derivatives.  The reference robot drives along it heading forward, and its pose and twist
follow from them exactly:

    v = |p'|,   theta = atan2(y', x')   (wrapped to (-pi, pi]),
    omega = N / D  with  N = x' y'' - y' x'',  D = x'^2 + y'^2 = v^2,
    v' = D' / (2 v),   omega' = (N' D - N D') / D^2,
    omega'' = (N'' D - N D'') / D^2 - 2 D' (N' D - N D') / D^3,

with N' = x' y''' - y' x''', N'' = x'' y''' + x' y'''' - y'' x''' - y' x'''',
D' = 2 (x' x'' + y' y''), D'' = 2 (x''^2 + x' x''' + y''^2 + y' y''').  Each needs v > 0; the
three shapes here never stop.  omega passes zero on the figure-eight and on the lane: there
the chained form's channel gain vanishes (docs/paper-deviations.md, "The channel gain passes
zero").
"""
from dataclasses import dataclass
import math
from typing import NamedTuple


class ReferenceState(NamedTuple):
    """The reference robot at one time (a named tuple: made every step, it must be cheap).

    Parameters
    ----------
    x, y : float
        Position [m].
    theta : float
        Heading [rad], in (-pi, pi].
    v, omega : float
        Twist: forward speed [m/s] and turn rate [rad/s].
    dv, domega, ddomega : float
        v' [m/s2], omega' [rad/s2] and omega'' [rad/s3].
    """
    x: float
    y: float
    theta: float
    v: float
    omega: float
    dv: float
    domega: float
    ddomega: float


def state_from_derivatives(p, d1, d2, d3, d4):
    """The reference pose, twist and their derivatives from the curve's derivatives.

    Parameters
    ----------
    p, d1, d2, d3, d4 : tuple of float
        (x, y) and its first four time derivatives [m, m/s, ..., m/s4].

    Returns
    -------
    ReferenceState

    Raises
    ------
    ValueError
        Where the curve stops (v = 0): heading and turn rate are not defined there.
    """
    (x1, y1), (x2, y2), (x3, y3), (x4, y4) = d1, d2, d3, d4
    d = x1 * x1 + y1 * y1
    if not d > 0.0:
        raise ValueError(f"the trajectory stops at ({p[0]:g}, {p[1]:g}): v = 0, no heading")
    v = math.sqrt(d)
    n = x1 * y2 - y1 * x2
    n1 = x1 * y3 - y1 * x3
    n2 = x2 * y3 + x1 * y4 - y2 * x3 - y1 * x4
    d1_ = 2.0 * (x1 * x2 + y1 * y2)
    d2_ = 2.0 * (x2 * x2 + x1 * x3 + y2 * y2 + y1 * y3)
    rate = n1 * d - n * d1_
    return ReferenceState(
        x=p[0], y=p[1], theta=math.atan2(y1, x1), v=v, omega=n / d, dv=d1_ / (2.0 * v),
        domega=rate / (d * d),
        ddomega=(n2 * d - n * d2_) / (d * d) - 2.0 * d1_ * rate / (d * d * d))


def _positive(**values):
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} must be a positive finite number")


class Curve:
    """A trajectory: a subclass gives ``derivatives(t)``, p(t) and its first four time
    derivatives; `state` is the reference robot on it."""

    def state(self, t):
        """The reference robot at t [s] (`ReferenceState`)."""
        return state_from_derivatives(*self.derivatives(t))


@dataclass(frozen=True)
class Circle(Curve):
    """A circle centred at the origin, driven anticlockwise at constant speed from
    (radius, 0), heading pi/2.

    Parameters
    ----------
    radius : float
        [m] (default 2).
    speed : float
        v [m/s] (default 0.5); omega = speed / radius.
    """
    radius: float = 2.0
    speed: float = 0.5

    def __post_init__(self):
        _positive(radius=self.radius, speed=self.speed)

    def derivatives(self, t):
        """p(t) and its first four derivatives: x = R cos(w t), y = R sin(w t)."""
        w = self.speed / self.radius
        c, s = self.radius * math.cos(w * t), self.radius * math.sin(w * t)
        return ((c, s), (-w * s, w * c), (-w * w * c, -w * w * s), (w ** 3 * s, -w ** 3 * c),
                (w ** 4 * c, w ** 4 * s))


@dataclass(frozen=True)
class FigureEight(Curve):
    """A Gerono lemniscate, x = a sin(w t), y = a sin(w t) cos(w t), one loop per period,
    from the origin heading pi/4.

    Parameters
    ----------
    size : float
        a [m] (default 2): the eight spans [-a, a] in x and [-a/2, a/2] in y.
    period : float
        The time of one loop [s] (default 40); w = 2 pi / period.
    """
    size: float = 2.0
    period: float = 40.0

    def __post_init__(self):
        _positive(size=self.size, period=self.period)

    def derivatives(self, t):
        """p(t) and its first four derivatives (y = (a/2) sin(2 w t))."""
        a, w = self.size, 2.0 * math.pi / self.period
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
        return ((a * s1, 0.5 * a * s2), (a * w * c1, a * w * c2),
                (-a * w ** 2 * s1, -2.0 * a * w ** 2 * s2),
                (-a * w ** 3 * c1, -4.0 * a * w ** 3 * c2),
                (a * w ** 4 * s1, 8.0 * a * w ** 4 * s2))


@dataclass(frozen=True)
class Lane(Curve):
    """A lane change repeated: y = A sin(2 pi x / L), driven at a constant speed along x from
    the origin.

    Parameters
    ----------
    amplitude : float
        A [m] (default 0.5).
    wavelength : float
        L [m] (default 4).
    speed : float
        x' [m/s] (default 0.5).
    """
    amplitude: float = 0.5
    wavelength: float = 4.0
    speed: float = 0.5

    def __post_init__(self):
        _positive(amplitude=self.amplitude, wavelength=self.wavelength, speed=self.speed)

    def derivatives(self, t):
        """p(t) and its first four derivatives: x = s t, y = A sin(k s t), k = 2 pi / L."""
        a, s = self.amplitude, self.speed
        w = 2.0 * math.pi / self.wavelength * s
        sn, cs = math.sin(w * t), math.cos(w * t)
        return ((s * t, a * sn), (s, a * w * cs), (0.0, -a * w ** 2 * sn),
                (0.0, -a * w ** 3 * cs), (0.0, a * w ** 4 * sn))


@dataclass(frozen=True)
class Stopping(Curve):
    """A trajectory that stops: the curve's pose up to a time, standing still from then on
    (v = omega = 0 and their derivatives 0).

    Parameters
    ----------
    curve : Curve
        The trajectory before the stop.
    at : float
        When it stops [s].
    """
    curve: Curve
    at: float

    def state(self, t):
        """The reference robot at t [s]: the curve's before `at`, at rest from then on."""
        if t < self.at:
            return self.curve.state(t)
        s = self.curve.state(self.at)
        return ReferenceState(s.x, s.y, s.theta, 0.0, 0.0, 0.0, 0.0, 0.0)


def curve(shape, size=None, speed=None, period=None):
    """One of the three shapes by number, as Trajectory.fmu's `shape` takes it.

    Parameters
    ----------
    shape : int
        0: `Circle`, 1: `FigureEight`, 2: `Lane`.
    size : float, optional
        The circle's radius, the eight's a, the lane's amplitude [m] (default: the shape's).
    speed : float, optional
        The circle's and the lane's speed [m/s] (default: the shape's; the eight has none).
    period : float, optional
        The eight's loop period [s] (default: the shape's; the others have none).

    Returns
    -------
    Curve

    Raises
    ------
    ValueError
        For a shape that is none of the three, or a size, speed or period that is not
        positive.
    """
    names = {0: (Circle, "radius", "speed", None), 1: (FigureEight, "size", None, "period"),
             2: (Lane, "amplitude", "speed", None)}
    if shape not in names:
        raise ValueError(f"parameter shape = {shape!r} must be 0 (circle), 1 (figure-eight) "
                         "or 2 (lane)")
    kind, *keys = names[shape]
    given = zip(keys, (size, speed, period))
    return kind(**{key: value for key, value in given if key is not None and value is not None})
