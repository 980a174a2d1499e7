"""Figures of a sweep's table: a heat map for two axes, curves for one, a histogram
for random samples; one PNG per metric in ``DIR/figures/``.

* two axes: a heat map of the metric over (first axis, second axis), the
  cells in value order, labelled with the axes' labels; a run that did not
  end ``ok`` is a grey cell;
* one axis of listed or spaced values: the metric against the axis (a line
  over numbers, on a log scale when the values span more than a decade and
  are positive; points over labels otherwise);
* one random axis: the histogram of the metric over the samples;
* more than two axes: a heat map of the first two, each cell the worst
  (largest) value over the other axes.

A metric with one value per joint or per estimate is drawn as its largest
entry ("max of ..."). Each file is written atomically (``_files.staged``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._files import staged

FIGURES = "figures"
#: Rows drawn: a run with infeasible steps ran to the end (its metrics are whole);
#: a diverged run's metrics cover only its start, an error has none.
DRAWN = ("ok", "infeasible")


def draw(sweep, rows: list[dict], directory) -> list[Path]:
    """Draw every metric of ``rows`` (the table, ``RunTable.rows``) into
    ``directory/figures/``; returns the files written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out = []
    by_run = {r["run"]: r for r in rows}
    combos = sweep.combinations()
    for metric in sweep.metrics:
        values = np.full(len(combos), np.nan)
        for i in range(len(combos)):
            row = by_run.get(i)
            if row is not None and row["status"] in DRAWN:
                values[i] = _scalar(row.get(metric))
        if not np.any(np.isfinite(values)):
            continue
        label = metric if not _listed(rows, metric) else f"max of {metric}"
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        if len(sweep.axes) == 1 and sweep.axes[0].random:
            _histogram(ax, sweep.axes[0], values, label)
        elif len(sweep.axes) == 1:
            _curve(ax, sweep.axes[0], values, label)
        else:
            _heat_map(fig, ax, sweep, combos, values, label)
        fig.tight_layout()
        target = Path(directory) / FIGURES / f"{metric}.png"
        with staged(target) as (tmp,):
            fig.savefig(tmp, format="png", dpi=110)
        plt.close(fig)
        out.append(target)
    return out


def _scalar(value) -> float:
    if value is None:
        return math.nan
    if isinstance(value, list):
        flat = np.asarray(value, dtype=float).ravel()
        return float(np.max(np.abs(flat))) if flat.size else math.nan
    if isinstance(value, (int, float)):
        return float(value)
    return math.nan


def _listed(rows, metric) -> bool:
    return any(isinstance(r.get(metric), list) for r in rows)


def _histogram(ax, axis, values, label) -> None:
    finite = values[np.isfinite(values)]
    ax.hist(finite, bins=max(5, min(30, int(math.sqrt(len(finite))) + 1)), color="C0")
    ax.set_xlabel(label)
    ax.set_ylabel("runs")
    ax.set_title(f"{label}: {len(finite)} samples of {axis.field}")


def _curve(ax, axis, values, label) -> None:
    if axis.numeric():
        x = np.asarray(axis.values, dtype=float)
        order = np.argsort(x)
        ax.plot(x[order], values[order], "o-")
        if np.all(x > 0) and x.max() / x.min() > 10:
            ax.set_xscale("log")
        ax.set_xlabel(axis.field)
    else:
        ax.plot(range(len(values)), values, "o")
        ax.set_xticks(range(len(values)), axis.labels, rotation=30, ha="right")
        ax.set_xlabel(axis.field)
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)


def _heat_map(fig, ax, sweep, combos, values, label) -> None:
    first, second = sweep.axes[0], sweep.axes[1]
    grid = np.full((len(second.values), len(first.values)), np.nan)
    rows_of = {_key(v): j for j, v in enumerate(second.values)}
    cols_of = {_key(v): i for i, v in enumerate(first.values)}
    for combo, value in zip(combos, values, strict=True):
        i, j = cols_of[_key(combo[0])], rows_of[_key(combo[1])]
        if math.isfinite(value):
            old = grid[j, i]
            grid[j, i] = value if math.isnan(old) else max(old, value)
    cmap = __import__("matplotlib").colormaps["viridis"].copy()
    cmap.set_bad("0.8")
    positive = grid[np.isfinite(grid)]
    norm = None
    if positive.size and np.all(positive > 0) and positive.max() / positive.min() > 100:
        from matplotlib.colors import LogNorm

        norm = LogNorm(positive.min(), positive.max())
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap,
                      norm=norm)  # fmt: skip
    ax.set_xticks(range(len(first.values)), first.labels, rotation=30, ha="right")
    ax.set_yticks(range(len(second.values)), second.labels)
    ax.set_xlabel(first.field)
    ax.set_ylabel(second.field)
    more = " (worst over the other axes)" if len(sweep.axes) > 2 else ""
    ax.set_title(f"{label}{more}; grey: diverged / error")
    fig.colorbar(image, ax=ax, label=label)
    for j in range(grid.shape[0]):
        for i in range(grid.shape[1]):
            if math.isfinite(grid[j, i]) and grid.size <= 64:
                ax.text(i, j, f"{grid[j, i]:.3g}", ha="center", va="center", fontsize=7,
                        color="w")  # fmt: skip


def _key(value):
    return repr(value)
