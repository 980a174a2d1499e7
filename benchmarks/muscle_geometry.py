"""Design of the default muscle preset, its check over the joint range, figures, timing.

    python benchmarks/muscle_geometry.py            # search, check tables, timing
    python benchmarks/muscle_geometry.py --write    # also rewrite urdf/muscles_default.toml
    python benchmarks/muscle_geometry.py --figures  # also write docs/figures/muscles_*.png
    python benchmarks/muscle_geometry.py --timing   # only the timing tables

What it does:

1. Starts from an anatomical template (below): which real muscles each of the
   six lumps, their maximum isometric forces and optimal fibre lengths
   (OpenSim arm26, derived from Holzbaur, Murray & Delp 2005, Ann. Biomed. Eng.
   33:829-840, and Holzbaur 2005 Table 1 for the deltoids and latissimus), and
   attachment points a few cm off the bone lines with wrap cylinders at the
   joints (moment-arm radii of 2-2.5 cm, the size of published elbow and
   shoulder moment arms).
2. Searches the one free choice that decides extreme elbow flexion: the
   distance rho_e from the elbow of the flexors' last two points and their
   offset h_e from the bone line. At 170 deg of flexion the flexors'
   insertion nearly meets the upper arm, and the moment arm of the straight
   piece is rho_p rho_q sin(Delta) / |PQ|; the search keeps the candidates
   that pass every requirement and picks the one with the largest weakest torque.
3. Sets the tendon slack length so that, with a rigid tendon, the fibre is at
   its optimal length at the mid-range posture q_ref = (40, 85) deg, and the
   maximum contraction velocity to 10 optimal lengths per second (Thelen 2003).
4. Prints the check table of both presets and a timing table.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import biarticular
from biarticular.muscles import MuscleSet, MuscleSpec, PathPoint, Wrap

ROOT = Path(__file__).resolve().parent.parent
Q_REF = np.radians([40.0, 85.0])
V_MAX_PER_LOPT = 10.0

# name: (components, F_max N, optimal fibre length m)
STRENGTH = {
    "shoulder_flexor": ("DELT1 (anterior deltoid), Holzbaur 2005", 1142.6, 0.0976),
    "shoulder_extensor": (
        "DELT3 259.9 N + LAT1-3 1059.9 N, Holzbaur 2005; l_opt of DELT3",
        1319.8,
        0.1367,
    ),
    "elbow_flexor": ("BRA, arm26", 987.3, 0.0858),
    "elbow_extensor": ("TRIlat + TRImed (624.3 N each), arm26", 1248.6, 0.1138),
    "biarticular_flexor": (
        "BIClong 624.3 N + BICshort 435.6 N, arm26; force-weighted l_opt",
        1059.9,
        0.1225,
    ),
    "biarticular_extensor": ("TRIlong, arm26", 798.5, 0.134),
}


def template(arm, rho_e: float, h_e: float) -> dict[str, tuple[list[PathPoint], list[Wrap]]]:
    """Points (body frame x along the bone, z = flexion side, m) and wraps."""
    d1 = arm.params.d1
    P = PathPoint
    return {
        "shoulder_flexor": (
            [P("torso", (-0.04, 0.0, 0.03)), P("upper_arm", (0.11, 0.0, 0.012))],
            [Wrap(0, "shoulder", 0.025, "flexion")],
        ),
        "shoulder_extensor": (
            [P("torso", (-0.04, 0.0, -0.03)), P("upper_arm", (0.11, 0.0, -0.012))],
            [Wrap(0, "shoulder", 0.025, "extension")],
        ),
        "elbow_flexor": (
            [
                P("upper_arm", (0.14, 0.0, 0.012)),
                P("upper_arm", (d1 - rho_e, 0.0, h_e)),
                P("forearm", (rho_e, 0.0, h_e)),
            ],
            [Wrap(1, "elbow", 0.02, "flexion")],
        ),
        "elbow_extensor": (
            [P("upper_arm", (0.15, 0.0, -0.015)), P("forearm", (-0.02, 0.0, -0.022))],
            [Wrap(0, "elbow", 0.02, "extension")],
        ),
        "biarticular_flexor": (
            [
                P("torso", (-0.03, 0.0, 0.035)),
                P("upper_arm", (0.10, 0.0, 0.02)),
                P("upper_arm", (d1 - rho_e, 0.0, h_e)),
                P("forearm", (rho_e + 0.01, 0.0, h_e)),
            ],
            [Wrap(0, "shoulder", 0.02, "flexion"), Wrap(2, "elbow", 0.025, "flexion")],
        ),
        "biarticular_extensor": (
            [
                P("torso", (-0.03, 0.0, -0.035)),
                P("upper_arm", (0.10, 0.0, -0.02)),
                P("upper_arm", (0.16, 0.0, -0.02)),
                P("forearm", (-0.02, 0.0, -0.022)),
            ],
            [Wrap(0, "shoulder", 0.02, "extension"), Wrap(2, "elbow", 0.02, "extension")],
        ),
    }


def build(arm, rho_e: float, h_e: float) -> MuscleSet:
    """A MuscleSet from the template, tendon slack set at Q_REF."""
    geo = template(arm, rho_e, h_e)

    def specs(slack):
        return tuple(
            MuscleSpec(
                name,
                tuple(geo[name][0]),
                tuple(geo[name][1]),
                STRENGTH[name][1],
                STRENGTH[name][2],
                float(slack[i]),
                V_MAX_PER_LOPT * STRENGTH[name][2],
                STRENGTH[name][0],
            )
            for i, name in enumerate(biarticular.muscles.MUSCLE_NAMES)
        )

    first = MuscleSet(arm, specs(np.zeros(6)), "template")
    slack = first.lengths(Q_REF) - first.optimal_fiber_length
    if np.any(slack <= 0):
        raise SystemExit(f"path shorter than the optimal fibre length at q_ref: {slack}")
    return MuscleSet(arm, specs(np.round(slack, 4)), "template")


def search(arm, n: int = 31):
    rows = []
    # Insertions 3-5 cm distal to the elbow centre (radial and ulnar tuberosities).
    for rho_e in (0.03, 0.04, 0.05):
        for h_e in (0.002, 0.004, 0.006, 0.008):
            ms = build(arm, rho_e, h_e)
            c = ms.check(n=n)
            r_170 = ms.moment_arms(np.radians([40.0, 170.0]))
            clearance = float(np.degrees(c.wrap_clearance.min()))
            rows.append((rho_e, h_e, float(c.weakest.min()), float(r_170[2, 1]), clearance, c.ok))
    print(f"\nsearch over the flexors' elbow attachments ({n} x {n} grid per candidate)")
    print(
        f"{'rho_e (m)':>10}{'h_e (m)':>9}{'weakest (N m)':>15}{'R3 elbow @170 (cm)':>20}"
        f"{'clearance (deg)':>17}{'ok':>5}"
    )
    for rho_e, h_e, w, r, cl, ok in rows:
        print(
            f"{rho_e:>10.3f}{h_e:>9.3f}{w:>15.2f}{100 * r:>20.2f}{cl:>17.1f}"
            f"{'yes' if ok else 'no':>5}"
        )
    good = [r for r in rows if r[5]]
    top = max(r[2] for r in good)
    # Ties on the weakest torque (often set by the shoulder muscles) go to the candidate whose
    # wrapped paths stay farthest from flipping through the elbow at full flexion.
    best = max((r for r in good if r[2] >= top - 0.5), key=lambda r: r[4])
    print(
        f"chosen: rho_e = {best[0]} m, h_e = {best[1]} m (weakest torque within 0.5 N m of the "
        "best passing candidate, then the largest wrap clearance)"
    )
    return best[0], best[1]


def to_toml(ms: MuscleSet, rho_e: float, h_e: float) -> str:
    out = [
        "# Default muscle geometry: points off the bone lines, wrap cylinders at the joints.",
        "# GENERATED by benchmarks/muscle_geometry.py --write (edit the template there).",
        "# Units m, N, m/s. Body frames: x along the bone from the proximal joint, z the",
        "# flexion side (the arm moves in the x-z plane; y must be 0).",
        "# Strength data: OpenSim arm26 (Holzbaur, Murray & Delp 2005) and Holzbaur 2005",
        "# Table 1 (deltoids, latissimus); see docs/muscles.md for the mapping.",
        f"# Search result: flexors' elbow attachments rho_e = {rho_e} m from the elbow,",
        f"# h_e = {h_e} m off the bone. Tendon slack: fibre at optimal length at",
        f"# q_ref = ({math.degrees(Q_REF[0]):.0f}, {math.degrees(Q_REF[1]):.0f}) deg, rigid tendon."
        " Max contraction velocity: 10 l_opt/s.",
    ]
    for i, s in enumerate(ms.specs):
        out += [
            "",
            "[[muscle]]",
            f'name = "{s.name}"',
            f'note = "{s.note}"',
            f"f_max = {s.f_max}",
            f"optimal_fiber_length = {s.optimal_fiber_length}",
            f"tendon_slack_length = {ms.tendon_slack_length[i]}",
            f"max_contraction_velocity = {round(s.max_contraction_velocity, 6)}",
            "points = [",
            *[
                f'  {{ body = "{p.body}", position = [{p.position[0]:.4f}, {p.position[1]:.1f}, '
                f"{p.position[2]:.4f}] }},"
                for p in s.points
            ],
            "]",
            "wraps = [",
            *[
                f'  {{ segment = {w.segment}, joint = "{w.joint}", radius = {w.radius}, '
                f'side = "{w.side}" }},'
                for w in s.wraps
            ],
            "]",
        ]
    return "\n".join(out) + "\n"


def timing(ms: MuscleSet, repeats: int = 5000) -> None:
    """Median time of moment_arms, batched vs one posture, vs finite differences.

    The baseline is ``moment_arms_unchecked``, the unchecked compiled single-posture
    path the control loop calls every step. Each case runs once untimed first
    (numba loads its cached kernel on the first call); the batch of 1000 runs
    ``repeats // 50`` times and is reported per posture.
    """
    rng = np.random.default_rng(0)
    lo, hi = ms.arm.q_min, ms.arm.q_max
    q1 = lo + (hi - lo) * rng.random(2)
    qb = lo + (hi - lo) * rng.random((1000, 2))
    eps = 1e-6

    def fd():
        return -np.stack(
            [(ms.lengths(q1 + eps * e) - ms.lengths(q1 - eps * e)) / (2 * eps) for e in np.eye(2)],
            -1,
        )

    cases = {
        "moment_arms_unchecked, 1 posture (control loop)": lambda: ms.moment_arms_unchecked(q1),
        "moment_arms, 1 posture (validated)": lambda: ms.moment_arms(q1),
        "lengths, 1 posture": lambda: ms.lengths(q1),
        "moment_arms, one (1, 2) array (numpy path)": lambda: ms.moment_arms(q1[None]),
        "moment_arms by central differences": fd,
        "moment_arms, batch of 1000 (per posture)": lambda: ms.moment_arms(qb),
    }
    res = {}
    for name, f in cases.items():
        f()
        ts = []
        for _ in range(repeats // 50 if "batch" in name else repeats):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
        res[name] = float(np.median(ts)) / (1000 if "batch" in name else 1)
    base = res["moment_arms_unchecked, 1 posture (control loop)"]
    print(f"\ntiming ({ms.source.name}, median of {repeats} calls)")
    print(f"{'case':<50}{'median (us)':>12}{'ratio':>8}")
    for name, t in res.items():
        print(f"{name:<50}{1e6 * t:>12.2f}{t / base:>8.2f}")


def figures(sets: dict[str, MuscleSet]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figdir = ROOT / "docs" / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    arm = next(iter(sets.values())).arm
    # moment arms vs joint angle
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex="col")
    q1s = np.linspace(arm.q_min[0], arm.q_max[0], 241)
    q2s = np.linspace(arm.q_min[1], arm.q_max[1], 341)
    for row, (label, ms) in enumerate(sets.items()):
        R1 = ms.moment_arms(np.stack([q1s, np.full_like(q1s, np.radians(90))], -1))
        R2 = ms.moment_arms(np.stack([np.full_like(q2s, np.radians(40)), q2s], -1))
        for i, name in enumerate(ms.names):
            if ms.crosses[i, 0]:
                axes[row, 0].plot(np.degrees(q1s), 100 * R1[:, i, 0], label=name)
            if ms.crosses[i, 1]:
                axes[row, 1].plot(np.degrees(q2s), 100 * R2[:, i, 1], label=name)
        axes[row, 0].set_ylabel(f"{label}: moment arm (cm)")
        for ax in axes[row]:
            ax.axhline(0, color="k", lw=0.5)
            ax.grid(alpha=0.3)
    axes[0, 0].set_title("shoulder (elbow at 90 deg)")
    axes[0, 1].set_title("elbow (shoulder at 40 deg)")
    axes[1, 0].set_xlabel("shoulder angle q1 (deg)")
    axes[1, 1].set_xlabel("elbow angle q2 (deg)")
    axes[0, 1].legend(fontsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figdir / "muscles_moment_arms.png", dpi=110)
    plt.close(fig)

    # check maps
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (label, ms) in zip(axes, sets.items(), strict=True):
        c = ms.check(n=121)
        im = ax.pcolormesh(
            np.degrees(c.q2), np.degrees(c.q1), c.weakest, shading="auto", cmap="viridis"
        )
        ax.contour(np.degrees(c.q2), np.degrees(c.q1), c.weakest, levels=[20.0], colors="w")
        bad = c.role_violation.any(axis=(-1, -2)) | c.singular
        if bad.any():
            pts = np.degrees(c.postures(bad))
            ax.plot(pts[:, 1], pts[:, 0], "r.", ms=2, label="rank lost / role change")
            ax.legend(fontsize=7, loc="lower right")
        ax.set_title(f"{label}: weakest torque (N m), white = 20 N m")
        ax.set_xlabel("elbow q2 (deg)")
        ax.set_ylabel("shoulder q1 (deg)")
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(figdir / "muscles_check_map.png", dpi=110)
    plt.close(fig)

    # geometry of both presets at two postures
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (label, ms) in zip(axes, sets.items(), strict=True):
        for qd, alpha in (((30, 60), 1.0), ((80, 150), 0.45)):
            q = np.radians(qd)
            elbow = arm.params.d1 * np.array([math.cos(q[0]), math.sin(q[0])])
            hand = elbow + arm.params.d2 * np.array([math.cos(q[0] + q[1]), math.sin(q[0] + q[1])])
            ax.plot(
                [-0.12, 0, elbow[0], hand[0]], [0, 0, elbow[1], hand[1]], "k-", lw=3, alpha=alpha
            )
            for i, pts in enumerate(ms.path_points(q)):
                xy = arm.to_plane(pts)
                ax.plot(
                    xy[:, 0],
                    xy[:, 1],
                    "-",
                    color=colors[i],
                    alpha=alpha,
                    label=ms.names[i] if alpha == 1.0 else None,
                )
        ax.set_aspect("equal")
        ax.set_title(f"{label} preset at q = (30, 60) and (80, 150) deg")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(figdir / "muscles_geometry.png", dpi=110)
    plt.close(fig)
    print(f"figures written to {figdir}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite urdf/muscles_default.toml")
    ap.add_argument("--figures", action="store_true", help="write docs/figures/muscles_*.png")
    ap.add_argument("-n", type=int, default=121, help="grid points per joint of the final check")
    ap.add_argument("--timing", action="store_true", help="only the timing tables")
    args = ap.parse_args(argv)
    arm = biarticular.load_arm()
    if args.timing:
        for preset in ("default", "paper"):
            timing(biarticular.load_muscles(arm, preset))
        return 0
    rho_e, h_e = search(arm)
    designed = build(arm, rho_e, h_e)
    if args.write:
        path = ROOT / "urdf" / "muscles_default.toml"
        path.write_text(to_toml(designed, rho_e, h_e), encoding="utf-8")
        print(f"wrote {path}")
    sets = {}
    for preset in ("paper", "default"):
        ms = biarticular.load_muscles(arm, preset)
        sets[preset] = ms
        print()
        print(ms.check(n=args.n).table())
    shipped = sets["default"]
    if not np.allclose(shipped.lengths(Q_REF), designed.lengths(Q_REF), atol=1e-12):
        print("NOTE: urdf/muscles_default.toml differs from this design; run with --write")
    print("\ntendon slack lengths (m):", np.round(designed.tendon_slack_length, 4).tolist())
    timing(shipped)
    if args.figures:
        figures(sets)
    return 0


if __name__ == "__main__":
    sys.exit(main())
