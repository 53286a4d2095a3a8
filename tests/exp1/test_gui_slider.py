"""The GUI slider teaching path for real: the PyBullet GUI under Xvfb, its debug slider
dragged with the mouse by xdotool while a teaching run records (issue 13, point 4).

Needs Xvfb and xdotool (``apt-get install -y xvfb xauth xdotool``; .ci/run installs them
when it runs as root); skipped with the reason where they are missing. With
``EMDS_GUI_SCREENSHOT=docs/gui_slider.png`` the test also saves the screenshot the README
shows.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from emds_lab.learning.activation_learning import load_activation_samples

pytestmark = pytest.mark.skipif(
    shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
    reason="needs Xvfb and xdotool (apt-get install -y xvfb xauth xdotool)")

WIDTH, HEIGHT = 1024, 768
# PyBullet's "Params" panel: the first slider's handle (value 0) and its right end (value
# 1), from the right edge of the 1024 x 768 window at the screen's top left
SLIDER_Y, SLIDER_X0, SLIDER_X1 = 105, WIDTH - 229, WIDTH - 32


@pytest.fixture()
def display():
    proc = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", f"{WIDTH}x{HEIGHT}x24",
                             "-nolisten", "tcp"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        number = proc.stdout.readline().strip()
        if not number:
            pytest.skip("Xvfb did not start")
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _xdotool(env: dict, *args: object) -> str:
    return subprocess.run(["xdotool", *map(str, args)], env=env, capture_output=True,
                          text=True, check=False).stdout


class Person(threading.Thread):
    """Waits for the PyBullet window, then drags the slider to 0.35, holds, drags to 1."""

    def __init__(self, env: dict, screenshot: Path) -> None:
        super().__init__(daemon=True)
        self.env, self.screenshot, self.moved = env, screenshot, False
        self.error: str | None = None

    def run(self) -> None:
        try:
            deadline = time.monotonic() + 240
            while not _xdotool(self.env, "search", "--name", "Bullet").strip():
                if time.monotonic() > deadline:
                    self.error = "no PyBullet window appeared"
                    return
                time.sleep(0.5)
            time.sleep(3.0)  # the run searches with the slider at 0 for a while
            _xdotool(self.env, "mousemove", SLIDER_X0, SLIDER_Y)
            _xdotool(self.env, "mousedown", 1)
            x_mid = SLIDER_X0 + 0.35 * (SLIDER_X1 - SLIDER_X0)
            for x in np.linspace(SLIDER_X0, x_mid, 8):
                _xdotool(self.env, "mousemove", int(x), SLIDER_Y)
                time.sleep(0.05)
            time.sleep(4.0)
            for x in np.linspace(x_mid, SLIDER_X1 + 10, 8):
                _xdotool(self.env, "mousemove", int(x), SLIDER_Y)
                time.sleep(0.05)
            _xdotool(self.env, "mouseup", 1)
            self.moved = True
            time.sleep(1.0)
            from PIL import ImageGrab

            ImageGrab.grab(xdisplay=self.env["DISPLAY"]).save(self.screenshot)
        except Exception as err:  # reported by the test
            self.error = repr(err)


@pytest.mark.slow
def test_gui_slider_drives_h_and_is_recorded(tmp_path, display):
    env = {**os.environ, "DISPLAY": display}
    run_dir = tmp_path / "teach"
    shot = tmp_path / "gui_slider.png"
    person = Person(env, shot)
    person.start()
    proc = subprocess.run(
        [sys.executable, "-m", "emds_lab.cli.main", "task=teach_hs_exp1", "plant.world.gui=true",
         "task.duration=12", "task.plot=false", "log.enabled=false", f"hydra.run.dir={run_dir}"],
        env=env, capture_output=True, text=True, timeout=900, check=False)
    person.join(timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert person.error is None and person.moved, person.error
    S, H = load_activation_samples(run_dir / "teacher_samples.npz")
    assert H.size > 10
    # the samples follow the mouse: 0 before the drag, about 0.35 while held, 1 after
    assert np.min(H) < 0.05 and np.max(H) > 0.95
    assert np.any(np.abs(H - 0.35) < 0.08)
    assert shot.stat().st_size > 20_000
    target = os.environ.get("EMDS_GUI_SCREENSHOT")
    if target:
        shutil.copyfile(shot, target)
