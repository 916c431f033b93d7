"""The frozen training configuration and ``key=value`` overrides.

A :class:`TrainConfig` holds the environment choice, the training loop's budget and schedule, a
:class:`~drystone.agents.config.NetworkConfig` (``net``), a
:class:`~drystone.agents.config.LearnerConfig` (``learner``) and the weights of the
:class:`~drystone.tasks.rewards.ModularReward` (``reward``).  Overrides name a field of the
configuration, of ``net`` or of ``learner``, bare (``lr=3e-4``, ``channels=16``, ``episodes=200``:
names are unique across them) or dotted (``learner.lr=3e-4``); reward weights are always dotted
(``reward.success=10``, ``reward.place=-0.1``).  Values are parsed by the field's type: numbers,
``true``/``false``, ``none`` for optional fields, one of the allowed words for choices, ``lo,hi`` for
ranges.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import re
import types
import typing
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

from drystone.agents.config import LearnerConfig, NetworkConfig
from drystone.tasks.rewards import REWARD_WEIGHTS, ModularReward


class ConfigError(ValueError):
    """A bad override or configuration; the message is one line that names the fix."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs (see :mod:`drystone.train.presets` for the thesis's values).

    Attributes:
        preset: name of the preset this configuration came from (informational).
        setup: environment setup, a key of :data:`drystone.envs.SETUPS` (``quick``, ``exp5.1``, …).
        encoder: observation: a registered grid encoder (``"od"``, ``"oi"`` or one added with
            :func:`drystone.encoders.register_encoder`; CNN agents) or ``"graph"`` (GNN agent).
        algo: ``"sac"`` (thesis Alg. 8), ``"a2c"`` (Alg. 6) or ``"exit"`` (expert iteration with the
            planner, :mod:`drystone.train.exit`; centralized, or one apprentice per robot trained on
            the planner's joint plans with ``training="decentral"``).
        training: ``"central"`` (one supervisor, the Gymnasium env) or ``"decentral"`` (independent
            agents with their own networks and buffers, the PettingZoo env; thesis Fig. 18b).
        reward_sharing: decentralized reward: ``"shared"`` (every agent gets the aggregate) or
            ``"individual"`` (its own).
        shared_aggregation: how a shared reward aggregates the robots' rewards: ``"mean"`` (keeps the
            failure reward −2 the lower bound on V) or ``"sum"`` (thesis §3.2.3 wording).
        gaps: override of the layout's gap range ``(lo, hi)``, inclusive (training and evaluation).
        train_gaps: train on these gaps only ``(lo, hi)`` (inside the layout's range), evaluate on every
            gap of the layout: generalisation to gaps never trained on (the action set, which depends
            on the layout's ground types, stays the whole range's).
        train_shift: translate every training episode's task left by ``s`` cells, ``s`` drawn uniformly
            from ``0..train_shift`` (:func:`~drystone.tasks.layouts.shifted_task`; 0: never): the
            same gaps at other places on the grid, so that a policy does not tie what it learned to
            absolute positions.  Evaluation uses the unshifted tasks.  Every shifted ground must be
            one of the layout's ground types (exp 5.1/5.3: gap + shift within the layout's range).
        train_lift: also train on the same gaps with the start ground (or the other grounds) raised
            into the air by ``h`` lattice rows, ``h`` drawn uniformly from ``0, ±2, …, ±train_lift``
            (even; :func:`~drystone.tasks.layouts.lifted_task`; 0: never): bridges that descend from
            a ledge or climb onto a plateau, so that a policy trained on narrow gaps has seen the long
            descents and climbs that wider gaps need.  Evaluation uses the layout's tasks.
        max_blocks: override of the step limit.
        timeout_is_failure: the step limit is a failure (thesis code) instead of a truncation.
        episodes: training episodes (thesis "train episodes").
        total_steps: stop also after this many environment steps (actions; rounds when
            decentralized); ``None``: no step budget.
        buffer_size: replay buffer capacity in transitions (per agent).
        buffer_mib: memory bound of one replay buffer (MiB); the graph buffer's arena.
        learning_starts: transitions before the first update (default: the batch size).
        num_envs: environments that collect at once (SAC and A2C): one episode in each, in lockstep,
            the learner acting on all of them in one batch; every environment step is stored and
            followed by its ``updates_per_step`` updates as with one environment.  Checkpoints,
            evaluations and a stop request wait for the episodes in flight to end, so a resumed run
            still writes what an uninterrupted one does.  1 (default): one episode at a time.
        updates_per_step: gradient updates per environment step and agent (1 in the thesis; may be
            fractional).
        eval_every: evaluate every this many episodes (0: only at the end).
        eval_episodes: stochastic-policy episodes per gap in an evaluation.
        eval_greedy_episodes: greedy-policy episodes per gap (the greedy policy on a fixed gap is
            deterministic, so 1 is enough).
        log_every: write the mean update metrics every this many updates.
        checkpoint_every: write a checkpoint every this many episodes (and at the end).
        demos: planner demonstrations before training (issue 6, centralized grid learners only):
            ``"none"``, ``"buffer"`` (the planner's transitions seed the replay buffer), ``"bc"``
            (behaviour cloning of the actor on them) or ``"both"``.
        demo_gaps: gaps ``(lo, hi)`` to plan demonstrations for (default: the task's gap range).
        demo_budget: planner seconds per gap and seed (a gap without a plan in time is skipped), used
            when ``demo_lp`` is 0 (overriding it without ``demo_lp`` sets ``demo_lp`` to 0).
        demo_lp: LP solves per gap and seed instead of ``demo_budget`` seconds (0: seconds): the
            demonstrations then do not depend on the machine's speed or load.
        demo_seeds: planner seeds per gap (each seed one demonstration episode).
        bc_updates: behaviour-cloning gradient steps (``demos`` ``"bc"``/``"both"``).
        demo_share: with ``demos`` ``"buffer"``/``"both"``: the demonstrations stay in the replay buffer
            for the whole run and this share of every batch is drawn from them, the rest from the
            agent's own transitions ("symmetric sampling" at 0.5); 0 (default): they are ordinary
            buffer entries, drawn uniformly with the rest and overwritten in turn.
        bc_weight: after every reinforcement-learning update, one more actor step on
            ``bc_weight · (cross-entropy on a mini-batch of demonstrations)`` (0: none; needs demos):
            keeps a cloned actor near the plans while SAC's critics are still untrained.
        bc_decay: the ``bc_weight`` falls linearly to 0 over this many updates (0: it stays).
        critic_warmup: SAC: the first this many updates step the critics only (the actor and α stay, and
            so does the ``bc_weight`` step): after cloning, the critics learn the cloned policy's values
            before the actor follows them.
        exit_rollouts: expert iteration: apprentice episodes per iteration.
        exit_updates: expert iteration: gradient steps per iteration.
        exit_label_budget: expert iteration: planner seconds per labelled state, used when
            ``exit_label_lp`` is 0 (overriding it, or ``exit_seed_budget``, without an LP budget sets
            both LP budgets to 0).
        exit_seed_budget: expert iteration: planner seconds for the empty task of each gap (the first
            labels, ``exit_seed_plans``).
        exit_label_lp: expert iteration: LP solves per labelled state instead of ``exit_label_budget``
            seconds (0: seconds): the labels, and so the whole run, then do not depend on the
            machine's speed or load, only on its floating point.
        exit_seed_lp: expert iteration: with ``exit_label_lp``, LP solves for the empty task of every
            gap (the larger of the two is used), as ``exit_seed_budget``.
        exit_label_algo: expert iteration: the planner's search (a registered name, e.g. ``portfolio``).
        exit_dataset: expert iteration: most labelled states kept (the oldest are dropped).
        exit_value_coef: expert iteration: weight of the value loss.
        exit_seed_plans: expert iteration: label the empty task of every gap before the first iteration.
        exit_jobs: expert iteration: worker processes that plan the labels in parallel (1: plan in
            the training process; 2 uses both cores of a 2-core machine); the labels are the same (a
            script needs the ``if __name__ == "__main__":`` guard: the workers are spawned).
        exit_explore: expert iteration: in the apprentice's rollouts, each action is with this
            probability a uniformly drawn legal one instead of a draw from the policy (DAgger-style: the
            planner then labels states off the apprentice's own path too; 0: the policy alone).
        exit_average: expert iteration: weight averaging, the decay ``d`` in ``[0, 1)`` of an
            exponential moving average of the apprentice's weights (0: none; e.g. 0.999, about the last
            1 000 updates): the average is what is evaluated, saved for ``drystone eval`` and used as the
            planner's guide, while the rollouts still play the trained networks (training runs as
            without it); each evaluation also plays the trained networks greedily (policy
            ``live-greedy`` in eval.csv).
        seed: seed of everything (network initialisation, episodes, actions, sampling).
        threads: torch intra-op threads.
        device: ``"auto"`` (CUDA when available, else CPU), ``"cpu"``, ``"cuda"`` or ``"cuda:N"``
            (replay buffers, acting's sampling and the environments stay on the CPU).
        net: network sizes.
        learner: algorithm hyper-parameters.
        reward: the environment's reward weights (default thesis Table 8; ``reward.NAME=VALUE``); it
            replaces the setup's reward function, as ``encoder`` and ``timeout_is_failure`` replace the
            setup's choices.
    """

    preset: str = "custom"
    setup: str = "quick"
    encoder: str = "oi"
    algo: Literal["sac", "a2c", "exit"] = "sac"
    training: Literal["central", "decentral"] = "central"
    reward_sharing: Literal["shared", "individual"] = "shared"
    shared_aggregation: Literal["mean", "sum"] = "mean"
    gaps: tuple[int, int] | None = None
    train_gaps: tuple[int, int] | None = None
    train_shift: int = 0
    train_lift: int = 0
    max_blocks: int | None = None
    timeout_is_failure: bool = False
    episodes: int = 1000
    total_steps: int | None = None
    buffer_size: int = 5000
    buffer_mib: float = 1024.0
    learning_starts: int | None = None
    num_envs: int = 1
    updates_per_step: float = 1.0
    eval_every: int = 500
    eval_episodes: int = 10
    eval_greedy_episodes: int = 1
    log_every: int = 100
    checkpoint_every: int = 500
    demos: Literal["none", "buffer", "bc", "both"] = "none"
    demo_gaps: tuple[int, int] | None = None
    demo_budget: float = 10.0
    demo_lp: int = 0
    demo_seeds: int = 1
    bc_updates: int = 500
    demo_share: float = 0.0
    bc_weight: float = 0.0
    bc_decay: int = 0
    critic_warmup: int = 0
    exit_rollouts: int = 8
    exit_updates: int = 100
    exit_label_budget: float = 2.0
    exit_seed_budget: float = 60.0
    exit_label_lp: int = 0
    exit_seed_lp: int = 0
    exit_label_algo: str = "portfolio"
    exit_dataset: int = 20_000
    exit_value_coef: float = 0.5
    exit_seed_plans: bool = True
    exit_jobs: int = 1
    exit_explore: float = 0.0
    exit_average: float = 0.0
    seed: int = 0
    threads: int = 2
    device: str = "auto"
    net: NetworkConfig = field(default_factory=NetworkConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    reward: ModularReward = field(default_factory=ModularReward)

    def __post_init__(self) -> None:
        from drystone.encoders.registry import ENCODERS
        from drystone.envs.registration import SETUPS

        if self.setup not in SETUPS:
            raise ConfigError(f"unknown setup {self.setup!r}; known: {', '.join(SETUPS)}")
        if self.encoder not in ENCODERS and self.encoder != "graph":
            known = ["od", "oi", "graph", *(n for n in ENCODERS if n not in ("od", "oi"))]
            raise ConfigError(f"encoder must be one of {', '.join(known)}; got {self.encoder!r} "
                              "(drystone.encoders.register_encoder adds a grid encoder)")
        for name, options in (("algo", ("sac", "a2c", "exit")),
                              ("training", ("central", "decentral")), ("reward_sharing", ("shared", "individual")),
                              ("shared_aggregation", ("mean", "sum")), ("demos", ("none", "buffer", "bc", "both"))):
            if getattr(self, name) not in options:
                raise ConfigError(f"{name} must be one of {', '.join(options)}; got {getattr(self, name)!r}")
        if self.encoder == "graph" and self.algo == "a2c":
            raise ConfigError("the graph encoder works with algo=sac or algo=exit only")
        if self.num_envs < 1:
            raise ConfigError(f"num_envs must be >= 1, got {self.num_envs}")
        if self.algo == "exit":
            if self.num_envs != 1:
                raise ConfigError("num_envs is for algo=sac and algo=a2c; expert iteration plays exit_rollouts "
                                  "episodes per iteration and plans their labels in exit_jobs processes")
            if self.demos != "none":
                raise ConfigError("algo=exit labels its own states with the planner: set demos=none")
            for name in ("exit_rollouts", "exit_dataset", "exit_jobs"):
                if getattr(self, name) < 1:
                    raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
            if self.exit_updates < 0:
                raise ConfigError(f"exit_updates must be >= 0, got {self.exit_updates}")
            for name in ("exit_label_lp", "exit_seed_lp"):
                if getattr(self, name) < 0:
                    raise ConfigError(f"{name} must be >= 0 LP solves (0: the seconds budget), got {getattr(self, name)}")
            if self.exit_seed_lp and not self.exit_label_lp:
                raise ConfigError("exit_seed_lp needs exit_label_lp (LP budgets replace the seconds budgets together)")
            for name in ("exit_label_budget", "exit_seed_budget"):
                v = getattr(self, name)
                if not (v > 0 and math.isfinite(v)):
                    raise ConfigError(f"{name} must be a positive number of seconds, got {v}")
            if not (self.exit_value_coef >= 0 and math.isfinite(self.exit_value_coef)):
                raise ConfigError(f"exit_value_coef must be >= 0, got {self.exit_value_coef}")
            if not 0.0 <= self.exit_explore <= 1.0:  # (NaN fails both comparisons)
                raise ConfigError(f"exit_explore must be a probability in [0, 1], got {self.exit_explore}")
            if not 0.0 <= self.exit_average < 1.0:
                raise ConfigError(f"exit_average must be a decay in [0, 1) (0: no weight averaging, e.g. 0.999), "
                                  f"got {self.exit_average}")
            from drystone.plan.registry import SEARCHES

            if self.exit_label_algo not in SEARCHES:
                raise ConfigError(f"exit_label_algo must be a registered search ({', '.join(SEARCHES)}); "
                                  f"got {self.exit_label_algo!r}")
        for name in ("episodes", "buffer_size", "eval_greedy_episodes", "log_every", "checkpoint_every", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("eval_every", "eval_episodes"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not (self.device in ("auto", "cpu", "cuda") or (self.device.startswith("cuda:")
                                                             and self.device[5:].isdigit())):
            raise ConfigError(f"device must be auto, cpu, cuda or cuda:N, got {self.device!r}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")
        for section in (self.learner, self.net):
            for f in fields(section):
                v = getattr(section, f.name)
                if isinstance(v, float) and not math.isfinite(v):
                    raise ConfigError(f"{f.name} must be a finite number, got {v}")
        for name in ("lr", "lr_alpha", "tau", "policy_lr_ratio"):
            if not getattr(self.learner, name) > 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self.learner, name)}")
        if not 0.0 <= self.learner.gamma <= 1.0:
            raise ConfigError(f"gamma must be in [0, 1], got {self.learner.gamma}")
        if self.learner.batch_size < 1:
            raise ConfigError(f"batch_size must be >= 1, got {self.learner.batch_size}")
        if self.train_shift < 0:
            raise ConfigError(f"train_shift must be >= 0 (cells), got {self.train_shift}")
        if self.train_lift < 0 or self.train_lift % 2:
            raise ConfigError(f"train_lift must be an even number of rows >= 0 (the grounds keep their places), "
                              f"got {self.train_lift}")
        if self.updates_per_step < 0:
            raise ConfigError(f"updates_per_step must be >= 0, got {self.updates_per_step}")
        for name in ("gaps", "demo_gaps", "train_gaps"):
            g = getattr(self, name)
            if g is not None and (len(g) != 2 or not 1 <= g[0] <= g[1]):
                raise ConfigError(f"{name} must be lo,hi with 1 <= lo <= hi, got {g}")
        if not isinstance(self.reward, ModularReward):
            raise ConfigError(f"reward must be a ModularReward (set its weights with reward.NAME=VALUE), "
                              f"got {type(self.reward).__name__}")
        for name in REWARD_WEIGHTS:
            if not math.isfinite(getattr(self.reward, name)):
                raise ConfigError(f"reward.{name} must be a finite number, got {getattr(self.reward, name)}")
        if self.demo_share and self.demos == "none":
            raise ConfigError("demo_share draws batches from demonstrations in the buffer: use demos=buffer or both")
        if self.demos != "none":
            if self.training != "central" or self.encoder == "graph":
                raise ConfigError("demos need a centralized learner with a grid encoder (training=central, "
                                  "encoder=od, oi or another registered grid encoder, not graph)")
            if not 0.0 <= self.demo_share < 1.0:
                raise ConfigError(f"demo_share must be in [0, 1), got {self.demo_share}")
            if self.demo_share > 0 and self.demos == "bc":
                raise ConfigError("demo_share draws batches from demonstrations in the buffer: use demos=buffer or both")
            if self.demo_budget <= 0 or self.demo_seeds < 1 or self.bc_updates < 0 or self.bc_weight < 0:
                raise ConfigError("demo_budget must be > 0, demo_seeds >= 1, bc_updates >= 0 and bc_weight >= 0")
            if self.demo_lp < 0:
                raise ConfigError(f"demo_lp must be >= 0 LP solves (0: the demo_budget seconds), got {self.demo_lp}")
        elif self.bc_weight != 0:
            raise ConfigError("bc_weight needs demonstrations (demos=buffer, bc or both)")
        if self.bc_decay < 0 or self.critic_warmup < 0:
            raise ConfigError(f"bc_decay and critic_warmup must be >= 0, got {self.bc_decay} and {self.critic_warmup}")
        if self.critic_warmup and self.algo != "sac":
            raise ConfigError("critic_warmup is for algo=sac (its critics are fitted before the actor moves)")

    def torch_device(self) -> str:
        """The device to train on (``"auto"`` resolved)."""
        import torch

        if self.device == "auto":
            return "cuda" if torch.cuda.is_available() else "cpu"
        if self.device.startswith("cuda") and not torch.cuda.is_available():
            raise ConfigError(f"device={self.device} but this torch has no usable CUDA device (the CPU wheel, or no "
                              "GPU); use device=cpu or device=auto")
        return self.device

    @property
    def warmup(self) -> int:
        """Transitions an agent's buffer must hold before its first update."""
        return max(self.learner.batch_size, self.learning_starts or 0)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (nested for ``net``, ``learner`` and ``reward``)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict` (unknown keys are an error; a dict without ``reward``, as
        written before reward weights were settable, gets Table 8's weights)."""
        d = dict(d)
        net = _build(NetworkConfig, d.pop("net", {}), "net.")
        learner = _build(LearnerConfig, d.pop("learner", {}), "learner.")
        reward = _build(ModularReward, d.pop("reward", {}), "reward.")
        for name in ("gaps", "demo_gaps", "train_gaps"):
            if d.get(name) is not None:
                d[name] = tuple(d[name])
        cfg: TrainConfig = _build(cls, d, "")
        return replace(cfg, net=net, learner=learner, reward=reward)

    def with_overrides(self, overrides: typing.Iterable[str]) -> TrainConfig:
        """A copy with ``key=value`` overrides applied (module docstring).

        Raises:
            ConfigError: malformed item, unknown key or a value that does not parse.
        """
        cfg = self
        pairs: list[tuple[str, str]] = []
        for item in overrides:
            key, sep, value = item.partition("=")
            key = key.strip()
            if not sep or not key:
                raise ConfigError(f"override {item!r} is not key=value")
            pairs.append((key, value.strip()))
        keys = {key for key, _ in pairs}
        for key, value in pairs:
            if key == "exit_label_lp" and value.isdigit() and int(value) == 0 and "exit_seed_lp" not in keys:
                cfg = replace(cfg, exit_seed_lp=0)  # back to seconds: both LP budgets go together
            cfg = _set(cfg, key, value)
        for seconds, lp in _BUDGET_SWITCHES:
            if keys & seconds and not keys & lp:
                # a seconds budget asked for without an LP budget: plan by seconds (the LP budgets of a
                # preset would otherwise silently win over it)
                cfg = replace(cfg, **{name: 0 for name in lp})
        return cfg


def _build(cls: type[Any], d: dict[str, Any], prefix: str) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ConfigError(f"unknown key {prefix}{unknown[0]!r} in the saved configuration")
    try:
        return cls(**d)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


_BUDGET_SWITCHES: tuple[tuple[set[str], set[str]], ...] = (
    ({"exit_label_budget", "exit_seed_budget"}, {"exit_label_lp", "exit_seed_lp"}),
    ({"demo_budget"}, {"demo_lp"}),
)
"""Overriding a seconds budget and none of its LP budgets sets those to 0, so the planner (expert
iteration's labels, the demonstrations) works by seconds (``TrainConfig.with_overrides``)."""

_SECTIONS: dict[str, type[Any]] = {"net": NetworkConfig, "learner": LearnerConfig, "reward": ModularReward}
_DOTTED_ONLY = ("reward",)
"""Sections whose keys must be written with their prefix (``reward.success``, never ``success``)."""


def known_keys() -> dict[str, str]:
    """Every override key and its section (``""``, ``"net"``, ``"learner"`` or ``"reward"``; the
    keys of ``"reward"`` are written with their prefix only: ``reward.success``)."""
    out = {f.name: "" for f in fields(TrainConfig) if f.name not in _SECTIONS}
    for section, cls in _SECTIONS.items():
        for f in fields(cls):
            if f.name in out:  # pragma: no cover - guarded by a test
                raise RuntimeError(f"override key {f.name!r} is ambiguous")
            out[f.name] = section
    return out


def _attribute_docs(cls: type[Any]) -> dict[str, str]:
    """``{field: description}`` from the ``Attributes:`` section of ``cls``'s docstring (Google style:
    ``name: text`` lines, continuation lines indented deeper; ``a, b: text`` describes both)."""
    doc = inspect.getdoc(cls) or ""
    out: dict[str, str] = {}
    if "Attributes:" not in doc:
        return out
    names: list[str] = []
    for line in doc.split("Attributes:", 1)[1].splitlines():
        if not line.strip():
            continue
        if not line.startswith(" "):  # the next section
            break
        head = re.match(r"^    ([A-Za-z_][\w, ]*):\s*(.*)$", line)
        if head:
            names = [n.strip() for n in head.group(1).split(",")]
            for n in names:
                out[n] = head.group(2).strip()
        elif names:
            for n in names:
                out[n] += " " + line.strip()
    return out


def describe_key(key: str) -> str:
    """One line that says what override key ``key`` (``name`` or ``section.name``) means, from the
    configuration classes' docstrings (empty when a field is undocumented)."""
    section, _, name = key.rpartition(".")
    cls = _SECTIONS.get(section, TrainConfig)
    text = _attribute_docs(cls).get(name, "")
    text = re.sub(r":\w+:`~?([^`]+)`", r"\1", text)  # :func:`drystone.x` -> drystone.x
    return text.replace("``", "")


def _set(cfg: TrainConfig, key: str, value: str) -> TrainConfig:
    keys = known_keys()
    section, _, name = key.rpartition(".")
    if section and section not in _SECTIONS:
        raise ConfigError(f"unknown section {section!r} in {key!r}; use net.KEY, learner.KEY, reward.NAME "
                          "or a bare KEY")
    if section == "reward" and name not in REWARD_WEIGHTS:
        raise ConfigError(f"unknown reward weight {name!r} in {key!r}; known: {', '.join(REWARD_WEIGHTS)}")
    if not section and keys.get(name) in _DOTTED_ONLY:
        raise ConfigError(f"{key!r} is a reward weight: write {keys[name]}.{key}={value}")
    if name not in keys or (section and keys[name] != section):
        candidates = [k for k, s in keys.items() if s not in _DOTTED_ONLY] + [f"{s}.{k}" for k, s in keys.items() if s]
        close = difflib.get_close_matches(key, candidates, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else "; see `drystone train --list-keys`"
        raise ConfigError(f"unknown key {key!r}{hint}")
    section = keys[name]
    target = getattr(cfg, section) if section else cfg
    hints = typing.get_type_hints(type(target))
    parsed = parse_value(value, hints[name], key)
    try:
        if section:
            inner: dict[str, Any] = {name: parsed}
            outer: dict[str, Any] = {section: replace(target, **inner)}
            return replace(cfg, **outer)
        changes: dict[str, Any] = {name: parsed}
        return replace(cfg, **changes)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key}={value}: {exc}") from exc


def parse_value(text: str, tp: Any, key: str = "value") -> Any:
    """``text`` parsed as type ``tp`` (int, float, bool, str, ``Literal``, ``X | None``, tuples).

    Raises:
        ConfigError: ``text`` is not a ``tp``.
    """
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if text.lower() in ("none", "null", "") and type(None) in args:
            return None
        if len(inner) == 1:
            return parse_value(text, inner[0], key)
        raise ConfigError(f"{key}: cannot parse {text!r}")  # pragma: no cover
    if origin is Literal:
        if text not in args:
            raise ConfigError(f"{key} must be one of {', '.join(map(str, args))}; got {text!r}")
        return text
    if origin is tuple:
        parts = [p for p in text.replace(" ", "").split(",") if p]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(parse_value(p, args[0], key) for p in parts)
        if len(parts) != len(args):
            raise ConfigError(f"{key} needs {len(args)} comma-separated values, got {text!r}")
        return tuple(parse_value(p, a, key) for p, a in zip(parts, args))
    if tp is bool:
        low = text.lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"{key} must be true or false, got {text!r}")
    if tp is int:
        try:
            return int(text)
        except ValueError:
            try:
                f = float(text)
            except ValueError:
                raise ConfigError(f"{key} must be an integer, got {text!r}") from None
            if not f.is_integer():
                raise ConfigError(f"{key} must be an integer, got {text!r}") from None
            return int(f)
    if tp is float:
        try:
            return float(text)
        except ValueError:
            raise ConfigError(f"{key} must be a number, got {text!r}") from None
    if tp is str:
        return text
    raise ConfigError(f"{key}: unsupported type {tp!r}")  # pragma: no cover


__all__ = ["ConfigError", "TrainConfig", "known_keys", "parse_value"]
