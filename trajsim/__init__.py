"""trajsim: a MuJoCo testbed that compares robot trajectory representations."""

from trajsim.portable_proxsuite import use_portable_build

__version__ = "0.1.0"

use_portable_build()  # before anything imports proxsuite: reproducible IK (see portable_proxsuite)
