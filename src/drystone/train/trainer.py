"""The training run (thesis Alg. 1–3): centralized and decentralized, evaluations, checkpoints, resume.

* **Centralized** (Alg. 2): one learner acts for the robot whose turn it is in
  :class:`~drystone.envs.AssemblyEnv`; every action stores ``(s, m, a, r, s′, m′)`` in its buffer and
  is followed by ``updates_per_step`` gradient updates (one in the thesis).
* **Decentralized** (Alg. 3, thesis Fig. 18b): one learner per robot, each with its own networks,
  optimisers and replay buffer, in :class:`~drystone.envs.AssemblyParallelEnv`; all robots choose at the
  same time from their own masks, each stores its own transition (its own action and reward; with a
  shared reward every robot gets the aggregate) and updates.
* **Evaluation** (:func:`drystone.train.evaluation.evaluate_policy`): for every gap of the layout, the
  greedy policy (argmax) and the stochastic one (the learner's behaviour policy: SAC samples π, A2C is
  ε-greedy), on an environment and with generators of their own, so an evaluation never changes the
  course of training.
* **Checkpoints** (:mod:`drystone.train.checkpoints`) are written at episode boundaries, atomically, with
  everything needed to continue exactly: networks, optimisers, α, replay buffers, counters, the
  generators (python, numpy, torch, the run's own, the environment's) and the size of every log file.
  A run resumed from a checkpoint writes the same rows as one that was never interrupted.
  :meth:`Trainer.request_stop` (Ctrl-C in the CLI) ends the run after the current episode, with a
  checkpoint.

Every episode starts with ``env.reset(seed=...)`` drawn from the run's generator, so the environment's
own generator only matters within an episode.  The episode loop is :func:`drystone.train.rollout.play_episode`,
replay buffers are sized by :mod:`drystone.train.buffers` and planner demonstrations come from
:mod:`drystone.train.demos`.
"""

from __future__ import annotations

import json
import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from drystone.agents import build_learner
from drystone.agents.codecs import GridCodec
from drystone.agents.common import Learner
from drystone.agents.replay import ReplayBuffer
from drystone.envs.central import AssemblyEnv
from drystone.sim.atomic import write_atomic
from drystone.train.buffers import make_replay_buffer
from drystone.train.checkpoints import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_NAME,
    load_checkpoint,
    load_learner_state,
    save_checkpoint,
)
from drystone.train.config import ConfigError, TrainConfig
from drystone.train.demos import Demo, clone_demonstrations, pack_demos, plan_demonstrations, unpack_demos
from drystone.train.environments import Observation, Observer, TrainingTasks, eval_gaps, make_env
from drystone.train.evaluation import GapStats, bucket_rates, evaluate_policy, shared_generators
from drystone.train.records import RunRecorder
from drystone.train.rollout import EpisodeResult, learner_act, learner_act_batch, play_episode, play_episodes

LOG_FILES = ("train.csv", "episodes.csv", "eval.csv")
"""The logs of a run directory whose sizes a checkpoint records."""
EMA_DECAY = 0.01
"""Per-gap training success rate: exponential moving average, this weight per episode of that gap
(facts §6.4)."""


@dataclass
class _Agent:
    learner: Any
    buffer: ReplayBuffer
    updates: int = 0
    credit: float = 0.0
    sums: dict[str, float] = field(default_factory=dict)
    count: int = 0


@dataclass(frozen=True)
class RunResult:
    """How a run ended.

    Attributes:
        status: ``"finished"`` (budget reached) or ``"interrupted"`` (stop requested).
        episodes, env_steps, updates: counters at the end.
        wall_s: training time in seconds (over all resumptions).
        checkpoint: the checkpoint written last.
        last_eval: success rates of the last evaluation, ``{"greedy": {gap: rate}, "stochastic": ...}``.
    """

    status: Literal["finished", "interrupted"]
    episodes: int
    env_steps: int
    updates: int
    wall_s: float
    checkpoint: Path
    last_eval: dict[str, dict[int, float]]


def _seed_from(seq: np.random.SeedSequence) -> int:
    return int(seq.generate_state(1, dtype=np.uint64)[0] % (2**63 - 1))


RESUME_FIXED_KEYS = ("setup", "algo", "encoder", "training", "max_blocks", "net")
"""Configuration entries a resumed run cannot change (``drystone train --resume --set KEY=...``): they
make the game and the networks' shapes, so the checkpoint's networks would not fit the new ones."""


class RunBase:
    """What every training loop shares (:class:`Trainer`, :class:`drystone.train.exit.ExItTrainer`): the
    budget, the stop request, the wall clock over resumptions, resuming from a run directory and the
    rows an evaluation writes.  A subclass sets ``cfg``, ``episode``, ``env_steps``, ``recorder``,
    ``wall_offset``, ``_t0`` and ``_stop`` and defines ``updates``."""

    cfg: TrainConfig
    episode: int
    env_steps: int
    recorder: RunRecorder
    wall_offset: float
    last_eval_episode: int
    last_eval: dict[str, dict[int, float]]
    _t0: float
    _stop: bool

    def __init__(self, cfg: TrainConfig, out_dir: Path | str, tensorboard: bool = True,
                 resume: dict[str, Any] | None = None, overwrite: bool = False) -> None:
        raise NotImplementedError  # pragma: no cover - the subclasses construct themselves

    @classmethod
    def resume(cls, out_dir: Path | str, overrides: tuple[str, ...] | list[str] = (),
               tensorboard: bool = True) -> Any:
        """Continue the run in ``out_dir`` from its checkpoint (``overrides`` may, e.g., raise the budget).

        Raises:
            FileNotFoundError: no checkpoint in ``out_dir``.
            ConfigError: the checkpoint is not a drystone checkpoint or does not fit the overrides.
        """
        return cls.from_payload(out_dir, load_checkpoint(Path(out_dir) / CHECKPOINT_NAME), overrides, tensorboard)

    @classmethod
    def from_payload(cls, out_dir: Path | str, payload: dict[str, Any],
                     overrides: tuple[str, ...] | list[str] = (), tensorboard: bool = True) -> Any:
        """:meth:`resume` from a checkpoint payload already loaded (:func:`load_checkpoint`).

        Raises:
            ConfigError: as :meth:`resume`; also when an override changes an entry of
                :data:`RESUME_FIXED_KEYS` (the networks' shapes and the game: the saved networks could
                not be loaded into the new ones), naming the entry and both values.
        """
        saved = TrainConfig.from_dict(payload["config"])
        cfg = saved.with_overrides(overrides)
        for key in RESUME_FIXED_KEYS:
            before, after = getattr(saved, key), getattr(cfg, key)
            if before != after:
                if key == "net":
                    changed = [f.name for f in fields(before) if getattr(before, f.name) != getattr(after, f.name)]
                    key, before, after = f"net.{changed[0]}", getattr(before, changed[0]), getattr(after, changed[0])
                raise ConfigError(f"a resumed run keeps its {key} ({before!r} in the checkpoint, {after!r} "
                                  f"asked for): drop that --set, or train a new run in another --out")
        return cls(cfg, out_dir, tensorboard=tensorboard, resume=payload)

    @property
    def wall_s(self) -> float:
        """Training time so far, over all resumptions."""
        return self.wall_offset + (time.perf_counter() - self._t0)

    def finished(self) -> bool:
        """The budget (episodes or environment steps) is spent."""
        cfg = self.cfg
        return self.episode >= cfg.episodes or (cfg.total_steps is not None and self.env_steps >= cfg.total_steps)

    def _start(self, cfg: TrainConfig, out_dir: Path | str, resume: dict[str, Any] | None,
               overwrite: bool) -> tuple[list[str], list[int]]:
        """The start every run shares: refuse a directory that holds a run (unless resuming or
        overwriting), set torch's threads and denormal handling, seed torch; returns the run files found
        and the five seeds of the run (network init, episodes, acting, buffers or batches, evaluation).

        Raises:
            ConfigError: ``out_dir`` already holds a run and neither ``resume`` nor ``overwrite``.
        """
        self.cfg = cfg
        self.out_dir = Path(out_dir)
        existing = [p.name for p in (self.out_dir / n for n in (CHECKPOINT_NAME, *LOG_FILES)) if p.exists()]
        if existing and resume is None and not overwrite:
            raise ConfigError(f"{self.out_dir} already holds a run ({existing[0]}); resume it, pass overwrite=True "
                              "or choose another directory")
        torch.set_num_threads(cfg.threads)
        seeds = [self._seed_of(s) for s in np.random.SeedSequence(cfg.seed).spawn(5)]
        torch.manual_seed(seeds[0])
        return existing, seeds

    @staticmethod
    def _seed_of(seq: np.random.SeedSequence) -> int:
        """One integer seed of a seed sequence (a subclass may keep its own, so its runs stay reproducible)."""
        return _seed_from(seq)

    def run(self, callback: Callable[[Any], None] | None = None) -> RunResult:
        """Train until the budget is spent or a stop is requested; ``callback(self)`` after each episode
        (and, for expert iteration, after each planned state and fit).  Denormal floats are flushed to
        zero while the run trains and the processor's default is restored afterwards: weights and
        gradients decaying towards 0 made updates 7x slower on the 2-core machine (an expert-iteration
        update: 1.77 s against 0.25 s after 2 000 updates)."""
        torch.set_flush_denormal(True)
        try:
            return self._run(callback)
        finally:
            torch.set_flush_denormal(False)

    def _run(self, callback: Callable[[Any], None] | None) -> RunResult:
        raise NotImplementedError  # pragma: no cover

    def close(self) -> None:
        """Close the log files."""
        self.recorder.close()

    def _write_evaluation(self, results: dict[str, dict[int, GapStats]]) -> None:
        """``eval.csv`` rows (per policy and gap, then the gap buckets), TensorBoard scalars, and
        :attr:`last_eval`."""
        summary: dict[str, dict[int, float]] = {}
        rows: list[dict[str, Any]] = []
        scalars: list[tuple[str, dict[str, float]]] = []
        updates = int(getattr(self, "updates"))  # noqa: B009 - a property of every subclass
        for policy, stats in results.items():
            summary[policy] = {g: s.success_rate for g, s in stats.items()}
            base = {"episode": self.episode, "env_steps": self.env_steps, "updates": updates, "policy": policy}
            for g, st in stats.items():
                rows.append({**base, "gaps": str(g), "episodes": st.episodes, "success_rate": st.success_rate,
                             "mean_return": st.mean_return, "mean_length": st.mean_length})
            buckets = bucket_rates(stats)
            rows += [{**base, "gaps": name, "episodes": "", "success_rate": rate} for name, rate in buckets.items()]
            scalars.append((f"eval_{policy}", {**{f"success_gap{g}": st.success_rate for g, st in stats.items()},
                                               **{f"success_{k}": v for k, v in buckets.items()}}))
        for row in rows:
            self.recorder.row("eval.csv", row)
        for prefix, values in scalars:
            self.recorder.scalars(prefix, values, self.env_steps)
        self.last_eval_episode = self.episode
        self.last_eval = summary


class Trainer(RunBase):
    """A training run writing into ``out_dir`` (module docstring).

    Args:
        cfg: the configuration.
        out_dir: run directory (CSV logs, TensorBoard, checkpoint).
        tensorboard: also write TensorBoard events (when installed).
        resume: a checkpoint payload to continue from (see :meth:`resume`).
        overwrite: start afresh in a directory that holds a run (its logs are emptied).

    Raises:
        ConfigError: ``out_dir`` already holds a run (and neither ``resume`` nor ``overwrite``).
    """

    def __init__(self, cfg: TrainConfig, out_dir: Path | str, tensorboard: bool = True,
                 resume: dict[str, Any] | None = None, overwrite: bool = False) -> None:
        existing, (_, episode_seed, act_seed, buffer_seed, eval_seed) = self._start(cfg, out_dir, resume, overwrite)
        self.env = make_env(cfg)
        self.envs = [self.env, *(make_env(cfg) for _ in range(cfg.num_envs - 1))]  # num_envs collect at once
        self.eval_env = make_env(cfg)
        self.observer = Observer.for_env(self.env, cfg.encoder)
        self.gaps = eval_gaps(self.env)
        self.train_gaps: list[int] | None = None
        if cfg.train_gaps is not None:
            lo, hi = cfg.train_gaps
            self.train_gaps = [g for g in self.gaps if lo <= g <= hi]
            if not self.train_gaps:
                raise ConfigError(f"train_gaps={lo},{hi} is outside the layout's gaps "
                                  f"{self.gaps[0] if self.gaps else '-'}..{self.gaps[-1] if self.gaps else '-'}")
        self.tasks = TrainingTasks(self.env, self.train_gaps if self.train_gaps is not None else self.gaps,
                                   cfg.train_shift, cfg.train_lift)
        n_agents = 1 if cfg.training == "central" else self.env.config.n_robots
        buffer_seeds = np.random.SeedSequence(buffer_seed).spawn(n_agents)
        self.agents = [_Agent(self._learner(), make_replay_buffer(cfg, self.observer.codec, _seed_from(buffer_seeds[i])))
                       for i in range(n_agents)]
        self._act = learner_act(self.observer, [a.learner for a in self.agents])
        self._act_batch = learner_act_batch(self.observer, [a.learner for a in self.agents])
        self.rng = np.random.default_rng(episode_seed)
        self.act_gen = torch.Generator().manual_seed(act_seed)
        self.eval_seed = eval_seed
        self.episode = 0
        self.env_steps = 0
        self.last_eval_episode = -1
        self.last_eval: dict[str, dict[int, float]] = {}
        self.ema = {g: 0.0 for g in self.gaps}
        self.demos: list[Demo] = []  # kept for the bc_weight regulariser
        self.bc_rng = np.random.default_rng([cfg.seed, 0xBC, 1])
        self.wall_offset = 0.0
        self.phase = "train"
        self.demos_pending = False
        self._variant: dict[str, int] = {}  # the current training episode's task variant (train_shift, train_lift)
        self._stop = False
        self._t0 = time.perf_counter()
        purge = int(resume["counters"]["env_steps"]) if resume else (0 if existing else None)
        self.recorder = RunRecorder(self.out_dir, tensorboard=tensorboard, purge_step=purge)
        if resume is not None:
            self._load(resume)
        else:
            if existing:
                self.recorder.truncate({})
            # planned when the run starts (run()), so that it shows progress and Ctrl-C leaves a checkpoint
            self.demos_pending = cfg.demos != "none"
        write_atomic(self.out_dir / "config.json", json.dumps(cfg.to_dict(), indent=2) + "\n")

    # ------------------------------------------------------------------ construction
    def _use_demonstrations(self, callback: Callable[[Trainer], None] | None = None) -> bool:
        """Plan demonstrations and put them in the replay buffer and/or clone them (``cfg.demos``);
        one row per gap and seed in ``demos.csv``, the cloning's outcome in ``pretrain.csv``.  False when
        a stop interrupted the planning (nothing is kept; the resumed run plans again)."""
        cfg = self.cfg
        t0 = time.perf_counter()
        store = self._store if cfg.demos in ("buffer", "both") else None

        def on_gap(done: int, total: int) -> None:
            self.phase = f"demos {done}/{total}"
            if callback is not None:
                callback(self)

        self.phase = "demos"
        pairs = plan_demonstrations(cfg, self.gaps, self.recorder, store, on_gap, lambda: self._stop)
        if pairs is None:
            return False
        if store is not None and cfg.demo_share > 0:  # symmetric sampling: the demonstrations stay
            for ag in self.agents:
                try:
                    ag.buffer.keep()  # type: ignore[attr-defined]
                except ValueError as exc:
                    raise ConfigError(str(exc)) from None
        if cfg.bc_weight > 0:
            self.demos = pairs
        if cfg.demos in ("bc", "both") and cfg.bc_updates > 0:
            self.phase = "cloning"
            if callback is not None:
                callback(self)
            codec = self.observer.codec
            assert isinstance(codec, GridCodec)
            clone_demonstrations(cfg, self.agents[0].learner, codec, pairs, self.recorder, t0)
        self.demos_pending = False
        self.phase = "train"
        return True

    def _learner(self) -> Any:
        learner = build_learner(self.cfg.algo, self.observer.codec, self.cfg.net, self.cfg.learner)
        return learner.to(self.cfg.torch_device())

    # ------------------------------------------------------------------ properties
    @property
    def updates(self) -> int:
        """Gradient updates so far (all agents)."""
        return sum(a.updates for a in self.agents)

    @property
    def learners(self) -> list[Learner]:
        """The learners (one, or one per robot)."""
        return [a.learner for a in self.agents]

    def request_stop(self) -> None:
        """End the run after the current episode (or evaluation episode), writing a checkpoint."""
        self._stop = True

    # ------------------------------------------------------------------ the loop
    def _run(self, callback: Callable[[Trainer], None] | None = None) -> RunResult:  # type: ignore[override]
        """The loop of :meth:`RunBase.run`."""
        self.wall_offset, self._t0 = self.wall_s, time.perf_counter()
        status: Literal["finished", "interrupted"] = "finished"
        try:
            if self.demos_pending and not self._use_demonstrations(callback):
                return RunResult("interrupted", self.episode, self.env_steps, self.updates, self.wall_s,
                                 self.save(), self.last_eval)
            while True:
                if self._eval_due() and not self._evaluate():
                    status = "interrupted"
                    break
                if self.finished():
                    break
                if self._stop:
                    status = "interrupted"
                    break
                before = self.episode
                if len(self.envs) == 1:
                    seed, options, self._variant = self._next_start()
                    result = play_episode(
                        self.env, self._act, "explore", self.act_gen, observer=self.observer,
                        seed=seed, options=options, on_transition=self._store, on_step=self._train_step,
                    )
                    self._end_episode(result, callback)
                else:  # one episode in each environment, in lockstep (num_envs)
                    starts = [self._next_start() for _ in range(min(len(self.envs), self.cfg.episodes - self.episode))]

                    def ended(k: int, r: EpisodeResult, starts: list[tuple[int, Any, dict[str, int]]] = starts) -> None:
                        self._variant = starts[k][2]  # recorded in the order the episodes end
                        self._end_episode(r, callback)

                    play_episodes(self.envs, self._act_batch, "explore", self.act_gen, observer=self.observer,
                                  starts=[(s, o) for s, o, _ in starts], on_transition=self._store,
                                  on_step=self._train_step, on_end=ended)
                every = self.cfg.checkpoint_every
                if self.episode // every > before // every and not self.finished():
                    self.save()
            path = self.save()
        finally:
            self.recorder.flush()
        return RunResult(status, self.episode, self.env_steps, self.updates, self.wall_s, path, self.last_eval)

    def _next_start(self) -> tuple[int, dict[str, Any] | None, dict[str, int]]:
        """``(seed, reset options, task variant)`` of the next training episode, drawn from the run's generator."""
        seed = int(self.rng.integers(2**31 - 1))
        if self.train_gaps is None and not self.tasks.varied:
            return seed, None, {}  # the environment draws the gap
        # a subset of the gaps (train_gaps) and/or translated or lifted tasks (train_shift, train_lift)
        gaps = self.tasks.gaps
        variant, options = self.tasks.draw(self.rng, int(gaps[int(self.rng.integers(len(gaps)))]))
        return seed, options, variant

    def _end_episode(self, result: EpisodeResult, callback: Callable[[Trainer], None] | None) -> None:
        self.episode += 1
        self._record_episode(result)
        if callback is not None:
            callback(self)

    def _store(self, agent: int, o: Observation, a: int, r: float, o2: Observation, terminal: bool) -> None:
        self.agents[agent].buffer.add(o, a, r, o2, terminal)  # type: ignore[arg-type]

    def _train_step(self) -> None:
        self.env_steps += 1
        cfg = self.cfg
        for i, ag in enumerate(self.agents):
            if len(ag.buffer) < cfg.warmup:
                continue
            share = cfg.demo_share if getattr(ag.buffer, "kept", 0) else 0.0
            if share:  # the batch's own part needs that many of the agent's own transitions
                _, own = ag.buffer.split(cfg.learner.batch_size, share)  # type: ignore[attr-defined]
                if len(ag.buffer) - ag.buffer.kept < own:  # type: ignore[attr-defined]
                    continue
            ag.credit += cfg.updates_per_step
            while ag.credit >= 1.0:
                ag.credit -= 1.0
                batch = (ag.buffer.sample(cfg.learner.batch_size, share) if share  # type: ignore[call-arg]
                         else ag.buffer.sample(cfg.learner.batch_size))
                warm = ag.updates < cfg.critic_warmup  # the critics learn the (cloned) actor's values first
                if warm:
                    metrics = ag.learner.update(batch, actor=False)  # type: ignore[call-arg]
                else:
                    metrics = ag.learner.update(batch)
                weight = cfg.bc_weight
                if cfg.bc_decay:
                    weight *= max(0.0, 1.0 - max(0, ag.updates - cfg.critic_warmup) / cfg.bc_decay)
                if self.demos and weight > 0 and not warm:
                    from drystone.agents.bc import bc_step

                    metrics["bc_loss"] = bc_step(ag.learner, self.observer.codec, self.demos,  # type: ignore[arg-type]
                                                 cfg.learner.batch_size, self.bc_rng, weight,
                                                 cfg.learner.max_grad_norm)
                    metrics["bc_weight"] = weight
                    metrics["_bc_count"] = 1.0  # the cloning term's own count (not every update has one)
                ag.updates += 1
                bad = [k for k, v in metrics.items() if not np.isfinite(v)]
                if bad:
                    raise ConfigError(f"the {bad[0]} is not finite at update {ag.updates} (episode {self.episode}); "
                                      "the run stops without overwriting its last checkpoint: lower lr or "
                                      "check the configuration")
                for k, v in metrics.items():
                    ag.sums[k] = ag.sums.get(k, 0.0) + v
                ag.count += 1
                if ag.count >= cfg.log_every:
                    self._record_updates(i, ag)

    def _record_updates(self, i: int, ag: _Agent) -> None:
        means = {k: v / ag.count for k, v in ag.sums.items()}
        if self.demos and self.cfg.bc_weight > 0:  # the cloning term's columns exist from the first row
            # on (the critics' warm-up rows come first and have no cloning term)
            n_bc = ag.sums.get("_bc_count", 0.0)
            means.pop("_bc_count", None)
            for k in ("bc_loss", "bc_weight"):
                means[k] = ag.sums[k] / n_bc if n_bc else (math.nan if k == "bc_loss" else 0.0)
        row = {"updates": ag.updates, "env_steps": self.env_steps, "episode": self.episode, "agent": i, **means}
        self.recorder.row("train.csv", row)
        self.recorder.scalars("train" if len(self.agents) == 1 else f"train/robot_{i}", means, self.env_steps)
        ag.sums, ag.count = {}, 0

    def _record_episode(self, r: EpisodeResult) -> None:
        if r.gap is not None and r.gap in self.ema:
            self.ema[r.gap] = (1.0 - EMA_DECAY) * self.ema[r.gap] + EMA_DECAY * float(r.success)
        row: dict[str, Any] = {
            "episode": self.episode, "env_steps": self.env_steps, "updates": self.updates,
            "gap": "" if r.gap is None else r.gap, "return": float(np.mean(r.returns)), "length": r.length,
            "success": int(r.success), "event": r.event,
        }
        row.update(self._variant)
        if len(r.returns) > 1:
            row.update({f"return_robot_{i}": v for i, v in enumerate(r.returns)})
        row.update({f"success_ema_gap{g}": v for g, v in self.ema.items()})
        row["wall_s"] = round(self.wall_s, 3)
        self.recorder.row("episodes.csv", row)
        tb = {k: v for k, v in row.items() if k not in ("event", "gap", "wall_s") and not k.startswith("success_ema")}
        self.recorder.scalars("episode", tb, self.env_steps)
        self.recorder.scalars("success_ema", {f"gap{g}": v for g, v in self.ema.items()}, self.env_steps)

    def _eval_due(self) -> bool:
        if self.last_eval_episode == self.episode or not self.gaps:
            return False
        every = self.cfg.eval_every
        if self.episode == 0 and self.cfg.demos in ("bc", "both"):
            return True  # the cloned policy before any reinforcement learning
        # a multiple of eval_every reached since the last evaluation (several environments end several
        # episodes at once, so the count can step over it)
        crossed = every > 0 and self.episode > 0 and self.episode // every > max(self.last_eval_episode, 0) // every
        return crossed or (self.finished() and self.episode > 0)

    def _evaluate(self) -> bool:
        """Evaluate both policies on every gap; nothing is written when a stop interrupts it."""
        cfg = self.cfg
        gen_seed = (self.eval_seed + 1_000_003 * self.episode) % (2**63 - 1)
        results = evaluate_policy(self.eval_env, self._act, self.gaps,
                                  {"greedy": cfg.eval_greedy_episodes, "stochastic": cfg.eval_episodes},
                                  shared_generators(gen_seed), observer=self.observer,
                                  should_stop=lambda: self._stop)
        if results is None:
            return False
        self._write_evaluation(results)
        return True

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        """The whole run (module docstring)."""
        env_rng = self.env.np_random if isinstance(self.env, AssemblyEnv) else None
        return {
            "format": CHECKPOINT_FORMAT,
            "config": self.cfg.to_dict(),
            "counters": {"episode": self.episode, "env_steps": self.env_steps,
                         "last_eval_episode": self.last_eval_episode, "wall_s": self.wall_s,
                         "demos_pending": self.demos_pending},
            "rng": {
                "python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state(),
                "episodes": self.rng.bit_generator.state, "act": self.act_gen.get_state(),
                "env": env_rng.bit_generator.state if env_rng is not None else None,
                "envs": [e.np_random.bit_generator.state for e in self.envs[1:] if isinstance(e, AssemblyEnv)],
                "bc": self.bc_rng.bit_generator.state,
            },
            "agents": [{"learner": a.learner.state_dict(), "buffer": a.buffer.state_dict(), "updates": a.updates,
                        "credit": a.credit, "sums": dict(a.sums), "count": a.count} for a in self.agents],
            "ema": dict(self.ema),
            "demos": self._demos_state(),
            "last_eval": self.last_eval,
            "records": self.recorder.offsets(),
        }

    def _load(self, payload: dict[str, Any]) -> None:
        c = payload["counters"]
        self.episode, self.env_steps = int(c["episode"]), int(c["env_steps"])
        self.last_eval_episode, self.wall_offset = int(c["last_eval_episode"]), float(c["wall_s"])
        self.demos_pending = bool(c.get("demos_pending", False))
        rng = payload["rng"]
        random.setstate(rng["python"])
        np.random.set_state(rng["numpy"])
        torch.set_rng_state(rng["torch"])
        self.rng.bit_generator.state = rng["episodes"]
        self.act_gen.set_state(rng["act"])
        if rng.get("env") is not None and isinstance(self.env, AssemblyEnv):
            gen = np.random.default_rng()
            gen.bit_generator.state = rng["env"]
            self.env.np_random = gen
        for e, st in zip(self.envs[1:], rng.get("envs", []), strict=False):
            if isinstance(e, AssemblyEnv):
                gen = np.random.default_rng()
                gen.bit_generator.state = st
                e.np_random = gen
        if len(payload["agents"]) != len(self.agents):
            raise ConfigError("the checkpoint has a different number of agents than the configuration")
        for ag, st in zip(self.agents, payload["agents"]):
            load_learner_state(ag.learner, st["learner"], self.out_dir / CHECKPOINT_NAME)
            ag.buffer.load_state_dict(st["buffer"])
            ag.updates, ag.credit = int(st["updates"]), float(st["credit"])
            ag.sums, ag.count = dict(st["sums"]), int(st["count"])
        self.ema = {int(g): float(v) for g, v in payload["ema"].items()}
        if rng.get("bc") is not None:
            self.bc_rng.bit_generator.state = rng["bc"]
        self._load_demos(payload.get("demos"))
        self.last_eval = payload.get("last_eval", {})
        self.recorder.truncate(payload["records"])

    def _demos_state(self) -> dict[str, np.ndarray] | None:
        """The kept demonstrations, compact (:func:`drystone.train.demos.pack_demos`)."""
        if not self.demos:
            return None
        codec = self.observer.codec
        assert isinstance(codec, GridCodec)
        return pack_demos(codec, self.demos)

    def _load_demos(self, state: dict[str, np.ndarray] | None) -> None:
        self.demos = []
        if not state:
            return
        codec = self.observer.codec
        assert isinstance(codec, GridCodec)
        self.demos = unpack_demos(codec, state)

    def save(self, path: Path | None = None) -> Path:
        """Write the checkpoint atomically (:func:`drystone.train.checkpoints.save_checkpoint`); returns
        its path (default ``out_dir/checkpoint.pt``)."""
        path = path or self.out_dir / CHECKPOINT_NAME
        save_checkpoint(path, self.state_dict())
        return path


__all__ = ["EMA_DECAY", "LOG_FILES", "RESUME_FIXED_KEYS", "RunBase", "RunResult", "Trainer"]
