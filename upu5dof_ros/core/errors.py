"""Exception types raised by the core: every bad input is one of these, with a message saying what and why."""


class Upu5dofError(ValueError):
    """Base class of every error the core raises on bad input."""


class NonFiniteInputError(Upu5dofError):
    """An input holds NaN or Inf."""


class InputShapeError(Upu5dofError):
    """An input array has the wrong shape."""


class GeometryError(Upu5dofError):
    """Geometry or limits are not physically meaningful (non-positive sides, min > max, ...)."""


class ConfigError(Upu5dofError):
    """A configuration value (a parameter, a parameter file, a limit of the drives or of a filter) is invalid."""


class MassModelError(ConfigError):
    """A mass model (the dynamics.* parameters) is not a physical one: negative masses, an inertia no rigid body has."""


class SimulationError(Upu5dofError):
    """The simulator cannot do what was asked (no mass model, a state with no pose or outside the limits)."""


class InputRejected(ValueError):
    """A message that cannot be used as given; str() is the reason published in diagnostics (the ROS shell's
    rejection, raised by the message checks in nodes/ and counted by the nodes' guarded callbacks)."""


class PoseDomainError(Upu5dofError):
    """A pose is outside the domain of the (alpha, beta, lambda, Yo, Zo) parametrisation (|alpha| or |beta| at
    90 deg)."""


class LegLengthError(Upu5dofError):
    """A leg length is zero or negative."""


class SingularPoseError(Upu5dofError):
    """J is (numerically) singular where J^-1 is needed (forward velocity/acceleration, statics)."""


class InadmissibleMotionError(Upu5dofError):
    """A 6-D twist or acceleration violates the 5-DoF constraint (row 6 of J)."""


class NonFiniteResultError(Upu5dofError):
    """Finite inputs gave a result that is not finite: they are too large for double precision."""


class PathRefusedError(Upu5dofError):
    """A path to plan leaves the limits (stroke, angles, max_condition, a singularity) or cannot be followed within
    the actuator limits; `s` is the first path parameter where it does (None when no single place is to blame)."""

    def __init__(self, reason: str, s: float | None = None) -> None:
        self.reason, self.s = reason, s
        super().__init__(reason if s is None else f"path refused at s = {s:.6g}: {reason}")


class CollisionError(Upu5dofError):
    """A pose whose clearance (core.clearance) is below limits.min_clearance: two bodies of the machine, its tool or
    its part are closer than that, or interpenetrate. `clearance` is the core.clearance.Clearance of the pose."""

    def __init__(self, reason: str, clearance=None) -> None:
        self.clearance = clearance
        super().__init__(reason)
