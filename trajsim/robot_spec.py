"""Robot descriptions without MuJoCo: model file, joints, limits, home, end-effector site.

Each shipped robot lives in `trajsim/robots/<name>/` (package data) with its MJCF and a sidecar
`robot.toml` holding what MJCF cannot: velocity, acceleration and jerk limits,
each with its source. Reading it needs no MuJoCo, so a scenario is checked
against its robot before anything heavy loads.
"""

from __future__ import annotations

import importlib.util
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from trajsim.interface.profile import InterfaceProfile, ProfileError, parse_interfaces
from trajsim.limits import KINDS, JointLimits, check_within
from trajsim.plant.config import check_plant_table

ROBOTS_DIR = Path(str(resources.files("trajsim") / "robots"))
"""Where the shipped robots live: the package data folder `trajsim/robots/`, found through
`importlib.resources` so that a wheel install finds them as an editable one does (MuJoCo
needs real files: pip always unpacks a wheel, so the folder is a real directory)."""


@dataclass(frozen=True)
class RobotSpec:
    """What trajsim knows about a robot before loading it.

    Attributes:
        name: short name ("panda", "ur5e", "planar2", "jaco" or the file stem).
        mjcf: path of the MJCF file to load.
        joint_names: the actuated joints, in reference order.
        limits: their `JointLimits`.
        home: a configuration inside the limits (rad).
        ee_site: the end-effector site.
        sources: where each number came from, by quantity.
        mjcf_edits: changes made to the MJCF at load time (see `MJCF_EDITS`); empty for
            models written for trajsim.
        plant: the sidecar's `[plant]` table, the realistic preset (keys of
            `trajsim.plant.config.PLANT_KEYS`, `identified_friction`, `sources`); empty when none.
        sidecar: the `robot.toml` this came from (named in errors about its values).
        interfaces: its controller interface profiles (`[interfaces.<name>]`), in the file's
            order, the first the default; empty when it has none (`trajsim.interface.profile`).
    """

    name: str
    mjcf: Path
    joint_names: tuple[str, ...]
    limits: JointLimits
    home: np.ndarray
    ee_site: str
    sources: dict[str, str] = field(default_factory=dict)
    # Edits `load_robot` applies through `mujoco.MjSpec` before compiling, for a model used as
    # someone else ships it (dm_control's Jaco); names from `MJCF_EDITS`.
    mjcf_edits: tuple[str, ...] = ()
    plant: dict = field(default_factory=dict)
    sidecar: Path | None = None
    interfaces: dict[str, InterfaceProfile] = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return len(self.joint_names)


SIDECAR = "robot.toml"
"""The file next to an MJCF that holds what MJCF cannot (see trajsim/robots/README.md)."""

MJCF_EDITS = {
    "torque_actuators": "add one <motor> (gear 1, ctrlrange = +-torque limit) per joint, in order",
    "no_contacts": "set contype = conaffinity = 0 on every geom of the model",
    "sim_options": "timestep 0.001 s, implicitfast integrator",
    "floor": "add a non-colliding floor plane and a light, for looks",
}
"""What `mjcf_edits` in a sidecar may name."""

_PACKAGE_PREFIX = "package:"
_LIMIT_KEYS = ("position_lower", "position_upper", *KINDS[1:])
_SOURCE_KEYS = KINDS
_TOP_KEYS = {
    "name", "mjcf", "joints", "ee_site", "home", "limits", "sources", "mjcf_edits", "description", "plant",
    "interfaces",
}  # fmt: skip


def known_robots() -> list[str]:
    """Names of the shipped robots: the folders of `trajsim/robots/` that hold a `robot.toml`."""
    if not ROBOTS_DIR.is_dir():
        return []
    return sorted(p.parent.name for p in ROBOTS_DIR.glob(f"*/{SIDECAR}"))


def find_robot(name_or_path: str, base_dir: Path | None = None) -> RobotSpec:
    """The `RobotSpec` of a shipped robot or of an MJCF file with a sidecar `robot.toml`.

    Args:
        name_or_path: a shipped name (see `known_robots`), or a path to an MJCF file, to a
            `robot.toml`, or to a folder holding one. Relative paths resolve against `base_dir`.
        base_dir: folder for relative paths (e.g. the scenario's); default the working directory.

    Raises:
        ValueError: unknown name (lists the known ones), missing file, malformed sidecar, or a
            home configuration outside the position limits.
    """
    if not isinstance(name_or_path, str) or not name_or_path.strip():
        raise ValueError(f"`name_or_path` must be a robot name or a path, got {name_or_path!r}")
    known = known_robots()
    if name_or_path in known:
        return _read_sidecar(ROBOTS_DIR / name_or_path / SIDECAR, mjcf=None, default_name=name_or_path)
    path = Path(name_or_path).expanduser()
    looks_like_path = len(path.parts) > 1 or path.suffix.lower() in (".xml", ".mjcf", ".toml")
    beside = (Path(base_dir) if base_dir is not None else Path.cwd()) / path
    if not looks_like_path and (beside / SIDECAR).is_file():  # a robot folder beside the scenario
        looks_like_path = True
    if not looks_like_path:
        raise ValueError(
            f"unknown robot {name_or_path!r}; known robots: {', '.join(known)} (or a path to an MJCF file)"
        )
    if not path.is_absolute():
        path = (Path(base_dir) if base_dir is not None else Path.cwd()) / path
    if not path.exists():
        raise ValueError(f"robot {name_or_path!r}: file {path} does not exist")
    if path.is_dir():
        sidecar, mjcf = path / SIDECAR, None
    elif path.suffix.lower() == ".toml":
        sidecar, mjcf = path, None
    else:
        sidecar, mjcf = path.parent / SIDECAR, path
    if not sidecar.is_file():
        raise ValueError(
            f"robot {name_or_path!r}: no sidecar {sidecar} (joint names, limits, home and end-effector "
            "site live there; see trajsim/robots/README.md for the format)"
        )
    default_name = mjcf.stem if mjcf is not None else sidecar.parent.name
    return _read_sidecar(sidecar, mjcf=mjcf, default_name=default_name)


def _read_sidecar(sidecar: Path, mjcf: Path | None, default_name: str) -> RobotSpec:
    """Parse and validate one `robot.toml`; `mjcf` overrides its `mjcf` entry when given."""
    try:
        with sidecar.open("rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{sidecar}: not valid TOML: {exc}") from exc

    def bad(field_name: str, message: str) -> ValueError:
        return ValueError(f"{sidecar}: `{field_name}`: {message}")

    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise bad(unknown[0], f"unknown key; known: {', '.join(sorted(_TOP_KEYS))}")
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise bad("name", f"must be a non-empty string, got {name!r}")
    joints = doc.get("joints")
    if not (isinstance(joints, list) and joints and all(isinstance(j, str) and j for j in joints)):
        raise bad("joints", f"must be a non-empty list of joint names, got {joints!r}")
    if len(set(joints)) != len(joints):
        raise bad("joints", f"names must be unique, got {joints}")
    dof = len(joints)
    ee_site = doc.get("ee_site")
    if not isinstance(ee_site, str) or not ee_site:
        raise bad("ee_site", f"must be a site name, got {ee_site!r}")
    if mjcf is None:
        mjcf = _resolve_mjcf(sidecar, doc.get("mjcf"), bad)

    limits = _sidecar_limits(sidecar, doc.get("limits"), tuple(joints), bad)
    home = _numbers(doc.get("home"), dof, "home", sidecar=sidecar, vector_only=True)
    check_home(home, limits, f"{sidecar}: `home`")
    sources = _sidecar_sources(doc.get("sources"), bad)
    edits = doc.get("mjcf_edits", [])
    if not isinstance(edits, list) or any(e not in MJCF_EDITS for e in edits):
        raise bad("mjcf_edits", f"must be a list drawn from {', '.join(MJCF_EDITS)}, got {edits!r}")
    plant = doc.get("plant", {})
    if not isinstance(plant, dict):
        raise bad("plant", f"must be a table, got {plant!r}")
    check_plant_table(plant, str(sidecar), "plant", robot=True)
    try:
        interfaces = parse_interfaces(doc.get("interfaces"), dof)
    except ProfileError as exc:
        raise bad(exc.field, exc.message) from None
    return RobotSpec(
        name=name,
        mjcf=mjcf,
        joint_names=tuple(joints),
        limits=limits,
        home=home,
        ee_site=ee_site,
        sources={str(k): str(v) for k, v in sources.items()},
        mjcf_edits=tuple(edits),
        plant=plant,
        sidecar=sidecar,
        interfaces=interfaces,
    )


def _sidecar_limits(
    sidecar: Path, limits_doc: object, joints: tuple[str, ...], bad: Callable[[str, str], ValueError]
) -> JointLimits:
    """The sidecar's `[limits]`: exactly `_LIMIT_KEYS`, torque finite (it sets the ctrlrange);
    named by `joints`, so that every message about a joint names it as the robot does."""
    dof = len(joints)
    if not isinstance(limits_doc, dict):
        raise bad("limits", "missing table [limits]")
    missing = [k for k in _LIMIT_KEYS if k not in limits_doc]
    if missing or set(limits_doc) - set(_LIMIT_KEYS):
        extra = sorted(set(limits_doc) - set(_LIMIT_KEYS))
        raise bad(
            f"limits.{(missing or extra)[0]}",
            f"{'missing' if missing else 'unknown key'}; [limits] needs exactly {', '.join(_LIMIT_KEYS)}",
        )
    try:
        values = {k: _numbers(limits_doc[k], dof, f"limits.{k}") for k in _LIMIT_KEYS}
        limits = JointLimits(**values, names=joints)
    except ValueError as exc:
        raise ValueError(f"{sidecar}: {exc}") from exc
    if not np.all(np.isfinite(limits.torque)):
        raise bad("limits.torque", "must be finite: it sets the actuators' ctrlrange")
    return limits


def _sidecar_sources(sources: object, bad: Callable[[str, str], ValueError]) -> dict:
    """The sidecar's `[sources]`: where each number came from, one text per `_SOURCE_KEYS`."""
    if not isinstance(sources, dict):
        raise bad("sources", "missing table [sources] (where each number came from)")
    for key in _SOURCE_KEYS:
        if not isinstance(sources.get(key), str) or not sources[key].strip():
            raise bad(f"sources.{key}", "must cite where the limit came from (or say it was chosen, and why)")
    return sources


def check_home(home: np.ndarray, limits: JointLimits, where: str) -> None:
    """Raise ValueError unless `home` is `limits.dof` finite numbers within the position
    limits, bounds included (the rule and why: `trajsim.limits.check_within`)."""
    home = np.asarray(home, dtype=float)
    if home.shape != (limits.dof,) or not np.all(np.isfinite(home)):
        raise ValueError(f"{where}: must be {limits.dof} finite numbers, got {home.tolist()}")
    try:
        check_within(home, limits.position_lower, limits.position_upper, limits.names)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _resolve_mjcf(sidecar: Path, value: object, bad: Callable[[str, str], ValueError]) -> Path:
    """The MJCF a sidecar names: relative to the sidecar, or `package:<pkg>/<path>` inside an
    installed package (found without importing it, so no MuJoCo loads here)."""
    if not isinstance(value, str) or not value:
        raise bad("mjcf", f"must name the MJCF file, got {value!r}")
    if value.startswith(_PACKAGE_PREFIX):
        package, _, rest = value[len(_PACKAGE_PREFIX) :].partition("/")
        found = importlib.util.find_spec(package) if package else None
        if found is None or not found.submodule_search_locations:
            raise bad("mjcf", f"package {package!r} is not installed (needed for {value!r})")
        path = Path(next(iter(found.submodule_search_locations))) / rest
    else:
        path = sidecar.parent / value
    if not path.is_file():
        raise bad("mjcf", f"file {path} does not exist")
    return path


def _numbers(
    value: object, dof: int, field_name: str, sidecar: Path | None = None, vector_only: bool = False
) -> np.ndarray:
    """A float vector of `dof` entries (or a scalar, broadcast) from a TOML value."""
    where = f"{sidecar}: " if sidecar else ""
    ok_scalar = isinstance(value, int | float) and not isinstance(value, bool) and not vector_only
    ok_list = isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    )
    if not (ok_scalar or ok_list) or (ok_list and len(value) != dof):
        want = f"{dof} numbers" if vector_only else f"a number or {dof} numbers"
        raise ValueError(f"{where}`{field_name}`: must be {want} (one per joint), got {value!r}")
    return np.full(dof, float(value)) if ok_scalar else np.array(value, dtype=float)
