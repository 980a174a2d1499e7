"""Design of the default muscle preset, its check over the joint range, figures, timing.

    python benchmarks/muscle_geometry.py            # search, check tables, timing
    python benchmarks/muscle_geometry.py --write    # also rewrite urdf/muscles_default.toml
    python benchmarks/muscle_geometry.py --figures  # also write docs/figures/muscles_*.png
    python benchmarks/muscle_geometry.py --timing   # only the timing tables (both ends)
    python benchmarks/muscle_geometry.py --timing --batch 1000000 --loop-n 100000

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
3. Calibrates the fibres (docs/muscles.md, "Fibre calibration"): with a
   rigid tendon the fibre length is L(q) - l_s, so each muscle's path lengths
   along the paper's bend-stretch motion and over the joint range fix what
   l_opt and the tendon slack length l_s can be. The design windows (the
   targets of ``MuscleSet.check`` with a margin) are 0.55..1.25 l_opt along
   the motion (1.25: passive force <= 0.1 F_max with either passive curve)
   and 0.25..1.75 l_opt over the joint range. l_opt keeps the data value
   where that leaves room for some l_s, else becomes the smallest multiple
   of 5 mm that does; l_s puts the motion's two fibre extremes at equal active
   force f_L (the force-length plateau in the middle), moved to the nearest
   edge of the allowed interval where that is outside it. The maximum
   contraction velocity is 10 optimal lengths per second (Thelen 2003).
4. Prints the check table of both presets and a timing table.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import timeit
import tracemalloc
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq

import biarticular
from biarticular import hill
from biarticular.muscle_check import posture_grid
from biarticular.muscles import MuscleSet, MuscleSpec, PathPoint, Wrap

ROOT = Path(__file__).resolve().parent.parent
V_MAX_PER_LOPT = 10.0
#: Design windows of the normalised fibre length l~ = (L - l_s) / l_opt: the
#: check's targets (0.5..1.5 along the motion with passive force <= 0.1 F_max;
#: 0.2..1.8 over the range) with a margin. 1.25 keeps the passive force below
#: 0.1 F_max with both passive curves: f_PE(1.25) = 0.080 (published), 0.097 (OpenSim).
MOTION_WINDOW = (0.55, 1.25)
RANGE_WINDOW = (0.25, 1.75)
#: l_opt grows in steps of this size (m) where the data value leaves no room for l_s.
L_OPT_STEP = 0.005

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


def _specs(geo, l_opt, slack) -> tuple[MuscleSpec, ...]:
    return tuple(
        MuscleSpec(
            name,
            tuple(geo[name][0]),
            tuple(geo[name][1]),
            STRENGTH[name][1],
            float(l_opt[i]),
            float(slack[i]),
            round(V_MAX_PER_LOPT * float(l_opt[i]), 6),
            STRENGTH[name][0],
        )
        for i, name in enumerate(STRENGTH)
    )


def slack_interval(motion, grid, l_opt: float) -> tuple[float, float]:
    """The tendon slack lengths l_s (m) that keep one fibre in both design windows.

    ``motion``, ``grid``: (lo, hi) path length along the motion and over the
    joint range, m. l~ = (L - l_s) / l_opt in MOTION_WINDOW along the motion and
    in RANGE_WINDOW over the range, l_s >= 0: an empty interval has lo > hi.
    """
    (m_lo, m_hi), (r_lo, r_hi) = motion, grid
    lo = max(m_hi - MOTION_WINDOW[1] * l_opt, r_hi - RANGE_WINDOW[1] * l_opt, 0.0)
    hi = min(m_lo - MOTION_WINDOW[0] * l_opt, r_lo - RANGE_WINDOW[0] * l_opt)
    return lo, hi


def plateau_slack(motion, l_opt: float) -> float:
    """l_s (m) with f_L(l~) equal at the motion's shortest and longest fibre.

    f_L(l~_min) - f_L(l~_max) rises from < 0 to > 0 as l_s goes from putting
    the whole motion above the plateau (l~_min = 1) to below it (l~_max = 1).
    """
    m_lo, m_hi = motion

    def gap(slack):
        return float(hill.active_force_length((m_lo - slack) / l_opt)
                     - hill.active_force_length((m_hi - slack) / l_opt))

    return brentq(gap, m_lo - l_opt, m_hi - l_opt, xtol=1e-12)


def calibrate(motion_lengths, grid_lengths, l_opt_data):
    """(l_opt, l_s, changed) per muscle, m: the rule of the module docstring, item 3.

    ``motion_lengths`` (k, n), ``grid_lengths`` (..., n): path lengths, m.
    """
    n = motion_lengths.shape[-1]
    grid_lengths = grid_lengths.reshape(-1, n)
    l_opt, slack = np.empty(n), np.empty(n)
    for i in range(n):
        motion = (motion_lengths[:, i].min(), motion_lengths[:, i].max())
        grid = (grid_lengths[:, i].min(), grid_lengths[:, i].max())
        length = float(l_opt_data[i])
        while slack_interval(motion, grid, length)[0] > slack_interval(motion, grid, length)[1]:
            length = L_OPT_STEP * (math.floor(length / L_OPT_STEP + 1e-9) + 1)
            if length > 1.0:
                raise SystemExit(f"muscle {i}: no optimal fibre length up to 1 m fits")
        lo, hi = slack_interval(motion, grid, length)
        # rounded to 0.1 mm inside [lo, hi] (the file's precision)
        l_opt[i] = length
        slack[i] = min(max(plateau_slack(motion, length), math.ceil(lo * 1e4) / 1e4),
                       math.floor(hi * 1e4) / 1e4)
    return l_opt, np.round(slack, 4), ~np.isclose(l_opt, l_opt_data)


def build(arm, rho_e: float, h_e: float) -> MuscleSet:
    """A MuscleSet from the template, its fibres calibrated along the motion and range."""
    geo = template(arm, rho_e, h_e)
    l_opt_data = np.array([STRENGTH[name][2] for name in STRENGTH])
    first = MuscleSet(arm, _specs(geo, l_opt_data, np.zeros(len(STRENGTH))), "template")
    postures = first.check(n=2).fibers.motion  # the check's own motion samples
    motion_lengths = first.lengths(postures)
    q1, q2 = posture_grid(121, arm.q_min, arm.q_max)
    grid_lengths = first.lengths(np.stack(np.meshgrid(q1, q2, indexing="ij"), axis=-1))
    l_opt, slack, _ = calibrate(motion_lengths, grid_lengths, l_opt_data)
    return MuscleSet(arm, _specs(geo, l_opt, slack), "template")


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
        f"# h_e = {h_e} m off the bone. Fibres calibrated with a rigid tendon: l~ within",
        f"# {MOTION_WINDOW[0]}..{MOTION_WINDOW[1]} l_opt along the bend-stretch motion and "
        f"{RANGE_WINDOW[0]}..{RANGE_WINDOW[1]} over the joint range",
        "# (l_opt the data value unless noted, l_s at the force-length plateau; docs/muscles.md,",
        '# "Fibre calibration"). Max contraction velocity: 10 l_opt/s. Pennation 0 (arm26).',
    ]
    data = {name: STRENGTH[name][2] for name in STRENGTH}
    for i, s in enumerate(ms.specs):
        note = s.note
        if not math.isclose(s.optimal_fiber_length, data[s.name]):
            note += f"; l_opt calibrated (data {data[s.name]} m)"
        out += [
            "",
            "[[muscle]]",
            f'name = "{s.name}"',
            f'note = "{note}"',
            f"f_max = {s.f_max}",
            f"optimal_fiber_length = {s.optimal_fiber_length}",
            f"tendon_slack_length = {ms.tendon_slack_length[i]}",
            f"max_contraction_velocity = {round(s.max_contraction_velocity, 6)}",
            f"pennation = {s.pennation}",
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


def _paired(ours, theirs, number: int, repeat: int) -> tuple[float, float]:
    """Median times (s) of one call of ``ours`` and of ``theirs``, timed alternately."""
    t_ours, t_theirs = [], []
    for _ in range(repeat):
        t_ours.append(timeit.timeit(ours, number=number) / number)
        t_theirs.append(timeit.timeit(theirs, number=number) / number)
    return statistics.median(t_ours), statistics.median(t_theirs)


def _peak_bytes(fn) -> int:
    """Peak memory allocated (tracemalloc, numpy's arrays included) while ``fn()`` runs."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def timing(ms: MuscleSet, batch: int = 1_000_000, loop_n: int = 100_000, repeat: int = 7) -> None:
    """Both ends of the geometry's speed (docs/muscles.md, "Speed"), medians, this process.

    One posture (float64 (2,) arrays): each public call against the Pinocchio
    kinematics a moment-arm computation on Pinocchio starts from
    (``computeJointJacobians`` for R, ``framesForwardKinematics`` for L), and
    against ``moment_arms_unchecked`` (the control loop's unchecked kernel).
    A batch of ``batch`` postures: one call of ours per posture, against a
    Python loop of our single-posture call over ``loop_n`` postures, with the
    call's peak allocation (tracemalloc) against the arrays it returns.
    """
    model, data = ms.arm.model, ms.arm.data
    rng = np.random.default_rng(0)
    lo, hi = ms.arm.q_min, ms.arm.q_max
    q1 = lo + (hi - lo) * rng.random(2)
    v1 = rng.uniform(-3.0, 3.0, 2)
    F1 = ms.f_max * rng.random(len(ms.names))

    def jac():
        return pin.computeJointJacobians(model, data, q1)

    def fk():
        return pin.framesForwardKinematics(model, data, q1)

    cases = [
        ("moment_arms | computeJointJacobians", lambda: ms.moment_arms(q1), jac),
        ("lengths | framesForwardKinematics", lambda: ms.lengths(q1), fk),
        ("lengths_and_moment_arms | computeJointJacobians",
         lambda: ms.lengths_and_moment_arms(q1), jac),
        ("velocities | computeJointJacobians", lambda: ms.velocities(q1, v1), jac),
        ("torque | computeJointJacobians", lambda: ms.torque(q1, F1), jac),
        ("moment_arms | moment_arms_unchecked", lambda: ms.moment_arms(q1),
         lambda: ms.moment_arms_unchecked(q1)),
    ]
    print(f"\ntiming ({ms.source.name}): one posture, float64 (2,) arrays, median of {repeat} "
          "runs of 5000 calls")
    print(f"{'ours | reference':<52}{'ours us':>9}{'ref us':>9}{'ours/ref':>9}")
    for name, ours, ref in cases:
        ours()
        t_ours, t_ref = _paired(ours, ref, 5000, repeat)
        print(f"{name:<52}{1e6 * t_ours:>9.3f}{1e6 * t_ref:>9.3f}{t_ours / t_ref:>9.2f}")

    qb = lo + (hi - lo) * rng.random((batch, 2))
    vb = rng.uniform(-3.0, 3.0, (batch, 2))
    m = min(batch, loop_n)

    def loop(fn, *arrays):
        def run():
            for row in zip(*arrays, strict=True):
                fn(*row)
        return run

    batches = [
        ("moment_arms + lengths", lambda: (ms.moment_arms(qb), ms.lengths(qb)),
         loop(lambda x: (ms.moment_arms(x), ms.lengths(x)), qb[:m])),
        ("lengths_and_moment_arms", lambda: ms.lengths_and_moment_arms(qb),
         loop(ms.lengths_and_moment_arms, qb[:m])),
        ("moment_arms", lambda: ms.moment_arms(qb), loop(ms.moment_arms, qb[:m])),
        ("velocities", lambda: ms.velocities(qb, vb), loop(ms.velocities, qb[:m], vb[:m])),
    ]
    print(f"\nbatch of {batch:,} postures, per posture (median of {repeat} runs; the loop over "
          f"{m:,}); cpu = the batch call's CPU time (process_time: the time the process ran, "
          "which another job on a shared machine does not lengthen); peak = the call's peak "
          "allocation, out = the arrays it returns")
    print(f"{'ours':<28}{'batch us':>10}{'cpu us':>9}{'our loop us':>12}{'loop/batch':>11}"
          f"{'peak MB':>9}{'out MB':>8}{'peak/out':>9}")
    for name, ours, our_loop in batches:
        result = ours()
        out = sum(x.nbytes for x in (result if isinstance(result, tuple) else (result,)))
        del result
        peak = _peak_bytes(ours)
        wall, cpu = [], []
        for _ in range(repeat):
            w0, c0 = time.perf_counter(), time.process_time()
            ours()
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
        t_ours, t_cpu = statistics.median(wall) / batch, statistics.median(cpu) / batch
        t_loop = statistics.median(timeit.repeat(our_loop, number=1, repeat=3)) / m
        print(f"{name:<28}{1e6 * t_ours:>10.4f}{1e6 * t_cpu:>9.4f}{1e6 * t_loop:>12.3f}"
              f"{t_loop / t_ours:>11.1f}{peak / 1e6:>9.1f}{out / 1e6:>8.1f}{peak / out:>9.2f}")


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
    ap.add_argument("--batch", type=int, default=1_000_000, help="postures of the batch timing")
    ap.add_argument("--loop-n", type=int, default=100_000, help="postures of the Python loop")
    ap.add_argument("--repeat", type=int, default=7, help="runs per median")
    args = ap.parse_args(argv)
    arm = biarticular.load_arm()
    if args.timing:
        for preset in ("default", "paper"):
            timing(biarticular.load_muscles(arm, preset), args.batch, args.loop_n, args.repeat)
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
    q = designed.check(n=2).fibers.motion
    if not (np.allclose(shipped.lengths(q), designed.lengths(q), atol=1e-12)
            and np.array_equal(shipped.optimal_fiber_length, designed.optimal_fiber_length)
            and np.array_equal(shipped.tendon_slack_length, designed.tendon_slack_length)):
        print("NOTE: urdf/muscles_default.toml differs from this design; run with --write")
    print("\noptimal fibre lengths (m):", designed.optimal_fiber_length.tolist())
    print("tendon slack lengths (m):", designed.tendon_slack_length.tolist())
    timing(shipped, args.batch, args.loop_n, args.repeat)
    if args.figures:
        figures(sets)
    return 0


if __name__ == "__main__":
    sys.exit(main())
