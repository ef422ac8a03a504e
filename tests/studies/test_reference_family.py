"""harness/studies/reference_family.py: the family of references, its settings, its verdicts;
and the proposed controller on members of the family, the ones that diverged before
included, under the master written in the tests (tests/fmus/fmu_child.py), with the bounds
checked at every step."""
import math

import pytest

from conftest import run_child, slow_except
from harness.studies import reference_family as family


def test_the_family_is_the_one_the_study_names():
    members = family.members()
    starts = [m for m in members if not m.sine_amplitude]
    sines = [m for m in members if m.sine_amplitude]
    assert len(starts) == 2 * 61 and len(sines) == 4 * 5
    assert sorted({m.x1d_start for m in starts}) == [round(-3 + 0.1 * i, 1) for i in range(61)]
    assert max(m.sine_amplitude for m in sines) == 2.0
    assert {m.sine_frequency for m in sines} >= {0.3, 2.0}
    assert len({m.name for m in members}) == len(members)


def test_a_member_sets_reference_and_plant_together():
    s = family.Member(-1.3, offset=True).settings()
    assert s[("controller", "x1d_start")] == -1.3
    assert [s[("plant", f"x{i}_start")] for i in (1, 2, 3)] == pytest.approx([-0.8, 0.5, 0.5])
    s = family.Member(0.4, offset=False, sine_amplitude=2.0, sine_frequency=0.3).settings()
    assert [s[("plant", f"x{i}_start")] for i in (1, 2, 3)] == [0.4, 0.0, 0.0]
    assert (s[("controller", "u1d_sine_amplitude")],
            s[("controller", "u1d_sine_frequency")]) == (2.0, 0.3)


def row(controller, case, late=0.001, peak=(3.0, 4.0), x3e=0.1, ended="completed"):
    return {"controller": controller, "case": case, "ended": ended, "late_max_abs_e": late,
            "peak_u": list(peak), "rmse": {"x1e": 0.0, "x2e": 0.0, "x3e": x3e}}


def test_verdicts_check_each_target():
    rows = [row("MPCController", c, x3e=0.1) for c in "abcde"] + [
        row("T3Controller", "a"), row("T3Controller", "b", peak=(3.0, 50.5)),
        row("T3Controller", "c", late=0.06), row("T3Controller", "d", x3e=0.21),
        row("T3Controller", "e", ended="error: diverged"), row("T3Controller", "f")]
    v = family.verdicts(rows)
    assert [v[c]["ok"] for c in "abcdef"] == [True, False, False, False, False, True]
    assert not v["b"]["u_bound"] and not v["c"]["late_bound"] and not v["d"]["rmse_vs_mpc"]
    assert not v["e"]["finite"] and v["f"]["rmse_vs_mpc"] is None


# x1d(0) 0.8 diverged to 1e12 with the floor, 0.5 recovered only after |u| = 182, 1 and
# 1.1 start with g_d at or across zero; the sine makes u1d negative for seconds
MEMBERS = [family.Member(0.5), family.Member(0.8), family.Member(1.0), family.Member(1.1),
           family.Member(1.0, offset=False), family.Member(-1.2),
           family.Member(2.0, True, 2.0, 0.3)]


@pytest.fixture(scope="module")
def loops(dist):
    """loops(member, controller): fmu_child's 20 s loop of the member with the controller FMU,
    run once in this module however many tests assert on it."""
    done = {}

    def loop(member, controller="T3Controller"):
        if (member, controller) not in done:
            settings = [f"{'c.' if fmu == 'controller' else ''}{name}={value}"
                        for (fmu, name), value in member.settings().items()]
            done[member, controller] = run_child("loop", dist, "controller-first", 20.0,
                                                 *settings, f"controller={controller}")
        return done[member, controller]
    return loop


@pytest.mark.parametrize("member", slow_except(MEMBERS, MEMBERS[1]), ids=lambda m: m.name)
def test_the_proposed_controller_holds_on_the_family(loops, member):
    r = loops(member)
    assert "failed_at" not in r, r
    assert all(math.isfinite(u) and u <= family.U_BOUND for u in r["peak_u"]), r
    assert max(r["late_max"]) < family.LATE_BOUND, r
    assert max(r["late_max"]) < 0.02, r        # the proposed controller's level, nearly


@pytest.mark.slow
def test_on_a_member_where_g_d_starts_at_zero_x3e_stays_within_twice_the_mpc(loops):
    member = family.Member(1.0)
    t3, mpc = loops(member), loops(member, "MPCController")
    assert t3["rmse"][2] <= family.RMSE_FACTOR * mpc["rmse"][2], (t3, mpc)
