"""``biarticular view``: the arm and its muscles, a saved result, or a scenario, in meshcat."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import zmq

from .._files import check_output
from ..viz import (
    ArmViewer,
    MeshcatServer,
    ViewerError,
    load_result,
    show_arm,
    show_muscles,
    show_result,
)

if TYPE_CHECKING:
    from ..model import Arm


def _scenario(spec: str):
    """``"paper"``: the paper's experiment with the controller that works in a
    sampled loop (``reproduce.paper_experiment``; the law as printed diverges
    within milliseconds), QP distribution, at 1 kHz, which is plenty for a
    30 frame/s replay; otherwise a scenario TOML file."""
    from ..reproduce import paper_experiment
    from ..scenario import Scenario

    if spec == "paper":
        return paper_experiment("qp", control_rate=1000.0)
    path = Path(spec)
    if not path.is_file():
        raise ViewerError(
            f"--scenario {spec!r}: neither 'paper' nor an existing scenario TOML file"
        )
    return Scenario.load(path)


def cli_view(args) -> int:
    """``biarticular view [RESULT.npz] [--scenario S] [--html FILE] [--force] [--port P] ...``.

    (``--url U`` too.) Shows the arm and its muscles (no result), a saved
    result, or a scenario simulated first; prints the URL to open. With
    ``--html`` writes the offline page (checked first: writable, and not
    there already unless ``--force``) and exits; otherwise keeps its own
    server running until Ctrl-C (with ``--url`` the existing server keeps the
    scene and the command returns at once). Returns the exit status (1 with a
    message on stderr).
    """
    prog = "biarticular view"
    server: MeshcatServer | None = None
    viewer: ArmViewer | None = None
    try:
        result = None
        if args.result is not None and args.scenario is not None:
            raise ViewerError("give a result file or --scenario, not both")
        if args.html is not None:
            # before any simulation or server start: an unwritable page fails at once
            try:
                check_output(Path(args.html), overwrite=args.force, hint="give --force")
            except OSError as exc:
                raise ViewerError(f"--html: {exc}") from exc
        if args.result is not None:
            result = load_result(args.result)
        elif args.scenario is not None:
            from ..simulation import simulate

            scenario = _scenario(args.scenario)
            print(f"{prog}: simulating scenario {args.scenario} ...", file=sys.stderr)
            result = simulate(scenario)
        if args.url is not None and args.port is not None:
            raise ViewerError(
                "--port starts a new server; --url connects to an existing one: give one"
            )

        if result is not None:
            arm = result.scenario.load_arm()
            muscles = result.scenario.load_muscles(arm)
        else:
            from ..model import load_arm
            from ..muscles import load_muscles

            arm = load_arm()
            muscles = load_muscles(arm)
        if args.url is None:
            server = MeshcatServer(args.port)
        viewer = show_arm(arm, url=args.url or server.zmq_url, legend="force")
        if result is not None:
            show_result(viewer, result, muscles, play=args.html is None)
        else:
            show_muscles(viewer, muscles, _rest_posture(arm))

        if args.html is not None:
            out = viewer.write_html(args.html)
            print(f"wrote {out}")
            return 0
        print(viewer.web_url)
        if server is None:
            print(f"{prog}: the scene is on the meshcat server at {args.url}", file=sys.stderr)
            return 0
        print(
            f"{prog}: serving at {viewer.web_url} (zmq {viewer.zmq_url}); Ctrl-C to stop",
            file=sys.stderr,
        )
        try:
            while server.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            return 0
        raise ViewerError(f"the meshcat server stopped (exit status {server.proc.returncode})")
    except (ViewerError, zmq.ZMQError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if viewer is not None:
            viewer.close()
        if server is not None:
            server.close()


def _rest_posture(arm: Arm) -> np.ndarray:
    """A posture that shows every muscle: 30 deg shoulder, 60 deg elbow, within limits."""
    return np.clip(np.radians([30.0, 60.0]), arm.q_min, arm.q_max)
