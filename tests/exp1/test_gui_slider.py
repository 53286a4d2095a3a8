"""The GUI slider teaching path for real: the PyBullet GUI under Xvfb, its debug slider
dragged with the mouse by xdotool while a teaching run records (issue 13, point 4).

Needs Xvfb and xdotool (``apt-get install -y xvfb xauth xdotool``; .ci/run installs them
when it runs as root); skipped with the reason where they are missing. With
``EMDS_GUI_SCREENSHOT=docs/gui_slider.png`` the test also saves the screenshot docs/robot.md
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
from emds_lab.log import read_run

pytestmark = [pytest.mark.gui, pytest.mark.skipif(
    shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
    reason="needs Xvfb and xdotool (apt-get install -y xvfb xauth xdotool)")]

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


def _stepping(mcap: Path) -> bool:
    """True once the run's (still open, flushed every 0.5 s) log holds a loop step."""
    if not mcap.exists():
        return False
    try:
        return next(iter(read_run(mcap).messages("/loop/state")), None) is not None
    except Exception:  # a chunk being written: try again
        return False


class Person(threading.Thread):
    """Waits for the PyBullet window, then drags the slider to 0.35, holds, drags to 1."""

    def __init__(self, env: dict, screenshot: Path, run_dir: Path) -> None:
        super().__init__(daemon=True)
        self.env, self.screenshot, self.moved = env, screenshot, False
        self.run_dir = run_dir
        self.error: str | None = None

    def run(self) -> None:
        try:
            deadline = time.monotonic() + 240
            while not _xdotool(self.env, "search", "--name", "Bullet").strip():
                if time.monotonic() > deadline:
                    self.error = "no PyBullet window appeared"
                    return
                time.sleep(0.5)
            from PIL import ImageGrab

            # the slider exists once the task has built its world (slow under load): wait
            # until the Params panel shows it (the panel is flat grey without)
            box = (SLIDER_X0 - 10, SLIDER_Y - 35, SLIDER_X1, SLIDER_Y + 8)
            while np.asarray(ImageGrab.grab(bbox=box, xdisplay=self.env["DISPLAY"])).std() < 8:
                if time.monotonic() > deadline + 600:
                    self.error = "the slider never appeared"
                    return
                time.sleep(1.0)
            # the loop may start stepping a while after the slider appears (the filter's
            # set-up, a loaded machine): wait until the log holds its first steps
            while not _stepping(self.run_dir / "run.mcap"):
                if time.monotonic() > deadline + 600:
                    self.error = "the run never started stepping"
                    return
                time.sleep(0.5)
            time.sleep(2.0)  # the run searches with the slider at 0 for a while
            _xdotool(self.env, "mousemove", SLIDER_X0, SLIDER_Y)
            _xdotool(self.env, "mousedown", 1)
            x_mid = SLIDER_X0 + 0.35 * (SLIDER_X1 - SLIDER_X0)
            for x in np.linspace(SLIDER_X0, x_mid, 8):
                _xdotool(self.env, "mousemove", int(x), SLIDER_Y)
                time.sleep(0.05)
            time.sleep(2.0)
            for x in np.linspace(x_mid, SLIDER_X1 + 10, 8):
                _xdotool(self.env, "mousemove", int(x), SLIDER_Y)
                time.sleep(0.05)
            _xdotool(self.env, "mouseup", 1)
            self.moved = True
            time.sleep(0.3)  # the slider's last position drawn
            if not _xdotool(self.env, "search", "--name", "Bullet").strip():
                self.error = ("the run ended before the screenshot (a fast machine): "
                              "raise the test's task.duration")
                return
            ImageGrab.grab(xdisplay=self.env["DISPLAY"]).save(self.screenshot)
        except Exception as err:  # reported by the test
            self.error = repr(err)


def test_gui_slider_drives_h_and_is_recorded(tmp_path, display):
    env = {**os.environ, "DISPLAY": display}
    run_dir = tmp_path / "teach"
    shot = tmp_path / "gui_slider.png"
    person = Person(env, shot, run_dir)
    person.start()
    proc = subprocess.run(
        [sys.executable, "-m", "emds_lab.cli", "task=teach_hs_exp1", "plant.world.gui=true",
         "task.duration=60", "task.plot=false", "estimator.n_particles=100",
         "log.flush_interval_s=0.5",
         f"hydra.run.dir={run_dir}"],
        env=env, capture_output=True, text=True, timeout=1800, check=False)
    # 60 s of simulated time: the run must outlast the person's two drags and the screenshot
    # (about 5 s of wall time after the first steps are logged) even when the machine is
    # fast; 40 s stopped being enough once a trial ran 20x real time
    person.join(timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert person.error is None and person.moved, person.error
    # the loop's h is the slider's: 0 before the drag, about 0.35 while held, 1 after
    h = np.array([msg["h"] for _, msg in read_run(run_dir / "run.mcap").messages("/loop/state")])
    assert h[0] == 0.0 and h[-1] > 0.95
    assert np.any(np.abs(h - 0.35) < 0.06)
    S, H = load_activation_samples(run_dir / "teacher_samples.npz")
    assert H.size > 0 and np.max(H) > 0.95  # the settled samples are recorded
    assert shot.stat().st_size > 20_000
    target = os.environ.get("EMDS_GUI_SCREENSHOT")
    if target:
        shutil.copyfile(shot, target)
