"""``biarticular simulate``: run a scenario TOML file, save the result and its summary."""

from __future__ import annotations

import json
from pathlib import Path

from ..reproduce import _json_safe
from ..scenario import Scenario
from ..simulation import simulate


def cli_simulate(args) -> int:
    """``biarticular simulate SCENARIO.toml [--out DIR]``: run and save a scenario."""
    path = Path(args.scenario)
    scenario = Scenario.load(path)
    result = simulate(scenario, progress=not args.no_progress)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    saved = result.save(out / f"{path.stem}.npz")
    summary = result.summary()
    (out / f"{path.stem}.json").write_text(
        json.dumps(_json_safe(summary), indent=2, allow_nan=False, default=str)
    )
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {value}")
    print(f"\nsaved {saved}")
    return 0
