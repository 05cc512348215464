"""Pure-numpy kinematics, statics and inverse dynamics of the 2SPS+UPU manipulator (no ROS). The most used entry points:

    from upu5dof_ros.core import Geometry, solve_inverse, forward_displacement
"""
from .errors import (ConfigError, GeometryError, InadmissibleMotionError, InputRejected, InputShapeError,  # noqa: F401
                     LegLengthError, MassModelError, NonFiniteInputError, PoseDomainError, SimulationError,
                     SingularPoseError, Upu5dofError)
from .dynamics import actuator_dynamics, inverse_dynamics  # noqa: F401
from .forward import forward_displacement  # noqa: F401
from .geometry import Geometry, Limits  # noqa: F401
from .inverse import actuator_positions, inverse_displacement  # noqa: F401
from .mass import MassModel  # noqa: F401
from .solve import solve_inverse  # noqa: F401
from .motion import forward_modes, track_motion  # noqa: F401

__all__ = ["Geometry", "Limits", "solve_inverse", "forward_modes", "forward_displacement", "track_motion",
           "inverse_displacement", "actuator_positions", "MassModel", "inverse_dynamics", "actuator_dynamics",
           "Upu5dofError", "GeometryError", "ConfigError", "MassModelError", "SimulationError", "InputRejected",
           "InadmissibleMotionError",
           "InputShapeError", "LegLengthError", "NonFiniteInputError", "PoseDomainError", "SingularPoseError"]
