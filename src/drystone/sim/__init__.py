"""The pure simulator: lattice, shapes, statics LP and structure rules (numpy + HiGHS only).

Importing this package never imports torch, gymnasium, pettingzoo or matplotlib.

Quick example (a hexagon on a single-triangle ground carries its weight 6 on two points)::

    >>> from drystone.sim import Structure, catalogue
    >>> s = Structure.empty(20, 15).add_ground([(10, 0, 1)])
    >>> s = s.place_relative(0, 0, catalogue("hexagon"), 0, 0).structure
    >>> res = s.stability(forces=True)
    >>> res.stable, res.contact_forces().normal.round(6).tolist()
    (True, [3.0, 3.0])
"""

from drystone.sim.actions import FeasiblePlacements, feasible_placements
from drystone.sim.episode import (
    EPISODE_FORMAT,
    Action,
    ActionKind,
    EpisodeFileError,
    EpisodeSpec,
    Placement,
)
from drystone.sim.episode_file import (
    dumps_episode,
    episode_to_dict,
    load_episode,
    loads_episode,
    parse_episode,
    write_episode,
)
from drystone.sim.fileio import (
    FORMAT,
    StructureFileError,
    StructureSpec,
    build,
    loads_structure,
    parse_structure,
    structure_to_dict,
    verdict,
)
from drystone.sim.physics import (
    ContactForces,
    FailurePoint,
    LPBudgetExhausted,
    Physics,
    SolveLimit,
    StaticsModel,
    StaticsResult,
    StaticsSolver,
    Status,
)
from drystone.sim.recording import EpisodeRecorder, episode_from_setup, episode_from_structures
from drystone.sim.shapes import BLOCK_NAMES, Shape, ShapeError, catalogue, make_shape, mirrored_name
from drystone.sim.structure import (
    Element,
    Placed,
    PlacementError,
    PlacementStatus,
    Preview,
    Structure,
    default_solver,
)

__all__ = [
    "BLOCK_NAMES", "EPISODE_FORMAT", "FORMAT", "Action", "ActionKind", "ContactForces", "Element",
    "EpisodeFileError", "EpisodeRecorder", "EpisodeSpec", "FailurePoint",
    "FeasiblePlacements", "LPBudgetExhausted", "Physics", "Placed", "Placement", "PlacementError",
    "PlacementStatus", "Preview", "Shape", "ShapeError", "SolveLimit", "StaticsModel", "StaticsResult", "StaticsSolver",
    "Status", "Structure", "StructureFileError", "StructureSpec", "build", "catalogue", "default_solver",
    "dumps_episode", "episode_from_setup", "episode_from_structures", "episode_to_dict",
    "feasible_placements", "load_episode", "loads_episode", "loads_structure", "make_shape",
    "mirrored_name", "parse_episode", "parse_structure", "structure_to_dict", "verdict",
    "write_episode"
]
