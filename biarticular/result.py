"""``Result``: a simulated run, its headline numbers, its self-check, and its file.

A result is saved as one .npz holding every array, the scenario as TOML text,
the run's ``status`` and ``message``, the files it used (``sources``) and
``format_version`` (``RESULT_FORMAT_VERSION``); ``Result.load`` checks each
array's shape against the record before building one, and turns anything it
cannot read into a ``ModelError`` naming the file.

Saving is atomic (``biarticular._files.staged``): the .npz, and with
``with_json=True`` its JSON summary, are written to temporary files beside
the targets and renamed over them together, so an existing result is either
kept whole or replaced whole; by default an existing file is not replaced.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import dynamics
from ._files import file_sha256, staged
from .errors import ModelError
from .muscle_file import MUSCLE_NAMES
from .scenario import Scenario

#: How a run ended: all its samples, stopped by Ctrl-C, or stopped by a divergence.
STATUSES = ("ok", "interrupted", "diverged")


@dataclass
class Result:
    """A simulated run, sampled at the control rate (N samples).

    Sample k is the state at t_k and what the controller did there.

    Attributes:
        t: (N,) time (s).
        q, v: (N, 2) true joint angles (rad) and velocities (rad/s).
        q_des, v_des: (N, 2) desired angles and velocities.
        s: (N, 2) sliding variable from the measured state (rad/s).
        tau_cmd: (N, 2) commanded torque, eq. (11) (N m).
        tau: (N, 2) applied torque R(q)^T F at t_k (N m); equal to tau_cmd
            with ``distribution="none"``.
        forces: (N, 6) applied muscle forces (N, tension > 0); zeros without muscles.
        activations: (N, 6) Hill activations of those forces (NaN where the
            Hill model has none, counted in ``summary()["undefined_activations"]``).
        estimates: (N, k) estimates used at t_k (k = 10 paper, 5 base/none).
        true_values: (N, k) what they estimate, for the true (loaded) arm.
        infeasible: (N,) the distributor could not produce tau_cmd.
        limit_violation: (N,) q outside the joint limits.
        labels: names of the k estimates.
        muscle_names: the six muscle names (empty without muscles).
        phi: (2,) boundary layer used (rad/s), NaN for sgn.
        scenario: the ``Scenario`` that produced this.
        status: ``"ok"`` (every sample of the scenario), ``"interrupted"``
            (Ctrl-C: the samples completed before it) or ``"diverged"`` (the
            samples up to and including the one that diverged).
        message: why the run stopped early ("" for ``"ok"``).
        sources: the files the run used, ``{"arm": {"path": absolute path,
            "sha256": hex digest}, "muscles": {...}}`` ("muscles" absent
            without muscles; empty for a result of format_version 1).

    Muscle mode (``scenario.actuation == "muscle"``; None otherwise):
    ``forces`` are the Hill forces the plant's muscles applied at t_k,
    ``activations`` their activation states, ``tau`` = R(q)^T forces, and

        excitations: (N, 6) the excitations u sent at t_k, held until t_k+1.
        desired_activations: (N, 6) the static optimization's activations at t_k.
        fiber_lengths: (N, 6) the plant's fibre lengths l_M (m).
        fiber_velocities: (N, 6) their lengthening speeds v_M (m/s).
        saturated: (N, 6) bool, an excitation at 0 or 1 whose target was out
            of reach in one period.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    s: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    forces: np.ndarray
    activations: np.ndarray
    estimates: np.ndarray
    true_values: np.ndarray
    infeasible: np.ndarray
    limit_violation: np.ndarray
    labels: tuple[str, ...]
    muscle_names: tuple[str, ...]
    phi: np.ndarray
    scenario: Scenario = field(repr=False)
    status: str = "ok"
    message: str = ""
    sources: dict = field(default_factory=dict)
    excitations: np.ndarray | None = None
    desired_activations: np.ndarray | None = None
    fiber_lengths: np.ndarray | None = None
    fiber_velocities: np.ndarray | None = None
    saturated: np.ndarray | None = None

    #: The muscle-mode records, in the file only when present.
    _MUSCLE_ARRAYS = ("excitations", "desired_activations", "fiber_lengths", "fiber_velocities",
                      "saturated")

    _ARRAYS = (
        "t", "q", "v", "q_des", "v_des", "s", "tau_cmd", "tau", "forces", "activations",
        "estimates", "true_values", "infeasible", "limit_violation", "phi",
    )  # fmt: skip

    @property
    def tracking_error(self) -> np.ndarray:
        """(N, 2) q - q_des (rad)."""
        return self.q - self.q_des

    def summary(self, settle: float | None = None) -> dict:
        """Headline numbers (SI units); no NaN for a valid run.

        Keys: ``settle`` (s, the start of the tracking-error window),
        ``max_tracking_error`` and ``rms_tracking_error`` (rad, both joints,
        t >= ``settle``), ``max_tracking_error_per_joint`` (2,),
        ``peak_torque`` (2,) max |tau| (N m), ``torque_range`` ((min, max) per
        joint), ``min_force`` (N; None without muscles),
        ``negative_force_share`` (fraction of (sample, muscle) forces below
        -1e-9 N), ``infeasible_steps``, ``limit_violation_steps``,
        ``undefined_activations``, ``parameter_error`` (|est - true| / |true|
        at the end, 2-norm) and ``parameter_error_per_estimate`` (k,), and the
        identifiability of the run's motion (``information_report``):
        ``information_condition``, ``weakest_eigenvalue`` and
        ``weakest_direction`` (5,) of the normalised information matrix of the
        five base parameters (None if the scenario's arm cannot be loaded).

        Args:
            settle: start of the tracking-error window (s). None: after the
                first second, ``min(1.0, T / 2)`` for a run of T s, so that
                a run of 2 s or less still has half its samples in it.

        Raises:
            ValueError: ``settle`` leaves no sample (after the end of the run,
                or not a finite number).
        """
        end = float(self.t[-1])
        if settle is None:
            settle = min(1.0, 0.5 * end)
        elif isinstance(settle, bool) or not (
            isinstance(settle, (int, float, np.integer, np.floating)) and math.isfinite(settle)
        ):
            raise ValueError(f"settle must be a finite number of seconds, got {settle!r}")
        settle = float(settle)
        after = self.t >= settle - 1e-12
        if not np.any(after):
            raise ValueError(
                f"settle = {settle:g} s leaves no sample: the run ends at t = {end:g} s"
            )
        err = np.abs(self.tracking_error[after])
        end_est, end_true = self.estimates[-1], self.true_values[-1]
        scale = np.where(np.abs(end_true) > 1e-12, np.abs(end_true), 1.0)
        has_muscles = len(self.muscle_names) > 0
        return {
            "settle": settle,
            "max_tracking_error": float(err.max()),
            "max_tracking_error_per_joint": err.max(axis=0).tolist(),
            "rms_tracking_error": float(np.sqrt(np.mean(err**2))),
            "peak_torque": np.abs(self.tau).max(axis=0).tolist(),
            "torque_range": [
                [float(self.tau[:, j].min()), float(self.tau[:, j].max())] for j in (0, 1)
            ],
            "min_force": float(self.forces.min()) if has_muscles else None,
            "negative_force_share": float(np.mean(self.forces < -1e-9)) if has_muscles else 0.0,
            "infeasible_steps": int(self.infeasible.sum()),
            "limit_violation_steps": int(self.limit_violation.sum()),
            "undefined_activations": int(np.isnan(self.activations).sum()) if has_muscles else 0,
            "parameter_error": float(
                np.linalg.norm(end_est - end_true) / max(np.linalg.norm(end_true), 1e-12)
            ),
            "parameter_error_per_estimate": (np.abs(end_est - end_true) / scale).tolist(),
            **self._identifiability(),
            **self._muscle_summary(),
        }

    def _muscle_summary(self) -> dict:
        """Muscle mode's headline numbers ({} in force mode): ``peak_excitation``
        (max u), ``saturated_excitation_share`` (fraction of (sample, muscle)
        excitations at 0 or 1 with their target out of reach), ``max_torque_gap``
        (N m, max |tau_cmd - tau| over the run, both joints) and
        ``max_torque_gap_per_joint`` (2,)."""
        if self.excitations is None:
            return {}
        gap = np.abs(self.tau_cmd - self.tau)
        return {
            "peak_excitation": float(self.excitations.max()),
            "saturated_excitation_share": float(np.mean(self.saturated)),
            "max_torque_gap": float(gap.max()),
            "max_torque_gap_per_joint": gap.max(axis=0).tolist(),
        }

    def _identifiability(self) -> dict:
        """``information_report`` of the recorded motion, with the scenario's arm
        geometry; None values if that arm can no longer be loaded (a result file
        whose URDF is not on this machine)."""
        try:
            params = self.scenario.load_arm().params
        except (ModelError, OSError):
            return dict.fromkeys(("information_condition", "weakest_eigenvalue",
                                  "weakest_direction"))  # fmt: skip
        dt = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        return information_report(params, self.q, self.v, dt)

    def check(self) -> dict:
        """Self-consistency of the record: returns the worst deviations.

        ``"desired"``: max |q_des - q_d(t)| (rad), the scenario's desired motion
        (``Scenario.desired_motion``) re-evaluated by its batched numpy form;
        ``"sliding"``: max |s - (q~' + Lambda q~)| without noise (rad/s; meaningless
        with noise); ``"finite"``: all
        state arrays finite.
        """
        sc = self.scenario
        des = sc.desired_motion()(self.t)
        lam = np.asarray(sc.Lambda)
        e = self.tracking_error
        s = (self.v - self.v_des) + lam * e
        return {
            "desired": float(np.abs(des.q - self.q_des).max()),
            "sliding": float(np.abs(s - self.s).max()),
            "finite": bool(
                all(np.all(np.isfinite(getattr(self, n))) for n in ("q", "v", "tau", "estimates"))
            ),
        }

    def save(self, path, *, overwrite: bool = False, with_json: bool = False) -> Path:
        """Write an .npz with every array, the scenario as TOML text, ``status``,
        ``message``, ``sources`` and ``format_version`` (``RESULT_FORMAT_VERSION``).

        The write is atomic: a temporary file in the same directory, renamed
        over the target only once complete (a Ctrl-C or a crash leaves the
        previous file, or none, never a truncated one).

        Args:
            path: the file; ``.npz`` is appended when the name does not end in
                it (as ``numpy.savez`` does). Missing directories are created.
            overwrite: replace an existing file. False (the default) raises
                ``FileExistsError`` before anything is written.
            with_json: also write ``summary()`` with ``status``, ``message``,
                ``sources``, the .npz's file name and SHA-256 as strict JSON
                (NaN as null) to the same name with ``.json``; the two files are
                one unit, renamed into place together with Ctrl-C held back.

        Returns:
            the path of the .npz written.

        Raises:
            FileExistsError: the .npz (or the .json) exists and ``overwrite``
                is False.
            OSError: the path cannot be written (the message names it).
        """
        path = result_path(path)
        targets = (path, path.with_suffix(".json")) if with_json else (path,)
        with staged(*targets, overwrite=overwrite) as temps:
            with open(temps[0], "wb") as f:
                np.savez_compressed(f, **self._file_arrays())
            if with_json:
                record = {
                    **self.summary(),
                    "status": self.status,
                    "message": self.message,
                    "sources": self.sources,
                    "npz_file": path.name,
                    "npz_sha256": file_sha256(temps[0]),
                }
                text = json.dumps(json_safe(record), indent=2, allow_nan=False, default=str)
                temps[1].write_text(text + "\n", encoding="utf-8")
        return path

    def _file_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the .npz, by name (the layout ``load`` reads)."""
        return {
            "format_version": np.array(RESULT_FORMAT_VERSION),
            "scenario_toml": np.array(self.scenario.to_toml()),
            "labels": np.array(self.labels, dtype=str),
            "muscle_names": np.array(self.muscle_names, dtype=str),
            "status": np.array(self.status),
            "message": np.array(self.message),
            "sources_json": np.array(json.dumps(self.sources)),
            **{name: getattr(self, name) for name in self._ARRAYS},
            **{name: getattr(self, name) for name in self._MUSCLE_ARRAYS
               if getattr(self, name) is not None},
        }

    @classmethod
    def load(cls, path) -> Result:
        """Read an .npz written by ``save`` (format_version 1 or 2).

        Raises:
            ModelError: naming the file: missing, a directory, unreadable,
                not an .npz (empty, truncated, damaged, a single .npy, another
                program's archive), no or a newer ``format_version``, a
                missing array, or an array whose shape or type does not fit
                the record (leading length N = len(t), trailing 2 for joint
                arrays, the six muscles (or none) for forces / activations,
                the labels of the scenario's law for estimates / true values).
            TypeError: ``path`` is not a path.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str or pathlib.Path), got {path!r}")
        path = Path(path)
        if path.is_dir():
            raise ModelError(f"{path}: is a directory, not a result file")
        if not path.is_file():
            raise ModelError(f"{path}: no such result file")
        data = _read_npz(path)
        missing = [
            n for n in (*cls._ARRAYS, "scenario_toml", "labels", "muscle_names") if n not in data
        ]
        if missing:
            raise ModelError(f"{path}: not a biarticular result, missing {missing}")
        version = _check_format_version(path, data)
        _check_shapes(path, data)
        status, message, sources = _run_record(path, data, version)
        scenario = Scenario.from_toml(
            str(data["scenario_toml"]), source=f"{path} (embedded scenario)"
        )
        k_law = 10 if scenario.adaptation == "paper" else 5
        if len(data["labels"]) != k_law:
            raise ModelError(
                f"{path}: {len(data['labels'])} estimate labels, but the embedded scenario's "
                f"adaptation={scenario.adaptation!r} has {k_law}"
            )
        kwargs = {n: data[n] for n in cls._ARRAYS}
        kwargs.update({n: data[n] for n in cls._MUSCLE_ARRAYS if n in data})
        return cls(
            **kwargs,
            labels=tuple(str(x) for x in data["labels"]),
            muscle_names=tuple(str(x) for x in data["muscle_names"]),
            scenario=scenario,
            status=status,
            message=message,
            sources=sources,
        )


def result_path(path) -> Path:
    """The file ``Result.save(path)`` writes: ``path`` with ``.npz`` appended
    unless its name ends in it (as ``numpy.savez`` does).

    Raises:
        TypeError: ``path`` is not a path (str or os.PathLike).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file path (str or pathlib.Path), got {path!r}")
    path = Path(path)
    return path if path.name.endswith(".npz") else path.with_name(path.name + ".npz")


def json_safe(value):
    """Floats as JSON numbers, NaN and infinities as null (JSON has neither)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of the .npz at ``path``; ``ModelError`` for anything unreadable.

    A damaged file fails in many ways inside numpy and zipfile (BadZipFile,
    EOFError, zlib.error, ValueError, OSError, ...): each becomes a
    ``ModelError`` that names the file and what was wrong.
    """
    try:
        loaded = np.load(path, allow_pickle=False)
    except Exception as exc:  # every way a file can be damaged (see the docstring)
        raise ModelError(
            f"{path}: not a biarticular result (.npz archive): {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise ModelError(
            f"{path}: not a biarticular result: a single numpy array (.npy), not an .npz archive"
        )
    try:
        with loaded as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # a damaged member fails only when it is read
        raise ModelError(
            f"{path}: damaged or truncated result (.npz): {type(exc).__name__}: {exc}"
        ) from exc


def information_report(params, q, v, dt: float) -> dict:
    """How well a motion identifies the five base parameters theta.

    The information matrix G = sum_k Y_k^T Y_k of the base regressor
    (docs/equations.md#base-parameters) over the motion's samples, at the
    midpoints of consecutive samples of q, v (N, 2) (rad, rad/s) with the
    acceleration (v_k+1 - v_k) / dt, normalised to a unit diagonal,
    N_ij = G_ij / sqrt(G_ii G_jj) (the correlation of the regressor's
    columns; independent of the parameters' units and values). ``params``:
    the arm's ``ArmParams`` (geometry only).

    Returns a dict: ``information_condition`` (largest / smallest eigenvalue
    of N; inf if one is 0), ``weakest_eigenvalue`` (the smallest, in [0, 1];
    the eigenvalues sum to 5) and ``weakest_direction`` (its unit eigenvector
    (5,), in theta_i scaled by sqrt(G_ii), the largest component positive):
    the combination of parameters the motion tells least about. A parameter
    the motion does not excite at all (a zero column) is that direction, with
    eigenvalue 0.
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    q_mid, v_mid = 0.5 * (q[1:] + q[:-1]), 0.5 * (v[1:] + v[:-1])
    Y = dynamics.base_regressor(params, q_mid, v_mid, np.diff(v, axis=0) / dt)
    G = np.einsum("nij,nik->jk", Y, Y)
    diag = np.diag(G).copy()
    if not np.all(diag > 0.0):
        direction = np.zeros(5)
        direction[int(np.argmin(diag))] = 1.0
        return {"information_condition": math.inf, "weakest_eigenvalue": 0.0,
                "weakest_direction": direction.tolist()}  # fmt: skip
    scale = np.sqrt(diag)
    eigenvalues, vectors = np.linalg.eigh(G / np.outer(scale, scale))
    weakest = max(float(eigenvalues[0]), 0.0)
    direction = vectors[:, 0]
    direction = direction if direction[np.argmax(np.abs(direction))] > 0 else -direction
    return {
        "information_condition": float(eigenvalues[-1]) / weakest if weakest > 0 else math.inf,
        "weakest_eigenvalue": weakest,
        "weakest_direction": direction.tolist(),
    }


#: Version of the .npz layout written by ``Result.save``; ``Result.load`` reads
#: it and every older one, and refuses files without one or with a newer one.
#: 2 added ``status``, ``message`` and ``sources_json``; a version 1 file reads
#: as status "ok", no message, no sources.
RESULT_FORMAT_VERSION = 2


def _check_format_version(path: Path, data: dict) -> int:
    if "format_version" not in data:
        raise ModelError(
            f"{path}: a result without format_version (written before results were "
            f"versioned, or not by Result.save); this biarticular reads format_version "
            f"1 to {RESULT_FORMAT_VERSION}: run the simulation again and save it"
        )
    raw = data["format_version"]
    if raw.shape != () or raw.dtype.kind not in "iu":
        raise ModelError(
            f"{path}: format_version must be an integer, got {raw!r} (dtype {raw.dtype})"
        )
    version = int(raw)  # an integer array of any size fits: bounds are checked next
    if version > RESULT_FORMAT_VERSION:
        raise ModelError(
            f"{path}: format_version {version} is newer than this biarticular reads "
            f"({RESULT_FORMAT_VERSION}); update biarticular"
        )
    if version < 1:
        raise ModelError(f"{path}: format_version {version} is not a valid version (>= 1)")
    return version


def _text(path: Path, data: dict, name: str) -> str:
    """The 0-d text array ``name`` of a version-2 file as str."""
    if name not in data:
        raise ModelError(f"{path}: a format_version 2 result without the array {name!r}")
    raw = data[name]
    if raw.shape != () or raw.dtype.kind != "U":
        raise ModelError(
            f"{path}: array {name!r} must be text of shape (), got shape {raw.shape} "
            f"and dtype {raw.dtype}"
        )
    return str(raw)


def _run_record(path: Path, data: dict, version: int) -> tuple[str, str, dict]:
    """(status, message, sources) of the file; ("ok", "", {}) for format_version 1."""
    if version < 2:
        return "ok", "", {}
    status = _text(path, data, "status")
    if status not in STATUSES:
        raise ModelError(f"{path}: status must be one of {STATUSES}, got {status!r}")
    message = _text(path, data, "message")
    try:
        sources = json.loads(_text(path, data, "sources_json"))
    except json.JSONDecodeError as exc:
        raise ModelError(f"{path}: array 'sources_json' is not valid JSON: {exc}") from exc
    ok = isinstance(sources, dict) and all(
        isinstance(v, dict) and isinstance(v.get("path"), str) and isinstance(v.get("sha256"), str)
        for v in sources.values()
    )
    if not ok:
        raise ModelError(
            f"{path}: array 'sources_json' must map names to {{'path': ..., 'sha256': ...}}, "
            f"got {sources!r}"
        )
    return status, message, sources


def _check_shapes(path: Path, data: dict) -> None:
    """Every array's shape against the record's: N = len(t), 2 joints, m muscles, k labels."""
    for name in ("scenario_toml", "labels", "muscle_names"):
        want_ndim = 0 if name == "scenario_toml" else 1
        if data[name].ndim != want_ndim or data[name].dtype.kind != "U":
            shape = "()" if want_ndim == 0 else "(count,)"
            raise ModelError(
                f"{path}: array {name!r} must be text of shape {shape}, got shape "
                f"{data[name].shape} and dtype {data[name].dtype}"
            )
    names = tuple(str(x) for x in data["muscle_names"])
    if names not in ((), MUSCLE_NAMES):
        raise ModelError(
            f"{path}: array 'muscle_names' must be empty or the six muscles "
            f"{', '.join(MUSCLE_NAMES)}, got {list(names)}"
        )
    t = data["t"]
    if t.ndim != 1 or t.shape[0] < 1:
        raise ModelError(f"{path}: array 't' has shape {t.shape}, expected (N,) with N >= 1")
    n = t.shape[0]
    m = len(data["muscle_names"]) or 6  # forces and activations are zeros (N, 6) without muscles
    k = len(data["labels"])
    expected = {
        "t": ((n,), "N = len(t)"),
        **{j: ((n, 2), "(N, 2): one column per joint")
           for j in ("q", "v", "q_des", "v_des", "s", "tau_cmd", "tau")},
        **{f: ((n, m), f"(N, {m}): one column per muscle")
           for f in ("forces", "activations")},
        **{e: ((n, k), f"(N, {k}): one column per label")
           for e in ("estimates", "true_values")},
        "infeasible": ((n,), "(N,)"),
        "limit_violation": ((n,), "(N,)"),
        "phi": ((2,), "(2,): one per joint"),
        **{f: ((n, m), f"(N, {m}): one column per muscle")
           for f in Result._MUSCLE_ARRAYS if f in data},
    }
    for name, (shape, why) in expected.items():
        got = data[name]
        if got.shape != shape:
            raise ModelError(
                f"{path}: array {name!r} has shape {got.shape}, expected {shape} "
                f"({why}, N = {n} samples of 't')"
            )
        kind = "b" if name in ("infeasible", "limit_violation", "saturated") else "f"
        if got.dtype.kind != kind:
            what = "bool" if kind == "b" else "float"
            raise ModelError(
                f"{path}: array {name!r} has dtype {got.dtype}, expected {what}"
            )


__all__ = ["RESULT_FORMAT_VERSION", "STATUSES", "Result", "information_report", "result_path"]
