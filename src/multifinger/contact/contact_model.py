"""The contact-model interface: fingertip positions and velocities in, forces out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from multifinger.registry import Registry

#: Contact laws of scenario files by their ``model`` name -> their spec class.
#: A spec class has ``toml_fields()``, ``object_description()`` and
#: ``build(hand) -> ContactModel``.
CONTACT_LAWS: Registry[type] = Registry("contact law", key="model")


class ContactModel(ABC):
    """Force law between the fingertips and a fixed grasped object.

    A model returns, for each fingertip, the force the fingertip exerts *on the
    object* (the paper's :math:`F_{tip_i}`, eqs 10-12) in hand-base axes [N].
    The finger feels the reaction: the plant's joint torques get
    :math:`-J^T F` (eqs 15-16).

    Subclasses implement :meth:`forces`; adding a contact law is one file.
    """

    #: Number of fingertips the model expects.
    n_fingers: int

    @abstractmethod
    def forces(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Forces exerted by the fingertips on the object.

        Args:
            positions: Fingertip positions, (n_fingers, 3) [m], or a batch
                (..., n_fingers, 3) (the batched simulator's lockstep runs).
            velocities: Fingertip velocities, same shape [m/s].

        Returns:
            Forces, same shape as ``positions`` [N]; a new array.
        """

    def forces_into(self, positions: np.ndarray, velocities: np.ndarray, out: np.ndarray) -> None:
        """:meth:`forces` written into ``out`` (n_fingers, 3) (the simulator's hot path).

        Override to avoid the temporary array; the default copies.
        """
        out[...] = self.forces(positions, velocities)

    def forces_kernel(
        self, positions: np.ndarray, velocities: np.ndarray, out: np.ndarray
    ) -> Callable[[], None]:
        """:meth:`forces_into` bound to fixed buffers: a call ``f()`` updates ``out``."""
        forces_into = self.forces_into
        return lambda: forces_into(positions, velocities, out)

    @property
    @abstractmethod
    def stiffness_scale(self) -> float:
        """A representative stiffness [N/m], used by eq. (74)'s stability check."""

    @abstractmethod
    def reference_points(self) -> np.ndarray:
        """Where each fingertip meets the object, (n_fingers, 3) [m] (metrics, views)."""
