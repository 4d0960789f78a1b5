"""Baseline gates: a planted regression fails with a message naming it; equal results pass."""

from __future__ import annotations

import copy

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.bench.compare import changes
from trajsim.bench.gates import (
    baseline_failures,
    bound,
    gated_metrics,
    gated_names,
    parse_tolerances,
    regressed,
)


def entry(rms: float = 1e-4, ldlj: float = -5.3, samples: int = 0, status: str = "ok") -> dict:
    return {
        "scenario": "s",
        "planners": {
            "quintic": {
                "kind": "quintic",
                "status": status,
                "error": None,
                "metrics": {
                    "tracking_rms_rad": rms,
                    "ldlj_ref": ldlj,
                    "planning_time_ms": 1.0,
                    "sim_steps_per_s": 1e4,
                    "violations": {"reference": {"velocity": {"samples": samples, "worst_excess": 0.0}}},
                },
            }
        },
    }


def test_identical_results_pass() -> None:
    base = {"scenarios": {"s": entry()}}
    assert baseline_failures(base, {"s": copy.deepcopy(entry())}, parse_tolerances([])) == []


def test_planted_regression_is_named() -> None:
    base = {"scenarios": {"s": entry(rms=1e-5)}}  # a better number than today's
    failures = baseline_failures(base, {"s": entry(rms=1e-4)}, parse_tolerances([]))
    assert len(failures) == 1
    assert "s: quintic.tracking_rms_rad = 0.0001 regressed: baseline 1e-05" in failures[0]


def test_tolerance_and_direction() -> None:
    base = {"scenarios": {"s": entry(rms=1e-4, ldlj=-5.0)}}
    within = entry(rms=1.05e-4, ldlj=-5.2)
    assert baseline_failures(base, {"s": within}, parse_tolerances(["0.1"])) == []
    tight = baseline_failures(base, {"s": within}, parse_tolerances(["0.1", "tracking_rms_rad=0.01"]))
    assert [f.split(" =")[0] for f in tight] == ["s: quintic.tracking_rms_rad"]
    rougher = baseline_failures(base, {"s": entry(rms=1e-4, ldlj=-6.0)}, parse_tolerances([]))
    assert [f.split(" =")[0] for f in rougher] == ["s: quintic.ldlj_ref"]
    faster = entry(rms=1e-4, ldlj=-5.0)
    faster["planners"]["quintic"]["metrics"]["planning_time_ms"] = 1e6  # timing is never gated
    assert baseline_failures(base, {"s": faster}, parse_tolerances([])) == []


def test_new_violations_and_status_changes_fail() -> None:
    base = {"scenarios": {"s": entry()}}
    assert (
        "violations.reference.velocity.samples"
        in baseline_failures(base, {"s": entry(samples=3)}, parse_tolerances([]))[0]
    )
    assert "status diverged" in baseline_failures(base, {"s": entry(status="diverged")}, {})[0]
    missing = entry()
    missing["planners"] = {}
    assert "missing" in baseline_failures(base, {"s": missing}, {})[0]


def test_single_run_json_works_as_a_baseline() -> None:
    assert baseline_failures(entry(rms=1e-6), {"s": entry(rms=1e-4)}, {"*": 0.1})


@pytest.mark.parametrize(
    ("spec", "why"),
    [("abc", "must be VALUE or METRIC=VALUE"), ("tracking_rms_rad=-1", "must be a number >= 0"),
     ("tracking_rms_rad=nan", "must be a number >= 0"),
     ("trackng_rms_rad=0.2", "'trackng_rms_rad' is not a gated"),
     ("violations.simulation.torque.time_s=1", "not a gated metric"),
     ("planning_time_ms=1", "not a gated metric")],
)  # fmt: skip
def test_bad_tolerance(spec: str, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        parse_tolerances([spec])


def test_every_gated_metric_takes_a_tolerance() -> None:
    """The names `--tolerance` accepts are exactly those `gated_metrics` yields for a full entry."""
    full = entry(samples=1)["planners"]["quintic"]["metrics"]
    names = {key for key, _, _ in gated_metrics(full)}
    assert names <= set(gated_names())
    assert parse_tolerances([f"{n}=0.5" for n in gated_names()]) == {
        "*": 0.1,
        **dict.fromkeys(gated_names(), 0.5),
    }


def test_a_run_that_stops_settling_regresses() -> None:
    """settling_time_s None is "never settled within the log": worse than any time, gated as +inf."""
    settled, never = entry(), entry()
    settled["planners"]["quintic"]["metrics"]["settling_time_s"] = 0.12
    never["planners"]["quintic"]["metrics"]["settling_time_s"] = None
    failures = baseline_failures({"scenarios": {"s": settled}}, {"s": never}, parse_tolerances([]))
    assert failures == ["s: quintic.settling_time_s = inf regressed: baseline 0.12, bound 0.132"]
    assert baseline_failures({"scenarios": {"s": never}}, {"s": settled}, parse_tolerances([])) == []
    assert baseline_failures({"scenarios": {"s": never}}, {"s": never}, parse_tolerances([])) == []

values = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(was=values, now=values, tol=st.floats(0.0, 2.0),
       key=st.sampled_from(["tracking_rms_rad", "ldlj_ref", "ringing_rad"]))  # fmt: skip
def test_compare_and_the_baseline_gate_apply_one_rule(was: float, now: float, tol: float, key: str) -> None:
    """`regressed` (what `compare` marks) fails exactly where `baseline_failures` does, on the
    metric's worse side of `bound`: beyond tol |was| + the larger of ABSOLUTE_SLACK and the
    metric's resolution."""
    doc = lambda v: {"scenario": "s", "planners": {"p": {"status": "ok", "metrics": {key: v}}}}  # noqa: E731
    lower = key != "ldlj_ref"
    failed = baseline_failures(doc(was), {"s": doc(now)}, {"*": tol})
    assert bool(failed) == regressed(was, now, lower, tol, key)
    limit = bound(was, lower, tol, key)
    assert regressed(was, now, lower, tol, key) == ((now > limit) if lower else (now < limit))


def test_ringing_below_a_microradian_is_no_regression() -> None:
    """A rigid, exactly known arm's ringing flips between 0 and ~1e-7 rad with the fit's last
    steps (quickstart's cubic read 0, then 1.57e-7): within `ringing_rad`'s 1e-6 rad resolution,
    no regression; 0 -> 2e-6 rad is one. Other metrics keep the exact 1e-12 slack."""
    doc = lambda key, v: {"scenario": "s", "planners": {"p": {"status": "ok", "metrics": {key: v}}}}  # noqa: E731
    assert baseline_failures(doc("ringing_rad", 0.0), {"s": doc("ringing_rad", 1.57e-7)}, {"*": 0.1}) == []
    failed = baseline_failures(doc("ringing_rad", 0.0), {"s": doc("ringing_rad", 2e-6)}, {"*": 0.1})
    assert failed == ["s: p.ringing_rad = 2e-06 regressed: baseline 0, bound 1e-06"]
    assert baseline_failures(doc("residual_vibration_rad", 0.0), {"s": doc("residual_vibration_rad", 1e-9)},
                             {"*": 0.1})  # fmt: skip


def test_compare_reads_each_metrics_direction_and_null_rule() -> None:
    """Lower-is-better down is better, higher-is-better down is worse, a frequency only changes;
    a settling that stops happening is +inf: worse, and gated; a timing is not gated."""
    def jerk(samples: int, excess: float) -> dict:
        return {"simulation": {"jerk": {"samples": samples, "worst_excess": excess}}}

    old = {"tracking_rms_rad": 2e-4, "ldlj_ref": -5.0, "ringing_hz": 12.0, "settling_time_s": 0.1,
           "planning_time_ms": 1.0, "violations": jerk(0, 0.0)}  # fmt: skip
    new = {"tracking_rms_rad": 1e-4, "ldlj_ref": -6.0, "ringing_hz": 15.0, "settling_time_s": None,
           "planning_time_ms": 1.0, "violations": jerk(3, 0.5)}  # fmt: skip
    doc = lambda m: {"scenario": "s", "planners": {"p": {"status": "ok", "metrics": m}}}  # noqa: E731
    found = {c.metric: c for c in changes(doc(old), doc(new), {"*": 0.1})}
    assert {k: (c.verdict, c.gated) for k, c in found.items()} == {
        "tracking_rms_rad": ("better", True), "ldlj_ref": ("worse", True), "ringing_hz": ("changed", False),
        "settling_time_s": ("worse", True), "planning_time_ms": ("same", False),
        "violations.simulation.jerk.samples": ("worse", True),
        "violations.simulation.jerk.worst_excess": ("worse", True),
    }  # fmt: skip
    assert found["tracking_rms_rad"].relative == pytest.approx(-0.5)
    # `regressed` is the gate's own verdict per metric: exactly the metrics baseline_failures names.
    failed = baseline_failures(doc(old), {"s": doc(new)}, {"*": 0.1})
    named = sorted(f.split(" =")[0][len("s: p.") :] for f in failed)
    assert sorted(k for k, c in found.items() if c.regressed) == named
    assert named == ["ldlj_ref", "settling_time_s", "violations.simulation.jerk.samples",
                     "violations.simulation.jerk.worst_excess"]  # fmt: skip
    assert found["settling_time_s"].b == float("inf") and found["settling_time_s"].delta is None


def test_a_zero_tolerance_gates_exactly() -> None:
    """`--tolerance 0` is allowed (a number >= 0): equal results pass, any worse value beyond
    rounding fails, and a per-metric 0 leaves the others at the default."""
    assert parse_tolerances(["0"]) == {"*": 0.0}
    assert parse_tolerances(["tracking_rms_rad=0"]) == {"*": 0.1, "tracking_rms_rad": 0.0}
    base = {"scenarios": {"s": entry(rms=1e-4)}}
    assert baseline_failures(base, {"s": entry(rms=1e-4)}, parse_tolerances(["0"])) == []
    worse = baseline_failures(base, {"s": entry(rms=1.001e-4)}, parse_tolerances(["0"]))
    assert [f.split(" =")[0] for f in worse] == ["s: quintic.tracking_rms_rad"]


def test_a_planner_failing_in_the_baseline_too_is_no_status_regression() -> None:
    """Only a planner that was ok and no longer is fails on its status: one that failed in the
    baseline and still fails (or now runs) is no regression of it."""
    base = {"scenarios": {"s": entry(status="diverged")}}
    assert baseline_failures(base, {"s": entry(status="diverged")}, parse_tolerances([])) == []
    assert baseline_failures(base, {"s": entry(status="error")}, parse_tolerances([])) == []
    assert baseline_failures(base, {"s": entry()}, parse_tolerances([])) == []


def test_a_metric_missing_now_does_not_hide_the_next_ones_regression() -> None:
    """A metric the baseline has and today's run lacks is skipped, not the end of the comparison:
    ldlj_ref (after tracking_rms_rad in the catalogue's order) still regresses."""
    base = {"scenarios": {"s": entry(rms=1e-4, ldlj=-5.0)}}
    now = entry(rms=1e-4, ldlj=-6.0)
    del now["planners"]["quintic"]["metrics"]["tracking_rms_rad"]
    failures = baseline_failures(base, {"s": now}, parse_tolerances([]))
    assert [f.split(" =")[0] for f in failures] == ["s: quintic.ldlj_ref"]
