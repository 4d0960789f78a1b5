"""Make `import proxsuite` load its portable build, so that IK results do not depend on the run.

proxsuite ships three builds of its solver and imports the widest one the CPU
supports (AVX-512, AVX2, or a generic one). The vectorised builds are not
bitwise reproducible: two processes solving the same sequence of 7x7 box QPs
differed by 1e-20 after 180 steps of `dense_frames`' slerp IK (the same
inputs, bit for bit), and the IK's bound decisions grew that to 0.2 rad, so one
scenario gave two tables, run to run. The generic build gives one answer, and
the same one on any x86-64 machine (the vectorised builds also differ from
each other). On 7 variables vector width buys nothing measurable
(`benchmarks/bench_ik.py`).

proxsuite has no switch for this; its `__init__` asks `proxsuite.instructionset`
which builds the CPU can run, so this module answers first, with "none".
`trajsim/__init__.py` calls `use_portable_build` before anything can import
proxsuite (mink imports it through qpsolvers).
"""

from __future__ import annotations

import sys
import types

_INSTRUCTIONSET = "proxsuite.instructionset"
PORTABLE_MODULE = "proxsuite.proxsuite_pywrap"


def use_portable_build() -> None:
    """Have the next `import proxsuite` load the generic build; no effect once proxsuite is loaded."""
    if "proxsuite" in sys.modules or _INSTRUCTIONSET in sys.modules:
        return
    answer = types.ModuleType(_INSTRUCTIONSET, "trajsim: report no vector instructions (portable_proxsuite)")
    answer.has_AVX512F = lambda: False  # type: ignore[attr-defined]
    answer.has_AVX2 = lambda: False  # type: ignore[attr-defined]
    sys.modules[_INSTRUCTIONSET] = answer


def loaded_build() -> str | None:
    """The proxsuite build in use (its module name), or None before proxsuite is imported."""
    proxsuite = sys.modules.get("proxsuite")
    submodule = getattr(proxsuite, "_submodule", None)
    return getattr(submodule, "__name__", None)
