"""Scenario `kind` -> planner factory; unknown kinds list the known ones.

A planner module registers its factories with `@register(...)`. Every module
of `trajsim.planners` and its family folders is imported on first lookup, so adding a planner is
adding a module. A planner from another package is found through its entry point in the group
`trajsim.planners` (`name = "module:factory"`, the name its kind): the module is imported after
the built-in ones and must register that kind; one that fails to (an import error, a kind a
built-in already has) is recorded as broken, and only that kind refuses to plan.

A factory is called as ``factory(task, limits, **options)`` where `task` is a `JointTask`
(space "joint") or `CartesianTask` (space "cartesian"), `limits` the planner's resolved
`JointLimits`, and `options` the remaining keys of its `[[planners]]` table. It returns a `Trajectory`, an
`OnlineGenerator`, or (Cartesian) a `PoseTrajectory`, and raises `ValueError`
naming the argument on bad input.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from trajsim.errors import PlannerError
from trajsim.strict_numbers import described, first_non_number, is_number


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner kind.

    Attributes:
        kind: the scenario `kind` string.
        factory: callable building the reference.
        space: "joint" or "cartesian" (which task it takes).
        options: the `[[planners]]` keys it accepts besides the common ones.
        summary: one line for `trajsim list planners`.
        online: True when it returns an `OnlineGenerator`.
        needs_times: True when the task must give `times`.
        requires: the pip extra that provides it, if optional.
        package: the distribution that provides it ("trajsim" for the built-in kinds).
        options_from: for a factory that takes its options as **kwargs, the function it passes
            them to, whose keyword defaults `check_options` judges them by.
    """

    kind: str
    factory: Callable[..., Any]
    space: str
    options: frozenset[str] = field(default_factory=frozenset)
    summary: str = ""
    online: bool = False
    needs_times: bool = False
    requires: str | None = None
    package: str = "trajsim"
    options_from: Callable[..., Any] | None = None

    @property
    def shapeable(self) -> bool:
        """Whether a `shaper` may filter its reference: a joint-space one, planned offline
        (`trajsim.planners.shaping` convolves a whole piecewise polynomial)."""
        return self.space == "joint" and not self.online


class OptionError(PlannerError):
    """A planner option refused by `check_options`: `key` names it (or its element,
    `acceleration[1]`), `why` says why, `unknown` whether the kind takes no such option."""

    def __init__(self, key: str, why: str, unknown: bool = False) -> None:
        super().__init__(why)
        self.key, self.why, self.unknown = key, why, unknown


def check_options(spec: PlannerSpec, options: Mapping[str, Any], hidden: Collection[str] = ()) -> None:
    """Refuse an option `spec` does not take, or one of the wrong kind, judged by the factory's
    default: a bool default is a flag (true or false only), a string default takes a string, and
    None or a number takes a number or a list of numbers, never a string or a boolean (TOML
    booleans are Python ints, so `duration = true` ran as 1 s; the factories' `float()` read
    `duration = "1.5"` as 1.5). The one check of planner options, for scenarios
    (`scenario.parse`) and `trajsim.plan`. Options a factory takes as **kwargs (the DMPs') are
    judged by the defaults of the function it passes them to (`options_from`), else left to it.
    `hidden`: accepted names not to list.
    """
    parameters = dict(inspect.signature(spec.options_from).parameters) if spec.options_from else {}
    parameters.update(inspect.signature(spec.factory).parameters)
    for key, value in options.items():
        if key not in spec.options:
            accepted = ", ".join(sorted(set(spec.options) - set(hidden))) or "none"
            why = f"planner kind {spec.kind!r} takes no option {key!r}; options: {accepted}"
            raise OptionError(key, why, unknown=True)
        if key not in parameters or parameters[key].kind == inspect.Parameter.VAR_KEYWORD:
            continue  # taken as **kwargs with no `options_from` default: the factory checks it
        check_kind(key, value, parameters[key].default)


def check_kind(key: str, value: Any, default: Any) -> None:
    """Refuse `value` for option `key` unless it is of the kind `default` is (`check_options`);
    an `OptionError` naming the option, or its element (`acceleration[1]`) in a list."""
    if value is None and default is None:  # the API's way of leaving an option at its default
        return
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise OptionError(key, f"must be true or false, got {described(value)}")
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise OptionError(key, f"must be a string, got {described(value)}")
    elif isinstance(value, list | tuple):
        found = first_non_number(value)
        if found is not None:
            raise OptionError(f"{key}{found[0]}", f"must be a number, got {described(found[1])}")
    elif not is_number(value):
        raise OptionError(key, f"must be a number, got {described(value)}")


ENTRY_POINT_GROUP = "trajsim.planners"
"""The entry-point group in which other packages name their planners (`_load_plugins`)."""

_REGISTRY: dict[str, PlannerSpec] = {}
_UNAVAILABLE: dict[str, str] = {}
_BROKEN: dict[str, str] = {}
"""Plugin kinds that could not be loaded: kind -> the one line that says why."""
_loaded = False


def register(
    kind: str,
    *,
    space: str = "joint",
    options: tuple[str, ...] = (),
    summary: str = "",
    online: bool = False,
    needs_times: bool = False,
    requires: str | None = None,
    options_from: Callable[..., Any] | None = None,
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator: register `factory` under `kind` (the arguments: `PlannerSpec`'s)."""
    if space not in ("joint", "cartesian"):
        raise ValueError(f"`space` must be 'joint' or 'cartesian', got {space!r}")

    def decorate(factory: Callable[..., Any]) -> Callable[..., Any]:
        if kind in _REGISTRY:
            raise ValueError(f"planner kind {kind!r} is registered twice")
        _REGISTRY[kind] = PlannerSpec(
            kind, factory, space, frozenset(options), summary, online, needs_times, requires,
            options_from=options_from,
        )
        return factory

    return decorate


def mark_unavailable(kind: str, hint: str) -> None:
    """Record an optional kind whose dependency is missing, with how to install it."""
    _UNAVAILABLE[kind] = hint


def _load() -> None:
    global _loaded
    if _loaded:
        return
    import trajsim.planners as pkg

    # Every module, family folders (double_s/, dmp/, cartesian/) included, in name order.
    found = pkgutil.walk_packages(pkg.__path__, prefix=f"{pkg.__name__}.")
    for info in sorted(found, key=lambda m: m.name):
        if info.name != f"{pkg.__name__}.registry":
            importlib.import_module(info.name)
    _load_plugins()
    _loaded = True  # only once every module imported: a failed import is retried, not hidden


def _load_plugins() -> None:
    """Import the planners other packages name in the `trajsim.planners` entry-point group.

    Each is guarded: a plugin that raises on import, names a kind a built-in (or an earlier
    plugin) has, or does not register the kind its entry point names is recorded in `_BROKEN`
    with one line saying so, and every other planner is unaffected.
    """
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        package = ep.dist.name if ep.dist is not None else "?"
        where = f"planner plugin {ep.name!r} ({ep.value}, from package {package!r})"
        if ep.name in _REGISTRY:
            owner = _REGISTRY[ep.name].package
            _BROKEN.setdefault(ep.name, f"{where}: the kind {ep.name!r} is already {owner}'s; rename it")
            continue
        try:
            factory = ep.load()
        except Exception as exc:  # anything a third-party import can raise
            _BROKEN[ep.name] = f"{where} cannot be loaded: {type(exc).__name__}: {exc}"
            _REGISTRY.pop(ep.name, None)
            continue
        spec = _REGISTRY.get(ep.name)
        if spec is None or spec.factory is not factory:
            why = f"does not register the kind {ep.name!r} with that factory (@register({ep.name!r}, ...))"
            _BROKEN[ep.name] = f"{where} {why}"
            continue
        _REGISTRY[ep.name] = replace(spec, package=package)


def broken() -> dict[str, str]:
    """Plugin kinds that could not be loaded, each with the one line that says why."""
    _load()
    return dict(_BROKEN)


def get(kind: str) -> PlannerSpec:
    """The spec of `kind`; a `PlannerError` listing the known kinds otherwise."""
    _load()
    if kind in _REGISTRY:
        return _REGISTRY[kind]
    if kind in _UNAVAILABLE:
        raise PlannerError(f"planner kind {kind!r} is not available: {_UNAVAILABLE[kind]}")
    if kind in _BROKEN:
        raise PlannerError(_BROKEN[kind])
    raise PlannerError(f"unknown planner kind {kind!r}; known: {', '.join(known())}")


def known() -> list[str]:
    """All registered kinds, sorted."""
    _load()
    return sorted(_REGISTRY)


def specs() -> list[PlannerSpec]:
    """All registered specs, sorted by kind."""
    _load()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]
