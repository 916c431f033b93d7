"""Expert iteration: the planner teaches a policy, on the states the policy itself visits.

The loop (Anthony et al. 2017; DAgger, Ross et al. 2011, with the exact-model planner of
:mod:`drystone.plan` as the expert), one *iteration* at a time:

1. **Roll out the apprentice**: ``exit_rollouts`` episodes of the current policy, *sampled* (its
   stochastic policy, so that it visits the states its own mistakes lead to), on gaps drawn uniformly
   from the task's range (or ``train_gaps``).  Before the first iteration (``exit_seed_plans``) the empty task of every
   training gap is labelled, so the first policy is a clone of the planner's solutions.
2. **Label every visited state with the planner**: the planner searches *from that state* — blocks
   and holds included, with the robot whose turn it is, within the steps left to the episode — for
   ``exit_label_budget`` seconds (``exit_label_algo``, the portfolio by default).  The policy target of
   the state is the first action of the plan it finds; its value target is 1.  Every state along that
   plan gets the rest of the plan as its label too (free labels); a state from which no plan is found
   gets value target 0 and no policy target.  Labels are cached by the state's transposition key (the
   blocks as a set, the holds, the robot to act and, in "last block" mode, the last block), so no state
   is planned twice and the targets of a state never change.
3. **Aggregate and fit**: every labelled state joins one dataset (the DAgger aggregate, at most
   ``exit_dataset`` states, oldest dropped); ``exit_updates`` gradient steps of the apprentice's loss
   (:mod:`drystone.agents.exit`: cross-entropy to the planner's action + ``exit_value_coef`` · binary
   cross-entropy of the value) on mini-batches of ``learner.batch_size`` drawn uniformly from it.

**Weight averaging** (``exit_average = d > 0``): the apprentice keeps an exponential moving average of
its weights (:mod:`drystone.agents.exit`); the average is evaluated, saved for ``drystone eval`` and
guides the planner, the rollouts play the trained networks, so the course of training is the same as
without it.  Each evaluation then also plays the trained networks greedily (``live-greedy``).

**Decentralized** (``training=decentral``, the PettingZoo game; centralized training, decentralized
execution): one apprentice per robot, each acting on its own observation (the shared grid, its own
mask) at the same time as the others.  The planner labels a round's state as the centralized game
would — the robot whose turn it is (:func:`drystone.game.next_robot`: one holding nothing, else the
one holding the oldest block) makes the plan's first move and every other robot's target is *stay* —
so each robot learns from the planner's joint plans when to act and what to place.  Every robot has
its own dataset (the same states, its own observation and target) and its own networks.

``episodes`` counts the apprentice's rollouts (so ``episodes / exit_rollouts`` iterations); evaluations
(greedy and stochastic, every gap, :func:`drystone.train.evaluation.evaluate_policy`) run every
``eval_every`` episodes, on an environment of their own.  The checkpoint holds the networks, the
optimiser, the dataset, the label cache and every generator: a resumed run continues exactly.  Logs:
``episodes.csv`` (one row per rollout), ``train.csv`` (one row per iteration: the fit's mean losses,
the labelling's planner calls, seconds and LP solves), ``eval.csv`` as for every learner.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import random
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from drystone.agents import build_learner
from drystone.agents.codecs import GraphArrays, GraphCodec, GridCodec, GridObservation
from drystone.agents.common import Learner
from drystone.agents.exit import ExItBatch, ExpertIteration
from drystone.envs.central import AssemblyEnv
from drystone.envs.parallel import AssemblyParallelEnv
from drystone.game import BuildState, apply, next_robot
from drystone.plan.planner import move_action, plan_moves, time_limit
from drystone.plan.search import Move
from drystone.sim.atomic import write_atomic
from drystone.sim.episode import Action
from drystone.train.checkpoints import CHECKPOINT_FORMAT, CHECKPOINT_NAME, load_learner_state, save_checkpoint
from drystone.train.config import ConfigError, TrainConfig
from drystone.train.environments import Observation, Observer, TrainingTasks, eval_gaps, make_env
from drystone.train.evaluation import evaluate_policy, shared_generators
from drystone.train.records import RunRecorder
from drystone.train.rollout import learner_act
from drystone.train.trainer import EMA_DECAY, RunBase, RunResult

StateKey = tuple[object, ...]

LIVE_POLICY = "live-greedy"
"""The evaluation policy name of the trained networks played greedily, next to ``greedy`` and
``stochastic`` (the averaged networks) when the run averages its weights (``exit_average``)."""


@dataclass(frozen=True)
class Label:
    """The planner's verdict on one state.

    Attributes:
        action: the flat environment action the plan takes first (``None``: no plan found).
        value: 1.0 when the planner completed the bridge from the state, else 0.0.
    """

    action: int | None
    value: float


_GROUND_KEYS: dict[int, tuple[object, tuple[object, ...]]] = {}


def _ground_key(task: Any) -> tuple[object, ...]:
    """The task's grounds and obstacles as cells (cached per task object)."""
    got = _GROUND_KEYS.get(id(task))
    if got is None or got[0] is not task:
        s = task.structure
        key = (tuple(tuple(sorted(map(tuple, g.cells.tolist()))) for g in s.grounds),
               tuple(sorted(map(tuple, s.obstacles.tolist()))))
        if len(_GROUND_KEYS) > 10_000:
            _GROUND_KEYS.clear()
        got = (task, key)
        _GROUND_KEYS[id(task)] = got
    return got[1]


def state_key(state: BuildState, mode: str) -> StateKey:
    """Transposition key of a state of a task: the grounds, the blocks as a set, what each robot
    holds, the robot to act and, in "last block" mode, the last block."""
    s = state.structure
    grounds = _ground_key(state.task)
    blocks = [(b.shape.name, b.offset) for b in s.blocks]
    holds = tuple(blocks[h] if h >= 0 else None for h in s.holds)
    last = blocks[-1] if (mode == "last" and blocks) else None
    return (grounds, state.task.start_ground, frozenset(blocks), holds, state.robot, last)


def _ignore_interrupts() -> None:
    """Worker processes leave Ctrl-C to the trainer (which stops at the next state boundary)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class PlannerLabels:
    """Labels states with the planner (step 2 of the module docstring), cached by :func:`state_key`.

    Args:
        env: the environment whose states are labelled (its action set, block types, support mode,
            step limit and solver): centralized, or the decentralized game (per-robot action set:
            a label is the acting robot's action; the states given must name the robot to act).
        budget: planner seconds per planned state.
        algorithm: the planner's search (:data:`drystone.plan.registry.SEARCHES`).
        seed: the planner's seed.
        jobs: worker processes (:meth:`prefetch`).
        lp_budget: LP solves per planned state instead of ``budget`` seconds (``None``: seconds): the
            labels then do not depend on the machine's speed or load (:func:`drystone.plan.plan`).
    """

    def __init__(self, env: AssemblyEnv | AssemblyParallelEnv, budget: float, algorithm: str, seed: int,
                 jobs: int = 1, lp_budget: int | None = None) -> None:
        self.env = env
        self.budget = budget
        self.lp_budget = lp_budget
        self.algorithm = algorithm
        self.seed = seed
        self.jobs = jobs
        self.cache: dict[StateKey, Label] = {}
        self.planned = 0
        self.solved = 0
        self.seconds = 0.0
        self.lp_solves = 0
        self._ready: dict[tuple[StateKey, tuple[float, int | None]], tuple[tuple[Move, ...] | None, int, float]] = {}
        self._pool: ProcessPoolExecutor | None = None
        self.prefetched = 0
        """States planned by the worker processes (diagnostics; not saved)."""

    def _plan_args(self, state: BuildState) -> tuple[Any, ...]:
        cfg = self.env.config
        return (state.structure, cfg.block_shapes, cfg.mode, state.task.start_ground,
                time_limit(self.budget, self.lp_budget), self.seed,
                self.algorithm, max(cfg.max_blocks - state.steps, 0), state.robot, self.lp_budget)

    def _budget(self) -> tuple[float, int | None]:
        """What a plan was made with (prefetched plans are looked up by state and budget)."""
        return (self.budget, self.lp_budget)

    def prefetch(self, states: list[BuildState], stop: Callable[[], bool] = lambda: False,
                 tick: Callable[[], None] = lambda: None) -> None:
        """Plan the not yet labelled ``states`` in ``jobs`` worker processes (nothing when ``jobs`` is
        1); :meth:`label` then takes their plans instead of planning.  A state's plan depends only on
        the state, the budget, the seed and the search, so the labels are those of ``jobs=1`` (while
        the searches end within their budget); states that an earlier plan labels for free are planned
        for nothing.  Returns early when ``stop()`` turns true (what is done is kept); ``tick()`` after
        every planned state."""
        if self.jobs <= 1:
            return
        mode = self.env.config.mode
        todo: dict[tuple[StateKey, tuple[float, int | None]], BuildState] = {}
        for st in states:
            k = (state_key(st, mode), self._budget())
            if k[0] not in self.cache and k not in self._ready and k not in todo:
                todo[k] = st
        if len(todo) < 2:
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.jobs, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_ignore_interrupts)
        futures = {self._pool.submit(plan_moves, *self._plan_args(st)): k for k, st in todo.items()}
        pending = set(futures)
        while pending and not stop():
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for f in done:
                self._ready[futures[f]] = f.result()
                self.prefetched += 1
                tick()
        for f in pending:
            f.cancel()

    def close(self) -> None:
        """Shut the worker processes down (a later :meth:`prefetch` starts new ones)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def label(self, state: BuildState) -> Label:
        """The label of ``state`` (planned on first use; the states of the plan are labelled too)."""
        cfg = self.env.config
        key = state_key(state, cfg.mode)
        got = self.cache.get(key)
        if got is not None:
            return got
        left = cfg.max_blocks - state.steps
        ready = self._ready.pop((key, self._budget()), None)
        moves, lp, secs = ready if ready is not None else plan_moves(*self._plan_args(state))
        self.planned += 1
        self.seconds += secs
        self.lp_solves += lp
        if moves is None or left <= 0:
            self.cache[key] = Label(None, 0.0)
            return self.cache[key]
        self.solved += 1
        aset, shapes = self.env.action_set, cfg.block_shapes
        st = state
        for move in moves:
            k = state_key(st, cfg.mode)
            self.cache.setdefault(k, Label(move_action(aset, st.structure, move), 1.0))
            t = apply(st.structure, Action.place(move.robot, shapes[move.shape], move.offset),
                      lambda s: s.is_stable(self.env.solver))
            st = BuildState(t.structure, st.task, (st.robot + 1) % cfg.n_robots, st.steps + 1)
        return self.cache[key]

    def state_dict(self) -> dict[str, Any]:
        """The cache (as a list of pairs) and the counters."""
        return {"cache": [(k, (v.action, v.value)) for k, v in self.cache.items()], "planned": self.planned,
                "solved": self.solved, "seconds": self.seconds, "lp_solves": self.lp_solves}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.cache = {k: Label(a, float(v)) for k, (a, v) in state["cache"]}
        self.planned, self.solved = int(state["planned"]), int(state["solved"])
        self.seconds, self.lp_solves = float(state["seconds"]), int(state["lp_solves"])


class LabelledStates:
    """The aggregated dataset of labelled states (step 3), a ring of at most ``capacity`` states.

    Grid observations are stored compressed (:meth:`GridCodec.compress`, bit-packed masks), graph
    observations as they are.
    """

    def __init__(self, codec: GridCodec | GraphCodec, capacity: int) -> None:
        self.codec = codec
        self.capacity = capacity
        self.keys: list[StateKey] = []
        self.index: dict[StateKey, int] = {}
        self.obs: list[Any] = []
        self.target = np.full(capacity, -1, dtype=np.int64)
        self.value = np.zeros(capacity, dtype=np.float32)
        self.next = 0

    def __len__(self) -> int:
        return len(self.keys)

    def __contains__(self, key: StateKey) -> bool:
        return key in self.index

    def add(self, key: StateKey, obs: Observation, target: int, value: float) -> None:
        """Add a labelled state (``target``: its position among the legal actions, -1 for none)."""
        if key in self.index:
            return
        if isinstance(self.codec, GridCodec):
            assert isinstance(obs, GridObservation)
            item: Any = (self.codec.compress(obs.x), self.codec.pack_mask(obs.mask))
        else:
            item = obs
        if len(self.keys) < self.capacity:
            i = len(self.keys)
            self.keys.append(key)
            self.obs.append(item)
        else:
            i = self.next
            del self.index[self.keys[i]]
            self.keys[i], self.obs[i] = key, item
            self.next = (self.next + 1) % self.capacity
        self.index[key] = i
        self.target[i], self.value[i] = target, value

    def batch(self, idx: np.ndarray) -> ExItBatch:
        """The states ``idx`` as an :class:`ExItBatch`."""
        target = torch.as_tensor(self.target[idx])
        value = torch.as_tensor(self.value[idx])
        if isinstance(self.codec, GridCodec):
            x = np.stack([self.obs[i][0] for i in idx])
            packed = np.stack([self.obs[i][1] for i in idx])
            actions, mask = self.codec.candidates_packed(packed)
            from drystone.agents.codecs import Observations

            return ExItBatch(Observations(self.codec.decompress(x), mask, actions), target, value)
        return ExItBatch(self.codec.collate([self.obs[i] for i in idx]), target, value)

    def state_dict(self) -> dict[str, Any]:
        """Everything, compact."""
        n = len(self.keys)
        out: dict[str, Any] = {"keys": list(self.keys), "next": self.next, "target": self.target[:n].copy(),
                               "value": self.value[:n].copy()}
        if isinstance(self.codec, GridCodec):
            out["x"] = np.stack([o[0] for o in self.obs]) if n else None
            out["mask"] = np.stack([o[1] for o in self.obs]) if n else None
        else:
            out["graphs"] = list(self.obs)
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.keys = list(state["keys"])
        n = len(self.keys)
        self.index = {k: i for i, k in enumerate(self.keys)}
        self.next = int(state["next"])
        self.target[:n], self.value[:n] = state["target"], state["value"]
        if isinstance(self.codec, GridCodec):
            self.obs = [(state["x"][i], state["mask"][i]) for i in range(n)]
        else:
            self.obs = list(state["graphs"])


def target_position(obs: Observation, action: int) -> int:
    """The learner action (position among the legal actions of ``obs``) of environment action
    ``action``, or -1 when ``action`` is not legal there."""
    if isinstance(obs, GraphArrays):
        hits = np.flatnonzero(np.asarray(obs.action_index) == action)
        return int(hits[0]) if len(hits) else -1
    mask = np.asarray(obs.mask, dtype=bool)
    return int(mask[:action].sum()) if mask[action] else -1


class ExItTrainer(RunBase):
    """An expert-iteration run writing into ``out_dir`` (module docstring); the same interface as
    :class:`drystone.train.trainer.Trainer` (``run``, ``request_stop``, ``resume``, ``save``).

    Raises:
        ConfigError: ``out_dir`` already holds a run (and neither ``resume`` nor ``overwrite``), or the
            configuration is not a centralized expert-iteration run.
    """

    @staticmethod
    def _seed_of(seq: np.random.SeedSequence) -> int:
        return int(seq.generate_state(1)[0])

    def __init__(self, cfg: TrainConfig, out_dir: Path | str, tensorboard: bool = True,
                 resume: dict[str, Any] | None = None, overwrite: bool = False) -> None:
        if cfg.algo != "exit":
            raise ConfigError("ExItTrainer runs algo=exit")
        existing, (_, episode_seed, act_seed, batch_seed, eval_seed) = self._start(cfg, out_dir, resume, overwrite)
        env = make_env(cfg)
        self.env = env
        self.decentral = isinstance(env, AssemblyParallelEnv)
        self.n_agents = len(env.possible_agents) if isinstance(env, AssemblyParallelEnv) else 1
        self.eval_env = make_env(cfg)
        self.observer = Observer.for_env(self.env, cfg.encoder)
        self.gaps = eval_gaps(self.env)
        if not self.gaps:
            raise ConfigError(f"expert iteration needs a layout with gaps; setup {cfg.setup!r} has none")
        self.train_gaps = self.gaps
        if cfg.train_gaps is not None:
            self.train_gaps = [g for g in self.gaps if cfg.train_gaps[0] <= g <= cfg.train_gaps[1]]
            if not self.train_gaps:
                raise ConfigError(f"train_gaps={cfg.train_gaps[0]},{cfg.train_gaps[1]} is outside the layout's "
                                  f"gaps {self.gaps[0]}..{self.gaps[-1]}")
        self.tasks = TrainingTasks(env, self.train_gaps, cfg.train_shift, cfg.train_lift)
        self.apprentices: list[ExpertIteration] = []
        for _ in range(self.n_agents):  # one per robot when decentralized
            learner = build_learner("exit", self.observer.codec, cfg.net, cfg.learner)
            assert isinstance(learner, ExpertIteration)
            learner.value_coef = cfg.exit_value_coef
            learner.set_average(cfg.exit_average)
            self.apprentices.append(learner.to(cfg.torch_device()))
        self._act = learner_act(self.observer, self.apprentices)
        self.labels = PlannerLabels(self.env, cfg.exit_label_budget, cfg.exit_label_algo, cfg.seed, cfg.exit_jobs,
                                    cfg.exit_label_lp or None)
        self.datasets = [LabelledStates(self.observer.codec, cfg.exit_dataset) for _ in range(self.n_agents)]
        self.rng = np.random.default_rng(episode_seed)
        self.batch_rng = np.random.default_rng(batch_seed)
        self.act_gen = torch.Generator().manual_seed(act_seed)
        self.eval_seed = eval_seed
        self.episode = 0
        self.env_steps = 0
        self.iteration = 0
        self.updates = 0
        self.seeded = False
        self.last_eval_episode = -1
        self.last_eval: dict[str, dict[int, float]] = {}
        self.ema = {g: 0.0 for g in self.gaps}  # per-gap success of the sampled rollouts (as Trainer's)
        self.phase = "start"
        self.wall_offset = 0.0
        self._stop = False
        self._t0 = time.perf_counter()
        purge = int(resume["counters"]["env_steps"]) if resume else (0 if existing else None)
        self.recorder = RunRecorder(self.out_dir, tensorboard=tensorboard, purge_step=purge)
        if resume is not None:
            self._load(resume)
            for learner in self.apprentices:  # a resumed run may start, change or stop weight averaging
                if learner.averaged is not None and cfg.exit_average > 0:
                    learner.average = cfg.exit_average
                elif learner.average != cfg.exit_average:
                    learner.set_average(cfg.exit_average)
        elif existing:
            self.recorder.truncate({})
        write_atomic(self.out_dir / "config.json", json.dumps(cfg.to_dict(), indent=2) + "\n")

    # ------------------------------------------------------------------ properties
    @property
    def learners(self) -> list[Learner]:
        """The apprentices (one learner; one per robot when decentralized)."""
        return list(self.apprentices)

    @property
    def learner(self) -> ExpertIteration:
        """The (first) apprentice."""
        return self.apprentices[0]

    @property
    def data(self) -> LabelledStates:
        """The (first robot's) dataset; every robot's holds the same states."""
        return self.datasets[0]

    def _env_rng(self) -> np.random.Generator:
        env = self.env
        return env._rng if isinstance(env, AssemblyParallelEnv) else env.np_random

    def _set_env_rng(self, gen: np.random.Generator) -> None:
        if isinstance(self.env, AssemblyParallelEnv):
            self.env._rng = gen
        else:
            self.env.np_random = gen

    def close(self) -> None:
        """Close the log files and the labelling's worker processes."""
        self.labels.close()
        super().close()

    def request_stop(self) -> None:
        """End the run at the next state boundary (a rollout, a planned state, a gradient step), with a
        checkpoint; the interrupted iteration's work so far is kept."""
        self._stop = True

    # ------------------------------------------------------------------ the loop
    def _run(self, callback: Callable[[Any], None] | None = None) -> RunResult:
        """The loop of :meth:`RunBase.run`: ``callback(self)`` after every rollout, planned state and fit
        (``self.phase`` says which phase runs)."""
        self.wall_offset, self._t0 = self.wall_s, time.perf_counter()
        status: Literal["finished", "interrupted"] = "finished"
        self._callback = callback
        try:
            while True:
                if self._eval_due() and not self._evaluate():
                    status = "interrupted"
                    break
                if self.finished() or self._stop:
                    status = "interrupted" if self._stop and not self.finished() else "finished"
                    break
                if not self._iterate():
                    status = "interrupted"
                    break
            path = self.save()
        finally:
            self.recorder.flush()
        return RunResult(status, self.episode, self.env_steps, self.updates, self.wall_s, path, self.last_eval)

    def _tick(self, phase: str) -> None:
        self.phase = phase
        if self._callback is not None:
            self._callback(self)

    def _turn(self, state: BuildState) -> BuildState:
        """``state`` as the planner labels it: in the decentralized game, the round's state as the
        centralized game sees it (the robot whose turn it is acts)."""
        if self.decentral:
            return BuildState(state.structure, state.task, next_robot(state.structure), state.steps)
        return state

    def _add(self, state: BuildState, seen: list[dict[str, np.ndarray]]) -> None:
        """Label ``state`` and add it to the dataset(s) (the labels of the plan's states too).

        Args:
            seen: the environment observation dict of each apprentice in ``state`` (one; one per robot
                when decentralized).
        """
        turn = self._turn(state)
        key = state_key(turn, self.env.config.mode)
        if key in self.datasets[0]:
            return
        label = self.labels.label(turn)
        stay = self.env.action_set.stay_index if self.decentral else -1
        for i, data in enumerate(self.datasets):
            obs = self.observer.observe(seen[i], state, robot=i if self.decentral else None)
            if label.action is None:
                target = -1
            else:
                target = target_position(obs, label.action if (not self.decentral or i == turn.robot) else stay)
            data.add(key, obs, target, label.value)

    def _iterate(self) -> bool:
        """One iteration; False when a stop interrupted it (its work so far is kept)."""
        cfg = self.cfg
        t0 = time.perf_counter()
        planned0, solved0, sec0, lp0 = self.labels.planned, self.labels.solved, self.labels.seconds, self.labels.lp_solves
        sums: dict[str, float] = {}
        count = 0
        if not self.seeded and cfg.exit_seed_plans:
            budget, lp_budget = self.labels.budget, self.labels.lp_budget
            self.labels.budget = max(budget, cfg.exit_seed_budget)
            if lp_budget is not None:
                self.labels.lp_budget = max(lp_budget, cfg.exit_seed_lp)
            try:
                starts = []
                for g in self.train_gaps:
                    for task in self.tasks.starts(g):
                        starts.append(BuildState(task.structure, task, -1 if self.decentral else 0, 0))
                self.labels.prefetch([self._turn(st) for st in starts], lambda: self._stop,
                                     lambda: self._tick("label"))
                for st in starts:
                    if self._stop:
                        return False
                    self._add(st, self._observe(st))
                    self._tick("label")
            finally:
                self.labels.budget, self.labels.lp_budget = budget, lp_budget
            self.seeded = True
            # the first rollouts already play the clone of the planner's solutions
            done = self._fit(sums)
            if done is None:
                return False
            count += done
        visited: list[tuple[BuildState, list[dict[str, np.ndarray]]]] = []
        n = min(cfg.exit_rollouts, cfg.episodes - self.episode)
        t_roll = time.perf_counter()
        with self._acting_live():  # (with weight averaging the trained networks play, not the average)
            for _ in range(n):
                if self._stop:
                    return False
                visited += self._rollout()
                self._tick("rollout")
        t_label = time.perf_counter()
        self.labels.prefetch([self._turn(st) for st, _ in visited], lambda: self._stop, lambda: self._tick("label"))
        for st, seen in visited:
            if self._stop:
                return False
            self._add(st, seen)
            self._tick("label")
        t_fit = time.perf_counter()
        done = self._fit(sums)
        if done is None:
            return False
        count += done
        phases = {"rollout_s": round(t_label - t_roll, 3), "label_s": round(t_fit - t_label, 3),
                  "fit_s": round(time.perf_counter() - t_fit, 3)}
        self._tick("fit")
        self.iteration += 1
        row = {"iteration": self.iteration, "episode": self.episode, "env_steps": self.env_steps,
               "updates": self.updates, "dataset": len(self.data),
               "planned": self.labels.planned - planned0, "solved": self.labels.solved - solved0,
               "plan_s": round(self.labels.seconds - sec0, 3), "plan_lp": self.labels.lp_solves - lp0,
               "iteration_s": round(time.perf_counter() - t0, 3), **phases,
               **{k: v / max(count, 1) for k, v in sums.items()}}
        self.recorder.row("train.csv", row)
        self.recorder.scalars("train", {k: float(v) for k, v in row.items()}, self.env_steps)
        if self.episode % cfg.checkpoint_every < cfg.exit_rollouts and not self.finished():
            self.save()
        return True

    def _fit(self, sums: dict[str, float]) -> int | None:
        """``exit_updates`` gradient steps on the dataset (metrics summed into ``sums``); the steps
        taken, or None when a stop interrupted the fit."""
        cfg = self.cfg
        self.phase = "fit"
        count = 0
        for _ in range(cfg.exit_updates if len(self.data) else 0):
            if self._stop:
                return None
            idx = self.batch_rng.integers(0, len(self.data), size=min(cfg.learner.batch_size, len(self.data)))
            for learner, data in zip(self.apprentices, self.datasets, strict=True):  # the same states for all
                batch = data.batch(idx).to(cfg.torch_device())
                try:
                    metrics = learner.update(batch)
                except FloatingPointError as exc:
                    raise ConfigError(str(exc)) from exc
                for k, v in metrics.items():
                    if np.isfinite(v):
                        sums[k] = sums.get(k, 0.0) + v / self.n_agents
            self.updates += 1
            count += 1
        return count

    def _observe(self, state: BuildState) -> list[dict[str, np.ndarray]]:
        """The environment observation dict(s) of ``state`` (an empty task: the decentralized env is
        reset on it, which draws nothing from its generator)."""
        if isinstance(self.env, AssemblyParallelEnv):
            obs, _ = self.env.reset(options={"task": state.task})
            return [obs[a] for a in self.env.possible_agents]
        return [self.env.observe(state)]

    def _explore(self, q: int, obs: dict[str, np.ndarray]) -> int:
        """The apprentice's action ``q`` (a position among the legal actions of ``obs``), or with
        probability ``exit_explore`` a uniformly drawn position (no draw at all when it is 0)."""
        eps = self.cfg.exit_explore
        if eps > 0.0 and self.rng.random() < eps:
            n = int(np.count_nonzero(obs["action_mask"]))
            if n > 0:
                return int(self.rng.integers(n))
        return q

    def _rollout(self) -> list[tuple[BuildState, list[dict[str, np.ndarray]]]]:
        """One episode of the sampled apprentice(s); the states they acted in, with what each saw."""
        env = self.env
        gap = int(self.rng.choice(self.train_gaps))
        seed = int(self.rng.integers(2**31 - 1))
        variant, options = self.tasks.draw(self.rng, gap)
        states: list[tuple[BuildState, list[dict[str, np.ndarray]]]] = []
        ret = 0.0
        if isinstance(env, AssemblyParallelEnv):
            agents = list(env.possible_agents)
            obs_d, infos = env.reset(seed=seed, options=options)
            while True:
                assert env.state is not None
                st = env.state
                seen = [obs_d[a] for a in agents]
                states.append((st, seen))
                os_ = [self.observer.observe(seen[i], st, robot=i) for i in range(len(agents))]
                qs = [self._explore(self._act(i, os_[i], "explore", self.act_gen), seen[i])
                      for i in range(len(agents))]
                obs_d, rewards, terms, truncs, infos = env.step(
                    {a: self.observer.env_action(os_[i], qs[i]) for i, a in enumerate(agents)})
                ret += float(np.mean([rewards[a] for a in agents]))
                self.env_steps += 1
                if any(terms.values()) or any(truncs.values()):
                    break
            info = dict(infos[agents[0]])
            info["event"] = "+".join(str(infos[a]["event"]) for a in agents)
        else:
            obs, info = env.reset(seed=seed, options=options)
            while True:
                assert env.state is not None
                states.append((env.state, [obs]))
                o = self.observer.observe(obs, env.state)
                q = self._explore(self._act(0, o, "explore", self.act_gen), obs)
                obs, r, term, trunc, info = env.step(self.observer.env_action(o, q))
                ret += float(r)
                self.env_steps += 1
                if term or trunc:
                    break
        self.episode += 1
        self.ema[gap] = (1.0 - EMA_DECAY) * self.ema[gap] + EMA_DECAY * float(info["success"])
        row = {"episode": self.episode, "env_steps": self.env_steps, "updates": self.updates, "gap": gap,
               "return": ret, "length": len(states), "success": int(info["success"]), "event": info["event"],
               **variant,
               **{f"success_ema_gap{g}": v for g, v in self.ema.items()}, "wall_s": round(self.wall_s, 3)}
        self.recorder.row("episodes.csv", row)
        return states

    def _eval_due(self) -> bool:
        if self.last_eval_episode == self.episode:
            return False
        every = self.cfg.eval_every
        return (every > 0 and self.episode > 0 and self.episode % every < self.cfg.exit_rollouts
                and self.episode // every > max(self.last_eval_episode, 0) // every) or \
            (self.finished() and self.episode > 0)

    def _evaluate(self) -> bool:
        cfg = self.cfg
        self.phase = "eval"
        gen_seed = (self.eval_seed + 1_000_003 * self.episode) % (2**63 - 1)
        results = evaluate_policy(self.eval_env, self._act, self.gaps,
                                  {"greedy": cfg.eval_greedy_episodes, "stochastic": cfg.eval_episodes},
                                  shared_generators(gen_seed), observer=self.observer,
                                  should_stop=lambda: self._stop)
        if results is None:
            return False
        if cfg.exit_average > 0 and cfg.eval_greedy_episodes > 0:
            # the trained networks too (what the rollouts play), greedily
            with self._acting_live():
                live = evaluate_policy(self.eval_env, self._act, self.gaps, {LIVE_POLICY: cfg.eval_greedy_episodes},
                                       shared_generators(gen_seed), observer=self.observer,
                                       modes={LIVE_POLICY: "greedy"}, should_stop=lambda: self._stop)
            if live is None:
                return False
            results.update(live)
        self._write_evaluation(results)
        self._tick("eval")
        return True

    @contextlib.contextmanager
    def _acting_live(self) -> Iterator[None]:
        """Every apprentice acts with its trained networks, not their average (:meth:`ExpertIteration.acting_live`)."""
        with contextlib.ExitStack() as stack:
            for learner in self.apprentices:
                stack.enter_context(learner.acting_live())
            yield

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        """The whole run: networks, optimiser, dataset, label cache, counters and generators."""
        return {
            "format": CHECKPOINT_FORMAT,
            "config": self.cfg.to_dict(),
            "counters": {"episode": self.episode, "env_steps": self.env_steps, "iteration": self.iteration,
                         "updates": self.updates, "seeded": self.seeded,
                         "last_eval_episode": self.last_eval_episode, "wall_s": self.wall_s},
            "rng": {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state(),
                    "episodes": self.rng.bit_generator.state, "batch": self.batch_rng.bit_generator.state,
                    "act": self.act_gen.get_state(), "env": self._env_rng().bit_generator.state},
            "agents": [{"learner": a.state_dict(), "updates": self.updates} for a in self.apprentices],
            "exit": {"labels": self.labels.state_dict(),
                     # one dataset (centralized, the first format) or one per robot
                     "data": ([d.state_dict() for d in self.datasets] if self.decentral
                              else self.datasets[0].state_dict())},
            "last_eval": self.last_eval,
            "ema": dict(self.ema),
            "records": self.recorder.offsets(),
        }

    def _load(self, payload: dict[str, Any]) -> None:
        c = payload["counters"]
        self.episode, self.env_steps = int(c["episode"]), int(c["env_steps"])
        self.iteration, self.updates, self.seeded = int(c["iteration"]), int(c["updates"]), bool(c["seeded"])
        self.last_eval_episode, self.wall_offset = int(c["last_eval_episode"]), float(c["wall_s"])
        rng = payload["rng"]
        random.setstate(rng["python"])
        np.random.set_state(rng["numpy"])
        torch.set_rng_state(rng["torch"])
        self.rng.bit_generator.state = rng["episodes"]
        self.batch_rng.bit_generator.state = rng["batch"]
        self.act_gen.set_state(rng["act"])
        gen = np.random.default_rng()
        gen.bit_generator.state = rng["env"]
        self._set_env_rng(gen)
        if len(payload["agents"]) != self.n_agents:
            raise ConfigError(f"the checkpoint has {len(payload['agents'])} apprentices, the configuration "
                              f"{self.n_agents}")
        for learner, st in zip(self.apprentices, payload["agents"], strict=True):
            load_learner_state(learner, st["learner"], self.out_dir / CHECKPOINT_NAME)
        self.labels.load_state_dict(payload["exit"]["labels"])
        saved = payload["exit"]["data"]
        for data, st in zip(self.datasets, saved if isinstance(saved, list) else [saved], strict=True):
            data.load_state_dict(st)
        self.last_eval = payload.get("last_eval", {})
        self.ema = {int(g): float(v) for g, v in payload.get("ema", self.ema).items()}
        self.recorder.truncate(payload["records"])

    def save(self, path: Path | None = None) -> Path:
        """Write the checkpoint atomically; returns its path (default ``out_dir/checkpoint.pt``)."""
        path = path or self.out_dir / CHECKPOINT_NAME
        save_checkpoint(path, self.state_dict())
        return path


__all__ = ["LIVE_POLICY", "ExItTrainer", "Label", "LabelledStates", "PlannerLabels", "state_key", "target_position"]
