"""The decentralized environment (PettingZoo ``ParallelEnv``): robots act at the same time.

Fixes of the thesis code (facts §6.3, §11.7): the success test looks at every robot's validity (the
code only looked at the last robot's); every robot's mask is computed from the same state before anyone
acts; a failed release check leaves no stale variables (the round simply ends as a failure); the
layouts are named for what they are (``CenteredGap`` is what the code called ``random_gap``).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from drystone.encoders.grid import grid_encoder
from drystone.envs.core import EnvConfig, encode
from drystone.envs.memo import ShallowMemo
from drystone.game import ActionSet, BuildState, VerdictMemo, simultaneous_round, task_from_options, to_action
from drystone.game.rules import Round
from drystone.sim.physics import StaticsSolver
from drystone.tasks.layouts import has_obstacles
from drystone.tasks.rewards import Aggregation, StepOutcome, aggregate


class AssemblyParallelEnv(ParallelEnv[str, dict[str, np.ndarray], int]):
    """Every robot chooses, at the same time, to place a block or to stay (thesis §3.2, exp 5.2).

    **Agents** ``robot_0 … robot_{N−1}``.  **Observation** per agent: ``{"observation": float32
    [C, W+1, H+1], "action_mask": int8 [n]}`` — the same grid for everyone, each agent's own mask.
    **Action** per agent: ``Discrete(n)`` over the per-robot base action set
    ``([M+R,] Tg+Tb, Tb+1, Smax_sup, Smax_new, 6)`` (:mod:`drystone.game.actions`); new type ``Tb`` is
    *stay* (index ``action_set.stay_index``, always legal).

    **A round**: every mask is computed before anyone acts.  An action outside its mask is a failure of
    that agent.  Every placing robot lets go of its block and the structure must still stand (one LP for
    all releases; if it falls, every placing robot fails).  Then the robots place in index order — a block
    that overlaps one placed earlier in the same round is a *dynamic collision* and fails.  After a round
    without failure, if every ground is connected the robots let go; if the structure stands it is a
    success for everyone.  Any failure ends the episode for every agent; a placing robot that did not
    get to place because of another robot's failure earlier in the round gets event ``not_placed`` and
    the plain place reward (it did nothing wrong; a shared aggregation passes the failure on).  The
    step limit is
    ``config.max_blocks`` rounds (truncation, or failure with ``timeout_is_failure``).

    **Info** per agent: ``action_mask``, ``event``, ``gap``, ``n_blocks``, ``success``; with
    ``config.legal_actions_info`` also ``legal_actions`` (``int64 [m]`` sorted flat indices of the
    agent's legal actions, read-only, equal to ``np.flatnonzero(obs[agent]["action_mask"])``; always
    available as :meth:`legal_actions`).  The per-robot set has no robot dimension, so every robot's
    legal set is the same: it is computed once per round from the state before anyone acts, and
    every agent's mask is written from it.

    **Rewards**: each robot's modular reward (place −0.2 + closer + contact sides, stay −0.3, failure −2,
    success +5 to everyone), then aggregated: ``"mean"`` (default: the thesis code's shared reward),
    ``"sum"`` or ``"individual"``.

    Args:
        config: an :class:`~drystone.envs.core.EnvConfig` (default: exp 5.2's setup is
            ``drystone.envs.registration.SETUPS["exp5.2"]``; here the plain default with ``mode="any"``
            and collision removal).
        aggregation: reward aggregation.
        render_mode: ``None`` or ``"rgb_array"``.
    """

    metadata = {"name": "drystone_assembly_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(
        self,
        config: EnvConfig | None = None,
        aggregation: Aggregation = "mean",
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        cfg = config or EnvConfig(mode="any", remove_colliding=True)
        if overrides:
            cfg = cfg.with_(**overrides)
        if aggregation not in ("mean", "sum", "individual"):
            raise ValueError(f"aggregation must be 'mean', 'sum' or 'individual', got {aggregation!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = cfg
        self.aggregation = aggregation
        self.render_mode = render_mode
        n_regions = cfg.layout.sample(np.random.default_rng(0)).structure.n_grounds
        self.action_set = ActionSet(
            cfg.block_shapes, cfg.layout.ground_shapes(), cfg.n_robots, cfg.mode, cfg.max_blocks, n_regions,
            per_robot=True,
        )
        obstacles = has_obstacles(cfg.layout)
        self.encoder = (
            # up to n_robots blocks a round: scale the OD block ids by the most blocks an episode can hold
            grid_encoder(cfg.encoder, cfg.max_blocks * cfg.n_robots, cfg.n_robots, n_regions, obstacles)
            if cfg.encoder != "none" else None
        )
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.agents: list[str] = []
        w, h = cfg.layout.width, cfg.layout.height
        self._obs_shape = self.encoder.shape(w, h) if self.encoder is not None else (0,)
        self.solver = StaticsSolver()
        self._stands = VerdictMemo(self.solver)
        self.state: BuildState | None = None
        self._no_legal = np.zeros(0, dtype=np.int64)
        self._no_legal.setflags(write=False)
        self._legal: np.ndarray = self._no_legal
        self._rng = np.random.default_rng()
        self.memo = ShallowMemo()
        """What the environment remembers of its episodes' first states: the rounds played there and
        their observations and legal sets (:class:`~drystone.envs.memo.ShallowMemo`; ``ShallowMemo(-1)``:
        nothing).  It changes no result, only the time."""

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo expects
    def observation_space(self, agent: str) -> spaces.Dict:
        """Observation space of ``agent`` (the same for all)."""
        return spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, self._obs_shape, np.float32),
                "action_mask": spaces.MultiBinary(self.action_set.n),
            }
        )

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        """Action space of ``agent`` (the same for all)."""
        return spaces.Discrete(self.action_set.n)

    def _robot(self, agent: str) -> int:
        return self.possible_agents.index(agent)

    def _legal_of(self, terminal: bool) -> np.ndarray:
        """The legal actions of ``self.state`` (none at a terminal state), once per round: every
        agent's mask is written from them and every agent's action is checked against them."""
        assert self.state is not None
        st = self.state
        if terminal:
            return self._no_legal
        # the per-robot set has no robot dimension: one legal set serves every robot
        return self.action_set.legal(st.structure, 0, st.task.start_ground, self.config.remove_colliding)

    def legal_actions(self, agent: str) -> np.ndarray:
        """``int64 [m]`` sorted flat indices of ``agent``'s current legal actions (read-only; the
        non-zeros of its mask; empty at a terminal state)."""
        self._robot(agent)  # a clear error for an unknown agent
        return self._legal

    def _enter(self, terminal: bool) -> dict[str, dict[str, np.ndarray]]:
        """Set the legal actions of the new ``self.state`` and return every agent's observation (both
        from the memo for a state it remembers)."""
        st = self.state
        assert st is not None
        grid, self._legal = self.memo.view(st, terminal, lambda: (encode(self.encoder, st), self._legal_of(terminal)))
        mask_of = self.action_set.mask_of
        return {a: {"observation": grid, "action_mask": mask_of(self._legal)} for a in self.possible_agents}

    def _infos(self, events: dict[str, str], success: bool) -> dict[str, dict[str, Any]]:
        assert self.state is not None
        infos: dict[str, dict[str, Any]] = {
            a: {
                "action_mask": self.action_set.mask_of(self._legal),
                "event": events.get(a, "reset"),
                "gap": self.state.task.gap,
                "n_blocks": self.state.structure.n_blocks,
                "success": success,
            }
            for a in self.possible_agents
        }
        if self.config.legal_actions_info:
            for info in infos.values():
                info["legal_actions"] = self._legal
        return infos

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode; options as :meth:`drystone.envs.central.AssemblyEnv.reset`."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        task = task_from_options(self.config.layout, options, self._rng)
        self.agents = list(self.possible_agents)
        self.state = BuildState(task.structure, task, robot=-1, steps=0)
        return self._enter(terminal=False), self._infos({}, False)

    def step(self, actions: dict[str, int]) -> tuple[dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]]:
        """One simultaneous round (see the class docstring)."""
        if self.state is None or not self.agents:
            raise RuntimeError("call reset() before step(): the episode has not started or has ended")
        st = self.state
        aset = self.action_set
        flat = tuple(int(actions.get(a, aset.stay_index)) for a in self.possible_agents)

        def play() -> Round:
            acts = {
                n: to_action(st, aset, index, None, n, legal=self._legal) for n, index in enumerate(flat)
            }
            return simultaneous_round(st.structure, acts, self._stands)

        rnd = self.memo.transition(st, flat, play)
        s, failed, success = rnd.structure, rnd.failure, rnd.success
        outcomes = {a: rnd.step_outcome(self._robot(a)) for a in self.possible_agents}
        events: dict[str, str] = {a: rnd.events[self._robot(a)] for a in self.possible_agents}
        steps = st.steps + 1
        terminated = failed or success
        truncated = False
        if not terminated and steps >= self.config.max_blocks:
            if self.config.timeout_is_failure:
                terminated = True
                outcomes = {a: StepOutcome(o.action, failure=True) for a, o in outcomes.items()}
                events = {a: "timeout" for a in outcomes}
            else:
                truncated = True
        raw = [self.config.reward(outcomes[a]) for a in self.possible_agents]
        rewards = dict(zip(self.possible_agents, aggregate(raw, self.aggregation)))
        self.state = BuildState(s, st.task, -1, steps, done=terminated or truncated)
        obs = self._enter(terminal=terminated)
        infos = self._infos(events, success)
        terms = {a: terminated for a in self.possible_agents}
        truncs = {a: truncated for a in self.possible_agents}
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> np.ndarray | None:
        """An ``[H, W, 3]`` uint8 picture of the structure (``render_mode="rgb_array"``)."""
        if self.render_mode is None or self.state is None:
            return None
        from drystone.render import RenderOptions, structure_picture

        rgb: np.ndarray = structure_picture(self.state.structure, RenderOptions(forces=True, crop=True)).rgb()
        return rgb

    def close(self) -> None:
        """Nothing to release."""


def aec_env(**kwargs: Any) -> Any:
    """The same game in PettingZoo's AEC form (through ``parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(AssemblyParallelEnv(**kwargs))
