"""Test-wide settings: headless rendering and no Rerun analytics."""

import os

# Rerun 0.41 turns its analytics off when `CI` is set (there is no RERUN_ANALYTICS switch);
# MuJoCo renders offscreen through EGL on a machine without a display.
os.environ.setdefault("CI", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

# Before any test module imports mink (which imports proxsuite): trajsim picks proxsuite's
# reproducible build (trajsim.portable_proxsuite).
import trajsim  # noqa: F401
