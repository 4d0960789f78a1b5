"""Data flows forward: walk every module's imports and hold the import direction, layer by folder
(docs/design.md, "Layers"). A layer is named by a folder or top-level module, or by a dotted module
where one folder's modules sit in two layers (`plant.config` has no MuJoCo, `plant.loop` steps it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "trajsim"

# Layers in the order data flows, by folder (a folder is one layer) and by top-level module;
# a module may import its own layer and earlier ones only.
LAYERS: list[tuple[str, ...]] = [
    (
        "errors",
        "strict_numbers",  # errors' message words for a value that is not a number
        "pieces",
        "trajectory",
        "rotations",
        "limits",
        "task",
        "robot_spec",
        "plant.config",  # the plant's room (trajsim/plant/): its MuJoCo-free parts with the core types
        "plant.friction",
        "controller_config",
        "toml_write",
        "portable_proxsuite",
        "interface",  # robot_spec reads its profiles
    ),
    ("planners", "retime"),
    ("ik",),
    ("sim", "plant"),  # the plant's model edits, loop and run: the simulation's, in the plant's room
    ("metrics",),
    ("scenario",),
    ("results",),
    ("pipeline",),  # plan, then run: pipeline.plan needs no MuJoCo (NO_MUJOCO)
    ("api",),  # the Python API: a facade on the pipeline (what it imports), which the CLI may use
    ("report", "recording"),
    ("bench",),
    ("sweep",),  # trials run on bench's process pool
    ("cli", "__main__"),
]
NO_MUJOCO = ("errors", "strict_numbers", "pieces", "trajectory", "rotations", "limits", "task", "robot_spec",
             "planners", "retime", "plant.config", "plant.friction", "controller_config", "metrics",
             "scenario", "pipeline.plan", "interface", "pipeline.acceptance")  # fmt: skip
FORBIDDEN = {
    "sim": ("planners", "ik", "scenario", "pipeline"),
    "plant": ("planners", "ik", "scenario", "pipeline"),
    "planners": ("sim", "plant.model", "plant.loop", "plant.run", "ik"),
}
# Every top-level module and folder of the package has a layer above; a new one must be placed.
FOLDERS = ("planners", "ik", "sim", "plant", "metrics", "scenario", "pipeline", "recording", "bench", "sweep",
           "interface")  # fmt: skip


def _within(dotted: str, name: str) -> bool:
    return dotted == name or dotted.startswith(name + ".")


def layer_of(dotted: str) -> int:
    """The rank of module `dotted` (relative to trajsim): the layer naming its longest prefix."""
    best = max(
        ((len(name), rank) for rank, names in enumerate(LAYERS) for name in names if _within(dotted, name)),
        default=None,
    )
    if best is None:
        raise AssertionError(f"trajsim.{dotted} has no layer in this test: add it where it belongs")
    return best[1]


def modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


def _is_module(name: str) -> bool:
    return (PACKAGE / f"{name}.py").is_file() or (PACKAGE / name).is_dir()


def imports(path: Path) -> list[tuple[str, int]]:
    """(imported module, line) for every import not under `if TYPE_CHECKING:`."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module == "trajsim" and node.level == 0:
            # `from trajsim import run` names module run; `from trajsim import __version__` no module.
            found += [(f"trajsim.{a.name}", node.lineno) for a in node.names if _is_module(a.name)]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.module, node.lineno))
        elif isinstance(node, ast.ImportFrom) and node.level > 0:  # relative: resolved from the file
            raise AssertionError(f"{path}:{node.lineno}: relative import; trajsim imports absolutely")
    return found


def dotted_name(path: Path) -> str:
    """`plant/loop.py` -> `plant.loop` (a package's `__init__` is the package)."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def needs_no_mujoco(path: Path) -> bool:
    """In NO_MUJOCO by its top name (a layer) or by its dotted name (`pipeline.plan`)."""
    return any(_within(dotted_name(path), name) for name in NO_MUJOCO)


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_flow_forward(path: Path) -> None:
    me = dotted_name(path)
    rank = layer_of(me)
    for name, line in imports(path):
        parts = name.split(".")
        if parts[0] == "mujoco" or parts[0] == "mink":
            assert not needs_no_mujoco(path), f"{path.name}:{line} imports {name}; {me} must not need MuJoCo"
        if parts[0] != "trajsim" or len(parts) < 2:
            continue
        target = ".".join(parts[1:])
        assert layer_of(target) <= rank, f"{path.name}:{line}: {me} imports {name}, which comes after it"
        forbidden = FORBIDDEN.get(me.split(".")[0], ())
        bad = any(_within(target, f) for f in forbidden)
        assert not bad, f"{path.name}:{line}: {me} must not import {name}"


def test_the_import_scan_sees_every_form(tmp_path: Path) -> None:
    """`import trajsim.x`, `from trajsim.x import y` and `from trajsim import x` all name x."""
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import trajsim.pipeline.run\nfrom trajsim.pipeline.plan import plan_all\nfrom trajsim import cli\n"
    )
    found = [("trajsim.pipeline.run", 1), ("trajsim.pipeline.plan", 2), ("trajsim.cli", 3)]
    assert imports(probe) == found


def test_every_module_has_a_layer() -> None:
    for path in modules():
        layer_of(dotted_name(path))


def test_the_layers_are_the_package_folders() -> None:
    """Each folder of trajsim/ is a layer of its own (or shares one): the tree is the architecture."""
    found = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert found == set(FOLDERS)
    for folder in FOLDERS:
        layer_of(folder)


MAX_FUNCTION_LINES = 60
"""Longest function body, docstring aside: longer ones are split into named steps."""
LONG_FUNCTIONS = {
    # The per-step simulation loops: MjData views and log rows hoisted into locals, every stage
    # inline, since a Python call per step per stage would cost a share of each ~20-35 us step.
    "plant/loop.py:plant_loop",
    "plant/drive_loop.py:drive_loop",  # the lean drive loop of servo and pid_feedforward, the same reason
    "sim/simulation.py:_python_loop",
    "plant/lockstep.py:impedance_lockstep",  # a joint_impedance over runs in lockstep, the same reason
    "plant/lockstep.py:drive_lockstep",  # a drive's lean loop over runs in lockstep, the same reason
    # The quaternion DMP's Heun integration: one loop of scalar algebra kept inline for speed.
    "planners/dmp/_quat_heun.py:heun_steps",
    # The double-S root cases, one case analysis: left to the double_s speed work rewriting it.
    "planners/double_s/_poly.py:candidate_roots",
    # argparse declarations, one block per verb: a flat list reads as the CLI's reference.
    "cli.py:build_parser",
}


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = node.body[0]
    doc = (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    )
    return node.end_lineno - node.lineno + 1 - (first.end_lineno - first.lineno + 1 if doc else 0)


def test_no_function_is_longer_than_the_limit_without_a_reason() -> None:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
                and _body_lines(node) > MAX_FUNCTION_LINES
            ):
                found[f"{path.relative_to(PACKAGE)}:{node.name}"] = _body_lines(node)
    unexplained = {name: n for name, n in found.items() if name not in LONG_FUNCTIONS}
    assert not unexplained, f"split into named steps, or give a reason in LONG_FUNCTIONS: {unexplained}"
    assert set(LONG_FUNCTIONS) <= set(found), f"no longer long: {set(LONG_FUNCTIONS) - set(found)}"


def test_a_dotted_layer_ranks_its_module_apart_from_its_folder() -> None:
    """The plant's room holds two layers: its config with the core types, its loop with the simulation."""
    assert layer_of("plant.config") == layer_of("errors") < layer_of("planners")
    assert layer_of("plant.loop") == layer_of("plant") == layer_of("sim")
    assert layer_of("pipeline.plan") == layer_of("pipeline")
