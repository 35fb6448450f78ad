"""kinverse: inverse kinematics of serial robot manipulators.

Closed-loop inverse kinematics with the singularity-robust gains of Chiacchio and
Siciliano (the Jacobian transpose scheme with gains k_i / ||j_i(q)||), its companions
(pseudo-inverse with a null-space term, damped least squares, Levenberg-Marquardt), and
the kinematic model they stand on: serial chains of revolute and prismatic joints from
a Denavit-Hartenberg table or a URDF.

Conventions: SI units ([m], [rad], [s]); poses are (4, 4) homogeneous transforms;
Jacobian rows are [linear; angular] in the world frame; quaternions are ordered wxyz.
"""

# First: numba picks where a kernel's cache lives when the kernel is defined (see _numba_cache).
from kinverse import _numba_cache  # noqa: F401, I001
from kinverse import transforms
from kinverse._version import __version__
from kinverse.clik import laws, stability, trajectories
from kinverse.clik.laws import (
    DampedLeastSquares,
    JacobianTranspose,
    JointLimitAvoidance,
    Law,
    ManipulabilityGradient,
    PseudoInverse,
    TwoStage,
)
from kinverse.clik.loop import ClosedLoop, TrackResult, converge, track
from kinverse.clik.tasks import Task
from kinverse.exceptions import (
    InputError,
    KinverseError,
    MissingDependencyError,
    MJCFError,
    ModelError,
    SolverError,
    URDFError,
)
from kinverse.kinematics import (
    SingularityReport,
    column_norms,
    condition_number,
    manipulability,
    singular_values,
    singularity_report,
)
from kinverse.model import robots
from kinverse.model.robot import DHRow, Joint, Mimic, Robot
from kinverse.model.tree import Model
from kinverse.reach import ReachabilityMap, reachability
from kinverse.solve import (
    BatchResult,
    PathResult,
    SolveResult,
    analytic,
    TaskDirections,
    TimedPath,
    retime,
    solutions,
    solve,
    solve_batch,
    solve_path,
    task_directions,
)
from kinverse.solve.starts import solve_multistart
# several frames at once and task priority
from kinverse.clik.priority import (  # noqa: I001
    FramesTrackResult,
    Level,
    converge_frames,
    prioritized_velocity,
    priority_step,
    track_frames,
)
from kinverse.solve.multi import FramesBatchResult, FramesResult, solve_frames, solve_frames_batch

__all__ = [
    "__version__",
    # model
    "Robot",
    "Model",
    "Joint",
    "Mimic",
    "DHRow",
    "robots",
    "transforms",
    # kinematics
    "column_norms",
    "manipulability",
    "singular_values",
    "condition_number",
    "singularity_report",
    "SingularityReport",
    # closed-loop inverse kinematics
    "Task",
    "JacobianTranspose",
    "PseudoInverse",
    "DampedLeastSquares",
    "JointLimitAvoidance",
    "Law",
    "ManipulabilityGradient",
    "TwoStage",
    "laws",
    "track",
    "converge",
    "ClosedLoop",
    "TrackResult",
    "trajectories",
    "stability",
    # positional IK
    "solve",
    "solve_batch",
    "solve_multistart",
    "solutions",
    "solve_path",
    "PathResult",
    "analytic",
    "retime",
    "TimedPath",
    "task_directions",
    "TaskDirections",
    "SolveResult",
    "BatchResult",
    # several frames at once and task priority
    "solve_frames",
    "solve_frames_batch",
    "FramesResult",
    "FramesBatchResult",
    "track_frames",
    "converge_frames",
    "priority_step",
    "Level",
    "prioritized_velocity",
    "FramesTrackResult",
    # workspace maps
    "reachability",
    "ReachabilityMap",
    # errors
    "KinverseError",
    "ModelError",
    "URDFError",
    "MJCFError",
    "InputError",
    "SolverError",
    "MissingDependencyError",
]
