"""A multi-finger hand on Pinocchio: dynamics, fingertip kinematics, Jacobians.

One class, :class:`HandModel`, wraps a fixed-base ``pinocchio.Model`` and the
names of its fingertip frames. It is built from a :class:`~multifinger.spec.HandSpec`
(through the generated URDF) or from any URDF whose fingertip frames the user
names, such as the Allegro hand of example-robot-data.

All quantities are in SI units and in the hand base frame (the URDF root).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.exceptions import (
    ArgumentError,
    FrameNotFoundError,
    ModelError,
    ShapeError,
    SpecError,
    UnreachableTargetError,
)
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.spec.hand import HandSpec
from multifinger.urdf.generator import exact_urdf_string

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOG = logging.getLogger("multifinger.model")


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[list[str]]:
    """Capture what C++ code (Pinocchio's URDF parser) writes to file descriptor 2.

    Yields a list that receives the captured lines when the block ends, so a
    caller can put them into its own one-line error.
    """
    captured: list[str] = []
    fd = 2  # C++ writes to file descriptor 2, whatever sys.stderr is
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    try:
        saved = os.dup(fd)
    except OSError:
        yield captured
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), fd)
        try:
            yield captured
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            captured.extend(line for line in text.splitlines() if line.strip())


def finger_major(model: pin.Model, tip_frames: Sequence[str]) -> pin.Model:
    """Rebuild a fixed-base model with its joints in the order of ``tip_frames``.

    Pinocchio's URDF parser (urdfdom) keeps a link's child joints in a map
    sorted by name, so a generated hand with 10 or more fingers parses as
    ``f10_mcp, ..., f19_dip, f1_mcp, f20_mcp, ...``. This walks the kinematic
    tree depth-first, visiting the children of each joint in the order of the
    first listed fingertip they carry (children that carry none keep their
    parsed order, after the others), and adds the joints, bodies and frames to
    a new model in that order. Names, placements, inertias, limits and frames
    are unchanged; only the indices move.

    Args:
        model: A model whose joints have ``nq == nv`` each (revolute, prismatic).
        tip_frames: Fingertip frame names, in the desired finger order; names the
            model lacks are ignored here (:class:`HandModel` reports them).

    Returns:
        The reordered model (``model`` itself if it is already in that order).
    """
    names = [f.name for f in model.frames]
    rank = [float("inf")] * model.njoints  # first finger each joint's subtree carries
    for k, tip in enumerate(tip_frames):
        if tip in names:
            j = model.frames[names.index(tip)].parentJoint
            for s in model.supports[j]:
                rank[s] = min(rank[s], k)
    children: list[list[int]] = [[] for _ in range(model.njoints)]
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    order: list[int] = []
    stack = [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(sorted(children[j], key=lambda c: (rank[c], c), reverse=True))
    if order == list(range(model.njoints)):
        return model
    if any(model.joints[j].nq != model.joints[j].nv for j in order[1:]):
        return model  # HandModel rejects such models with a clear message
    new_id = {old: new for new, old in enumerate(order)}
    out = pin.Model()
    out.name = model.name
    dofs: list[int] = []
    for old in order[1:]:
        joint = model.joints[old]
        out.addJoint(
            new_id[model.parents[old]], joint, model.jointPlacements[old], model.names[old]
        )
        out.appendBodyToJoint(new_id[old], model.inertias[old], pin.SE3.Identity())
        dofs.extend(range(joint.idx_v, joint.idx_v + joint.nv))
    for attr in dir(model):  # every per-dof vector: limits, damping, friction, armature...
        value = getattr(model, attr, None) if not attr.startswith("_") else None
        if attr != "gravity981" and isinstance(value, np.ndarray) and value.shape == (model.nv,):
            setattr(out, attr, value[dofs].copy())
    # Frames sorted by their new parent joint (stable), parents before children.
    frame_order = sorted(range(1, model.nframes), key=lambda f: new_id[model.frames[f].parentJoint])
    new_frame = {0: 0} | {old: new for new, old in enumerate(frame_order, start=1)}
    for old in frame_order:
        f = model.frames[old]
        out.addFrame(
            pin.Frame(
                f.name,
                new_id[f.parentJoint],
                new_frame[f.parentFrame],
                f.placement,
                f.type,
                f.inertia,
            ),
            False,
        )
    out.gravity = model.gravity
    return out


class HandModel:
    """Rigid-body model of a fixed-base hand with named fingertips.

    Args:
        model: A fixed-base Pinocchio model (``nq == nv``: revolute/prismatic
            joints only).
        tip_frames: Names of the fingertip frames, one per finger, in finger
            order. Each finger's joints are the ones that move its tip.
        orientation: Hand orientation with respect to the earth; sets the
            gravity direction (eq. 1).
        gravity: Gravity magnitude [m/s^2].
        spec: The specification the model was built from, if any (enables
            :meth:`inverse_kinematics`).
        tip_radii: Fingertip sphere radii [m], one per finger, for contact
            (:attr:`tip_radii`). Default: the spec's ``tip_radius`` of each
            finger, or 0 (point tips) for a hand without a spec.

    Raises:
        ModelError: If the model has a floating base or continuous joints, a
            joint moves more than one fingertip, or ``tip_radii`` is not one
            finite radius >= 0 per finger.
        FrameNotFoundError: If a tip frame does not exist.
    """

    def __init__(
        self,
        model: pin.Model,
        tip_frames: Sequence[str],
        *,
        orientation: Orientation | None = None,
        gravity: float = STANDARD_GRAVITY,
        spec: HandSpec | None = None,
        tip_radii: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise ModelError(
                f"model {model.name!r} has nq = {model.nq} != nv = {model.nv}: multifinger "
                "supports fixed-base hands with revolute or prismatic joints only "
                "(no floating base, no continuous joints)"
            )
        if isinstance(tip_frames, str) or len(tip_frames) < 1:
            raise ModelError("tip_frames must be a non-empty list of frame names")
        self.model = model
        self.spec = spec
        #: The URDF document the model was read from (:meth:`from_urdf`), or None.
        self.urdf_text: str | None = None
        self.tip_frames: tuple[str, ...] = tuple(tip_frames)
        names = [f.name for f in model.frames]
        self.tip_frame_ids: tuple[int, ...] = tuple(
            self._frame_id(name, names) for name in self.tip_frames
        )
        self.finger_slices: tuple[slice, ...] = self._finger_slices()
        #: Fingertip sphere radii (n_fingers,) [m]: the contact layer's default
        #: tip radius (a scenario's ``contact.tip_radius`` overrides it).
        self.tip_radii: np.ndarray = self._tip_radii(tip_radii)
        self._make_buffers()
        self.orientation = Orientation()
        self.gravity = STANDARD_GRAVITY
        self.set_gravity(orientation or Orientation(), gravity)

    def _make_buffers(self) -> None:
        """Pinocchio data and the buffers of :meth:`tip_kinematics` (the hot path)."""
        self.data = self.model.createData()
        n = len(self.tip_frames)
        self._tip_state = np.zeros((2, n, 3))  # positions, velocities
        self._tip_jac = np.zeros((3 * n, self.model.nv))
        self._tip_jac_t = self._tip_jac.T
        # Views of data.oMf[i].translation: Pinocchio updates them in place, and
        # reading a view is ~3x cheaper than indexing data.oMf every step.
        self._tip_translations = [self.data.oMf[f].translation for f in self.tip_frame_ids]
        self._default_kernel: Callable[[np.ndarray, np.ndarray], None] | None = None

    def __getstate__(self) -> dict[str, object]:
        # The buffers are views into Pinocchio's data (and into each other):
        # a copy or a pickle would detach them, so they are rebuilt instead.
        buffers = ("data", "_tip_state", "_tip_jac", "_tip_jac_t", "_tip_translations")
        state = {k: v for k, v in self.__dict__.items() if k not in buffers}
        state["_default_kernel"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._make_buffers()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_spec(
        cls,
        spec: HandSpec | str,
        *,
        orientation: Orientation | None = None,
        gravity: float = STANDARD_GRAVITY,
    ) -> HandModel:
        """Build the model of a specified hand (via its generated URDF).

        The joints are in finger-major order (``f1_mcp, f1_pip, f1_dip, f2_mcp,
        ...``) for any number of fingers: Pinocchio's URDF parser orders sibling
        joints by name (``f10_mcp`` before ``f1_mcp``), so the parsed model is
        rebuilt in the order of :meth:`HandSpec.joint_names` (see
        :func:`finger_major`).

        Args:
            spec: The hand, or the name of a preset (``paper``, ``three``, ``five``).
            orientation: Hand orientation with respect to the earth.
            gravity: Gravity magnitude [m/s^2].

        Raises:
            ArgumentError: If ``spec`` is neither a :class:`HandSpec` nor a string.
            SpecError: If ``spec`` is an unknown preset name.
        """
        from multifinger.spec.presets import as_spec

        spec = as_spec(spec)
        with _quiet_stderr():
            model = pin.buildModelFromXML(exact_urdf_string(spec))
        model = finger_major(model, spec.tip_frames())
        return cls(model, spec.tip_frames(), orientation=orientation, gravity=gravity, spec=spec)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tip_frames: Sequence[str],
        *,
        orientation: Orientation | None = None,
        gravity: float = STANDARD_GRAVITY,
        implausible_inertia: Literal["warn", "error"] = "warn",
        tip_radii: Sequence[float] | np.ndarray | None = None,
    ) -> HandModel:
        """Load any fixed-base URDF and name its fingertip frames.

        The file's masses and inertias are checked first
        (:func:`~multifinger.model.urdf_check.check_urdf_inertials`): finite,
        masses > 0 (a link without ``<inertial>`` is massless), inertia
        positive definite and satisfying the triangle inequality. The joints
        keep the order of Pinocchio's URDF parser (siblings sorted by name);
        :attr:`finger_slices` tells which belong to each finger.

        Args:
            path: URDF file.
            tip_frames: Fingertip frame (or link) names, one per finger.
            orientation: Hand orientation with respect to the earth.
            gravity: Gravity magnitude [m/s^2].
            implausible_inertia: What to do with an inertia that is not
                positive definite or breaks the triangle inequality (vendor
                files often have such, e.g. the Allegro hand): ``"warn"`` loads
                it and logs one warning per link on the ``multifinger.model``
                logger; ``"error"`` raises. Non-finite values and masses <= 0
                are always errors.
            tip_radii: Fingertip sphere radii [m], one per tip frame (default
                0: point tips; a URDF does not say which geometry touches).

        Raises:
            ArgumentError: An argument of the wrong kind (an orientation that
                is not an :class:`Orientation`, ``implausible_inertia`` not
                ``"warn"``/``"error"``, ...), naming it.
            ModelError: If the file cannot be read or parsed by Pinocchio, has
                a mimic joint (not supported) or a joint limit lower > upper
                (:func:`~multifinger.model.urdf_check.check_urdf_joints`).
            URDFInertialError: If a link's mass or inertia is not finite, a mass
                is <= 0, or (with ``implausible_inertia="error"``) an inertia
                is implausible.
        """
        from multifinger.model.urdf_check import check_urdf_inertials, check_urdf_joints

        if not isinstance(path, (str, Path)):
            raise ArgumentError("path", path, "a URDF file path (str or pathlib.Path)")
        if not isinstance(tip_frames, (list, tuple)) or not all(
            isinstance(t, str) for t in tip_frames
        ):
            raise ArgumentError(
                "tip_frames", tip_frames, "a list of fingertip frame names, one per finger"
            )
        if orientation is not None and not isinstance(orientation, Orientation):
            raise ArgumentError(
                "orientation",
                orientation,
                "an Orientation(roll, pitch, yaw) [rad] or None (upright); names are not accepted",
            )
        if isinstance(gravity, bool) or not isinstance(gravity, (int, float)):
            raise ArgumentError("gravity", gravity, "a number >= 0 [m/s^2]")
        if implausible_inertia not in ("warn", "error"):
            raise ArgumentError("implausible_inertia", implausible_inertia, "'warn' or 'error'")
        p = Path(path)
        if not p.is_file():
            raise ModelError(f"{p}: no such URDF file")
        check_urdf_joints(p)
        for line in check_urdf_inertials(p, implausible_inertia=implausible_inertia):
            _LOG.warning("%s", line)
        return cls._from_checked_urdf(
            p, tip_frames, orientation=orientation, gravity=gravity, tip_radii=tip_radii
        )

    @classmethod
    def _from_checked_urdf(
        cls,
        path: Path,
        tip_frames: Sequence[str],
        *,
        orientation: Orientation | None,
        gravity: float,
        tip_radii: Sequence[float] | np.ndarray | None = None,
    ) -> HandModel:
        """Parse a URDF whose inertials were checked, with the C++ parser's stderr captured."""
        try:
            with _quiet_stderr() as noise:
                model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as e:
            reason = " ".join(str(e).split()) or "; ".join(noise) or type(e).__name__
            raise ModelError(f"{path}: Pinocchio cannot load the URDF: {reason}") from None
        if noise:
            _LOG.debug("Pinocchio's URDF parser said: %s", " | ".join(noise))
        hand = cls(model, tip_frames, orientation=orientation, gravity=gravity, tip_radii=tip_radii)
        hand.urdf_text = path.read_text(encoding="utf-8")
        return hand

    def _tip_radii(self, tip_radii: Sequence[float] | np.ndarray | None) -> np.ndarray:
        if tip_radii is None:
            if self.spec is not None:
                return np.array([f.tip_radius for f in self.spec.fingers], dtype=float)
            return np.zeros(len(self.tip_frames))
        try:
            r = np.array(tip_radii, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            r = np.array([np.nan])
        high = v.RADIUS_RANGE[1]
        if (
            r.shape != (len(self.tip_frames),)
            or not np.all(np.isfinite(r))
            or np.any(r < 0.0)
            or np.any(r > high)
        ):
            raise ModelError(
                f"tip_radii = {np.asarray(tip_radii).tolist()} is invalid: must be "
                f"{len(self.tip_frames)} finite radii in [0, {high:g}] [m] (0: a point tip), "
                f"one per fingertip frame ({', '.join(self.tip_frames)})"
            )
        return r

    def _frame_id(self, name: str, names: list[str]) -> int:
        if name not in names:
            raise FrameNotFoundError(name, names)
        return names.index(name)

    def _finger_slices(self) -> tuple[slice, ...]:
        owner: dict[int, str] = {}
        slices = []
        for name, fid in zip(self.tip_frames, self.tip_frame_ids):
            joint = self.model.frames[fid].parentJoint
            dofs: list[int] = []
            for j in self.model.supports[joint]:
                if j == 0:
                    continue
                idx, nv = self.model.joints[j].idx_v, self.model.joints[j].nv
                for k in range(idx, idx + nv):
                    if k in owner:
                        raise ModelError(
                            f"joint {self.model.names[j]!r} moves both {owner[k]!r} and "
                            f"{name!r}: each joint must belong to one finger"
                        )
                    owner[k] = name
                    dofs.append(k)
            if not dofs:
                raise ModelError(f"fingertip frame {name!r} is not moved by any joint")
            dofs.sort()
            if dofs != list(range(dofs[0], dofs[-1] + 1)):
                raise ModelError(f"the joints of finger {name!r} are not contiguous in q ({dofs})")
            slices.append(slice(dofs[0], dofs[-1] + 1))
        return tuple(slices)

    def set_gravity(self, orientation: Orientation, gravity: float = STANDARD_GRAVITY) -> None:
        """Set the hand orientation (eq. 1) and gravity magnitude [m/s^2]."""
        self.orientation = orientation
        self.gravity = gravity
        self.model.gravity.linear = orientation.gravity_in_hand(gravity)

    # ------------------------------------------------------------------ sizes and names
    @property
    def nq(self) -> int:
        """Number of joint coordinates."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joint velocities (equals ``nq``)."""
        return int(self.model.nv)

    @property
    def n_fingers(self) -> int:
        """Number of fingers (fingertip frames)."""
        return len(self.tip_frames)

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints in q order."""
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in the hand base frame [m/s^2]."""
        return np.array(self.model.gravity.linear)

    def neutral(self) -> np.ndarray:
        """The zero configuration (all fingers stretched, for generated hands)."""
        return np.zeros(self.nq)

    # ------------------------------------------------------------------ argument checks
    def _vec(self, x: np.ndarray | Sequence[float], name: str) -> np.ndarray:
        return v.finite_vector(x, name, self.nq, valid="must be finite (no NaN or inf)")

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) [kg m^2], symmetric (n x n)."""
        m = pin.crba(self.model, self.data, self._vec(q, "q"))
        return np.triu(m) + np.triu(m, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, v) (Christoffel form: Mdot - 2C skew)."""
        return pin.computeCoriolisMatrix(
            self.model, self.data, self._vec(q, "q"), self._vec(v, "v")
        ).copy()

    def coriolis_vector(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal torques h = C(q, v) v [N m] (the paper's D q̇)."""
        return self.nonlinear_effects(q, v) - self.gravity_torques(q)

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity G(q) [N m] (the paper's -Q, eqs 25-27)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._vec(q, "q")).copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """H + G = C(q, v) v + G(q) [N m]."""
        return pin.nonLinearEffects(
            self.model, self.data, self._vec(q, "q"), self._vec(v, "v")
        ).copy()

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torques for an acceleration: M a + C v + G [N m] (RNEA)."""
        return pin.rnea(
            self.model, self.data, self._vec(q, "q"), self._vec(v, "v"), self._vec(a, "a")
        ).copy()

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations under torques ``tau``: M^-1 (tau - C v - G) (ABA)."""
        return pin.aba(
            self.model, self.data, self._vec(q, "q"), self._vec(v, "v"), self._vec(tau, "tau")
        ).copy()

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy ½ vᵀ M(q) v [J]."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"))
        )

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J] (zero at the hand base origin)."""
        return float(pin.computePotentialEnergy(self.model, self.data, self._vec(q, "q")))

    # ------------------------------------------------------------------ fingertips
    def fingertip_positions(self, q: np.ndarray) -> np.ndarray:
        """Fingertip contact points in the hand base frame, (n_fingers, 3) [m]."""
        pin.framesForwardKinematics(self.model, self.data, self._vec(q, "q"))
        return np.array([self.data.oMf[f].translation for f in self.tip_frame_ids])

    def fingertip_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Fingertip linear velocities in hand-base axes, (n_fingers, 3) [m/s]."""
        pin.forwardKinematics(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"))
        return np.array(
            [
                pin.getFrameVelocity(self.model, self.data, f, _WORLD_ALIGNED).linear
                for f in self.tip_frame_ids
            ]
        )

    def fingertip_jacobians(self, q: np.ndarray) -> np.ndarray:
        """Linear fingertip Jacobians in hand-base axes, (n_fingers, 3, nv) [m/rad].

        Row block k maps joint velocities to the velocity of fingertip k; its
        columns outside finger k's slice are zero.
        """
        pin.computeJointJacobians(self.model, self.data, self._vec(q, "q"))
        pin.updateFramePlacements(self.model, self.data)
        return np.array(
            [
                pin.getFrameJacobian(self.model, self.data, f, _WORLD_ALIGNED)[:3]
                for f in self.tip_frame_ids
            ]
        )

    def tip_kinematics(
        self,
        q: np.ndarray,
        v: np.ndarray,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fingertip positions, velocities and stacked Jacobian in one kinematics pass.

        The simulation's hot path: no argument checks, and without ``out`` the
        returned arrays are internal buffers that the next call overwrites.

        Args:
            q: Joint positions (nq,) [rad], finite.
            v: Joint velocities (nv,) [rad/s], finite.
            out: Optional (2, n_fingers, 3) array receiving positions and
                velocities (e.g. a row of a log), to avoid a copy.

        Returns:
            Positions (n_fingers, 3) [m], velocities (n_fingers, 3) [m/s] (views
            of ``out`` when given) and the stacked Jacobian (3 n_fingers, nv)
            [m/rad], all in hand-base axes.
        """
        if out is None:
            if self._default_kernel is None:
                self._default_kernel = self.kinematics_kernel(self._tip_state)
            self._default_kernel(q, v)
            return self._tip_state[0], self._tip_state[1], self._tip_jac
        self.kinematics_kernel(out)(q, v)
        return out[0], out[1], self._tip_jac

    def kinematics_kernel(self, out: np.ndarray) -> Callable[[np.ndarray, np.ndarray], None]:
        """A function ``f(q, v)`` doing :meth:`tip_kinematics` into fixed buffers.

        The simulator's hot path: every name the step needs is bound once, so a
        call costs the Pinocchio calls and little else.

        Args:
            out: (2, n_fingers, 3) array (or larger along the first axis)
                receiving positions and velocities; the Jacobian goes to the
                buffer :attr:`tip_jacobian_transpose` views.
        """
        model, data = self.model, self.data
        joint_jacobians, frame_placements = pin.computeJointJacobians, pin.updateFramePlacements
        frame_jacobian = pin.getFrameJacobian
        jac = self._tip_jac
        pos, vel_flat = out[0], out[1].reshape(-1)
        # (jacobian rows, position row, frame id, translation view) per fingertip
        tips = [
            (jac[3 * k : 3 * k + 3], pos[k], fid, self._tip_translations[k])
            for k, fid in enumerate(self.tip_frame_ids)
        ]
        dot = np.dot

        def kernel(q: np.ndarray, v: np.ndarray) -> None:
            joint_jacobians(model, data, q)
            frame_placements(model, data)
            for rows, position, fid, translation in tips:
                rows[...] = frame_jacobian(model, data, fid, _WORLD_ALIGNED)[:3]
                position[...] = translation
            dot(jac, v, out=vel_flat)

        return kernel

    @property
    def tip_translation_views(self) -> list[np.ndarray]:
        """Views of ``data.oMf[tip].translation`` per fingertip (3,) [m], updated in place.

        Valid after any Pinocchio call that updates the frame placements on
        :attr:`data` (e.g. ``updateFramePlacements``); reading a view is
        cheaper than indexing ``data.oMf``.
        """
        return self._tip_translations

    @property
    def tip_jacobian_transpose(self) -> np.ndarray:
        """A view, (nv, 3 n_fingers), of the Jacobian buffer :meth:`tip_kinematics` fills."""
        return self._tip_jac_t

    def fingertip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked hand Jacobian (eq. 9), (3 n_fingers, nv) [m/rad]."""
        return self.fingertip_jacobians(q).reshape(3 * self.n_fingers, self.nv)

    # ------------------------------------------------------------------ inverse kinematics
    def inverse_kinematics(
        self,
        finger: int,
        target: Sequence[float] | np.ndarray,
        phi: float,
        elbow: Literal["down", "up"] = "down",
    ) -> np.ndarray:
        """Joint angles of one finger that put its tip on a target (eqs 4-6).

        Only for hands built from a :class:`HandSpec` (planar fingers). The
        target is moved into the finger's base frame, then the planar
        three-link problem is solved for the wrist (DIP) point.

        Args:
            finger: 0-based finger index.
            target: Fingertip position in the hand base frame [m].
            phi: Absolute angle of the distal phalanx in the finger plane,
                θ1 + θ2 + θ3 [rad].
            elbow: ``"down"`` for θ2 >= 0 (normal flexion), ``"up"`` otherwise.

        Returns:
            The finger's three joint angles [rad].

        Raises:
            ModelError: If the model has no spec.
            UnreachableTargetError: If the target is off the finger's plane or
                out of reach for this ``phi`` (the message gives the φ range
                for which it is reachable).
        """
        from multifinger.reference.kinematics import solve_planar_3r

        if self.spec is None:
            raise ModelError(
                "inverse_kinematics needs a hand built from a HandSpec (planar fingers); "
                "for a URDF hand use a numerical IK such as pink or mink"
            )
        if not 0 <= finger < self.n_fingers:
            raise SpecError("finger", finger, f"must be in [0, {self.n_fingers - 1}]")
        f = self.spec.fingers[finger]
        p = np.asarray(target, dtype=float)
        if p.shape != (3,):
            raise ShapeError("target", p.shape, (3,))
        local = f.base_rotation().T @ (p - np.asarray(f.base_position))
        if abs(local[2]) > 1e-9:
            raise UnreachableTargetError(
                tuple(p),
                f"it lies {local[2] * 1e3:.3g} mm off the plane of finger {finger + 1} "
                "(its fingertip moves in that plane only)",
            )
        try:
            return solve_planar_3r(local[0], local[1], f.lengths, phi, elbow)
        except UnreachableTargetError as e:  # report the caller's target, not the local one
            raise UnreachableTargetError(
                tuple(float(x) for x in p), f"finger {finger + 1}: {e.reason}"
            ) from None
