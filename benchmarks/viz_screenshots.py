"""Screenshots for docs/visualization.md, taken the way tests/test_viz.py does.

Real meshcat server, the offline page written by ``ArmViewer.write_html`` and
rendered by headless Chromium (the same flags as the tests). Writes
docs/figures/viz_muscles.png (a posture with forces across the colour map)
and docs/figures/viz_replay_*.png (two frames of a 0.6 s run).

    python benchmarks/viz_screenshots.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import biarticular.viz as viz  # noqa: E402
from biarticular.muscles import load_muscles  # noqa: E402
from biarticular.scenario import Scenario  # noqa: E402
from biarticular.simulation import simulate  # noqa: E402
from tests.test_viz import CHROMIUM_FLAGS, _chromium  # noqa: E402

FIGURES = REPO / "docs" / "figures"


def shoot(html: Path, png: Path, size=(900, 600)) -> None:
    exe = _chromium()
    if exe is None:
        raise SystemExit("chromium is needed (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [exe, *CHROMIUM_FLAGS, f"--screenshot={png}", f"--window-size={size[0]},{size[1]}",
             f"--user-data-dir={profile}", html.resolve().as_uri()],
            capture_output=True, timeout=120, check=True,
        )  # fmt: skip
    print(f"wrote {png}")


def main() -> None:
    FIGURES.mkdir(parents=True, exist_ok=True)
    result = simulate(Scenario(duration=0.6), progress=False)
    arm = result.scenario.load_arm()
    muscles = load_muscles(arm)
    with tempfile.TemporaryDirectory() as tmp, viz.show_arm(arm) as viewer:
        tmp = Path(tmp)
        levels = np.array([1.0, 0.8, 0.6, 0.4, 0.2, 0.0])
        viz.show_muscles(viewer, muscles, np.radians([40.0, 70.0]), forces=levels * muscles.f_max)
        shoot(viewer.write_html(tmp / "m.html"), FIGURES / "viz_muscles.png")
        viz.show_result(viewer, result, muscles, play=False)
        for t in (0.0, 0.5):
            html = viewer.write_html(tmp / f"r{t}.html", time=t)
            shoot(html, FIGURES / f"viz_replay_t{t:.1f}s.png")


if __name__ == "__main__":
    main()
