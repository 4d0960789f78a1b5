"""Every registered planner option is judged by its kind (`registry.check_options`): a number is
never a string or a boolean, a flag only true or false, a name only a string.

The factories `float()` an option, which read `duration = "1.5"` as 1.5 and `true` as 1: each
kind's options are listed from the registry itself (the factory's signature, or for the DMPs
`JointDMP.fit`'s), so a planner added later is checked here without being named.
"""

from __future__ import annotations

import inspect

import pytest

from trajsim.planners import registry


def _judged() -> list[tuple[str, str, object]]:
    """(kind, option, default) for every option whose kind a default fixes."""
    out = []
    for spec in registry.specs():
        params = dict(inspect.signature(spec.options_from).parameters) if spec.options_from else {}
        params.update(inspect.signature(spec.factory).parameters)
        for key in sorted(spec.options):
            if key in params and params[key].kind != inspect.Parameter.VAR_KEYWORD:
                out.append((spec.kind, key, params[key].default))
    return out


JUDGED = _judged()


def test_every_option_but_demo_from_has_a_kind() -> None:
    """Only `demo_from` (a planner's label, checked against the scenario) is left to its reader."""
    judged = {(kind, key) for kind, key, _ in JUDGED}
    left = {(s.kind, k) for s in registry.specs() for k in s.options} - judged
    assert {k for _, k in left} <= {"demo_from"}, sorted(left)
    assert any(kind == "dmp" and key == "tau" for kind, key, _ in JUDGED)  # via JointDMP.fit


def _wrong(default: object) -> list[object]:
    if isinstance(default, bool):
        return [1, 0.0, "true", [True]]
    if isinstance(default, str):
        return [1, 2.5, True, [default]]
    return ["1.5", "2", True, False, {"a": 1}]


@pytest.mark.parametrize(("kind", "key", "default"), JUDGED, ids=[f"{k}.{o}" for k, o, _ in JUDGED])
def test_an_option_of_the_wrong_kind_is_refused_and_its_own_kind_passes(kind, key, default) -> None:
    spec = registry.get(kind)
    said = r"^must be (a number|a string|true or false), got "
    for value in _wrong(default):
        with pytest.raises(registry.OptionError, match=said) as info:
            registry.check_options(spec, {key: value})
        assert info.value.key == key and not info.value.unknown
    right = default if default is not None else 1.0
    registry.check_options(spec, {key: right})  # the default's own kind is never refused


def test_a_string_or_boolean_in_a_list_option_names_its_element() -> None:
    spec = registry.get("lspb")
    registry.check_options(spec, {"acceleration": [50.0, 60]})
    for bad, said in (("60", 'the string "60"'), (True, "the boolean true")):
        with pytest.raises(registry.OptionError, match=f"^must be a number, got {said}$") as info:
            registry.check_options(spec, {"acceleration": [50.0, bad]})
        assert info.value.key == "acceleration[1]"
