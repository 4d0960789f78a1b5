"""Shared test helper: check a recording with the CLI of the pinned rerun-sdk."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

RERUN_CLI = Path(sys.executable).with_name("rerun")


def _rrd(command: str, path: Path, *options: str) -> str:
    """Output (stdout and stderr) of `rerun rrd COMMAND PATH`, which must succeed (analytics off: CI set)."""
    out = subprocess.run([str(RERUN_CLI), "rrd", command, *options, str(path)], capture_output=True,
                         text=True, env={**os.environ, "CI": "1"}, check=False, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return out.stdout + out.stderr


def verify_rrd(path: Path) -> None:
    """`rerun rrd verify` accepts the file."""
    assert "without error" in _rrd("verify", path)


def rrd_summary(path: Path) -> str:
    """`rerun rrd print -v`: the file's stores, chunks and commands, one line each."""
    return _rrd("print", path, "-v")
