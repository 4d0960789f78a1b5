"""Look at a recording as a reviewer does: served by the web viewer rerun-sdk bundles, opened in
headless Chromium, every tab clicked and screenshotted, and each screenshot checked from its pixels.

What `rerun rrd verify` cannot see: whether each plot draws its series and each 3D view the
arm. The checks know trajsim's layout (`recording.blueprint.layout_tabs`): which overview
columns hold a 3D view; a joint tab is a grid of `dof` plots in `grid_columns(dof)`
columns; the end-effector tab has rows of plots. A plot
pane passes when a series colour (the planner palette, the x/y/z colours) reaches across
most of its width (a legend's dots do not); a 3D pane when a solid patch of it differs from
its background (the arm; the paths are left out by colour). A pane that draws nothing, a
joint plot left empty because another drew every joint, or a recording with no tabs fails.
Before the panes, a screenshot must show the tab it is checked as: the clicked tab's label
on the tab bar's selection pill (`selected_tab`), so a click the busy viewer did not take
is sent again instead of the previous tab's panes being checked as this one's.

Chromium is the Debian `chromium` package (not Playwright's download), driven by Playwright
from PyPI, rendering with SwiftShader (no GPU). The viewer's own calls to the internet
(fonts, examples, analytics) are blocked: it works offline.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from time import monotonic
from urllib.parse import quote

import numpy as np

from trajsim.recording.blueprint import TabLayout, grid_columns
from trajsim.recording.geometry import ERROR_RGB
from trajsim.recording.series import planner_rgb

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
CHROMIUM_ARGS = (
    "--use-angle=swiftshader",
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT = (1280, 800)
"""The browser's viewport (CSS px) for screenshots a reviewer reads (`trajsim bench --viewer`)."""
TEST_VIEWPORT = (800, 500)
"""A smaller one for the suite: SwiftShader's time per frame grows with the pixels drawn, and a
tab costs about one frame (quickstart's seven tabs after the overview: 30 s at 960 x 600,
23 s at 800 x 500, measured on 2 busy cores); a plot is still ~200 x 200 px, room for its checks.
Opening the file costs ~25 s at any size (the viewer ingesting 15 MB while drawing)."""
TOP_PANEL_PX = 36  # the viewer's top panel, and below, the tab bar (CSS px, at any viewport)
TIME_PANEL_PX = 36  # the collapsed time panel at the bottom
_AXIS_RGB = ((230, 40, 40), (40, 200, 40), (40, 80, 230))  # recording.geometry's x, y, z colours
_PATH_RGB = ((255, 140, 0), (60, 120, 255))  # the end-effector paths in the 3D views
_COLOUR_TOLERANCE = 45.0  # RGB distance: anti-aliased lines stay within it of their colour
_MIN_SATURATION = 25.0  # max - min channel: greys (grid lines, text) are below it
_SPAN_FRACTION = 0.25  # of a plot's width its series must reach (the first plot's legend hides up to ~65%)
_ARM_FRACTION = 0.003  # of a 3D pane's sampled area that the arm must cover
_PILL_SATURATION = 100  # max - min channel of the selection pill's blue (24, 106, 221): 197
_PILL_FRACTION = 0.4  # of a label's box on the pill when selected (~0.8; the others 0)
_STILL_S = 10.0  # a tab still wrong this long after the viewer stopped drawing has failed


def chromium_path() -> str | None:
    """The system Chromium: `$TRAJSIM_CHROMIUM`, else the first of `CHROMIUM_NAMES` on the PATH."""
    configured = os.environ.get("TRAJSIM_CHROMIUM")
    if configured:
        return configured if Path(configured).is_file() else None
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


def browser_missing() -> str | None:
    """Why no recording can be looked at here (a sentence), or None when Chromium and Playwright are there."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright; its browser download is not needed)"
    if chromium_path() is None:
        names = ", ".join(CHROMIUM_NAMES)
        return f"no Chromium on this machine (apt-get install chromium; looked for {names})"
    return None


def rerun_cli() -> Path:
    """The `rerun` CLI that ships with the installed rerun-sdk (viewer and file versions match)."""
    return Path(sys.executable).with_name("rerun")


def free_port() -> int:
    """A TCP port free on localhost now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for_port(port: int, deadline: float, process: subprocess.Popen) -> None:
    while True:
        if process.poll() is not None:
            raise RuntimeError(f"the rerun web viewer exited ({process.returncode}) before serving")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return
        if monotonic() > deadline:
            raise TimeoutError(f"the rerun web viewer did not listen on port {port}")


@contextlib.contextmanager
def serve_web(path: str | Path, timeout_s: float = 30.0) -> Iterator[str]:
    """Serve `path` with the bundled web viewer on free local ports; yields the URL that opens it.

    `rerun --serve-web FILE` (the pinned CLI, analytics off: CI set) in its own process
    group, stopped (that group only) on leaving the block.
    """
    web, grpc = free_port(), free_port()
    command = [str(rerun_cli()), "--serve-web", "--web-viewer-port", str(web), "--port", str(grpc), str(path)]
    process = subprocess.Popen(command, env={**os.environ, "CI": "1"}, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    try:
        _wait_for_port(web, monotonic() + timeout_s, process)
        yield f"http://127.0.0.1:{web}/?url={quote(f'rerun+http://127.0.0.1:{grpc}/relay', safe='')}"
    finally:
        stop_group(process)


def stop_group(process: subprocess.Popen, grace_s: float = 10.0) -> None:
    """Stop `process`, started in a process group of its own (`start_new_session`), with the
    whole group: SIGTERM, then SIGKILL if it has not exited `grace_s` later; reaped either way."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGTERM)
    try:
        process.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


@dataclass
class TabShot:
    """One tab's screenshot and what is wrong with it (empty when it passed)."""

    tab: TabLayout
    path: Path
    problems: list[str] = field(default_factory=list)


def _series_rgb(count: int) -> np.ndarray:
    colours = [planner_rgb(k, reference=r) for k in range(max(count, 1)) for r in (False, True)]
    return np.array(colours, dtype=float)


def _near(image: np.ndarray, colours: np.ndarray) -> np.ndarray:
    """Mask of coloured pixels within `_COLOUR_TOLERANCE` of any of `colours` (K, 3).

    Greys never match (saturation, max - min channel, below `_MIN_SATURATION`): the plots'
    grid lines and the legend's text are grey, and a light reference colour is near them.
    """
    pixels = image[..., None, :].astype(float)
    near = (np.linalg.norm(pixels - colours, axis=-1) < _COLOUR_TOLERANCE).any(axis=-1)
    saturation = image.max(axis=-1).astype(float) - image.min(axis=-1)
    return near & (saturation >= _MIN_SATURATION)


def _luminance(image: np.ndarray) -> np.ndarray:
    return image[..., :3].astype(float) @ np.array([0.299, 0.587, 0.114])


def tab_bar(image: np.ndarray) -> tuple[int, list[tuple[int, int]]] | None:
    """(row, [(x0, x1) per tab label]) of the viewer's tab bar, or None when it shows none.

    The tab bar is the first band of text below the top panel: columns holding text,
    merged across the gaps inside a label ("tracking error"), split at the wider gaps
    between labels.
    """
    luma = _luminance(image)
    top = TOP_PANEL_PX  # below the top panel; the viewer's panels keep their size in any viewport
    band = luma[top : top + 84]
    background = np.median(band)
    text = np.abs(band - background) > 100
    rows = np.flatnonzero(text.any(axis=1))
    if rows.size == 0:
        return None
    end = rows[0]
    while end + 1 < band.shape[0] and text[end + 1].any():
        end += 1
    cols = np.flatnonzero(text[rows[0] : end + 1].any(axis=0))
    labels = [[int(cols[0]), int(cols[0])]]
    for c in cols[1:]:
        if c - labels[-1][1] <= 13:  # an icon and its label ~11 px apart, tabs ~17
            labels[-1][1] = int(c)
        else:
            labels.append([int(c), int(c)])
    return top + (rows[0] + end) // 2, [(a, b) for a, b in labels]


def _viewport(image: np.ndarray, bar_row: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the area below the tab bar and above the time panel."""
    height, width = image.shape[:2]
    return 0, bar_row + 16, width, height - TIME_PANEL_PX


def _cells(box: tuple[int, int, int, int], columns: int, rows: int) -> list[tuple[int, int, int, int]]:
    x0, y0, x1, y1 = box
    w, h = (x1 - x0) / columns, (y1 - y0) / rows
    return [(round(x0 + c * w), round(y0 + r * h), round(x0 + (c + 1) * w), round(y0 + (r + 1) * h))
            for r in range(rows) for c in range(columns)]  # fmt: skip


def _inner(cell: tuple[int, int, int, int], left: float, top: float, right: float, bottom: float):
    x0, y0, x1, y1 = cell
    w, h = x1 - x0, y1 - y0
    return round(x0 + left * w), round(y0 + top * h), round(x0 + right * w), round(y0 + bottom * h)


def plot_problem(image: np.ndarray, cell, colours: np.ndarray) -> str | None:
    """Why the plot in `cell` draws no series (None when a series colour spans most of its width)."""
    x0, y0, x1, y1 = _inner(cell, 0.1, 0.12, 0.97, 0.96)  # inside the axes: no title, no x tick labels
    series = _near(image[y0:y1, x0:x1, :3], colours)
    span = float(series.any(axis=0).mean()) if series.size else 0.0
    if span < _SPAN_FRACTION:
        return f"no series drawn (series colours reach {span:.0%} of its width)"
    return None


def arm_problem(image: np.ndarray, cell) -> str | None:
    """Why the 3D view in `cell` shows no arm (None when a patch differs from its background)."""
    x0, y0, x1, y1 = _inner(cell, 0.05, 0.08, 0.95, 0.95)
    region = image[y0:y1, x0:x1, :3].astype(float)
    if region.size == 0:
        return "empty pane"
    quantised = (region // 16).reshape(-1, 3)
    values, counts = np.unique(quantised, axis=0, return_counts=True)
    background = values[np.argmax(counts)] * 16 + 8
    differs = np.linalg.norm(region - background, axis=-1) > 80
    differs &= ~_near(region, np.array(_PATH_RGB, dtype=float))
    fraction = float(differs.mean())
    if fraction < _ARM_FRACTION:
        return f"no arm drawn ({fraction:.2%} of the view differs from its background)"
    return None


def check_tab(image: np.ndarray, tab: TabLayout, bar_row: int, planners: int) -> list[str]:
    """What is wrong with `image` of `tab` (empty when every pane draws what it should)."""
    box = _viewport(image, bar_row)
    colours = _series_rgb(planners)
    problems = []
    if tab.kind == "overview":
        for k, cell in enumerate(_cells(box, len(tab.panes), 1)):
            if not tab.panes[k]:
                continue
            # the 3D view fills the top of its column (above status and events)
            why = arm_problem(image, (cell[0], cell[1], cell[2], cell[1] + round(0.55 * (cell[3] - cell[1]))))
            if why:
                problems.append(f"3D view in column {k + 1}: {why}")
    elif tab.kind == "grid":
        count = tab.panes[0]
        columns = grid_columns(count)
        for k, cell in enumerate(_cells(box, columns, math.ceil(count / columns))[:count]):
            why = plot_problem(image, cell, colours)
            if why:
                problems.append(f"plot {k + 1}: {why}")
    elif tab.kind == "rows":
        with_axes = np.vstack([colours, np.array([*_AXIS_RGB, ERROR_RGB], dtype=float)])
        rows = _cells(box, 1, len(tab.panes))
        for r, (row, count) in enumerate(zip(rows, tab.panes, strict=True)):
            for k, cell in enumerate(_cells(row, count, 1)):
                why = plot_problem(image, cell, with_axes)
                if why:
                    problems.append(f"row {r + 1} plot {k + 1}: {why}")
    return problems


def selected_tab(image: np.ndarray, row: int, labels: Sequence[tuple[int, int]]) -> int | None:
    """Index of the tab label the viewer's selection pill is behind, or None when none is.

    A clicked tab is selected and shown together; its label sits on a saturated blue pill
    (lighter or darker under the pointer), the other labels are grey text on the panel's
    grey-white. Read from the pixels, so the loop knows which tab is on screen whatever
    became of a click. The viewer opens on the blueprint's active tab with no pill.
    """
    band = image[max(row - 8, 0) : row + 8, :, :3].astype(int)
    saturated = (band.max(axis=-1) - band.min(axis=-1)) > _PILL_SATURATION
    fractions = [float(saturated[:, a : b + 1].mean()) for a, b in labels]
    best = int(np.argmax(fractions)) if fractions else 0
    return best if fractions and fractions[best] >= _PILL_FRACTION else None


def tab_problems(image: np.ndarray, tab: TabLayout, index: int, bar, planners: int) -> list[str]:
    """`check_tab`'s problems, after checking that tab `index` (of the tab bar `bar`) is the one
    on screen: the selected one, or with none selected the first (the blueprint's active tab)."""
    row, labels = bar
    shown = selected_tab(image, row, labels)
    if shown != index and not (index == 0 and shown is None):
        on_screen = "none" if shown is None else shown + 1
        return [f"the viewer shows tab {on_screen}, not tab {index + 1} ({tab.name})"]
    return check_tab(image, tab, row, planners)


# Dispatched in one JavaScript task, a press and its release reach egui in one frame. egui
# counts a press and release as a click only when they are at most 0.8 s of frame time apart;
# Playwright's `mouse.click` sends them as two browser round trips, so on a busy software
# rasteriser the press starts a frame of seconds and the release lands in the next: lost.
_CLICK_JS = """([x, y]) => {
  const target = document.elementFromPoint(x, y);
  const at = {clientX: x, clientY: y, bubbles: true, cancelable: true, composed: true,
              pointerId: 1, pointerType: "mouse", isPrimary: true, view: window};
  target.dispatchEvent(new PointerEvent("pointermove", {...at, buttons: 0}));
  target.dispatchEvent(new PointerEvent("pointerdown", {...at, button: 0, buttons: 1}));
  target.dispatchEvent(new PointerEvent("pointerup", {...at, button: 0, buttons: 0}));
}"""


def click(page, x: float, y: float) -> None:
    """Click the viewer at (x, y) CSS px with the press and release in one frame (`_CLICK_JS`)."""
    page.evaluate(_CLICK_JS, [float(x), float(y)])


def _png(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def _save(image: np.ndarray, path: Path) -> None:
    from PIL import Image

    Image.fromarray(image).save(path)


def _wait_for_tab_bar(page, count: int, deadline: float, out: Path):
    """The tab bar `(row, labels)` once it shows `count` labels on two screenshots alike (the
    viewer done loading: a label can run into what is still drawn beside it before)."""
    image, previous = _png(page), None
    while True:
        bar = tab_bar(image)
        still = previous is not None and np.array_equal(image, previous)
        if bar is not None and len(bar[1]) == count and still:
            return bar
        if monotonic() > deadline:
            _save(image, out / "00-loading.png")
            found = 0 if bar is None else len(bar[1])
            raise TimeoutError(f"the viewer shows {found} tabs, expected {count} ({out}/00-loading.png)")
        previous, image = image, _png(page)


def _visit(page, tab: TabLayout, index: int, bar, planners: int, deadline: float):
    """Show tab `index` and screenshot it until it passes on a screenshot like the one before (the
    viewer done drawing), or it is still wrong `_STILL_S` after the viewer stopped drawing, or
    the time is up. Clicks again while the viewer is idle on another tab. (image, problems)."""
    row, (x0, x1) = bar[0], bar[1][index]
    if index:
        click(page, (x0 + x1) / 2.0, row)
    image, still_since = None, None
    while True:
        previous, image = image, _png(page)
        problems = tab_problems(image, tab, index, bar, planners)
        idle = previous is not None and np.array_equal(image, previous)
        still_since = (still_since or monotonic()) if idle else None
        if idle and not problems:
            return image, problems
        if monotonic() > deadline or (still_since is not None and monotonic() - still_since > _STILL_S):
            return image, problems
        if idle and problems[0].startswith("the viewer shows tab"):
            click(page, (x0 + x1) / 2.0, row)  # done drawing, on another tab: the click was lost
            still_since = None


def screenshot_tabs(
    rrd: str | Path,
    out_dir: str | Path,
    tabs: Sequence[TabLayout],
    planners: int,
    *,
    timeout_s: float = 240.0,
    viewport: tuple[int, int] = VIEWPORT,
) -> list[TabShot]:
    """Serve `rrd`, open it in headless Chromium, click every tab and screenshot it into `out_dir`.

    Each tab is screenshotted until it is the tab on screen (`selected_tab`) and its checks
    pass on a screenshot like the one before (`_visit`); the last screenshot is kept either
    way, as `NN-{tab}.png`. Raises `TimeoutError` when the viewer never shows the tab bar.
    """
    from playwright.sync_api import sync_playwright

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    deadline = monotonic() + timeout_s
    shots: list[TabShot] = []
    with serve_web(rrd) as url, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
            # A screenshot waits for the viewer's next frame, seconds on a busy software rasteriser.
            page.set_default_timeout(timeout_s * 1000.0)
            # Offline: only the local viewer and its gRPC proxy.
            page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("http://127.0.0.1")
                       else r.abort())  # fmt: skip
            page.goto(url)
            bar = _wait_for_tab_bar(page, len(tabs), deadline, out)
            for k, tab in enumerate(tabs):
                image, problems = _visit(page, tab, k, bar, planners, deadline)
                path = out / f"{k:02d}-{tab.name.replace(' ', '_')}.png"
                _save(image, path)
                shots.append(TabShot(tab, path, problems))
        finally:
            browser.close()
    return shots
