"""The hand and its free object in MuJoCo, as a plant of the one closed-loop driver.

:class:`MujocoPlant` implements :class:`~multifinger.simulation.plants.base.Plant`
over a MuJoCo model built by
:func:`~multifinger.crosscheck.mujoco_grasp.build_mujoco_model`: the driver
gives it the same plan, sensing, controller, torque saturation, joint stops
and pushes as our own plant, so the two engines differ only in their physics.

What the controller and the sensors read is taken from MuJoCo's state each
control period: the joints (``qpos``, ``qvel``), the fingertips by Pinocchio's
kinematics of the same hand at those joints, the object's pose and twist, the
contact geometry by the project's own fingertip–object test (so the controller
sees the same kind of measurement on both engines) and each fingertip's force
on the object summed from MuJoCo's contact forces (``efc_force`` in the
contact frames). MuJoCo's own penetration of each fingertip is logged beside
(:attr:`MujocoPlant.engine_depth`).

When MuJoCo finds the acceleration unstable it resets its state and warns;
the plant then reports a non-finite joint state from that step on, so the
driver's divergence check names the step, and :attr:`MujocoPlant.failure`
says why.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.simulation.object_world import CONTACT_WIDTH, OBJECT_WIDTH, GraspIO, ObjectWorld
from multifinger.simulation.stages.pushes import PushStage
from multifinger.simulation.state import SimState

#: The name of the object's body, joint and geom in the MuJoCo model.
OBJECT_NAME = "multifinger_object"

log = logging.getLogger(__name__)


def _log_mujoco_warning(message: str) -> None:
    log.warning("MuJoCo: %s", message.strip())


def route_warnings(mujoco: Any) -> None:
    """Send MuJoCo's warnings to this module's logger.

    Otherwise MuJoCo prints them and writes ``MUJOCO_LOG.TXT`` into the working
    directory (outside a run's ``--out``).
    """
    if mujoco.get_mju_user_warning() is not _log_mujoco_warning:
        mujoco.set_mju_user_warning(_log_mujoco_warning)


class MujocoPlant:
    """MuJoCo's hand and object as a :class:`~multifinger.simulation.plants.base.Plant`.

    Args:
        mujoco: The imported ``mujoco`` module.
        model: The MuJoCo model of the hand, the object and the ground (its
            ``opt.timestep`` is the plant step).
        hand: The same hand in Pinocchio (joint order, fingertip kinematics).
        world: Our world of the same object: its initial state, fingertip
            radii, contact geometry and pushes.
    """

    name = "mujoco"
    applied_force = False

    def __init__(self, mujoco: Any, model: Any, hand: HandModel, world: ObjectWorld) -> None:
        self.mujoco, self.model, self.hand, self.world = mujoco, model, hand, world
        route_warnings(mujoco)
        self.data = mujoco.MjData(model)
        m = model
        joints = [m.joint(name) for name in hand.joint_names]
        self.qpos_index = np.array([m.jnt_qposadr[j.id] for j in joints])
        self.dof_index = np.array([m.jnt_dofadr[j.id] for j in joints])
        free = m.joint(OBJECT_NAME).id
        self.object_qpos, self.object_dof = int(m.jnt_qposadr[free]), int(m.jnt_dofadr[free])
        self.object_body = m.body(OBJECT_NAME).id
        self.object_geom = m.geom(OBJECT_NAME).id
        nf, n = hand.n_fingers, hand.nq
        self.tip_geoms = [m.geom(f"multifinger_tip_{k}").id for k in range(nf)]
        self.row = np.zeros(2 * n + 9 * nf)
        self.q, self.v = self.row[:n], self.row[n : 2 * n]
        self.tip = self.row[2 * n :].reshape(3, nf, 3)
        self.force3 = self.row[2 * n + 6 * nf :].reshape(nf, 3)
        width = OBJECT_WIDTH + CONTACT_WIDTH * nf
        self.object_row = np.zeros(width + nf)
        obj, block = self.object_row[:OBJECT_WIDTH], self.object_row[OBJECT_WIDTH:width]
        self.grasp: GraspIO | None = GraspIO(
            position=obj[0:3],
            rotation=obj[3:12].reshape(3, 3),
            velocity=obj[12:15],
            angular_velocity=obj[15:18],
            contact_points=block[: 3 * nf].reshape(nf, 3),
            contact_normals=block[3 * nf : 6 * nf].reshape(nf, 3),
            depth=block[6 * nf : 7 * nf],
        )
        #: MuJoCo's own penetration of each fingertip (N,) [m] (deepest contact).
        self.engine_depth = self.object_row[width:]
        self.pushes = PushStage(world.disturbances)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._spec, self._state = spec, np.zeros(mujoco.mj_stateSize(model, spec))
        self._steps = 0
        self._h = float(model.opt.timestep)
        #: Why the state became unusable (MuJoCo reset it), or None.
        self.failure: str | None = None
        self._tip_forces = self._tip_force_kernel()
        self._hand_kinematics = hand.kinematics_kernel(self.tip)
        # The fingertips' forces MuJoCo solved in its last step (or forward pass),
        # read out lazily: the step's contact data belong to the state before it.
        self._forces = np.zeros((nf, 3))
        self._depth = np.zeros(nf)
        self._stale = True

    def __reduce__(self) -> tuple[object, ...]:
        raise TypeError("a MuJoCo plant is not pickled: save its state() and rebuild it")

    def check(self, dt: float, substeps: int) -> None:
        """Refuse a plant step other than the MuJoCo model's timestep."""
        h = dt / substeps
        if abs(h - self._h) > 1e-12 * max(h, self._h):
            raise SpecError(
                "substeps",
                substeps,
                f"must give the MuJoCo model's timestep {self._h:g} s (dt / substeps = {h:g} s)",
            )

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, v: np.ndarray, h: float, state: SimState | None = None) -> None:
        """Hand at ``(q, v)``, the object at its initial state (or ``state``'s); contacts solved."""
        mujoco, m, d = self.mujoco, self.model, self.data
        self.check(h, 1)
        mujoco.mj_resetData(m, d)
        d.qpos[self.qpos_index] = q
        d.qvel[self.dof_index] = v
        a, b = self.object_qpos, self.object_dof
        if state is not None and len(state.objects):
            p, (x, y, z, w), lin, ang = np.split(np.asarray(state.objects[0], float), [3, 7, 10])
            rotation = _quat_to_matrix(np.array([w, x, y, z]), mujoco)
        else:
            s = self.world.initial
            p, (x, y, z, w), lin, ang = s.position, s.quaternion, s.velocity, s.angular_velocity
            rotation = s.rotation
        d.qpos[a : a + 7] = [*p, w, x, y, z]
        d.qvel[b : b + 3] = lin
        d.qvel[b + 3 : b + 6] = np.asarray(rotation).T @ np.asarray(ang)  # body axes
        d.time = 0.0 if state is None else float(state.t)
        self._steps = 0 if state is None else round(float(state.t) / self._h)
        self.failure = None
        mujoco.mj_forward(m, d)
        self._stale = True

    def state(self) -> tuple[np.ndarray | None, np.ndarray | None, dict[str, Any] | None]:
        """The object's (1, 13) row, no contact memory, and MuJoCo's whole integration state."""
        d, a, b = self.data, self.object_qpos, self.object_dof
        w, x, y, z = d.qpos[a + 3 : a + 7]
        rotation = _quat_to_matrix(d.qpos[a + 3 : a + 7], self.mujoco)
        row = np.concatenate(
            [d.qpos[a : a + 3], [x, y, z, w], d.qvel[b : b + 3], rotation @ d.qvel[b + 3 : b + 6]]
        )[None]
        self.mujoco.mj_getState(self.model, d, self._state, self._spec)
        self._read_forces()
        exact = {
            "mujoco_state": self._state.copy(),
            "steps": self._steps,
            "failure": self.failure,
            "tip_forces": self._forces.copy(),
            "engine_depth": self._depth.copy(),
        }
        return row, np.zeros((0, 3)), exact

    def restore(self, part: dict[str, Any]) -> None:
        """Continue from :meth:`state`'s exact part: MuJoCo's integration state, bit for bit."""
        saved = np.asarray(part["mujoco_state"], dtype=float)
        if saved.shape != self._state.shape:
            raise ValueError(
                f"a MuJoCo state of {saved.size} numbers, this model has {self._state.size}"
            )
        forces = np.asarray(part["tip_forces"], dtype=float).reshape(self._forces.shape)
        depth = np.asarray(part["engine_depth"], dtype=float).reshape(self._depth.shape)
        # no forward pass: MuJoCo's next step makes its own from this state, and the
        # forces of the step that led here (what the sensors read) come with the state
        self.mujoco.mj_setState(self.model, self.data, saved, self._spec)
        self._forces[:], self._depth[:] = forces, depth
        self._stale = False
        self._steps = int(part["steps"])
        self.failure = part["failure"]

    # --------------------------------------------------------------- kernels
    def kinematics(self) -> None:
        """The joints, fingertips, object and contact forces from MuJoCo's current state."""
        d, q, v = self.data, self.q, self.v
        q[:] = d.qpos[self.qpos_index]
        v[:] = d.qvel[self.dof_index]
        if self.failure is not None:  # MuJoCo reset its state: no state to report
            q[:] = np.nan
        self._hand_kinematics(q, v)
        g, a, b = self.grasp, self.object_qpos, self.object_dof
        assert g is not None
        g.position[:] = d.qpos[a : a + 3]
        g.rotation[:] = _quat_to_matrix(d.qpos[a + 3 : a + 7], self.mujoco)
        g.velocity[:] = d.qvel[b : b + 3]
        np.dot(g.rotation, d.qvel[b + 3 : b + 6], out=g.angular_velocity)  # body → hand axes
        depth, points, normals = self.world.object.sphere_contact(
            g.position, g.rotation, self.tip[0], self.world.tip_radius
        )
        g.depth[:], g.contact_points[:], g.contact_normals[:] = depth, points, normals
        self._read_forces()
        self.force3[:], self.engine_depth[:] = self._forces, self._depth

    def _read_forces(self) -> None:
        if self._stale:
            self._tip_forces(self._forces, self._depth)
            self._stale = False

    def step(self, tau: np.ndarray) -> None:
        """One MuJoCo step (``opt.timestep``) under joint torques ``tau``, pushes applied."""
        if self.failure is not None:
            return
        mujoco, m, d = self.mujoco, self.model, self.data
        d.qfrc_applied[self.dof_index] = tau
        xfrc = d.xfrc_applied[self.object_body]
        if self.pushes(self._steps * self._h):
            xfrc[:] = self.pushes.wrench
            mujoco.mj_step(m, d)
            xfrc[:] = 0.0
        else:
            mujoco.mj_step(m, d)
        self._steps += 1
        self._stale = True
        if d.time < (self._steps - 0.5) * self._h:
            self.failure = "MuJoCo reset its state: unstable acceleration"
        # the row holds the state just integrated (the driver checks it and SimState reads it)
        self.q[:] = d.qpos[self.qpos_index] if self.failure is None else np.nan
        self.v[:] = d.qvel[self.dof_index]

    def _tip_force_kernel(self) -> Any:
        """``f(force, mj_depth)``: each tip's force on the object (N, 3) from the contacts."""
        d, obj = self.data, self.object_geom
        tip_of = np.full(self.model.ngeom, -1)
        tip_of[self.tip_geoms] = np.arange(len(self.tip_geoms))
        frame = np.zeros((3, 3))
        local = np.zeros(3)

        def tip_forces(force: np.ndarray, mj_depth: np.ndarray) -> None:
            force[:] = 0.0
            mj_depth[:] = 0.0
            n = d.ncon
            if n == 0:
                return
            contacts, efc = d.contact, d.efc_force
            geoms, frames, address, dist = (
                contacts.geom,
                contacts.frame,
                contacts.efc_address,
                contacts.dist,
            )
            for c in range(n):
                g1, g2 = geoms[c]
                # MuJoCo's contact force acts on geom2, in the contact frame
                # (rows: normal from geom1 to geom2, two tangents); elliptic
                # cones store exactly those three components.
                if g2 == obj:
                    tip, sign = tip_of[g1], 1.0
                elif g1 == obj:
                    tip, sign = tip_of[g2], -1.0
                else:
                    continue
                if tip < 0 or address[c] < 0:
                    continue
                frame.flat[:] = frames[c]
                local[:] = efc[address[c] : address[c] + 3]
                force[tip] += sign * (local @ frame)
                mj_depth[tip] = max(mj_depth[tip], -dist[c])

        return tip_forces


def _quat_to_matrix(wxyz: np.ndarray, mujoco: Any) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(wxyz, dtype=float))
    return out.reshape(3, 3)


__all__ = ["OBJECT_NAME", "MujocoPlant"]
