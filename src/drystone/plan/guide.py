"""A trained learner as the planner's guide (AlphaZero-style): its policy as the MCTS prior, its critic
as the leaf value.

>>> from drystone.train.guide import load_guide                                             # doctest: +SKIP
>>> guide = load_guide("runs/exp5.3-sac-cpu-seed0/checkpoint.pt", gap=8)                     # doctest: +SKIP
>>> mcts = MCTS(shapes, prior=guide.prior, value=guide.value, rollout_policy=True)          # doctest: +SKIP

This module takes a loaded policy and never imports :mod:`drystone.train` (search takes hooks, not
checkpoints): :func:`drystone.train.guide.load_guide` loads a checkpoint into a :class:`PolicyGuide`.

A planner node is a structure (holds included) and the robot to act.  :class:`PolicyGuide` turns it
into the environment's observation with :meth:`drystone.envs.AssemblyEnv.observe` (the same encoder
and mask the learner was trained on), evaluates the actor once per node (cached by the transposition
key) and maps each planner child to its flat environment action with
:func:`drystone.plan.planner.move_action`, hence to its probability.  Children the environment's mask
would not allow cannot occur (the planner generates the same macro-actions), but the prior is floored
(``floor``) so that a child the policy dislikes is still explored.

Values: SAC's ``V(s) = Σ_a π(a|s) min(Q₁, Q₂)(s, a)`` (no entropy bonus), A2C's value network; mapped
linearly from ``[failure reward, success reward]`` to ``[0, 1]`` and clipped — the scale of the
MCTS's own rollout values (1 = a finished bridge).

Needs torch (the ``graph`` extra) and a centralized checkpoint with a grid (OD/OI) or graph encoder.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from drystone.game.state import BuildState
from drystone.plan.planner import move_action
from drystone.plan.search import Child, Move
from drystone.sim.structure import Structure
from drystone.tasks import Task


class PolicyGuide:
    """Prior and value callables for :class:`drystone.plan.MCTS` from a loaded policy.

    Args:
        policy: a loaded policy of a centralized run (a :class:`drystone.train.checkpoints.Policy`, as
            :func:`drystone.train.load_policy` returns it; :func:`drystone.train.guide.load_guide`
            loads a checkpoint into a guide): its ``env`` (an :class:`~drystone.envs.AssemblyEnv`),
            ``observer`` and ``learners`` (one) are used.
        task: the task being planned (its start ground and gap enter the observation).
        floor: mixing weight of the uniform prior, ``w = (1 − floor)·k·π + floor`` over the ``k``
            children (mean weight 1).
        temperature: the actor's logits are divided by it before the softmax.

    Raises:
        ValueError: a decentralized policy (the planner plays the centralized game).
    """

    def __init__(self, policy: Any, task: Task, floor: float = 0.25, temperature: float = 1.0) -> None:
        from drystone.envs.central import AssemblyEnv

        if not isinstance(policy.env, AssemblyEnv) or len(policy.learners) != 1:
            raise ValueError("a planner guide needs a centralized policy (training=central)")
        if not 0.0 <= floor <= 1.0 or temperature <= 0:
            raise ValueError("floor must be in [0, 1] and temperature > 0")
        self.policy = policy
        self.task = task
        self.floor = float(floor)
        self.temperature = float(temperature)
        reward = policy.env.config.reward
        self.v_low = float(getattr(reward, "failure", -2.0))
        self.v_high = float(getattr(reward, "success", 5.0))
        self.prior_calls = 0
        self.value_calls = 0
        self.rank_calls = 0
        self._cache: dict[tuple[object, ...], tuple[np.ndarray, np.ndarray, float]] = {}

    # ------------------------------------------------------------------ evaluation of a node
    def _evaluate(self, structure: Structure, robot: int) -> tuple[np.ndarray, np.ndarray, float]:
        """``(legal flat actions [K], π over them [K], value in [0, 1])`` at a node (cached)."""
        key = (frozenset((b.shape.name, b.offset) for b in structure.blocks),
               tuple((structure.blocks[h].shape.name, structure.blocks[h].offset) if h >= 0 else None
                     for h in structure.holds),
               robot, (structure.blocks[-1].shape.name, structure.blocks[-1].offset) if structure.n_blocks else None)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        import torch

        from drystone.agents.codecs import GraphArrays
        from drystone.agents.common import acting_actor, evaluating, module_device

        p = self.policy
        state = BuildState(structure, self.task, robot, steps=structure.n_blocks)
        raw = p.env.observe(state)
        legal = np.flatnonzero(raw["action_mask"])
        if len(legal) == 0:
            out = (legal, np.zeros(0), 0.0)
            self._cache[key] = out
            return out
        obs = p.observer.observe(raw, state)
        batch = p.observer.codec.collate([obs])
        learner = p.learners[0]
        # SAC and A2C learners are modules; expert iteration's is not (its actor and value are)
        actor = acting_actor(learner)  # (expert iteration with weight averaging: the averaged actor)
        modules = [learner] if isinstance(learner, torch.nn.Module) else [
            m for m in (actor, getattr(learner, "value", None)) if isinstance(m, torch.nn.Module)]
        with torch.no_grad(), evaluating(*modules):
            batch = batch.to(module_device(actor))
            logits = actor(batch)[0].float().cpu()
            valid = batch.mask[0].cpu()
            logits = torch.where(valid, logits / self.temperature, torch.full_like(logits, -torch.inf))
            probs = torch.softmax(logits, dim=-1)
            if hasattr(learner, "critics"):
                q = torch.minimum(*(c(batch)[0].float().cpu() for c in learner.critics))
                v = float((probs * torch.where(valid, q, torch.zeros_like(q))).sum())
            elif hasattr(learner, "state_value"):  # expert iteration: already a probability of success
                v = self.v_low + (self.v_high - self.v_low) * float(learner.state_value(batch).reshape(-1)[0])
            else:
                v = float(learner.value(batch).reshape(-1)[0])
        n = int(valid.sum())
        if isinstance(obs, GraphArrays):  # graphs: entries are the action nodes
            actions = np.asarray(obs.action_index[:n])
        else:  # grids: entries are the legal base actions in increasing order
            assert batch.actions is not None
            actions = batch.actions[0, :n].cpu().numpy()
        value = float(np.clip((v - self.v_low) / (self.v_high - self.v_low), 0.0, 1.0))
        out = (actions.astype(np.int64), probs[:n].numpy().astype(np.float64), value)
        self._cache[key] = out
        return out

    # ------------------------------------------------------------------ the MCTS hooks
    def prior(self, structure: Structure, children: Sequence[Child]) -> list[float]:
        """One weight per child (mean 1): ``(1 − floor)·k·π(child) / Σ π + floor``."""
        self.prior_calls += 1
        if not children:
            return []
        robot = children[0].move.robot
        actions, probs, _ = self._evaluate(structure, robot)
        lookup = dict(zip(actions.tolist(), probs.tolist()))
        aset = self.policy.env.action_set
        p = np.array([lookup.get(move_action(aset, structure, c.move), 0.0) for c in children])
        k = len(children)
        p = p / p.sum() if p.sum() > 0 else np.full(k, 1.0 / k)
        weights: list[float] = ((1.0 - self.floor) * k * p + self.floor).tolist()
        return weights

    def rank(self, structure: Structure, robot: int, moves: Sequence[Move]) -> list[float]:
        """The policy's probability of each candidate move at a node (0 for a move it cannot express):
        the planner's ordering hook (:data:`drystone.plan.registry.Rank`)."""
        self.rank_calls += 1
        actions, probs, _ = self._evaluate(structure, robot)
        lookup = dict(zip(actions.tolist(), probs.tolist()))
        aset = self.policy.env.action_set
        out = []
        for m in moves:
            try:
                out.append(lookup.get(move_action(aset, structure, m), 0.0))
            except (ValueError, IndexError):  # a candidate outside the action set
                out.append(0.0)
        return out

    def value(self, structure: Structure, robot: int) -> float:
        """The critic's value of the node, in ``[0, 1]``."""
        self.value_calls += 1
        return self._evaluate(structure, robot)[2]

    def greedy_action(self, structure: Structure, robot: int) -> int | None:
        """The policy's most probable flat action at a node (``None`` without a legal one)."""
        actions, probs, _ = self._evaluate(structure, robot)
        return int(actions[int(np.argmax(probs))]) if len(actions) else None


__all__ = ["PolicyGuide"]
