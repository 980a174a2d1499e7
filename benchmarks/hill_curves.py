"""Plot the De Groote et al. 2016 muscle curves into docs/figures/hill_curves.png.

    python -m benchmarks.hill_curves [--out docs/figures/hill_curves.png]

Three panels: active and passive force-length (and their sum at full
activation), force-velocity, and the isometric force-length of a muscle at
several activations. Also prints the curves' anchor values and the time of a
vectorised force_from_activation / activation_from_force call.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from biarticular import hill

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "hill_curves.png")
    args = parser.parse_args()

    l = np.linspace(0.2, 1.8, 400)
    v = np.linspace(-1.0, 1.0, 400)
    f_l, f_pe = hill.active_force_length(l), hill.passive_force_length(l)
    f_v = hill.force_velocity(v)

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    ax = axes[0]
    ax.plot(l, f_l, label=r"active $f_L$")
    ax.plot(l, f_pe, label=r"passive $f_{PE}$")
    ax.plot(l, f_l + f_pe, "--", color="0.4", label=r"$f_L + f_{PE}$ (a = 1)")
    ax.set(xlabel=r"normalised fibre length $\tilde l = l_M / l_{opt}$",
           ylabel="force / $F_{max}$", title="force-length", ylim=(-0.05, 1.6))
    ax.axvline(1.0, color="0.8", lw=0.8)
    ax.legend(frameon=False)

    ax = axes[1]
    ax.plot(v, f_v, color="C2")
    ax.axvline(0.0, color="0.8", lw=0.8)
    ax.axhline(1.0, color="0.8", lw=0.8)
    ax.set(xlabel=r"normalised fibre velocity $\tilde v = v_M / v_{max}$ (lengthening > 0)",
           ylabel=r"$f_V$", title="force-velocity")

    ax = axes[2]
    for a in (0.25, 0.5, 0.75, 1.0):
        ax.plot(l, a * f_l + f_pe, label=f"a = {a:g}")
    ax.set(xlabel=r"$\tilde l$", ylabel="isometric force / $F_{max}$",
           title=r"$a f_L + f_{PE}$ at $\tilde v = 0$", ylim=(-0.05, 1.6))
    ax.legend(frameon=False)
    fig.suptitle("Hill-type muscle, De Groote et al. 2016 (rigid tendon)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")

    print("\nanchor values")
    print(f"  f_L(1)      = {float(hill.active_force_length(1.0)):.6f}")
    print(f"  argmax f_L  = {l[np.argmax(f_l)]:.4f}")
    print(f"  f_PE(1)     = {float(hill.passive_force_length(1.0)):.3g}, "
          f"f_PE(1.6) = {float(hill.passive_force_length(1.6)):.6f}")
    print(f"  f_V(-1)     = {float(hill.force_velocity(-1.0)):.3g}, "
          f"f_V(0) = {float(hill.force_velocity(0.0)):.6f}, "
          f"f_V(1) = {float(hill.force_velocity(1.0)):.4f}")

    m = hill.MuscleProperties(
        f_max=np.full(6, 800.0), optimal_fiber_length=np.full(6, 0.1),
        tendon_slack_length=np.full(6, 0.1))
    rng = np.random.default_rng(0)
    for batch in (1, 1000):
        shape = (batch, 6)
        length = 0.1 + 0.1 * rng.uniform(0.6, 1.4, shape)
        vel = rng.uniform(-0.5, 0.5, shape)
        act = rng.uniform(0, 1, shape)
        times_f, times_a = [], []
        for _ in range(200):
            t0 = time.perf_counter()
            F = hill.force_from_activation(act, length, vel, m)
            t1 = time.perf_counter()
            hill.activation_from_force(F, length, vel, m)
            times_f.append(t1 - t0)
            times_a.append(time.perf_counter() - t1)
        print(f"  batch {batch:5d} x 6: force_from_activation {1e6 * np.median(times_f):8.1f} us, "
              f"activation_from_force {1e6 * np.median(times_a):8.1f} us (median of 200)")


if __name__ == "__main__":
    main()
