"""A real browser: JupyterLab runs notebook 07 in headless Chromium, we click an object, the arm goes there.

Playwright drives Debian's Chromium (never a downloaded browser: `playwright install` needs the
network). JupyterLab serves a temporary copy of the notebooks on 127.0.0.1 with a token. The
pixel to click is where the simulator's truth puts an object's top; the arm's position is read
back from the click-and-go widget on the page and compared with that same truth.
"""

import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from chromium import CHROMIUM_ARGS, chromium_or_skip

ROOT = Path(__file__).resolve().parents[1]
SEED = 0
#: The object clicked in the browser (the notebook itself clicks the red cube).
TARGET = "blue block"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_server(url: str, process: subprocess.Popen, log: Path, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"JupyterLab exited with {process.returncode}:\n{log.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    raise TimeoutError(f"JupyterLab did not answer at {url} within {timeout_s} s")


@pytest.fixture()
def jupyterlab(tmp_path):
    """(base URL, token) of a JupyterLab serving a copy of the notebooks; stopped afterwards."""
    pytest.importorskip("jupyterlab", reason="jupyterlab is not installed")
    pytest.importorskip("ipyevents", reason="ipyevents is not installed")
    root = tmp_path / "notebooks"
    shutil.copytree(ROOT / "notebooks", root, ignore=shutil.ignore_patterns("*.jsonl", "calibration.json"))
    port, token = _free_port(), secrets.token_hex(16)
    env = {k: v for k, v in os.environ.items() if not k.startswith("ARMSTRONG_")}
    env.pop("MPLBACKEND", None)
    env.update(
        {
            "ARMSTRONG_UTILS": "solutions",
            "ARMSTRONG_BACKEND": "sim",
            "ARMSTRONG_SEED": str(SEED),
            "JUPYTER_CONFIG_DIR": str(tmp_path / "config"),
            "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime"),
        }
    )
    command = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--ServerApp.ip=127.0.0.1",
        f"--ServerApp.port={port}",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={root}",
        "--LabApp.expose_app_in_browser=True",
        f"--LabApp.user_settings_dir={tmp_path / 'settings'}",
        f"--LabApp.workspaces_dir={tmp_path / 'workspaces'}",
        "--LabApp.news_url=None",
        "--LabApp.check_for_updates_class=jupyterlab.handlers.announcements.NeverCheckForUpdate",
        "--LabApp.extension_manager=readonly",
    ]
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # CI and containers run as root
        command.append("--allow-root")
    log = (tmp_path / "jupyterlab.log").open("w")
    process = subprocess.Popen(command, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_for_server(f"{base}/api/status?token={token}", process, tmp_path / "jupyterlab.log")
        yield base, token
    finally:
        process.terminate()
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()


def _target_pixel_and_point() -> tuple[np.ndarray, np.ndarray]:
    """Where the target's top centre appears in the 1280x720 image, and where it is (base frame, mm)."""
    from armstrong.camera import D405_INTRINSICS
    from armstrong.jobs.clickgo import pixel_of_point
    from armstrong.sim import SimWorld

    truth = SimWorld(SEED).truth()
    p_base = next(o["top_center_base_mm"] for o in truth["objects"] if o["name"] == TARGET)
    return pixel_of_point(D405_INTRINSICS[(1280, 720)], truth["T_base_camera"], p_base), np.asarray(p_base)


def _arm_position(status_text: str) -> np.ndarray:
    match = re.search(r"arm at \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", status_text)
    assert match, f"no arm position in the widget's status: {status_text!r}"
    return np.array([float(g) for g in match.groups()])


def _settled_box(page, locator, timeout_s: float = 20.0) -> dict:
    """The element's box once it stops moving (the same on two reads 0.2 s apart): on a loaded machine
    JupyterLab may still be laying the notebook out, and a click aimed at an earlier box lands elsewhere
    (a full-suite run once clicked 211 image rows above the target)."""
    deadline = time.monotonic() + timeout_s
    box = locator.bounding_box()
    while time.monotonic() < deadline:
        page.wait_for_timeout(200)
        again = locator.bounding_box()
        if again == box:
            return box
        box = again
    return box


def test_click_on_an_object_in_jupyterlab_and_the_arm_goes_there(jupyterlab, tmp_path):
    from playwright.sync_api import sync_playwright

    chromium = chromium_or_skip()
    base, token = jupyterlab
    (u, v), p_true = _target_pixel_and_point()
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(chromium), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.set_default_timeout(90_000)
        page.goto(f"{base}/lab/tree/07_click_and_go.ipynb?token={token}")
        page.wait_for_function("window.jupyterapp && document.querySelector('.jp-NotebookPanel')")
        page.wait_for_function(  # the kernel is up
            "document.querySelector('.jp-NotebookPanel .jp-Notebook') && "
            "window.jupyterapp.shell.currentWidget?.sessionContext?.session?.kernel?.status === 'idle'"
        )
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
        status = page.locator(".armstrong-clickgo-status")
        status.wait_for()
        # every cell has run (07 moves the arm itself, then homes it in its last cell): the last code
        # cell has its count and the kernel is idle; with no calibration.json 07 calibrates first
        page.wait_for_function(
            "(() => { const nb = window.jupyterapp.shell.currentWidget;"
            " const code = nb.content.widgets.filter(c => c.model.type === 'code');"
            " const last = code[code.length - 1];"
            " return document.querySelector('.armstrong-clickgo-status') && last.model.executionCount !== null"
            " && nb.sessionContext.session.kernel.status === 'idle'; })()",
            timeout=300_000,
        )
        before = status.inner_text()
        image = page.locator("img.armstrong-click-image")
        image.scroll_into_view_if_needed()
        box = _settled_box(page, image)
        natural = page.evaluate(
            "() => { const i = document.querySelector('img.armstrong-click-image');"
            " return [i.naturalWidth, i.naturalHeight]; }"
        )
        assert natural == [1280, 720], natural
        page.mouse.click(
            box["x"] + (u + 0.5) * box["width"] / natural[0], box["y"] + (v + 0.5) * box["height"] / natural[1]
        )
        page.wait_for_function(
            "before => document.querySelector('.armstrong-clickgo-status').innerText !== before", arg=before
        )
        after = status.inner_text()
        screenshot = tmp_path / "07_click_and_go.png"
        page.screenshot(path=str(screenshot))
        browser.close()
    if os.environ.get("ARMSTRONG_SCREENSHOTS"):  # to look at it: ARMSTRONG_SCREENSHOTS=DIR pytest ...
        shutil.copy(screenshot, os.environ["ARMSTRONG_SCREENSHOTS"])
    clicked = re.search(r"pixel \((\d+), (\d+)\)", after)
    assert clicked, after
    assert abs(int(clicked.group(1)) - u) <= 2 and abs(int(clicked.group(2)) - v) <= 2, (after, u, v)
    assert "arm at" not in before, before  # the widget had not moved the arm before the click
    arm = _arm_position(after)
    assert np.linalg.norm(arm - p_true) < 8.0, f"arm at {arm}, the {TARGET}'s top is at {p_true.round(1)}"


def test_the_3d_scene_turns_under_the_mouse_in_jupyterlab(jupyterlab, tmp_path):
    """Notebook 03's scene (every frame and the camera's frustum) is live WebGL in JupyterLab, not a picture."""
    from playwright.sync_api import sync_playwright

    chromium = chromium_or_skip()
    base, token = jupyterlab
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=str(chromium),
            args=[*CHROMIUM_ARGS, "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
        )
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.set_default_timeout(120_000)
        page.goto(f"{base}/lab/tree/03_apriltag_and_camera.ipynb?token={token}")
        page.wait_for_function("window.jupyterapp && document.querySelector('.jp-NotebookPanel')")
        page.wait_for_function(
            "window.jupyterapp.shell.currentWidget?.sessionContext?.session?.kernel?.status === 'idle'"
        )
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
        output = page.locator(".jp-OutputArea .jp-RenderedPlotly").first
        output.wait_for(state="attached")  # JupyterLab paints cells out of view only when they come into view
        output.scroll_into_view_if_needed()
        page.wait_for_function("document.querySelectorAll('.jp-RenderedPlotly canvas').length > 0")  # WebGL
        plot = page.locator(".jp-RenderedPlotly.js-plotly-plot").first
        traces = page.evaluate("() => document.querySelector('.jp-RenderedPlotly').data.map(t => t.name)")
        assert {"camera", "tag", "camera's view"} <= set(traces), traces
        eye = (
            "() => JSON.stringify(document.querySelector('.jp-RenderedPlotly')"
            "._fullLayout.scene._scene.getCamera().eye)"
        )  # the live camera, as the drag turns it
        before = page.evaluate(eye)
        box = plot.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 150, y + 40, steps=10)
        page.mouse.up()
        page.wait_for_function(f"before => ({eye})() !== before", arg=before, timeout=20_000)
        page.screenshot(path=str(tmp_path / "03_scene.png"))
        browser.close()
    if os.environ.get("ARMSTRONG_SCREENSHOTS"):
        shutil.copy(tmp_path / "03_scene.png", os.environ["ARMSTRONG_SCREENSHOTS"])
