"""Stopping `trajsim view FILE --web` stops the `rerun --serve-web` it started: SIGTERM ends both
(the server is not left running under init), Ctrl-C (SIGINT, what its line says stops it) is a
normal end, "stopped the viewer", exit 0; the server's own INFO log lines are quiet."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path
from time import monotonic, sleep

import pytest
import rerun as rr

from trajsim.recording.viewer import rerun_cli

pytestmark = [
    pytest.mark.skipif(not rerun_cli().is_file(), reason=f"no rerun CLI at {rerun_cli()}"),
    pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the server's process in /proc"),
]
STARTUP_S = 60.0
"""Generous: the server starts in well under a second, on two busy cores more."""


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (from /proc/*/stat: field 4 after the command's ')')."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(stat.parent.name))
    return found


def _descendants(pid: int) -> list[int]:
    """Every process below `pid`: the `rerun` console script and the binary it starts."""
    found, todo = [], [pid]
    while todo:
        children = _children(todo.pop())
        found += children
        todo += children
    return found


def _alive(pid: int) -> bool:
    """Whether `pid` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture
def serving(tmp_path: Path):
    """`trajsim view FILE --web` on a small recording, once its server listens: (trajsim, the
    server's processes, trajsim's first line)."""
    path = tmp_path / "small.rrd"
    recording = rr.RecordingStream("trajsim_view_stop")
    recording.save(path)
    recording.log("x", rr.Scalars(1.0))
    recording.flush()
    recording.disconnect()
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"} | {"CI": "1"}
    trajsim = subprocess.Popen([sys.executable, "-m", "trajsim.cli", "view", str(path), "--web"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=env)  # fmt: skip
    server: list[int] = []
    try:
        line = trajsim.stdout.readline()
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", line)[1])
        deadline = monotonic() + STARTUP_S
        while True:
            assert trajsim.poll() is None, f"trajsim ended ({trajsim.returncode}): {trajsim.stderr.read()}"
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
                server = _descendants(trajsim.pid)
                break
            assert monotonic() < deadline, f"the web viewer never listened on {port}"
            sleep(0.1)
        yield trajsim, server, line
    finally:
        if trajsim.poll() is None:
            trajsim.kill()
            trajsim.wait()
        for pid in filter(_alive, server):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _ends(trajsim: subprocess.Popen, server: list[int]) -> tuple[int, str, str, list[int]]:
    """(exit code, stdout, stderr, the server's processes still alive when trajsim had ended);
    those are killed before the output is read (they hold its pipes open)."""
    rc = trajsim.wait(timeout=STARTUP_S)
    left = list(filter(_alive, server))
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    out, err = trajsim.communicate(timeout=STARTUP_S)
    return rc, out, err, left


def test_sigterm_stops_the_server_it_started(serving) -> None:
    trajsim, server, _ = serving
    assert server and all(map(_alive, server))
    trajsim.send_signal(signal.SIGTERM)
    rc, _, err, left = _ends(trajsim, server)
    assert not left, f"rerun --serve-web (pids {left}) outlived trajsim"
    assert rc == 128 + signal.SIGTERM, err


def test_ctrl_c_is_a_normal_stop_and_the_server_is_quiet(serving) -> None:
    trajsim, server, first = serving
    trajsim.send_signal(signal.SIGINT)
    rc, out, err, left = _ends(trajsim, server)
    assert server and not left, f"rerun --serve-web (pids {left}) outlived trajsim"
    assert rc == 0, err
    assert out.splitlines() == ["stopped the viewer"]
    assert first.startswith("serving ")
    # The server's INFO lines (telemetry, loading, its own second URL) are not printed.
    assert " INFO " not in err and "Hosting a web-viewer" not in err, err
