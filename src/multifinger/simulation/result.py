"""The typed record of a simulation run, saveable as .npz and CSV."""

from __future__ import annotations

import csv
import json
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.exceptions import DamagedFileError, SpecFileError
from multifinger.io_utils import atomic_path
from multifinger.simulation.object_series import ObjectSeries

#: Array fields of :class:`SimulationResult`, in file order.
ARRAY_FIELDS = (
    "t",
    "q",
    "v",
    "tau",
    "q_ref",
    "v_ref",
    "tip_positions",
    "tip_velocities",
    "tip_ref",
    "tip_vel_ref",
    "contact_force",
    "measured_force",
)


@dataclass
class SimulationResult:
    """Time series of one run, sampled at the control rate.

    Row k of every array is the state at ``t[k]`` and what the controller
    computed from it. Shapes: K samples, n joints, N fingertips.

    Attributes:
        t: Time (K,) [s].
        q: Joint positions (K, n) [rad].
        v: Joint velocities (K, n) [rad/s].
        tau: Applied joint torques (K, n) [N m]: the controller's command,
            saturated at the motors' effort limits when the run has limits.
        q_ref: Desired joint positions (K, n) [rad].
        v_ref: Desired joint velocities (K, n) [rad/s].
        tip_positions: Fingertip positions (K, N, 3) [m], hand base frame.
        tip_velocities: Fingertip velocities (K, N, 3) [m/s].
        tip_ref: Desired fingertip positions (K, N, 3) [m].
        tip_vel_ref: Desired fingertip velocities (K, N, 3) [m/s].
        contact_force: True force of each fingertip on the object (K, N, 3) [N].
        measured_force: The force the controller measured (with noise) (K, N, 3) [N].
        joint_names: Names of the n joints.
        tip_frames: Names of the N fingertip frames.
        metadata: Free-form JSON-serialisable description of the run.
        tau_command: The controller's requested torques (K, n) [N m] when
            the run saturates them (None: no limits, ``tau`` is the command).
        objects: The free object and the fingertip contacts
            (:class:`~multifinger.simulation.object_series.ObjectSeries`), or
            None when the run has no free object.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    tip_positions: np.ndarray
    tip_velocities: np.ndarray
    tip_ref: np.ndarray
    tip_vel_ref: np.ndarray
    contact_force: np.ndarray
    measured_force: np.ndarray
    joint_names: list[str]
    tip_frames: list[str]
    metadata: dict[str, Any] = field(default_factory=dict)
    objects: ObjectSeries | None = None
    tau_command: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return len(self.t)

    @property
    def stopped_early(self) -> dict[str, Any] | None:
        """Why and when the run ended before its requested duration, or None.

        ``metadata["stopped_early"]`` of a run with a stop condition that was
        met (:mod:`multifinger.simulation.stop_condition`): ``reason``,
        ``detected_time`` [s], ``time`` (the last sample) [s],
        ``requested_duration`` [s]. The result then holds only the samples
        simulated up to ``time``.
        """
        return self.metadata.get("stopped_early")

    @property
    def joint_error(self) -> np.ndarray:
        """Joint error e = q_ref - q (K, n) [rad] (eq. 31)."""
        return self.q_ref - self.q

    def save_npz(self, path: str | Path) -> Path:
        """Write all series and names to a compressed ``.npz`` file.

        The file is written under a temporary name and renamed when complete,
        so a failed write leaves no partial file.

        Raises:
            OutputPathError: If the file cannot be written.
        """
        p = Path(path)
        with atomic_path(p) as tmp:
            np.savez_compressed(
                tmp,
                **{name: getattr(self, name) for name in ARRAY_FIELDS},
                joint_names=np.array(self.joint_names),
                tip_frames=np.array(self.tip_frames),
                metadata=np.array(json.dumps(self.metadata)),
                **(self.objects.arrays() if self.objects is not None else {}),
                **({"tau_command": self.tau_command} if self.tau_command is not None else {}),
            )
        return p

    @classmethod
    def load_npz(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save_npz`.

        Nothing is unpickled (``allow_pickle=False``), and the content is
        checked (:func:`check_loaded`): shapes against the joint and fingertip
        names, a finite and increasing time axis, unit quaternions, metadata a
        JSON table with the types :meth:`save_npz` writes.

        Raises:
            SpecFileError: If the file is missing or not a multifinger result.
            DamagedFileError: If it is one, but its content is inconsistent.
        """
        p = Path(path)
        try:
            with np.load(p, allow_pickle=False) as data:
                arrays = {name: data[name] for name in ARRAY_FIELDS}
                for key in ("joint_names", "tip_frames"):
                    if data[key].ndim != 1 or data[key].dtype.kind != "U":
                        raise DamagedFileError(
                            "result", str(p), f"{key} is not a list of names ({data[key].dtype})"
                        )
                names = [str(x) for x in data["joint_names"]]
                tips = [str(x) for x in data["tip_frames"]]
                meta = json.loads(str(data["metadata"]))
                objects = ObjectSeries.from_arrays(data)
                command = np.asarray(data["tau_command"]) if "tau_command" in data else None
        except DamagedFileError:
            raise
        except FileNotFoundError:
            raise SpecFileError(str(p), "no such file") from None
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as e:
            reason = " ".join(str(e).split()) or type(e).__name__
            raise SpecFileError(str(p), f"not a multifinger result file ({reason})") from None
        check_loaded(str(p), arrays, names, tips, meta, objects, command)
        return cls(
            **arrays,
            joint_names=names,
            tip_frames=tips,
            metadata=meta,
            objects=objects,
            tau_command=command,
        )

    def save_csv(self, path: str | Path) -> Path:
        """Write one row per sample: t, then every joint and fingertip series.

        Columns: ``t``, ``q_<joint>``, ``v_<joint>``, ``tau_<joint>``,
        ``q_ref_<joint>``, ``v_ref_<joint>`` (and ``tau_cmd_<joint>`` with
        limits), then for each fingertip and axis
        ``<tip>_x``, ``<tip>_vx``, ``<tip>_ref_x``, ``<tip>_vref_x``, ``<tip>_f_x``,
        ``<tip>_fmeas_x`` (SI units); with a free object also ``object_x``,
        ``object_qx`` .. ``object_qw``, ``object_vx``, ``object_wx`` and per
        fingertip ``<tip>_depth``, ``<tip>_sliding``. Written atomically, as
        :meth:`save_npz`.
        """
        p = Path(path)
        header, columns = ["t"], [self.t[:, None]]
        joint_series = [("q", self.q), ("v", self.v), ("tau", self.tau)]
        if self.tau_command is not None:
            joint_series.append(("tau_cmd", self.tau_command))
        for prefix, arr in (*joint_series, ("q_ref", self.q_ref), ("v_ref", self.v_ref)):
            header += [f"{prefix}_{j}" for j in self.joint_names]
            columns.append(arr)
        for suffix, arr in (
            ("", self.tip_positions),
            ("v", self.tip_velocities),
            ("ref_", self.tip_ref),
            ("vref_", self.tip_vel_ref),
            ("f_", self.contact_force),
            ("fmeas_", self.measured_force),
        ):
            header += [f"{tip}_{suffix}{ax}" for tip in self.tip_frames for ax in "xyz"]
            columns.append(arr.reshape(len(self.t), -1))
        o = self.objects
        if o is not None:
            for prefix, arr, axes in (
                ("object_", o.position, "xyz"),
                ("object_q", o.quaternion, "xyzw"),
                ("object_v", o.velocity, "xyz"),
                ("object_w", o.angular_velocity, "xyz"),
            ):
                header += [f"{prefix}{ax}" for ax in axes]
                columns.append(arr)
            header += [f"{tip}_depth" for tip in self.tip_frames]
            columns.append(o.contact_depth)
            header += [f"{tip}_sliding" for tip in self.tip_frames]
            columns.append(o.contact_sliding.astype(float))
        table = np.hstack(columns)
        with atomic_path(p) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            writer.writerows(table.tolist())
        return p

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimulationResult):
            return NotImplemented

        def same(name: str) -> bool:
            a, b = getattr(self, name), getattr(other, name)
            if name in ARRAY_FIELDS or isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                return a is b or (a is not None and b is not None and np.array_equal(a, b))
            return bool(a == b)

        return all(same(f.name) for f in fields(self))


#: Largest deviation of a stored quaternion's norm from 1 (they are written normalised).
QUATERNION_TOLERANCE = 1e-6

#: Metadata keys whose type the readers (``multifinger view``) rely on.
_METADATA_TYPES: dict[str, tuple[type, ...]] = {
    "scenario": (str,),
    "hand": (str,),
    "dt": (int, float),
    "orientation": (dict,),
    "object": (dict, str),
    "stopped_early": (dict, type(None)),
}


def check_loaded(
    source: str,
    arrays: dict[str, np.ndarray],
    joint_names: list[str],
    tip_frames: list[str],
    metadata: Any,
    objects: ObjectSeries | None,
    tau_command: np.ndarray | None,
) -> None:
    """Check the content of a loaded result; raise :class:`DamagedFileError` if inconsistent.

    Args:
        source: The file, named in the error.
        arrays: :data:`ARRAY_FIELDS` by name.
        joint_names: The n joint names.
        tip_frames: The N fingertip frame names.
        metadata: The decoded metadata.
        objects: The object series, if any.
        tau_command: The requested torques, if stored.
    """

    def damaged(reason: str) -> DamagedFileError:
        return DamagedFileError("result", source, reason)

    if not isinstance(metadata, dict):
        raise damaged(f"metadata is a {type(metadata).__name__}, not a JSON table")
    for key, kinds in _METADATA_TYPES.items():
        value = metadata.get(key)
        if key in metadata and (not isinstance(value, kinds) or isinstance(value, bool)):
            raise damaged(f"metadata {key} = {value!r} is of the wrong type")
    orientation = metadata.get("orientation")
    if orientation is not None:
        bad = set(orientation) - {"roll", "pitch", "yaw"}
        values = list(orientation.values())
        if bad or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)
            for x in values
        ):
            raise damaged(
                f"metadata orientation = {orientation!r} is not roll, pitch, yaw in rad (finite)"
            )
    t = arrays["t"]
    if t.ndim != 1 or len(t) < 1 or t.dtype.kind != "f":
        raise damaged(f"t has shape {t.shape} ({t.dtype}), expected (K,) floats with K >= 1")
    if not np.all(np.isfinite(t)):
        k = int(np.argmax(~np.isfinite(t)))
        raise damaged(f"t is not finite at sample {k}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise damaged(f"t is not increasing at sample {k} ({t[k - 1]:g} s, then {t[k]:g} s)")
    k, n, m = len(t), len(joint_names), len(tip_frames)
    expected: dict[str, tuple[int, ...]] = {
        name: (k, n) for name in ("q", "v", "tau", "q_ref", "v_ref")
    }
    expected.update({name: (k, m, 3) for name in ARRAY_FIELDS[6:]})
    if tau_command is not None:
        arrays = {**arrays, "tau_command": tau_command}
        expected["tau_command"] = (k, n)
    for name, shape in expected.items():
        a = arrays[name]
        if a.shape != shape or a.dtype.kind != "f":
            raise damaged(
                f"{name} has shape {a.shape} ({a.dtype}), expected {shape} floats for "
                f"{k} samples, {n} joints, {m} fingertips"
            )
    if objects is None:
        return
    series = {f.name: getattr(objects, f.name) for f in fields(objects)}
    shapes: dict[str, tuple[int, ...]] = {
        "position": (k, 3),
        "quaternion": (k, 4),
        "velocity": (k, 3),
        "angular_velocity": (k, 3),
        "contact_points": (k, m, 3),
        "contact_normals": (k, m, 3),
        "contact_depth": (k, m),
        "contact_sliding": (k, m),
        "slip_velocity": (k, m, 3),
    }
    for name, shape in shapes.items():
        a = series[name]
        kind_ok = a.dtype.kind == "b" if name == "contact_sliding" else a.dtype.kind == "f"
        if a.shape != shape or not kind_ok:
            raise damaged(f"the object's {name} has shape {a.shape} ({a.dtype}), expected {shape}")
    norm = np.linalg.norm(series["quaternion"], axis=1)
    off = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
    if np.any(off):  # NaN compares False: the viewer reports non-finite series itself
        j = int(np.argmax(off))
        raise damaged(f"the object's quaternion at sample {j} has norm {norm[j]:.6g}, not 1")
