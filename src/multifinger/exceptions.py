"""Exceptions raised by multifinger.

Every error the package raises on purpose derives from :class:`MultifingerError`,
so a caller (or the CLI) can catch one type. Each subclass carries the evidence
as structured fields and a message that says how to fix the problem.
"""

from __future__ import annotations

from typing import Any


class MultifingerError(Exception):
    """Base class of every error raised by multifinger."""


class SpecError(MultifingerError, ValueError):
    """A hand specification field holds an invalid value.

    Attributes:
        field: Dotted path of the offending field, e.g.
            ``fingers[1].phalanges[0].length``.
        value: The value that was rejected.
        valid: Human-readable description of the valid range or type.
        source: File the value came from, if any.
        line: 1-based line in ``source``, if it could be located.
    """

    def __init__(
        self,
        field: str,
        value: Any,
        valid: str,
        *,
        source: str | None = None,
        line: int | None = None,
    ) -> None:
        self.field = field
        self.value = value
        self.valid = valid
        self.source = source
        self.line = line
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.source is not None:
            where = f"{self.source}:{self.line}: " if self.line else f"{self.source}: "
        return f"{where}{self.field} = {self.value!r} is invalid: {self.valid}"

    def within(self, prefix: str) -> SpecError:
        """Return the same error with ``prefix`` prepended to its field path."""
        field = f"{prefix}.{self.field}" if self.field else prefix
        return SpecError(field, self.value, self.valid, source=self.source, line=self.line)

    def located(self, source: str, line: int | None) -> SpecError:
        """Return the same error attributed to a file and line."""
        return SpecError(self.field, self.value, self.valid, source=source, line=line)


class MeshError(SpecError):
    """A mesh file the objects refuse: unreadable, open (not watertight), flat or out of range.

    ``field`` is the scenario key (``object.file``), ``value`` the file.
    """

    def within(self, prefix: str) -> MeshError:
        """The same error with ``prefix`` prepended to its field path."""
        field = f"{prefix}.{self.field}" if self.field else prefix
        return MeshError(field, self.value, self.valid, source=self.source, line=self.line)

    def located(self, source: str, line: int | None) -> MeshError:
        """The same error attributed to a file and line."""
        return MeshError(self.field, self.value, self.valid, source=source, line=line)


class InvalidGoalError(SpecError):
    """A goal pose the task refuses: outside the arena, too low or high, a corner below the floor.

    Attributes:
        position: The goal's position (3,) [m].
        quaternion: Its orientation (x, y, z, w).
    """

    def __init__(self, field: str, value: Any, valid: str, position: Any, quaternion: Any) -> None:
        super().__init__(field, value, valid)
        self.position = position
        self.quaternion = quaternion


class SpecFileError(MultifingerError):
    """A specification file cannot be read or parsed (missing, empty, bad TOML).

    Attributes:
        source: Path of the file.
        line: 1-based line of a syntax error, if known.
        reason: What went wrong.
    """

    def __init__(self, source: str, reason: str, line: int | None = None) -> None:
        self.source = source
        self.reason = reason
        self.line = line
        where = f"{source}:{line}" if line else source
        super().__init__(f"{where}: {reason}")


class FrameNotFoundError(MultifingerError, KeyError):
    """A frame name (e.g. a fingertip frame) does not exist in the model.

    Attributes:
        frame: The requested name.
        available: Names of the frames the model has.
    """

    def __init__(self, frame: str, available: list[str]) -> None:
        self.frame = frame
        self.available = available
        shown = ", ".join(available[:40]) + (" ..." if len(available) > 40 else "")
        super().__init__(f"frame {frame!r} not found in the model; available frames: {shown}")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0])


class ModelError(MultifingerError):
    """A robot model cannot be used as a multi-finger hand (structure, URDF)."""


class UnreachableTargetError(MultifingerError, ValueError):
    """An inverse-kinematics target is out of the finger's reach.

    Attributes:
        target: The requested fingertip position [m].
        reason: Why no solution exists, with the reachable range where known.
    """

    def __init__(self, target: Any, reason: str) -> None:
        self.target = target
        self.reason = reason
        super().__init__(f"target {target} is out of reach: {reason}")


class UnstableGainsError(MultifingerError, ValueError):
    """Controller gains violate a stability condition of Section 3.

    Attributes:
        gain: Name of the offending gain.
        value: Its value.
        condition: The condition it violates, with the paper's equation.
    """

    def __init__(self, gain: str, value: float, condition: str) -> None:
        self.gain = gain
        self.value = value
        self.condition = condition
        super().__init__(f"gain {gain} = {value!r} violates the stability condition {condition}")


class SimulationDivergedError(MultifingerError, RuntimeError):
    """A simulation's state became non-finite or exploded.

    Attributes:
        step: Index of the first bad step.
        time: Its time [s].
        reason: What was detected.
    """

    def __init__(self, step: int, time: float, reason: str) -> None:
        self.step = step
        self.time = time
        self.reason = reason
        super().__init__(
            f"simulation diverged at step {step} (t = {time:.4f} s): {reason}. Try a smaller "
            "time step (dt) or more plant substeps, a softer contact stiffness, or smaller "
            "controller gains"
        )


class ShapeError(MultifingerError, ValueError):
    """An array argument has the wrong shape.

    Attributes:
        name: Argument name.
        shape: The shape received.
        expected: The shape expected.
    """

    def __init__(self, name: str, shape: tuple[int, ...], expected: tuple[int, ...]) -> None:
        self.name = name
        self.shape = shape
        self.expected = expected
        super().__init__(f"{name} has shape {shape}, expected {expected}")


class ArgumentError(MultifingerError, ValueError):
    """A Python API function was called with an invalid argument (API misuse).

    :class:`SpecError` is for the content of a specification or scenario
    (a field of a file or dataclass); this is for direct calls.

    Attributes:
        name: Argument name (also readable as ``field``, like
            :attr:`SpecError.field`, so code handling either error can name it).
        value: The value received.
        valid: Description of the valid range or type.
    """

    def __init__(self, name: str, value: Any, valid: str) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        super().__init__(f"argument {name} = {value!r} is invalid: {valid}")

    @property
    def field(self) -> str:
        """The argument name, under the attribute name :class:`SpecError` uses."""
        return self.name


class InfeasibleGraspError(MultifingerError, ValueError):
    """No contact forces satisfy the wrench, friction and normal-force constraints.

    Attributes:
        constraint: Which constraint binds, e.g. ``"friction"``,
            ``"max_normal_force"``, ``"wrench"`` (the grasp matrix cannot
            produce the wrench at all).
        detail: What was found, with numbers where known.
    """

    def __init__(self, constraint: str, detail: str) -> None:
        self.constraint = constraint
        self.detail = detail
        super().__init__(f"no feasible contact forces ({constraint}): {detail}")


class ContactStiffnessError(MultifingerError, ValueError):
    """A contact is too stiff for the time step of an explicit integrator.

    Attributes:
        field: The stiffness field, e.g. ``contact.stiffness``.
        stiffness: The requested stiffness [N/m].
        max_stiffness: The largest stable stiffness at this time step [N/m].
        substeps: Plant substeps that would make ``stiffness`` stable.
    """

    def __init__(self, field: str, stiffness: float, max_stiffness: float, substeps: int) -> None:
        self.field = field
        self.stiffness = stiffness
        self.max_stiffness = max_stiffness
        self.substeps = substeps
        super().__init__(
            f"{field} = {stiffness:g} N/m is too stiff for the time step: the largest stable "
            f"stiffness is {max_stiffness:.4g} N/m; lower it, or use substeps >= {substeps}"
        )


class NotBatchableError(MultifingerError):
    """A scenario or controller cannot run in the batched lockstep simulator.

    The batched simulator runs exactly the controller the single-run simulator
    would; what it cannot batch it refuses with this error, never silently
    tuning a different law.
    """


class SimulationStateError(MultifingerError, RuntimeError):
    """A simulator was asked to step or record before it was given a state (reset)."""


__all__ = [
    "ArgumentError",
    "ContactStiffnessError",
    "FrameNotFoundError",
    "InfeasibleGraspError",
    "ModelError",
    "MultifingerError",
    "NotBatchableError",
    "ShapeError",
    "SimulationDivergedError",
    "SimulationStateError",
    "SpecError",
    "SpecFileError",
    "UnreachableTargetError",
    "UnstableGainsError",
]


class URDFInertialError(ModelError, ValueError):
    """A URDF link's mass or inertia is not physically plausible.

    Attributes:
        source: The URDF file.
        link: Name of the offending link.
        quantity: ``mass`` or ``inertia``.
        value: The rejected value (the mass [kg], or the principal moments
            [kg m^2]).
        rule: The rule it breaks, and how to fix it.
    """

    def __init__(self, source: str, link: str, quantity: str, value: Any, rule: str) -> None:
        self.source = source
        self.link = link
        self.quantity = quantity
        self.value = value
        self.rule = rule
        super().__init__(f"{source}: link {link!r}: {quantity} = {value} is invalid: {rule}")


class OutputPathError(MultifingerError, OSError):
    """An output path given to a command cannot be written.

    Attributes:
        option: The option or argument that named the path, e.g. ``--out``.
        path: The path.
        reason: Why it cannot be written, e.g. ``is a file``.
    """

    def __init__(self, option: str, path: str, reason: str) -> None:
        self.option = option
        self.path = path
        self.reason = reason
        super().__init__(f"{option} {path}: {reason}")

    def __str__(self) -> str:  # OSError would otherwise format its errno fields
        return str(self.args[0])


class OutputLockedError(OutputPathError):
    """An output folder is held by another multifinger run (its ``.multifinger.lock``).

    Attributes:
        option: The option that named the folder, e.g. ``--out``.
        path: The folder.
        holder: `` (process PID)`` of the run holding it, or empty if unknown.
    """

    def __init__(self, option: str, path: str, holder: str = "") -> None:
        self.holder = holder
        super().__init__(
            option,
            path,
            f"is in use by another multifinger run{holder}; wait for it to finish, or "
            "choose another folder",
        )


class DamagedFileError(MultifingerError, ValueError):
    """A checkpoint or result file is readable but its content is not what we wrote.

    Attributes:
        kind: ``checkpoint`` or ``result``.
        source: The file.
        reason: What is wrong, e.g. ``t is not increasing at sample 3``.
    """

    def __init__(self, kind: str, source: str, reason: str) -> None:
        self.kind = kind
        self.source = source
        self.reason = reason
        super().__init__(f"damaged {kind}: {source}: {reason}")


__all__ += ["DamagedFileError", "OutputLockedError", "OutputPathError", "URDFInertialError"]
__all__ += ["MeshError"]


class FieldPathError(SpecError):
    """A dotted scenario field path (``contact.friction``) names no settable field.

    Attributes:
        field: The path as given.
        reason: What is wrong with it.
        valid_fields: The fields (or dotted paths) that could be meant.
    """

    def __init__(self, path: str, reason: str, valid_fields: tuple[str, ...] = ()) -> None:
        self.reason = reason
        self.valid_fields = tuple(valid_fields)
        super().__init__(path, None, reason)

    def _format(self) -> str:
        tail = f"; valid: {', '.join(self.valid_fields)}" if self.valid_fields else ""
        return f"{self.field}: {self.reason}{tail}"


class CampaignError(MultifingerError):
    """A robustness campaign cannot run or resume (e.g. a checkpoint that does not match)."""


__all__ += ["CampaignError", "FieldPathError"]


#: The exit code of an interrupted command (Ctrl-C or SIGTERM), everywhere: 128 + SIGINT,
#: what a shell reports for a program stopped by Ctrl-C.
INTERRUPT_EXIT_CODE = 130


class RunInterrupted(MultifingerError):
    """A run was stopped by Ctrl-C or SIGTERM; the message says what was kept.

    The command line prints ``multifinger COMMAND: MESSAGE`` and exits with
    :data:`INTERRUPT_EXIT_CODE` (130), as for any other interruption.
    """


__all__ += ["INTERRUPT_EXIT_CODE", "RunInterrupted"]


class MemoryLimitError(MultifingerError, MemoryError):
    """A run's logs would not fit in the memory available; refused before it starts.

    Attributes:
        need: Bytes the logs would take.
        available: Bytes they may take (a share of the memory available).
    """

    def __init__(self, need: int, available: int, message: str) -> None:
        self.need = need
        self.available = available
        super().__init__(message)


__all__ += ["MemoryLimitError"]
__all__ += ["InvalidGoalError"]


class GraspNotFoundError(MultifingerError):
    """Grasp synthesis found no grasp that meets every requirement.

    Attributes:
        requirement: The requirement that eliminated the last candidates:
            ``"reach"`` (no contact reachable within the joint limits),
            ``"collision"`` (links against the object, the palm, the ground
            or each other), ``"torque"`` (Jᵀf beyond the effort limits) or
            ``"quality"`` (no admissible contact forces resist the weight and
            the wrench set).
        detail: What was found, with numbers.
        counts: Candidates rejected per requirement (``{"reach": 30, ...}``).
    """

    def __init__(self, requirement: str, detail: str, counts: dict[str, int] | None = None) -> None:
        self.requirement = requirement
        self.detail = detail
        self.counts = dict(counts or {})
        super().__init__(f"no grasp found ({requirement}): {detail}")


__all__ += ["GraspNotFoundError"]


class GaitPlanningError(SpecError):
    """A finger-gaiting goal the hand cannot reach, or a gait plan that does not fit it.

    A :class:`SpecError` (``field``, ``value``, ``valid``): the field is the
    planner's argument or the plan file's entry, e.g. ``target_yaw`` with the
    angle the hand reached and the limit that stopped it.
    """


__all__ += ["GaitPlanningError"]
