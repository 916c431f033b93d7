"""The centralized environment (Gymnasium): one supervisor places blocks for N robots in turn."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from drystone.encoders.grid import grid_encoder
from drystone.envs.core import EnvConfig, encode
from drystone.envs.memo import ShallowMemo
from drystone.game import ActionSet, BuildState, VerdictMemo, sequential_step, task_from_options
from drystone.sim.physics import StaticsSolver
from drystone.tasks.layouts import has_obstacles
from drystone.tasks.rewards import StepOutcome


def _n_regions(config: EnvConfig) -> int:
    return config.layout.sample(np.random.default_rng(0)).structure.n_grounds


class AssemblyEnv(gym.Env):  # type: ignore[type-arg]
    """Build a spanning structure with N robots acting in turn under one policy (thesis §3.2.4).

    **Observation** ``{"observation": float32 [C, W+1, H+1], "action_mask": int8 [n]}``: the grid
    encoding chosen by ``config.encoder`` (OI: 14 channels, OD: 6; see :mod:`drystone.encoders.grid`)
    and the mask of legal actions (also in ``info["action_mask"]`` and :meth:`action_masks`).
    Which robot acts is only in the mask: robots alternate ``0, 1, …`` and only the acting robot's half of
    the action set is legal (as in the thesis).

    **Action** ``Discrete(n)``: an index into the thesis's augmented base action set
    (:mod:`drystone.game.actions`): ``(robot, support type, new type, j, i, k)`` in ``"last"`` mode,
    with a support-slot dimension in ``"any"`` mode.  Each action is the macro-action of thesis §3.2.4:
    the robot lets go of its block, places a new block against the support and holds it.

    **Reward** ``config.reward`` (default thesis Table 8: success +5, failure −2, closer +0.4, +0.05
    per contact side, place −0.2).

    **Termination**: failure (the release leaves an unstable structure, the block collides or leaves the
    grid, or the action is not in the mask — an illegal action never raises) or success (all grounds
    connected and the structure stands once every robot lets go; if it does not stand the robots keep
    holding and the episode goes on). **Truncation** after ``config.max_blocks`` actions, unless
    ``config.timeout_is_failure`` (the thesis's rule) makes it a terminating failure.

    **Info** ``action_mask``, ``robot`` (to act next), ``event`` (``placed``, ``success``,
    ``unstable_release``, ``collision``, ``out_of_bounds``, ``illegal``, ``timeout``,
    ``no_legal_action``), ``gap``,
    ``n_blocks``, ``success``; with ``config.legal_actions_info`` also ``legal_actions``: the sparse
    form of the mask, ``int64 [m]`` sorted flat indices of the legal actions (read-only; equal to
    ``np.flatnonzero(obs["action_mask"])``, empty at a terminal state; always available as
    :meth:`legal_actions`).  It is off by default because Gymnasium's vector environments stack every
    info array and cannot stack arrays of different lengths.

    The mask costs what the legal set costs, not what the action space costs: the legal indices are
    computed once per step (:meth:`drystone.game.actions.ActionSet.legal`) and the dense mask is
    written from them.  The arrays returned are never written to afterwards (each step builds new ones).
    The first states of the episodes repeat (one task per gap, a few placements open at first): their
    transitions, observations and legal actions are remembered (:attr:`memo`, a
    :class:`~drystone.envs.memo.ShallowMemo` of the states with at most one block), which changes no
    result, only the time.

    Args:
        config: an :class:`~drystone.envs.core.EnvConfig`; keyword arguments override its fields.
        render_mode: ``None`` or ``"rgb_array"`` (a picture of the structure, forces included).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 3}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides: Any) -> None:
        cfg = config or EnvConfig()
        if overrides:
            cfg = cfg.with_(**overrides)
        self.config = cfg
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        n_regions = _n_regions(cfg)
        self.action_set = ActionSet(
            cfg.block_shapes, cfg.layout.ground_shapes(), cfg.n_robots, cfg.mode, cfg.max_blocks, n_regions
        )
        obstacles = has_obstacles(cfg.layout)
        self.encoder = (
            grid_encoder(cfg.encoder, cfg.max_blocks, cfg.n_robots, n_regions, obstacles)
            if cfg.encoder != "none" else None
        )
        w, h = cfg.layout.width, cfg.layout.height
        obs_shape = self.encoder.shape(w, h) if self.encoder is not None else (0,)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, obs_shape, np.float32),
                "action_mask": spaces.MultiBinary(self.action_set.n),
            }
        )
        self.action_space = spaces.Discrete(self.action_set.n)
        self.solver = StaticsSolver()
        self.state: BuildState | None = None
        self._stands = VerdictMemo(self.solver)
        self._no_legal = np.zeros(0, dtype=np.int64)
        self._no_legal.setflags(write=False)
        self._legal: np.ndarray = self._no_legal
        self.memo = ShallowMemo()
        """What the environment remembers of its episodes' first states (``ShallowMemo(-1)``: nothing)."""

    # ------------------------------------------------------------------ helpers
    def _legal_of(self, terminal: bool) -> np.ndarray:
        """The legal actions of ``self.state`` (none at a terminal state), once per step: the masks
        handed out are written from them, legality is checked against them."""
        assert self.state is not None
        st = self.state
        if terminal:
            return self._no_legal
        return self.action_set.legal(st.structure, st.robot, st.task.start_ground, self.config.remove_colliding)

    @property
    def _mask(self) -> np.ndarray:
        """The current ``[n]`` int8 mask (a fresh array: each one handed out is its own, never written
        to afterwards; a fresh zero array costs only the pages the legal set touches)."""
        return self.action_set.mask_of(self._legal)

    def _enter(self, terminal: bool) -> dict[str, np.ndarray]:
        """Set the legal actions of the new ``self.state`` and return its observation dict (both from
        the memo for a state it remembers)."""
        st = self.state
        assert st is not None
        obs, self._legal = self.memo.view(st, terminal, lambda: (encode(self.encoder, st), self._legal_of(terminal)))
        return {"observation": obs, "action_mask": self._mask}

    def _info(self, event: str = "reset", success: bool = False) -> dict[str, Any]:
        assert self.state is not None
        info = {
            "action_mask": self._mask,
            "robot": self.state.robot,
            "event": event,
            "gap": self.state.task.gap,
            "n_blocks": self.state.structure.n_blocks,
            "success": success,
        }
        if self.config.legal_actions_info:
            info["legal_actions"] = self._legal
        return info

    def observe(self, state: BuildState) -> dict[str, np.ndarray]:
        """The observation dict (``{"observation", "action_mask"}``) this environment would return in
        ``state``, without changing the environment (a planner uses it to query a policy at its own
        nodes).  ``state.structure`` carries the holds; ``state.robot`` is the robot to act."""
        mask = self.action_set.mask(state.structure, state.robot, state.task.start_ground,
                                    self.config.remove_colliding)
        return {"observation": encode(self.encoder, state), "action_mask": mask}

    def action_masks(self) -> np.ndarray:
        """The current mask as booleans (the sb3-contrib ``MaskablePPO`` convention)."""
        out = np.zeros(self.action_set.n, dtype=bool)
        out[self._legal] = True
        return out

    def legal_actions(self) -> np.ndarray:
        """``int64 [m]`` sorted flat indices of the current legal actions (read-only; the non-zeros of
        the mask; empty at a terminal state)."""
        return self._legal

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode on a task drawn from the layout.

        Options: ``{"gap": g}`` picks the gap (layouts with ``make(gap)``), ``{"task": Task}`` a task.
        """
        super().reset(seed=seed)
        task = task_from_options(self.config.layout, options, self.np_random)
        self.state = BuildState(task.structure, task, robot=0, steps=0)
        return self._enter(terminal=False), self._info()

    def step(self, action: int) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        """Act for the robot whose turn it is (see the class docstring)."""
        if self.state is None or self.state.done:
            raise RuntimeError("call reset() before step(): the episode has not started or has ended")
        st = self.state
        index = int(action)
        result = self.memo.transition(
            st, index, lambda: sequential_step(st, self.action_set, index, None, self._stands, legal=self._legal)
        )
        reward = float(self.config.reward(result.step_outcome()))
        steps = st.steps + 1
        terminated = result.failure or result.success
        truncated = False
        event: str = result.event
        if not terminated and steps >= self.config.max_blocks:
            if self.config.timeout_is_failure:
                terminated, event = True, "timeout"
                reward = float(self.config.reward(StepOutcome("place", failure=True)))
            else:
                truncated = True
        self.state = BuildState(
            result.structure, st.task, (st.robot + 1) % self.config.n_robots, steps, done=terminated or truncated
        )
        obs = self._enter(terminal=terminated)
        if not terminated and len(self._legal) == 0:
            # a dead end: the next robot cannot act (see drystone.envs.core)
            terminated, truncated, event = True, False, "no_legal_action"
            reward = float(self.config.reward(StepOutcome("place", failure=True)))
            self.state = replace(self.state, done=True)
        return obs, reward, terminated, truncated, self._info(event, result.success)

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An ``[H, W, 3]`` uint8 picture of the structure (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        assert self.state is not None
        from drystone.render import RenderOptions, structure_picture

        rgb: np.ndarray = structure_picture(self.state.structure, RenderOptions(forces=True, crop=True)).rgb()
        return rgb
