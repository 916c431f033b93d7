"""Environments of a training run and the observers that turn their output into learner observations."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from drystone.agents.codecs import GraphArrays, GraphCodec, GridCodec, GridObservation, grid_channel_scale
from drystone.envs.central import AssemblyEnv
from drystone.envs.core import EnvConfig
from drystone.envs.parallel import AssemblyParallelEnv
from drystone.envs.registration import make_config
from drystone.game import ActionSet, BuildState
from drystone.tasks.layouts import Task, gap_range, lifted_task, make_gap, shifted_task
from drystone.train.config import ConfigError, TrainConfig

Observation = GridObservation | GraphArrays


def env_config(cfg: TrainConfig) -> EnvConfig:
    """The environment configuration of a run: the setup with the run's overrides (encoder, step limit,
    timeout rule, gap range and the reward weights ``cfg.reward``)."""
    changes: dict[str, Any] = {
        "encoder": "none" if cfg.encoder == "graph" else cfg.encoder,
        "timeout_is_failure": cfg.timeout_is_failure,
        "reward": cfg.reward,
    }
    if cfg.max_blocks is not None:
        changes["max_blocks"] = cfg.max_blocks
    base = make_config(cfg.setup)
    if cfg.gaps is not None:
        if gap_range(base.layout) is None:
            raise ConfigError(f"the layout of setup {cfg.setup!r} has no gap range to override")
        try:
            changes["layout"] = dataclasses.replace(base.layout, gaps=tuple(cfg.gaps))  # type: ignore[type-var]
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
    return base.with_(**changes)


def make_env(cfg: TrainConfig) -> AssemblyEnv | AssemblyParallelEnv:
    """The run's environment: :class:`AssemblyEnv` (central) or :class:`AssemblyParallelEnv`."""
    ec = env_config(cfg)
    if cfg.training == "central":
        return AssemblyEnv(ec)
    aggregation = cfg.shared_aggregation if cfg.reward_sharing == "shared" else "individual"
    return AssemblyParallelEnv(ec, aggregation=aggregation)


def eval_gaps(env: AssemblyEnv | AssemblyParallelEnv) -> list[int]:
    """The gaps an evaluation runs over (the layout's range), or ``[]`` for layouts without gaps."""
    gaps = gap_range(env.config.layout)
    if gaps is None:
        return []
    lo, hi = gaps
    return list(range(lo, hi + 1))


class TrainingTasks:
    """The tasks a run trains on: the gaps ``gaps``, each also translated left by ``0..shift`` cells
    (``TrainConfig.train_shift``) and with a ground raised by ``0, 2, …, lift`` rows
    (``TrainConfig.train_lift``: the start ground, or the others), built and checked once.

    Args:
        env: the run's environment (its layout and action set).
        gaps: the training gaps (the layout's, or ``train_gaps``).
        shift: the largest translation in cells (0: the layout's own places).
        lift: the largest lift in lattice rows (even; 0: the layout's own heights).

    Raises:
        ConfigError: a shift or lift on a layout without gaps, or a varied task that the environment
            cannot play (a ground that leaves the grid, or a moved ground that is none of the
            layout's ground types).
    """

    def __init__(self, env: AssemblyEnv | AssemblyParallelEnv, gaps: list[int], shift: int, lift: int = 0) -> None:
        self.gaps, self.shift, self.lift, self.layout = list(gaps), int(shift), int(lift), env.config.layout
        self.lifts = [0, *(v for k in range(2, self.lift + 1, 2) for v in (k, -k))]
        """The lifts an episode draws from (rows; > 0 the start ground raised, < 0 the others)."""
        self.tasks: dict[tuple[int, int, int], Task] = {}
        if not self.varied:
            return
        if not self.gaps:
            raise ConfigError("train_shift and train_lift need a layout with gaps (exp5.1, exp5.2, exp5.3, quick)")
        aset = env.action_set
        for g in self.gaps:
            base = make_gap(env.config.layout, g)
            for s in range(self.shift + 1):
                for h in self.lifts:
                    if s == h == 0:
                        continue
                    try:
                        task = lifted_task(shifted_task(base, -s), h)
                        for i in range(task.structure.n_grounds):
                            aset.support_type(task.structure, i)
                    except ValueError as exc:
                        what = " and ".join(x for x in (f"shifted by {s} cells" if s else "",
                                                        f"lifted by {h} rows" if h else "") if x)
                        knob = "train_shift" if not h else "train_lift"
                        raise ConfigError(f"{knob}: gap {g} {what} cannot be played ({exc}); lower {knob}") from None
                    self.tasks[(g, s, h)] = task

    @property
    def varied(self) -> bool:
        """Whether the training tasks differ from the layout's own (a shift or a lift)."""
        return bool(self.shift or self.lift)

    def draw(self, rng: np.random.Generator, gap: int) -> tuple[dict[str, int], dict[str, Any]]:
        """``(variant, reset options)`` of one training episode of ``gap``: the variant (``{"shift": s}``
        and/or ``{"lift": h}``, for the episode logs; empty when the tasks are not varied) is drawn
        from ``rng``, the shift first (nothing is drawn without variants, so such runs keep their
        generator streams)."""
        variant: dict[str, int] = {}
        s = h = 0
        if self.shift:
            s = variant["shift"] = int(rng.integers(self.shift + 1))
        if self.lift:
            h = variant["lift"] = int(self.lifts[int(rng.integers(len(self.lifts)))])
        return variant, ({"gap": gap} if s == h == 0 else {"task": self.tasks[(gap, s, h)]})

    def starts(self, gap: int) -> list[Task]:
        """The empty tasks of ``gap``: the layout's first, then every variant."""
        return [make_gap(self.layout, gap), *(t for (g, _, _), t in self.tasks.items() if g == gap)]


@dataclass
class Observer:
    """Turns environment output into learner observations and learner actions into env actions.

    Args:
        action_set: the environment's action set.
        codec: :class:`GridCodec` or :class:`GraphCodec`.
    """

    action_set: ActionSet
    codec: GridCodec | GraphCodec

    @classmethod
    def for_env(cls, env: AssemblyEnv | AssemblyParallelEnv, encoder: str) -> Observer:
        """The observer of ``env`` for ``encoder`` (``"graph"``, or a grid encoder's name: ``"od"``,
        ``"oi"`` or a registered one, whose grids ``env`` already produces)."""
        aset = env.action_set
        if encoder == "graph":
            return cls(aset, GraphCodec(aset))
        if isinstance(env, AssemblyEnv):
            space: Any = env.observation_space
        else:
            space = env.observation_space(env.possible_agents[0])
        c, w, h = (int(v) for v in space["observation"].shape)
        return cls(aset, GridCodec((c, w, h), aset.n, grid_channel_scale(env.encoder)))

    def __post_init__(self) -> None:
        self._graph = None
        if isinstance(self.codec, GraphCodec):
            from drystone.encoders.graph import GraphEncoder

            self._graph = GraphEncoder(self.action_set, undirected=False)

    def observe(self, obs: dict[str, np.ndarray], state: BuildState, robot: int | None = None) -> Observation:
        """The observation of an env observation dict (its grid and mask) in ``state``.

        Args:
            robot: the acting robot (decentralized game); default ``state.robot``.
        """
        if self._graph is None:
            return GridObservation(obs["observation"], obs["action_mask"])
        assert isinstance(self.codec, GraphCodec)
        return self.codec.from_hetero(self._graph(state, obs["action_mask"], robot=robot))

    @staticmethod
    def env_action(obs: Observation, action: int) -> int:
        """The environment action of learner action ``action`` (a position among the legal actions of
        ``obs``, see :mod:`drystone.agents.codecs`)."""
        if isinstance(obs, GraphArrays):
            return int(obs.action_index[action])
        return GridCodec.base_action(obs.mask, action)


__all__ = ["Observation", "Observer", "TrainingTasks", "env_config", "eval_gaps", "make_env"]
