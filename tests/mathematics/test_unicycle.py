"""t3nwr.unicycle: the reference in the sample's frame, the twist limits, the turn in place,
and the proposed controller on a robot: world invariance, its start, on the reference, the
limits, the turn at +-pi and far from the reference."""
import math
from dataclasses import dataclass

import numpy as np
import pytest

from t3nwr.controller import N_FIXED
from t3nwr.diffdrive import DiffDrive
from t3nwr.frames import reference_frame_error, wrap
from t3nwr.robot_loop import offset_pose, simulate_robot
from t3nwr.trajectory import Circle, Curve, FigureEight, Lane, ReferenceState, Stopping
from t3nwr.unicycle import FrameReference, TurnInPlace, TwistLimits, UnicycleT3

H = 0.01        # the communication step of the closed loops [s]


@dataclass(frozen=True)
class Straight(Curve):
    """A straight line at a constant speed from a point, at a heading."""
    heading: float = 2.5
    speed: float = 0.6
    start: tuple = (1.0, -2.0)

    def derivatives(self, t):
        c, s = math.cos(self.heading), math.sin(self.heading)
        v = self.speed
        return ((self.start[0] + v * c * t, self.start[1] + v * s * t), (v * c, v * s),
                (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))


def moved(pose, angle, shift, turns=0):
    """A pose under the rigid motion (rotation by angle, then shift), heading + 2 pi turns."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, th = pose
    return (shift[0] + c * x - s * y, shift[1] + s * x + c * y, th + angle + 2 * math.pi * turns)


class Moved(Curve):
    """A curve's reference states under a rigid motion, the heading + 2 pi turns (the
    twist and its derivatives are the same in every frame)."""

    def __init__(self, curve, angle, shift, turns):
        self.curve, self.angle, self.shift, self.turns = curve, angle, shift, turns

    def state(self, t):
        s = self.curve.state(t)
        x, y, theta = moved((s.x, s.y, s.theta), self.angle, self.shift, self.turns)
        return ReferenceState(x, y, theta, s.v, s.omega, s.dv, s.domega, s.ddomega)


def in_diamond(v, omega, limits):
    """|v| / max_speed + |omega| / max_turn_rate (at most 1 inside the limits)."""
    return np.abs(v) / limits.max_speed + np.abs(omega) / limits.max_turn_rate


def start_pose(curve, along, left, heading):
    return offset_pose(curve.state(0.0), along, left, heading)


# --- FrameReference -----------------------------------------------------------------------
def reference_with(v, omega, dv, domega, ddomega):
    """A reference state with this twist and its derivatives (its pose does not matter to
    FrameReference)."""
    return ReferenceState(1.0, -2.0, 0.3, v, omega, dv, domega, ddomega)


TWISTS = [(0.8, -1.3, 0.4, 0.7, -2.0), (0.5, 0.25, 0.0, 0.0, 0.0), (1.2, 3.0, -0.5, -4.0, 6.0)]
TWIST_IDS = ["all-rates", "circle", "fast-turn"]


@pytest.mark.parametrize("twist", TWISTS, ids=TWIST_IDS)
def test_at_the_sample_the_inputs_are_the_reference_twist_and_its_rates(twist):
    """u1d = v, u2d = omega, u1d' = dv, u2d' = domega at t0 (psi_r = 0 there)."""
    v, omega, dv, domega, _ = twist
    ref = FrameReference()
    ref.set_sample(2.5, reference_with(*twist))
    (u1d, du1d, nan1), (u2d, du2d, nan2) = ref.inputs(2.5)
    assert (u1d, du1d, u2d, du2d) == pytest.approx((v, dv, omega, domega), rel=1e-15)
    assert math.isnan(nan1) and math.isnan(nan2)


@pytest.mark.parametrize("d", [0.005, 0.3])
@pytest.mark.parametrize("twist", TWISTS, ids=TWIST_IDS)
def test_inputs_are_the_reference_twist_seen_in_the_sample_frame(twist, d):
    """u1d = v_r cos psi_r, u2d = omega_r / cos(psi_r)^2 with v_r, omega_r the twist's Taylor
    expansion and psi_r the integral of omega_r, here by Simpson's rule (exact: omega_r is a
    quadratic in d)."""
    v, omega, dv, domega, ddomega = twist
    ref = FrameReference()
    ref.set_sample(1.0, reference_with(*twist))

    def omega_r(s):
        return omega + domega * s + 0.5 * ddomega * s * s
    psi_r = d / 6.0 * (omega_r(0.0) + 4.0 * omega_r(d / 2) + omega_r(d))
    (u1d, _, _), (u2d, _, _) = ref.inputs(1.0 + d)
    assert u1d == pytest.approx((v + dv * d) * math.cos(psi_r), rel=1e-12, abs=1e-14)
    assert u2d == pytest.approx(omega_r(d) / math.cos(psi_r) ** 2, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("d", [0.005, 0.3])
@pytest.mark.parametrize("twist", TWISTS, ids=TWIST_IDS)
def test_the_input_rates_are_the_derivatives_of_the_inputs(twist, d):
    """u1d', u2d' against central differences of u1d, u2d at t0 + d.

    Step 1e-5 s: truncation (e^2 / 6) |u'''| <= 2e-10 * |u'''|, and |u'''| stays below ~100
    for these twists over 0.3 s; rounding eps |u| / e ~ 1e-10; so 1e-7 is a margin of ~10
    over the worst of them and far below the size of any term of the rates."""
    ref = FrameReference()
    ref.set_sample(3.0, reference_with(*twist))
    t, e = 3.0 + d, 1e-5
    (_, du1d, _), (_, du2d, _) = ref.inputs(t)
    (u1a, _, _), (u2a, _, _) = ref.inputs(t + e)
    (u1b, _, _), (u2b, _, _) = ref.inputs(t - e)
    assert du1d == pytest.approx((u1a - u1b) / (2 * e), rel=0, abs=1e-7)
    assert du2d == pytest.approx((u2a - u2b) / (2 * e), rel=0, abs=1e-7)


def test_the_reference_derivatives_are_the_chained_form_rates():
    """(u1d, u2d, x2d u1d): eq. 54 with f = 0."""
    ref = FrameReference()
    ref.set_sample(0.0, reference_with(0.8, -1.3, 0.4, 0.7, -2.0))
    xd = np.array([0.1, -0.4, 0.02])
    (u1d, _, _), (u2d, _, _) = ref.inputs(0.2)
    np.testing.assert_allclose(ref.derivatives(0.2, xd), [u1d, u2d, -0.4 * u1d], rtol=1e-15)
    assert u1d != 0 and u2d != 0


# --- TwistLimits --------------------------------------------------------------------------
LIMITS = [TwistLimits(), TwistLimits(max_speed=0.7, max_turn_rate=3.0)]


@pytest.mark.parametrize("limits", LIMITS, ids=["default", "small"])
def test_a_clipped_twist_is_inside_the_diamond_with_the_turn_rate_kept(limits):
    """Over a grid and random twists: inside the diamond after clipping; omega is the asked
    one up to max_turn_rate; v keeps its sign and only shrinks, onto the diamond's edge."""
    rng = np.random.default_rng(3)
    grid = np.linspace(-3.0, 3.0, 25)
    asked = [(a * limits.max_speed, b * limits.max_turn_rate) for a in grid for b in grid]
    asked += [tuple(p) for p in rng.normal(0, 2, (500, 2)) * (limits.max_speed,
                                                             limits.max_turn_rate)]
    for v, omega in asked:
        v_out, omega_out = limits.clip(v, omega)
        assert in_diamond(v_out, omega_out, limits) <= 1.0 + 1e-12
        assert omega_out == min(max(omega, -limits.max_turn_rate), limits.max_turn_rate)
        assert abs(v_out) <= abs(v) and v_out * v >= 0
        if v_out != v:      # v gave way: it is all the room the turn rate leaves
            assert in_diamond(v_out, omega_out, limits) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("limits", LIMITS, ids=["default", "small"])
def test_a_twist_inside_the_diamond_is_unchanged(limits):
    rng = np.random.default_rng(5)
    for _ in range(300):
        a, b = rng.uniform(-1, 1, 2)
        scale = rng.uniform(0, 0.999) / max(abs(a) + abs(b), 1e-12)
        twist = (a * scale * limits.max_speed, b * scale * limits.max_turn_rate)
        assert limits.clip(*twist) == twist
    assert limits.clip(0.0, 0.0) == (0.0, 0.0)
    assert limits.clip(limits.max_speed, 0.0) == (limits.max_speed, 0.0)
    assert limits.clip(0.0, -limits.max_turn_rate) == (0.0, -limits.max_turn_rate)


def test_at_full_turn_rate_the_speed_is_zero():
    limits = TwistLimits()
    assert limits.clip(1.5, 100.0) == (0.0, limits.max_turn_rate)
    # half the turn rate leaves half the speed
    assert limits.clip(-5.0, 0.5 * limits.max_turn_rate) == \
        pytest.approx((-0.5 * limits.max_speed, 0.5 * limits.max_turn_rate))


@pytest.mark.parametrize("bad, name", [({"max_speed": 0.0}, "max_speed"),
                                       ({"max_speed": -1.0}, "max_speed"),
                                       ({"max_turn_rate": 0.0}, "max_turn_rate"),
                                       ({"max_turn_rate": math.inf}, "max_turn_rate"),
                                       ({"v_start": math.nan}, "v_start")])
def test_bad_limits_are_refused_by_name(bad, name):
    with pytest.raises(ValueError, match=name):
        TwistLimits(**bad)


def test_a_start_command_may_be_negative():
    assert TwistLimits(v_start=-0.3, omega_start=-1.0).v_start == -0.3


# --- TurnInPlace --------------------------------------------------------------------------
@pytest.mark.parametrize("until, above", [(0.6, 0.6), (0.8, 0.6), (0.6, math.pi / 2),
                                          (0.6, 2.0)],
                         ids=["equal", "reversed", "at-right-angle", "above-right-angle"])
def test_turn_in_place_needs_until_below_above_below_a_right_angle(until, above):
    with pytest.raises(ValueError, match="turn_in_place_until"):
        TurnInPlace(above=above, until=until)


def test_turn_in_place_accepts_a_hysteresis_below_a_right_angle():
    turn = TurnInPlace(above=1.5, until=0.1)
    assert turn.until < turn.above < math.pi / 2
    assert TurnInPlace().until < TurnInPlace().above < math.pi / 2


@pytest.mark.parametrize("bad, name", [({"until": 0.0}, "until"), ({"gain": 0.0}, "gain"),
                                       ({"above": math.nan}, "above")])
def test_a_bad_turn_parameter_is_refused_by_name(bad, name):
    with pytest.raises(ValueError, match=name):
        TurnInPlace(**bad)


# --- UnicycleT3: world invariance ---------------------------------------------------------
def robot_path(start, v, omega):
    """An open-loop robot path: a unicycle from start at a constant twist."""
    def pose(t):
        th = start[2] + omega * t
        r = v / omega
        return (start[0] + r * (math.sin(th) - math.sin(start[2])),
                start[1] - r * (math.cos(th) - math.cos(start[2])), th)
    return pose


def commands_along(curve, pose, steps=200):
    """The controller's commands at each step for given poses (open loop), and whether it
    turned in place at each."""
    controller, commands, turning = UnicycleT3(), [], []
    for k in range(steps):
        commands.append(controller.step(k * H, H, pose(k * H), curve.state(k * H)))
        turning.append(controller.turned is not None)
    return np.array(commands), turning


# (robot, reference) transforms: rotation, shift, heading turns of the reference and robot
TRANSFORMS = [(2.0, (50.0, -30.0), 3, -2), (-0.7, (-1e3, 1e3), -5, 4)]


@pytest.mark.parametrize("curve, offset, twist, turns_in_place",
                         [(Circle(), (0.3, 0.2, 0.9), (0.4, 0.3), False),
                          (FigureEight(), (-0.2, 0.3, -1.0), (0.6, 1.5), True)],
                         ids=["circle-law", "eight-law-and-turn"])
def test_the_commands_are_the_same_in_a_moved_world(curve, offset, twist, turns_in_place):
    """Robot poses and reference states rotated, shifted and their headings turned by whole
    turns give the same commands at each of 200 steps, to rounding: a shift of 1e3 m leaves
    the pose relative to the reference exact to about 1e-13 m, which the terminal laws'
    fractional powers amplify to a few 1e-10 of the command.  The second path runs into a
    heading error above `above` (turn in place)."""
    pose = robot_path(start_pose(curve, *offset), *twist)
    base, turning = commands_along(curve, pose)
    for angle, shift, turns, robot_turns in TRANSFORMS:
        world = Moved(curve, angle, shift, turns)
        seen, seen_turning = commands_along(
            world, lambda t, a=angle, s=shift, n=robot_turns: moved(pose(t), a, s, n))
        np.testing.assert_allclose(seen, base, rtol=1e-8, atol=1e-9)
        assert seen_turning == turning
    assert np.ptp(base[:, 0]) > 0.1 and np.ptp(base[:, 1]) > 0.1      # the commands move
    assert any(turning) is turns_in_place and not all(turning)


def test_the_closed_loop_is_the_same_in_a_moved_world():
    """The robot in the loop, moved with its reference: the commands agree to 1e-8 (the
    robot's integration in world coordinates rounds differently, and the terminal powers
    amplify the 1e-14 differences of the errors that follow)."""
    curve = FigureEight()
    start = start_pose(curve, 0.3, 0.2, 0.2)
    base = simulate_robot(UnicycleT3(), DiffDrive(pose=start), curve, stop=2.0)
    angle, shift, turns, robot_turns = -2.2, (4.0, 7.0), 2, -3
    world = simulate_robot(UnicycleT3(), DiffDrive(pose=moved(start, angle, shift, robot_turns)),
                           Moved(curve, angle, shift, turns), stop=2.0)
    for name in ("v", "omega", "e_along", "e_cross", "e_theta"):
        np.testing.assert_allclose(world.columns[name], base.columns[name], rtol=0, atol=1e-8)


# --- UnicycleT3: start and on the reference -----------------------------------------------
def test_the_command_before_the_first_step_is_the_start_twist():
    ref = Circle().state(0.0)
    pose = offset_pose(ref)
    assert UnicycleT3().twist(0.0, pose, ref) == (0.0, 0.0)
    controller = UnicycleT3(limits=TwistLimits(v_start=0.3, omega_start=-0.2))
    assert controller.twist(0.0, pose, ref) == (0.3, -0.2)
    # from then on the twist is the one the last step computed
    command = controller.step(0.0, H, pose, ref)
    assert controller.twist(H, pose, ref) == command == controller.command


@pytest.mark.parametrize("curve", [Straight(), Circle(), Circle(radius=0.8, speed=0.4)],
                         ids=["straight", "circle", "tight-circle"])
def test_on_the_reference_the_command_stays_the_reference_twist(curve):
    """Started on the reference pose with the reference twist: zero error, and the reference's
    rates fed forward, keep the command at the twist (1e-8 over 3 s)."""
    s = curve.state(0.0)
    controller = UnicycleT3(limits=TwistLimits(v_start=s.v, omega_start=s.omega))
    run = simulate_robot(controller, DiffDrive(pose=(s.x, s.y, s.theta)), curve, stop=3.0)
    assert run.columns["v"] == pytest.approx(np.full(run.time.size, s.v), abs=1e-8)
    assert run.columns["omega"] == pytest.approx(np.full(run.time.size, s.omega), abs=1e-8)
    assert run.late_max(0.0) == pytest.approx((0.0, 0.0), abs=1e-8)


# --- UnicycleT3: limits and far starts ----------------------------------------------------
@pytest.mark.parametrize("offset", [(1e3, 0.0, 0.0), (0.0, 1e3, 0.0), (-1e3, 1e3, 0.3),
                                    (0.0, 0.0, 1.5), (0.0, 0.0, -1.5), (0.3, 0.2, 1.19),
                                    (0.3, -0.2, -1.19), (0.0, 0.0, math.pi / 2)],
                         ids=["far-ahead", "far-left", "far-behind-right", "heading-1.5",
                              "heading--1.5", "heading-1.19", "heading--1.19", "heading-pi/2"])
@pytest.mark.parametrize("curve", [Circle(), Lane()], ids=["circle", "lane"])
def test_far_or_across_the_commands_are_finite_and_within_the_limits(curve, offset):
    """2 s from 1 km away or at a heading error near a right angle: every command finite and
    in the diamond; above `above` the first step turns in place (v = 0)."""
    limits = TwistLimits()
    run = simulate_robot(UnicycleT3(limits=limits), DiffDrive(pose=start_pose(curve, *offset)),
                         curve, stop=2.0)
    v, omega = run.columns["v"], run.columns["omega"]
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(omega))
    assert np.all(in_diamond(v, omega, limits) <= 1.0 + 1e-12)
    if abs(offset[2]) > TurnInPlace().above:
        assert v[1] == 0.0 and omega[1] * offset[2] < 0     # turns toward the reference


def test_smaller_limits_are_kept_in_the_loop():
    limits = TwistLimits(max_speed=0.8, max_turn_rate=3.0)
    curve = FigureEight()
    run = simulate_robot(UnicycleT3(limits=limits),
                         DiffDrive(pose=start_pose(curve, -0.5, 0.4, 1.0)), curve, stop=3.0)
    load = in_diamond(run.columns["v"], run.columns["omega"], limits)
    assert np.all(load <= 1.0 + 1e-12)
    assert np.max(load) == pytest.approx(1.0)        # the limits were reached


# --- UnicycleT3: turn in place ------------------------------------------------------------
def turn_loop(curve, heading, steps):
    """The loop from the reference's start pose turned by heading: at each sample the heading
    error, the command the step computed and whether the controller turns in place after it."""
    robot, controller = DiffDrive(pose=start_pose(curve, 0.0, 0.0, heading)), UnicycleT3()
    rows = []
    for k in range(steps):
        t, pose, ref = k * H, robot.pose(), curve.state(k * H)
        v, omega = controller.twist(t, pose, ref)
        e_theta = reference_frame_error(pose, (ref.x, ref.y, ref.theta))[2]
        command = controller.step(t, H, pose, ref)
        rows.append((e_theta, command, controller.turned is not None))
        robot.step(t, H, v, omega)
    return rows


BACKWARDS = [math.pi, -math.pi, math.pi - 1e-9, -math.pi + 1e-9]
BACKWARDS_IDS = ["pi", "-pi", "pi-1e-9", "-pi+1e-9"]


@pytest.mark.parametrize("heading", BACKWARDS, ids=BACKWARDS_IDS)
@pytest.mark.parametrize("curve", [Circle(), Lane()], ids=["circle", "lane"])
def test_facing_backwards_the_robot_turns_one_way_then_runs_the_law(curve, heading):
    """v = 0 and omega of one sign at every step of the turn (no reversal at the +-pi wrap),
    until the first sample with |e_theta| < until, where the law runs again."""
    until = TurnInPlace().until
    rows = turn_loop(curve, heading, 150)
    leave = next(k for k, row in enumerate(rows) if not row[2])
    assert leave > 10
    turning = [command for _, command, _ in rows[:leave]]
    assert all(v == 0.0 for v, _ in turning)
    signs = {math.copysign(1.0, omega) for _, omega in turning}
    assert len(signs) == 1 and all(abs(omega) > 0.5 for _, omega in turning)
    if abs(wrap(heading)) < math.pi:            # not a tie: the shorter way round
        assert signs == {-math.copysign(1.0, wrap(heading))}
    assert abs(rows[leave][0]) < until <= abs(rows[leave - 1][0])
    assert all(row[2] is False for row in rows[leave:leave + 20])  # the law keeps running


@pytest.mark.parametrize("heading", BACKWARDS, ids=BACKWARDS_IDS)
def test_the_turn_in_place_follows_its_heading_error_recurrence(heading):
    """On the circle (omega_r constant) the sampled turn gives, with the command held and one
    step late, psi_1 = psi_0 - omega_r h (the robot at rest) and psi_(k+1) = psi_k - gain h
    psi_(k-1), psi followed continuously across the wrap: the heading errors match it, and
    the law starts at the first |psi_k| < until."""
    curve, turn = Circle(), TurnInPlace()
    rows = turn_loop(curve, heading, 120)
    psi = [rows[0][0], rows[0][0] - curve.state(0.0).omega * H]
    while abs(psi[-1]) >= turn.until:
        psi.append(psi[-1] - turn.gain * H * psi[-2])
    leave = len(psi) - 1
    for k, predicted in enumerate(psi):
        assert abs(math.remainder(rows[k][0] - predicted, 2 * math.pi)) < 1e-9
        assert rows[k][2] is (k < leave)
    omega_r = curve.state(0.0).omega
    for k in range(leave):
        assert rows[k][1] == pytest.approx((0.0, omega_r - turn.gain * psi[k]), abs=1e-9)


def test_a_robot_that_does_not_turn_keeps_its_turn_command_across_the_wrap():
    """A robot held still (wheels stuck) at e_theta = -pi + 0.01 while the reference turns
    left: e_theta passes -pi and wraps to +pi, and the command keeps turning the same way,
    omega = omega_r - gain psi with psi followed continuously (the chattering of a wrapped
    psi would flip it)."""
    curve, turn = Circle(), TurnInPlace()
    start = curve.state(0.0)
    pose = (start.x, start.y, start.theta - math.pi + 0.01)
    controller = UnicycleT3()
    omegas, errors = [], []
    for k in range(20):
        ref = curve.state(k * H)
        errors.append(reference_frame_error(pose, (ref.x, ref.y, ref.theta))[2])
        v, omega = controller.step(k * H, H, pose, ref)
        assert v == 0.0
        psi = -math.pi + 0.01 - start.omega * k * H
        assert omega == pytest.approx(start.omega - turn.gain * psi, abs=1e-9)
        omegas.append(omega)
    assert min(errors) < -3.0 and max(errors) > 3.0         # the error did cross the wrap
    assert all(omega > 0 for omega in omegas)


def test_below_above_the_law_runs_and_above_it_the_robot_turns():
    """The hysteresis: a heading error between until and above does not start a turn."""
    turn, ref = TurnInPlace(), Circle().state(0.0)
    for heading, turns in [(0.5 * (turn.until + turn.above), False),
                           (turn.above + 0.05, True), (-turn.above - 0.05, True)]:
        controller = UnicycleT3()
        v, omega = controller.step(0.0, H, offset_pose(ref, 0.0, 0.0, heading), ref)
        assert (controller.turned is not None) is turns
        if turns:
            assert v == 0.0 and omega == pytest.approx(ref.omega - turn.gain * heading)


def test_the_law_starts_again_with_the_weights_it_had_before_the_turn():
    """The T3-FLS's weights are kept over a turn in place and are the law's when it restarts."""
    curve = Circle()
    controller, robot = UnicycleT3(), DiffDrive(pose=offset_pose(curve.state(0.0)))
    for k in range(100):
        t, pose, ref = k * H, robot.pose(), curve.state(k * H)
        v, omega = controller.twist(t, pose, ref)
        controller.step(t, H, pose, ref)
        robot.step(t, H, v, omega)
    learned = controller.z[N_FIXED:].copy()
    assert np.max(np.abs(learned)) > 0                       # it has learned something
    t = 100 * H
    ref = curve.state(t)
    assert controller.step(t, H, offset_pose(ref, 0.0, 0.0, 1.4), ref)[0] == 0.0
    assert controller.z is None
    ref = curve.state(t + H)
    controller.step(t + H, H, offset_pose(ref, 0.0, 0.0, 0.3), ref)
    assert controller.turned is None and controller.z is not None
    # the law ran one step from the kept weights: within that step's learning of them, and
    # far from the zero weights a fresh start has
    moved = np.linalg.norm(controller.z[N_FIXED:] - learned)
    assert moved < 0.1 * np.linalg.norm(learned)


@pytest.mark.slow
def test_where_the_reference_stops_the_robot_comes_to_rest_by_it():
    """A circle that stops at 6 s: 4 s later the commands are at rest and the robot by the
    stop pose (the channel's gain u1d = v_r is zero there: the law hands the heading back)."""
    curve = Stopping(Circle(), 6.0)
    run = simulate_robot(UnicycleT3(), DiffDrive(pose=offset_pose(curve.state(0.0))), curve,
                         stop=10.0)
    rest = run.time >= 9.0
    assert np.all(np.isfinite(run.columns["v"])) and np.all(np.isfinite(run.columns["omega"]))
    assert np.max(np.abs(run.columns["v"][rest])) < 1e-6
    assert np.max(np.abs(run.columns["omega"][rest])) < 1e-6
    position, heading = run.late_max(9.0)
    assert position < 0.0036 and heading < 0.002            # 1 % of the start's offset


def test_a_start_command_outside_the_limits_is_brought_into_them():
    limits = TwistLimits(v_start=5.0, omega_start=20.0)
    v, omega = UnicycleT3(limits=limits).command
    assert omega == limits.max_turn_rate and v == 0.0
