"""Input shapers and moving-average filters (trajsim.planners.shaping) against their references:
the published shaper tables and insensitivity widths (Singer & Seering 1990; Singhose, Seering &
Singer 1994), the shifted copies summed by sampling, the double-S as three moving averages of a
step (Biagiotti & Melchiorri 2012), scipy's quadrature of the average; then the `shaper` key of
a scenario, its bad input, and the pipeline's mode hook with a stubbed modal analysis."""

from __future__ import annotations

import contextlib
import io
import math
import re
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from trajsim.cli import main
from trajsim.errors import ExitCode, ScenarioError
from trajsim.limits import JointLimits
from trajsim.pipeline import shaper_modes
from trajsim.pipeline.validate import validate
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.planners.polynomial import quintic
from trajsim.planners.shaping import (
    IMPULSE_KINDS,
    KEYS,
    KINDS,
    ShaperConfig,
    ShaperError,
    impulses,
    insensitivity,
    moving_average,
    residual_vibration,
    shape,
    shaper_config,
    shifted_sum,
)
from trajsim.scenario.parse import load_scenario
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

# The 5 % bands of the undamped shapers (EI at V = 0.05), as the classic figures give them.
PUBLISHED_BANDS = {"zv": (0.968, 1.032), "zvd": (0.856, 1.144), "ei": (0.800, 1.200), "zvdd": (0.760, 1.240)}
PUBLISHED_DURATION = {"zv": 0.5, "zvd": 1.0, "ei": 1.0, "zvdd": 1.5}  # in periods Td


def _limits(v: float, a: float, j: float, dof: int = 1) -> JointLimits:
    big = np.full(dof, 100.0)
    return JointLimits(-big, big, np.full(dof, v), np.full(dof, a), np.full(dof, j), np.full(dof, 1e3))


@pytest.mark.parametrize("kind", IMPULSE_KINDS)
def test_undamped_insensitivity_bands_are_the_published_ones(kind):
    a, t = impulses(kind, 1.0)
    r = np.linspace(0.5, 1.5, 100001)
    lo, hi = insensitivity(r, residual_vibration(a, t, 2 * np.pi * r))
    assert (lo, hi) == pytest.approx(PUBLISHED_BANDS[kind], abs=1.5e-3)
    assert t[-1] == pytest.approx(PUBLISHED_DURATION[kind])
    assert a.sum() == pytest.approx(1.0, abs=1e-15)


def test_undamped_amplitudes_are_the_tables():
    """Singer & Seering's ZV and ZVD, Singhose et al.'s ZVDD and EI at V = 0.05, as printed."""
    assert impulses("zv", 2.0)[0] == pytest.approx([0.5, 0.5])
    assert impulses("zvd", 2.0)[0] == pytest.approx([0.25, 0.5, 0.25])
    assert impulses("zvdd", 2.0)[0] == pytest.approx([0.125, 0.375, 0.375, 0.125])
    assert impulses("ei", 2.0)[0] == pytest.approx([0.2625, 0.475, 0.2625])
    assert impulses("zvd", 2.0)[1] == pytest.approx([0.0, 0.25, 0.5])  # Td = 0.5 s at 2 Hz


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(("zv", "zvd", "zvdd")), f=st.floats(0.2, 50.0), zeta=st.floats(0.0, 0.7))
def test_damped_zero_vibration_shapers_cancel_their_mode(kind, f, zeta):
    """V = 0 at the design frequency and damping; ZVD and ZVDD also have dV/dw = 0 there."""
    a, t = impulses(kind, f, zeta)
    w = 2 * np.pi * f
    assert residual_vibration(a, t, w, zeta) < 1e-12
    if kind != "zv":
        dw = 1e-4 * w
        slope = (residual_vibration(a, t, w + dw, zeta) - residual_vibration(a, t, w - dw, zeta)) / (2 * dw)
        assert abs(slope * w) < 1e-6


@pytest.mark.parametrize("tolerance", [0.02, 0.05, 0.1])
def test_undamped_ei_leaves_its_tolerance_at_the_design_frequency_and_zero_beside_it(tolerance):
    a, t = impulses("ei", 1.0, 0.0, tolerance)
    assert residual_vibration(a, t, 2 * np.pi, 0.0) == pytest.approx(tolerance, abs=1e-14)
    # V(r) = |(1+V)/2 cos(pi r) + (1-V)/2|: zeros where cos(pi r) = -(1-V)/(1+V), about 1 -+ 0.14
    r0 = math.acos(-(1 - tolerance) / (1 + tolerance)) / math.pi
    for r in (r0, 2 - r0):
        assert residual_vibration(a, t, 2 * np.pi * r) < 1e-12


@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.3, 0.5])
def test_damped_ei_meets_the_ei_conditions_on_a_dense_grid(zeta):
    """V evaluated afresh on a grid: the tolerance at a local maximum at the design frequency,
    a zero (to the grid's resolution) on either side, positive amplitudes summing to 1."""
    a, t = impulses("ei", 1.0, zeta)
    assert np.all(a > 0) and a.sum() == pytest.approx(1.0, abs=1e-15)
    r = np.linspace(0.4, 2.5, 210001)
    v = residual_vibration(a, t, 2 * np.pi * r, zeta)
    k = int(np.argmin(np.abs(r - 1.0)))
    assert v[k] == pytest.approx(0.05, abs=1e-9)
    assert v[k] >= v[k - 100 : k + 101].max() - 1e-12  # the hump's top
    assert v[:k].min() < 1e-4 and v[k:].min() < 1e-4


def test_damped_shapers_approach_the_undamped_ones():
    for kind in IMPULSE_KINDS:
        a0, t0 = impulses(kind, 3.0)
        a1, t1 = impulses(kind, 3.0, 1e-7)
        np.testing.assert_allclose(a1, a0, atol=1e-6)
        np.testing.assert_allclose(t1, t0, atol=1e-6)


def _references():
    rest = JointTask(np.array([[0.0, 1.0], [0.7, -0.4]]), np.array([0.0, 0.8]))
    return {
        "quintic": quintic(rest, _limits(5, 50, 1e3, 2)),
        "double_s": double_s(JointTask(np.array([[0.0, 1.0], [0.7, -0.4]])), _limits(2.0, 9.0, 80.0, 2)),
    }


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(("quintic", "double_s")),
    weights=st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=4),
    shifts=st.lists(st.floats(0.0, 1.5), min_size=4, max_size=4),
)
def test_shifted_sum_equals_the_copies_sampled(name, weights, shifts):
    """Every derivative of the one polynomial equals the sum of the shifted references sampled
    (held at their ends outside), before, inside and after."""
    ref = _references()[name]
    s = np.asarray(shifts[: len(weights)])
    out = shifted_sum(ref, weights, s)
    t = np.linspace(0.0, out.duration, 3001)
    knots = (ref.breakpoints[None, :] + s[:, None]).ravel()
    t = t[np.abs(t[:, None] - knots[None, :]).min(axis=1) > 1e-9]  # a jump's side is either's choice
    got = out.sample(t)
    for order in ("q", "qd", "qdd", "qddd"):
        want = sum(w * getattr(ref.sample(t - si), order) for w, si in zip(weights, s, strict=False))
        scale = 1.0 + np.abs(want).max()
        np.testing.assert_allclose(getattr(got, order), want, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("kind", IMPULSE_KINDS)
def test_a_shaped_reference_is_a_piecewise_polynomial_with_exact_extrema(kind):
    """Its range is exact (dense sampling never exceeds it, and comes within the next
    derivative's peak x the grid step of it); with positive amplitudes it is a convex mix, so no
    derivative's peak exceeds the reference's."""
    ref = _references()["double_s"]
    out, shaped = shape(ref, ShaperConfig(kind, (3.0,)))
    assert isinstance(out, PiecewisePolynomial)
    assert shaped.extra_duration_s == pytest.approx(impulses(kind, 3.0)[1][-1], abs=1e-12)
    assert out.duration == pytest.approx(ref.duration + shaped.extra_duration_s, abs=1e-12)
    t = np.linspace(0.0, out.duration, 200001)
    s = out.sample(t)
    for order, name in enumerate(("q", "qd", "qdd")):
        lo, hi = out.range(order)
        v = getattr(s, name)
        scale = 1.0 + np.abs(v).max()
        assert np.all(v.min(axis=0) >= lo - 1e-12 * scale) and np.all(v.max(axis=0) <= hi + 1e-12 * scale)
        reach = out.peak(order + 1).max() * (t[1] - t[0])
        np.testing.assert_allclose(v.min(axis=0), lo, rtol=0, atol=reach)
        np.testing.assert_allclose(v.max(axis=0), hi, rtol=0, atol=reach)
        assert np.all(out.peak(order) <= ref.peak(order) * (1 + 1e-12))
    np.testing.assert_allclose(s.q[-1], ref.sample(np.array([ref.duration])).q[0], atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    h=st.floats(0.05, 3.0),
    t1=st.floats(0.05, 2.0),
    f2=st.floats(0.05, 0.5),
    f3=st.floats(0.05, 1.0),
)
def test_three_moving_averages_of_a_step_are_the_double_s(h, t1, f2, f3):
    """A step of height h through moving averages T1 = h/v, T2 = v/a, T3 = a/j (T1 >= T2 >= T3)
    is trajsim's own time-optimal rest-to-rest double-S, to rounding on a dense grid (T1 >= T2 + T3
    and T2 >= T3: the profile reaches its velocity and acceleration limits). The first
    average of a step is the ramp of duration T1 (the integral of the box); the other two are
    `moving_average` itself, the shaper's cascade applied in either order."""
    t2 = f2 * t1
    t3 = f3 * t2
    v, a = h / t1, h / (t1 * t2)
    j = a / t3
    ds = double_s(JointTask(np.array([[0.0], [h]])), _limits(v, a, j))
    assert ds.duration == pytest.approx(t1 + t2 + t3, rel=1e-9)
    ramp = PiecewisePolynomial([0.0, t1], np.array([[v], [0.0]]))
    cascade, _ = shape(ramp, ShaperConfig("moving_average", (1 / t2, 1 / t3)))
    swapped = moving_average(moving_average(ramp, t3), t2)
    t = np.linspace(0.0, ds.duration, 20001)
    want = ds.sample(t)
    # Rounding of a derivative: relative to its own size and to the next one's over the move.
    scales = {"q": h + v * ds.duration, "qd": v + a * ds.duration, "qdd": a + j * ds.duration}
    for got in (cascade.sample(t), swapped.sample(t)):
        for name, scale in scales.items():
            err = np.abs(getattr(got, name) - getattr(want, name)).max()
            assert err <= 1e-12 * scale, (name, err, scale)


def test_moving_average_is_the_mean_over_its_window():
    """y(t) = (1/T) int_{t-T}^t r, by scipy's quadrature of the reference held at its ends."""
    ref = _references()["quintic"]
    T = 0.23
    out = moving_average(ref, T)
    assert out.duration == pytest.approx(ref.duration + T)
    for t in (0.05, 0.2, 0.5, 0.81, 0.95, out.duration):
        for j in range(2):
            mean = quad(lambda s, j=j: float(ref.sample(np.array([s])).q[0, j]), t - T, t,
                        points=[0.0, ref.duration], limit=200, epsabs=1e-13)[0] / T  # fmt: skip
            assert out.sample(np.array([t])).q[0, j] == pytest.approx(mean, abs=1e-11)


def test_moving_average_of_one_period_cancels_the_mode():
    """Biagiotti & Melchiorri 2012: (1 - e^{-sT})/(sT) is zero at f = 1/T, so the averaged
    move's acceleration has no spectral content there (the residual vibration it excites)."""
    ref = _references()["quintic"]
    f = 7.0
    out, _ = shape(ref, ShaperConfig("moving_average", (f,)))
    w = 2 * np.pi * f

    def spectrum(traj):
        def acc(t: float) -> float:
            return float(traj.sample(np.array([t])).qdd[0, 0])

        pts = list(traj.breakpoints[1:-1])
        re = quad(lambda t: acc(t) * np.cos(w * t), 0, traj.duration, points=pts, limit=400)[0]
        im = quad(lambda t: acc(t) * np.sin(w * t), 0, traj.duration, points=pts, limit=400)[0]
        return abs(complex(re, im))

    assert spectrum(ref) > 1e-2
    assert spectrum(out) < 1e-9 * spectrum(ref) + 1e-11


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({"kind": "zvx", "frequency_hz": 5.0}, "kind"),
        ({"kind": "zv"}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": 0.0}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": -3.0}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": float("nan")}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": float("inf")}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": True}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": "mode0"}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": "first"}, "frequency_hz"),
        ({"kind": "zv", "frequency_hz": [5.0, 6.0]}, "frequency_hz"),
        ({"kind": "moving_average", "frequency_hz": []}, "frequency_hz"),
        ({"kind": "zvd", "frequency_hz": 5.0, "damping": 1.0}, "damping"),
        ({"kind": "zvd", "frequency_hz": 5.0, "damping": -0.1}, "damping"),
        ({"kind": "zvd", "frequency_hz": 5.0, "damping": float("nan")}, "damping"),
        ({"kind": "zvd", "frequency_hz": 5.0, "tolerance": 0.1}, "tolerance"),
        ({"kind": "ei", "frequency_hz": 5.0, "tolerance": 0.0}, "tolerance"),
        ({"kind": "ei", "frequency_hz": 5.0, "damping": 0.6}, "damping"),
        ({"kind": "moving_average", "frequency_hz": 5.0, "damping": 0.1}, "damping"),
        ({"kind": "zv", "frequency_hz": 5.0, "freq": 1}, "freq"),
    ],
)
def test_bad_shaper_tables_name_their_key(table, key):
    with pytest.raises(ShaperError) as err:
        shaper_config(table)
    assert err.value.key == key


def test_mode_names_resolve_and_too_few_modes_are_refused():
    config = shaper_config({"kind": "moving_average", "frequency_hz": ["mode2", 4.0, "mode1"]})
    assert config.modes == (2, 1)
    assert config.with_modes([9.0, 12.5]).frequencies_hz == (12.5, 4.0, 9.0)
    with pytest.raises(ShaperError, match=r"mode 3.*finds 2"):
        shaper_config({"kind": "zv", "frequency_hz": "mode3"}).with_modes([9.0, 12.5])


SCENARIO = """
name = "shaped"
[robot]
model = "planar2"
home = [0.0, 0.0]
[sim]
timestep = 0.002
settle = 0.05
[controller]
kind = "computed_torque"
[task]
space = "joint"
waypoints = [[0.0, 0.0], [0.3, 0.2]]
times = [0.0, 0.4]
[[planners]]
kind = "quintic"
name = "plain"
[[planners]]
kind = "quintic"
name = "shaped"
shaper = {shaper}
"""


def _scenario(tmp_path: Path, shaper: str, extra: str = "") -> Path:
    path = tmp_path / "shaped.toml"
    path.write_text(SCENARIO.replace("{shaper}", shaper) + extra)
    return path


def _cli(path: Path) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["validate", str(path)])
    return code, err.getvalue()


def test_a_shaped_planner_plans_longer_by_the_shaper(tmp_path):
    planned = validate(load_scenario(_scenario(tmp_path, '{ kind = "zvd", frequency_hz = 5.0 }')))
    plain, shaped = planned["plain"], planned["shaped"]
    assert shaped.shaped is not None and plain.shaped is None
    assert shaped.reference.duration == pytest.approx(plain.reference.duration + 0.2, abs=1e-12)
    assert shaped.shaped.to_dict()["amplitudes"] == pytest.approx([0.25, 0.5, 0.25])
    assert shaped.shaped.unshaped is not shaped.reference


@pytest.mark.parametrize(
    ("shaper", "extra", "field"),
    [
        ('{ kind = "zz", frequency_hz = 5.0 }', "", "planners[1].shaper.kind"),
        ('{ kind = "zv", frequency_hz = -1.0 }', "", "planners[1].shaper.frequency_hz"),
        ('{ kind = "zv", frequency_hz = nan }', "", "planners[1].shaper.frequency_hz"),
        ('{ kind = "zv", frequency_hz = 5.0, damping = 1.5 }', "", "planners[1].shaper.damping"),
        ('{ kind = "zv", frequency_hz = 1e-200 }', "", "planners[1].shaper.frequency_hz"),  # lasts too long
        ('{ kind = "zvd", frequency_hz = 9800 }', "", "planners[1].shaper.frequency_hz"),  # within a step
        ('{ kind = "moving_average", frequency_hz = [5.0, 250.0] }', "", "planners[1].shaper.frequency_hz"),
        ('{ kind = "moving_average", frequency_hz = [5.0, 0] }', "", "planners[1].shaper.frequency_hz"),
        ('"zv"', "", "planners[1].shaper"),
        ('{ kind = "zv", frequency_hz = 5.0 }', '\n[[planners]]\nkind = "dmp"\ndemo_from = "plain"\n'
         'shaper = { kind = "zv", frequency_hz = 5.0 }\n', "planners[2].shaper"),
    ],
)
def test_bad_shapers_exit_2_with_one_line_naming_file_and_field(tmp_path, shaper, extra, field):
    path = _scenario(tmp_path, shaper, extra)
    code, err = _cli(path)
    assert code == ExitCode.BAD_INPUT
    assert err.count("\n") == 1 and str(path) in err and field in err, err


def test_a_shaper_just_below_half_the_simulation_rate_is_planned(tmp_path):
    """At this scenario's 2 ms step the shapers' limit is 250 Hz: 249 Hz plans (ZV's second impulse
    half a period, 2.008 ms, on)."""
    planned = validate(load_scenario(_scenario(tmp_path, '{ kind = "zv", frequency_hz = 249.0 }')))
    assert planned["shaped"].shaped.to_dict()["times_s"] == pytest.approx([0.0, 1 / 498.0])


def test_a_shaper_on_a_cartesian_planner_is_refused(tmp_path):
    path = tmp_path / "cartesian.toml"
    path.write_text(
        '[robot]\nmodel = "panda"\n[task]\nspace = "cartesian"\n'
        "waypoints = [[0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0], [0.5, 0.1, 0.5, 1.0, 0.0, 0.0, 0.0]]\n"
        "times = [0.0, 1.0]\n"
        '[[planners]]\nkind = "cartesian_linear"\nshaper = { kind = "zv", frequency_hz = 5.0 }\n'
    )
    code, err = _cli(path)
    assert code == ExitCode.BAD_INPUT and "planners[0].shaper" in err and "Cartesian" in err, err


def test_mode_frequencies_come_from_the_modal_analysis_at_the_end_pose(tmp_path, monkeypatch):
    seen = []

    def stub(robot, plant, controller, q):
        seen.append(np.array(q))
        return [4.0, 11.0]

    monkeypatch.setattr(shaper_modes, "modes_hz", stub)
    extra = ('\n[[planners]]\nkind = "septic"\nname = "also"\n'
             'shaper = { kind = "zvd", frequency_hz = "mode1" }\n')
    planned = validate(load_scenario(_scenario(tmp_path, '{ kind = "zv", frequency_hz = "mode2" }', extra)))
    assert planned["shaped"].shaped.config.frequencies_hz == (11.0,)
    assert planned["shaped"].shaped.extra_duration_s == pytest.approx(0.5 / 11.0)
    assert planned["also"].shaped.config.frequencies_hz == (4.0,)
    assert len(seen) == 1  # one analysis of the end pose for both planners
    np.testing.assert_array_equal(seen[0], [0.3, 0.2])


def test_a_mode_the_analysis_does_not_find_exits_2(tmp_path, monkeypatch):
    monkeypatch.setattr(shaper_modes, "modes_hz", lambda *args: [4.0, 11.0])
    path = _scenario(tmp_path, '{ kind = "zv", frequency_hz = "mode3" }')
    code, err = _cli(path)
    assert code == ExitCode.BAD_INPUT
    assert err.count("\n") == 1 and "planners[1].shaper.frequency_hz" in err and "mode 3" in err, err


def test_without_a_modal_analysis_a_mode_name_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(shaper_modes, "ANALYSIS", "trajsim.sim._no_such_analysis")
    scenario = load_scenario(_scenario(tmp_path, '{ kind = "ei", frequency_hz = "mode1" }'))
    with pytest.raises(ScenarioError, match="mode frequencies need the modal analysis") as err:
        validate(scenario)
    assert err.value.field == "planners[1].shaper.frequency_hz"


def test_documented_shaper_keys_and_kinds_are_the_parsers():
    """docs/scenarios.md's "Input shapers" table: a row per key `shaper_config` takes, every kind named."""
    text = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    section = text.split("\n## Input shapers", 1)[1].split("\n## ", 1)[0]
    rows = {m[1]: line for line in section.splitlines() if (m := re.match(r"^\| `([a-z_]+)` \|", line))}
    assert set(rows) == set(KEYS)
    assert all(f'"{k}"' in rows["kind"] for k in KINDS)


def test_the_python_api_shapes_too():
    import trajsim
    from trajsim.errors import PlannerError

    move = ("quintic", [[0.0], [1.0]], [0.0, 1.0])
    plain = trajsim.plan(*move)
    shaped = trajsim.plan(*move, shaper={"kind": "zv", "frequency_hz": 4.0})
    assert shaped.duration == pytest.approx(1.125)
    t = np.linspace(0.0, 1.125, 101)
    both = 0.5 * (plain.sample(t).q + plain.sample(t - 0.125).q)  # ZV undamped: two halves, Td / 2 apart
    np.testing.assert_allclose(shaped.sample(t).q, both, atol=1e-12)
    with pytest.raises(PlannerError, match=r"`shaper.damping`"):
        trajsim.plan(*move, shaper={"kind": "zv", "frequency_hz": 4.0, "damping": 2})
    with pytest.raises(PlannerError, match="names a mode"):
        trajsim.plan(*move, shaper={"kind": "zv", "frequency_hz": "mode1"})
