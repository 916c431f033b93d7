"""The heterogeneous graph of thesis §4.1.1 (facts §7.3) as a ``torch_geometric`` ``HeteroData``.

Nodes (``data[type].x``):

=============  =======================================================================================
``ground``     one-hot ground type (``Tg``) + centroid ``(x, y)``
``block``      one-hot block type (``Tb``) + centroid ``(x, y)``
``robot``      the robot's six LP variables ``Fx+, Fx−, Fy+, Fy−, M+, M−`` in the current state
               (zeros when it holds nothing or the structure is unstable)
``side_sup``   one-hot orientation ``k`` of the new block's side (6) + support side id ``j``
``new_block``  one-hot new block type (``Tb``; +1 *stay* flag in the per-robot game) + new side id ``i``
=============  =======================================================================================

The ``new_block`` nodes are exactly the legal actions: node ``q`` is flat action
``graph.action_index[q]`` (the mask's non-zero entries in increasing order), so a graph agent needs no
base action set.  Edges (thesis names; the thesis code swapped two of them): ``(robot, reaches, block)``,
``(robot, reaches, ground)``, ``(robot, communicates, robot)`` (all pairs, with self),
``(robot, holds, block)``, ``(block, put_against, side_sup)`` and ``(ground, put_against, side_sup)``
(a support side to its element; the thesis's single relation, split because the first support is a
ground), ``(side_sup, describes, new_block)`` ("action description"), ``(robot, chooses, new_block)``
from the robot to act, ``(block, touches, block)`` and ``(block, touches, ground)`` (side *or* vertex
contact, d = 0 as in the thesis text).  With ``undirected=True`` (default) every relation also gets its
reverse (``rev_*``, PyG's ``ToUndirected``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from drystone.game.actions import ActionSet
from drystone.game.state import BuildState
from drystone.sim.physics import StaticsSolver

NODE_TYPES = ("ground", "block", "robot", "side_sup", "new_block")
EDGE_TYPES = (
    ("robot", "reaches", "block"),
    ("robot", "reaches", "ground"),
    ("robot", "communicates", "robot"),
    ("robot", "holds", "block"),
    ("block", "put_against", "side_sup"),
    ("ground", "put_against", "side_sup"),
    ("side_sup", "describes", "new_block"),
    ("robot", "chooses", "new_block"),
    ("block", "touches", "block"),
    ("block", "touches", "ground"),
)


@dataclass
class GraphEncoder:
    """Encode a :class:`~drystone.game.state.BuildState` and its mask as a ``HeteroData`` graph.

    Args:
        action_set: the environment's action set (to decode the legal actions into nodes).
        undirected: add reverse relations.
        solver: LP solver for the robot features (by default a shared one that loads every LP from
            scratch, so that the features depend on the state alone).
    """

    action_set: ActionSet
    undirected: bool = True
    solver: StaticsSolver | None = None

    def __call__(self, state: BuildState, mask: np.ndarray, robot: int | None = None) -> Any:
        """The graph of ``state`` whose action nodes are the non-zero entries of ``mask``.

        Args:
            robot: the robot to act (default ``state.robot``; required in the simultaneous game).
        """
        import torch
        from torch_geometric.data import HeteroData
        from torch_geometric.transforms import ToUndirected

        aset = self.action_set
        s = state.structure
        acting = state.robot if robot is None else robot
        g, nb = s.n_grounds, s.n_blocks
        tg, tb = len(aset.ground_shapes), len(aset.block_shapes)
        stay_col = 1 if aset.per_robot else 0
        data = HeteroData()

        def f32(a: Any, cols: int) -> Any:
            return torch.as_tensor(np.asarray(a, dtype=np.float32).reshape(-1, cols))

        ground_x = np.zeros((g, tg + 2))
        for e in range(g):
            ground_x[e, aset.support_type(s, e)] = 1.0
            ground_x[e, tg:] = s.elements[e].centroid
        block_x = np.zeros((nb, tb + 2))
        for b in range(nb):
            block_x[b, aset.support_type(s, g + b) - tg] = 1.0
            block_x[b, tb:] = s.block(b).centroid
        robot_x = np.zeros((len(s.holds), 6))
        if any(h >= 0 for h in s.holds):
            res = s.stability(self.solver or _solver(), forces=True)
            if res.stable and res.robot_values is not None:
                robot_x = res.robot_values
        data["ground"].x = f32(ground_x, tg + 2)
        data["block"].x = f32(block_x, tb + 2)
        data["robot"].x = f32(robot_x, 6)

        # action nodes: decode every legal action
        actions = np.flatnonzero(mask)
        side_key: dict[tuple[int, int, int], int] = {}
        side_rows: list[list[float]] = []
        side_owner: list[int] = []
        new_rows: list[list[float]] = []
        describes: list[tuple[int, int]] = []
        for q, a in enumerate(actions.tolist()):
            d = aset.decode(s, a, state.task.start_ground, robot=acting if aset.per_robot else None)
            row = [0.0] * (tb + stay_col + 1)
            if d.stay:
                row[tb] = 1.0
                new_rows.append(row)
                continue
            row[d.shape] = 1.0
            row[-1] = float(d.new_side)
            new_rows.append(row)
            key = (d.support, d.k, d.support_side)
            if key not in side_key:
                side_key[key] = len(side_rows)
                onehot = [0.0] * 7
                onehot[d.k] = 1.0
                onehot[6] = float(d.support_side)
                side_rows.append(onehot)
                side_owner.append(d.support)
            describes.append((side_key[key], q))
        data["side_sup"].x = f32(side_rows, 7)
        data["new_block"].x = f32(new_rows, tb + stay_col + 1)
        data.action_index = torch.as_tensor(actions, dtype=torch.long)

        def edges(pairs: list[tuple[int, int]]) -> Any:
            if not pairs:
                return torch.zeros((2, 0), dtype=torch.long)
            return torch.as_tensor(np.asarray(pairs, dtype=np.int64).T.copy())

        n_r = len(s.holds)
        data["robot", "reaches", "block"].edge_index = edges([(r, b) for r in range(n_r) for b in range(nb)])
        data["robot", "reaches", "ground"].edge_index = edges([(r, e) for r in range(n_r) for e in range(g)])
        data["robot", "communicates", "robot"].edge_index = edges([(r, t) for r in range(n_r) for t in range(n_r)])
        data["robot", "holds", "block"].edge_index = edges([(r, b) for r, b in enumerate(s.holds) if b >= 0])
        data["block", "put_against", "side_sup"].edge_index = edges(
            [(e - g, i) for i, e in enumerate(side_owner) if e >= g]
        )
        data["ground", "put_against", "side_sup"].edge_index = edges(
            [(e, i) for i, e in enumerate(side_owner) if e < g]
        )
        data["side_sup", "describes", "new_block"].edge_index = edges(describes)
        data["robot", "chooses", "new_block"].edge_index = edges(
            [(acting, q) for q in range(len(actions))] if acting >= 0 else []
        )
        bb, bg = [], []
        for a, b in s.contacts:
            lo, hi = min(a, b), max(a, b)
            if lo >= g:
                bb += [(lo - g, hi - g), (hi - g, lo - g)]
            elif hi >= g:
                bg.append((hi - g, lo))
        data["block", "touches", "block"].edge_index = edges(bb)
        data["block", "touches", "ground"].edge_index = edges(bg)
        if self.undirected:
            data = ToUndirected()(data)
        return data


_SOLVER: StaticsSolver | None = None


def _solver() -> StaticsSolver:
    global _SOLVER
    if _SOLVER is None:
        # cold solves: the robot features are then a function of the state alone (a warm start can end
        # at another optimum of a degenerate LP, so the features would depend on what was encoded before)
        _SOLVER = StaticsSolver(warm=False)
    return _SOLVER
