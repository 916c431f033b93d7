"""RLlib adapter: PPO with action masking on the centralized environment, multi-agent PPO on the
PettingZoo environment (RLlib's new API stack, tested with Ray 2.61).

    python -m drystone.scale.rllib ppo --setup quick --iterations 4
    python -m drystone.scale.rllib mappo --setup quick --iterations 4 [--shared]

:class:`MaskedActorCritic` is the RLModule: a CNN (or MLP) trunk on ``obs["observation"]`` (float32
``[C, W+1, H+1]``, the environment's grid encoding), a policy head whose logits are masked by
``obs["action_mask"]`` (int8 ``[n]``) with :func:`drystone.agents.distributions.masked_logits` (illegal
actions get ``finfo.min``, so RLlib's categorical never samples them and entropies stay finite), and a
value head for PPO's GAE.  ``mappo`` wraps :class:`~drystone.envs.AssemblyParallelEnv` in RLlib's
``ParallelPettingZooEnv``; each robot has its own module (``robot_0``, ``robot_1``), or one shared module
with ``--shared``, each masked by its own robot's mask.

:func:`evaluate_algorithm` measures success per gap with the evaluation ``drystone eval`` uses
(:func:`drystone.train.evaluation.evaluate_policy`; greedy: argmax of the masked logits, one episode per
gap; stochastic: ``episodes`` samples per gap; every episode reset with ``seed=0`` on its gap), so PPO
and drystone's SAC can be compared (docs/scale.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from drystone.agents.distributions import masked_logits
from drystone.scale._ray import RayNotInstalled, ray_session, require_ray

if TYPE_CHECKING:
    from drystone.train.rollout import PolicyAct

try:  # importable without Ray (so that docs and doctests can walk the package); using it needs Ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.columns import Columns
    from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.core.rl_module.torch import TorchRLModule
    from ray.tune.registry import register_env
except ImportError:
    HAVE_RLLIB = False
else:
    HAVE_RLLIB = True

CENTRAL_ENV = "drystone-central"
"""RLlib name of the centralized environment (``env_config``: ``{"setup": NAME}``)."""
PARALLEL_ENV = "drystone-parallel"
"""RLlib name of the PettingZoo environment wrapped as an RLlib ``MultiAgentEnv``."""
SHARED_MODULE = "shared"
"""Module id of the one policy every robot uses with ``shared=True``."""


def _central_env(env_config: dict[str, Any]) -> Any:
    from drystone.envs.central import AssemblyEnv
    from drystone.envs.registration import make_config

    return AssemblyEnv(make_config(str(env_config.get("setup", "quick"))))


def _parallel_env(env_config: dict[str, Any]) -> Any:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from drystone.envs.parallel import AssemblyParallelEnv
    from drystone.envs.registration import make_config

    return ParallelPettingZooEnv(AssemblyParallelEnv(make_config(str(env_config.get("setup", "quick")))))


if HAVE_RLLIB:
    register_env(CENTRAL_ENV, _central_env)
    register_env(PARALLEL_ENV, _parallel_env)
    _Bases: tuple[type, ...] = (TorchRLModule, ValueFunctionAPI)
else:  # the class exists (for the docs) but cannot be instantiated usefully without Ray
    _Bases = (nn.Module,)


class MaskedActorCritic(*_Bases):  # type: ignore[misc]
    """Actor-critic RLModule for ``{"observation": [C, W+1, H+1], "action_mask": [n]}`` observations.

    ``model_config`` keys: ``trunk`` (``"cnn"``, default, or ``"mlp"``), ``channels`` (CNN channels,
    16), ``conv_layers`` (3×3 same-padding convolutions, 2), ``hidden`` (width of the dense layer(s),
    64).  Outputs: ``action_dist_inputs`` ``[B, n]`` masked logits; ``compute_values`` ``[B]``.
    """

    def setup(self) -> None:
        """Build the trunk, the policy head and the value head."""
        cfg = dict(self.model_config or {})
        space = self.observation_space["observation"]
        c, w, h = space.shape
        hidden = int(cfg.get("hidden", 64))
        if cfg.get("trunk", "cnn") == "cnn":
            ch = int(cfg.get("channels", 16))
            layers: list[nn.Module] = []
            for i in range(int(cfg.get("conv_layers", 2))):
                layers += [nn.Conv2d(c if i == 0 else ch, ch, 3, padding=1), nn.ReLU()]
            feat = (ch if layers else c) * w * h
            self.trunk = nn.Sequential(*layers, nn.Flatten(), nn.Linear(feat, hidden), nn.ReLU())
        else:
            self.trunk = nn.Sequential(nn.Flatten(), nn.Linear(c * w * h, hidden), nn.ReLU(),
                                       nn.Linear(hidden, hidden), nn.ReLU())
        self.pi = nn.Linear(hidden, int(self.action_space.n))
        self.vf = nn.Linear(hidden, 1)
        nn.init.orthogonal_(self.pi.weight, 0.01)
        nn.init.zeros_(self.pi.bias)

    def _embed(self, batch: dict[str, Any]) -> torch.Tensor:
        return self.trunk(batch[Columns.OBS]["observation"].float())

    def _logits(self, batch: dict[str, Any], emb: torch.Tensor) -> torch.Tensor:
        return masked_logits(self.pi(emb), batch[Columns.OBS]["action_mask"])

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        emb = self._embed(batch)
        return {Columns.ACTION_DIST_INPUTS: self._logits(batch, emb)}

    def _forward_train(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        emb = self._embed(batch)
        return {Columns.ACTION_DIST_INPUTS: self._logits(batch, emb), Columns.EMBEDDINGS: emb}

    def compute_values(self, batch: dict[str, Any], embeddings: Any = None) -> torch.Tensor:
        """State values ``[B]`` (from the trunk's ``embeddings`` when given)."""
        if embeddings is None:
            embeddings = self._embed(batch)
        return self.vf(embeddings).squeeze(-1)


@dataclass(frozen=True)
class PPOSettings:
    """PPO's hyperparameters for the adapter (RLlib's names in brackets).

    Attributes:
        train_batch: env steps per iteration [train_batch_size_per_learner].
        minibatch: SGD minibatch [minibatch_size].
        epochs: passes over each batch [num_epochs].
        lr: Adam step size.
        gamma: discount (the thesis's 0.9).
        lambda_: GAE λ.
        entropy_coeff: entropy bonus.
        trunk, hidden, channels, conv_layers: :class:`MaskedActorCritic`'s model_config.
        env_runners: remote sampling workers (0: sample in the driver) [num_env_runners].
    """

    train_batch: int = 500
    minibatch: int = 100
    epochs: int = 4
    lr: float = 1e-3
    gamma: float = 0.9
    lambda_: float = 0.95
    entropy_coeff: float = 0.01
    trunk: str = "cnn"
    hidden: int = 64
    channels: int = 16
    conv_layers: int = 2
    env_runners: int = 0

    def model_config(self) -> dict[str, Any]:
        """The RLModule's model_config."""
        return {"trunk": self.trunk, "hidden": self.hidden, "channels": self.channels,
                "conv_layers": self.conv_layers}


def _agents(setup: str) -> list[str]:
    from drystone.envs.registration import make_config

    return [f"robot_{i}" for i in range(make_config(setup).n_robots)]


def ppo_config(setup: str = "quick", multi_agent: bool = False, shared: bool = False, seed: int = 0,
               settings: PPOSettings | None = None) -> Any:
    """An RLlib ``PPOConfig`` (new API stack, torch) for a drystone setup.

    Args:
        setup: a named setup (``quick``, ``exp5.1``, ``exp5.2``, ``exp5.3``).
        multi_agent: the PettingZoo environment (one module per robot) instead of the centralized one.
        shared: with ``multi_agent``, one module for every robot.
        seed: RLlib's seed (network initialisation, sampling, environment resets).
        settings: hyperparameters (default :class:`PPOSettings`).

    Returns:
        a ``ray.rllib.algorithms.ppo.PPOConfig``; ``.build_algo()`` makes the algorithm.

    Raises:
        RayNotInstalled: no RLlib; KeyError: unknown setup.
    """
    from drystone.envs.registration import make_config

    require_ray("rllib")
    make_config(setup)  # KeyError with the known setups
    s = settings or PPOSettings()
    spec = RLModuleSpec(module_class=MaskedActorCritic, model_config=s.model_config())
    cfg = (
        PPOConfig()
        .environment(PARALLEL_ENV if multi_agent else CENTRAL_ENV, env_config={"setup": setup})
        .framework("torch")
        .env_runners(num_env_runners=s.env_runners, num_envs_per_env_runner=1)
        .training(train_batch_size_per_learner=s.train_batch, minibatch_size=s.minibatch, num_epochs=s.epochs,
                  lr=s.lr, gamma=s.gamma, lambda_=s.lambda_, entropy_coeff=s.entropy_coeff)
        .debugging(seed=seed)
    )
    if not multi_agent:
        return cfg.rl_module(rl_module_spec=spec)
    agents = _agents(setup)
    if shared:
        return (cfg.multi_agent(policies={SHARED_MODULE}, policy_mapping_fn=_map_shared)
                .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={SHARED_MODULE: spec})))
    return (cfg.multi_agent(policies=set(agents), policy_mapping_fn=_map_own)
            .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={a: spec for a in agents})))


def _map_shared(agent_id: str, episode: Any = None, **kwargs: Any) -> str:
    return SHARED_MODULE


def _map_own(agent_id: str, episode: Any = None, **kwargs: Any) -> str:
    return agent_id


@dataclass(frozen=True)
class IterationLog:
    """One training iteration: ``env_steps`` (lifetime, actions or rounds), ``episode_return`` (mean of
    the episodes finished in it, summed over agents; NaN when none), ``wall_s`` (since training began)."""

    iteration: int
    env_steps: int
    episode_return: float
    wall_s: float


@dataclass(frozen=True)
class RLlibRun:
    """What :func:`train_ppo` did: the per-iteration log and the final evaluation
    ``{"greedy"|"stochastic": {gap: success_rate}}``."""

    algorithm: str
    setup: str
    seed: int
    log: tuple[IterationLog, ...]
    success: dict[str, dict[int, float]] = field(default_factory=dict)


def _lifetime_steps(result: dict[str, Any]) -> int:
    env = result.get("env_runners", {})
    for key in ("num_env_steps_sampled_lifetime", "num_env_steps_sampled"):
        if key in env:
            return int(env[key])
    return int(result.get("num_env_steps_sampled_lifetime", 0))


def train_ppo(setup: str = "quick", iterations: int = 4, multi_agent: bool = False, shared: bool = False,
              seed: int = 0, settings: PPOSettings | None = None, eval_episodes: int = 10,
              num_cpus: int | None = None, address: str | None = None, temp_dir: str | None = None,
              on_iteration: Any = None) -> RLlibRun:
    """Train RLlib PPO for ``iterations`` iterations (``settings.train_batch`` env steps each), then
    evaluate it (:func:`evaluate_algorithm`).

    Args:
        setup, multi_agent, shared, seed, settings: as :func:`ppo_config`.
        iterations: PPO iterations (≥ 1).
        eval_episodes: stochastic-policy episodes per gap in the final evaluation (0: greedy only).
        num_cpus, address, temp_dir: the Ray session (:func:`drystone.scale.ray_session`).
        on_iteration: called with each :class:`IterationLog`.

    Raises:
        ValueError: ``iterations < 1``; KeyError: unknown setup.
    """
    if iterations < 1:
        raise ValueError(f"iterations must be >= 1, got {iterations}")
    cfg = ppo_config(setup, multi_agent, shared, seed, settings)
    logs: list[IterationLog] = []
    with ray_session(address, num_cpus, temp_dir):
        algo = cfg.build_algo()
        try:
            t0 = time.perf_counter()
            for i in range(1, iterations + 1):
                result = algo.train()
                ret = result.get("env_runners", {}).get("episode_return_mean", float("nan"))
                entry = IterationLog(i, _lifetime_steps(result), float(ret), time.perf_counter() - t0)
                logs.append(entry)
                if on_iteration is not None:
                    on_iteration(entry)
            success = evaluate_algorithm(algo, setup, multi_agent, shared, eval_episodes, seed)
        finally:
            algo.stop()
    return RLlibRun("mappo" if multi_agent else "ppo", setup, seed, tuple(logs), success)


def _act(module: Any, obs: dict[str, np.ndarray], greedy: bool, gen: torch.Generator | None) -> int:
    batch = {Columns.OBS: {"observation": torch.as_tensor(obs["observation"])[None],
                           "action_mask": torch.as_tensor(obs["action_mask"])[None]}}
    with torch.no_grad():
        logits = module.forward_inference(batch)[Columns.ACTION_DIST_INPUTS][0]
    if greedy:
        return int(torch.argmax(logits))
    return int(torch.multinomial(torch.softmax(logits, -1), 1, generator=gen))


def module_act(modules: Sequence[Any]) -> PolicyAct:
    """The policy act (:data:`drystone.train.rollout.PolicyAct`) of RLlib modules, one per agent (robot
    ``i`` of the PettingZoo environment uses ``modules[i]``; the centralized environment, agent 0, uses
    ``modules[0]``): it sees the environment's observation dict and returns an environment action, the
    argmax of the masked logits in ``"greedy"`` mode, else a sample from them."""

    def act(agent: int, obs: Any, mode: str, generator: torch.Generator | None) -> int:
        return _act(modules[agent], obs, mode == "greedy", generator)

    return act


def evaluate_algorithm(algo: Any, setup: str, multi_agent: bool = False, shared: bool = False,
                       episodes: int = 10, seed: int = 0) -> dict[str, dict[int, float]]:
    """Success rate per gap of a trained PPO, as ``drystone eval`` measures it
    (:func:`drystone.train.evaluation.evaluate_policy` with the modules' act).

    Every episode is reset with ``seed=0`` on its gap; greedy takes the argmax of the masked logits (one
    episode per gap), stochastic samples from them (``episodes`` per gap, one generator per gap seeded
    from ``(seed, gap)``).

    Returns:
        ``{"greedy": {gap: rate}, "stochastic": {gap: rate}}`` (``"stochastic"`` absent when
        ``episodes`` is 0).
    """
    from drystone.envs.central import AssemblyEnv
    from drystone.envs.parallel import AssemblyParallelEnv
    from drystone.envs.registration import make_config
    from drystone.train.evaluation import evaluate_policy, seeded_generators, success_rates

    ec = make_config(setup)
    lo, hi = ec.layout.gaps  # type: ignore[attr-defined]
    env: Any = AssemblyParallelEnv(ec) if multi_agent else AssemblyEnv(ec)
    if multi_agent:
        modules = [algo.get_module(SHARED_MODULE if shared else a) for a in env.possible_agents]
    else:
        modules = [algo.get_module()]
    stats = evaluate_policy(env, module_act(modules), list(range(lo, hi + 1)),
                            {"greedy": 1, "stochastic": episodes}, seeded_generators(seed))
    assert stats is not None  # nothing can stop it
    return {policy: success_rates(per_gap) for policy, per_gap in stats.items()}


# ---------------------------------------------------------------------------------------------- CLI
HELP = """\
RLlib PPO on drystone's environments (Ray's new API stack; pip install 'drystone[ray]').

  python -m drystone.scale.rllib ppo --setup quick --iterations 4      (centralized env, masked PPO)
  python -m drystone.scale.rllib mappo --setup quick --iterations 4    (PettingZoo env, one PPO per robot)
  python -m drystone.scale.rllib mappo --setup exp5.2 --iterations 50 --shared   (one policy for both)

Each iteration samples --batch env steps (actions; rounds for mappo) and runs --epochs passes of SGD.
At the end the policy is evaluated per gap as drystone eval does: greedy (argmax of the masked logits,
one episode per gap) and stochastic (--eval-episodes samples per gap).  docs/scale.md compares it with
drystone's own SAC at the same budget.
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m drystone.scale.rllib``."""
    parser = argparse.ArgumentParser(prog="python -m drystone.scale.rllib", description=HELP,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="algorithm", required=True)
    d = PPOSettings()
    for name, what in (("ppo", "masked PPO on the centralized environment"),
                       ("mappo", "multi-agent PPO on the PettingZoo environment")):
        p = sub.add_parser(name, help=what, description=what)
        p.add_argument("--setup", default="quick", help="quick, exp5.1, exp5.2 or exp5.3 (default quick)")
        p.add_argument("--iterations", type=int, default=4, help="PPO iterations (default 4)")
        p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
        p.add_argument("--batch", type=int, default=d.train_batch, help=f"env steps per iteration ({d.train_batch})")
        p.add_argument("--minibatch", type=int, default=d.minibatch, help=f"SGD minibatch ({d.minibatch})")
        p.add_argument("--epochs", type=int, default=d.epochs, help=f"SGD passes per batch ({d.epochs})")
        p.add_argument("--lr", type=float, default=d.lr, help=f"learning rate ({d.lr:g})")
        p.add_argument("--gamma", type=float, default=d.gamma, help=f"discount ({d.gamma:g})")
        p.add_argument("--trunk", choices=("cnn", "mlp"), default=d.trunk, help="network trunk (default cnn)")
        p.add_argument("--hidden", type=int, default=d.hidden, help=f"dense width ({d.hidden})")
        p.add_argument("--env-runners", type=int, default=0, help="remote sampling workers (default 0)")
        p.add_argument("--eval-episodes", type=int, default=10, help="stochastic episodes per gap (default 10)")
        p.add_argument("--num-cpus", type=int, help="cores of the local Ray (default all)")
        p.add_argument("--address", help="a Ray cluster's address")
        p.add_argument("--ray-temp", help="Ray's temporary folder (short path)")
        p.add_argument("--json", action="store_true", help="print the result as one JSON object")
        if name == "mappo":
            p.add_argument("--shared", action="store_true", help="one policy for every robot")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``python -m drystone.scale.rllib``; returns the exit status."""
    args = build_parser().parse_args(argv)
    settings = PPOSettings(train_batch=args.batch, minibatch=args.minibatch, epochs=args.epochs, lr=args.lr,
                           gamma=args.gamma, trunk=args.trunk, hidden=args.hidden, env_runners=args.env_runners)

    def show(e: IterationLog) -> None:
        if not args.json:
            print(f"iteration {e.iteration}: {e.env_steps} env steps, episode return {e.episode_return:.2f}, "
                  f"{e.wall_s:.1f} s", flush=True)

    try:
        run = train_ppo(args.setup, args.iterations, args.algorithm == "mappo", getattr(args, "shared", False),
                        args.seed, settings, args.eval_episodes, args.num_cpus, args.address, args.ray_temp, show)
    except KeyError as exc:
        print(f"drystone.scale.rllib: {exc.args[0]}", file=sys.stderr)
        return 2
    except (ValueError, RayNotInstalled) as exc:
        print(f"drystone.scale.rllib: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"algorithm": run.algorithm, "setup": run.setup, "seed": run.seed,
                          "log": [e.__dict__ for e in run.log],
                          "success": {p: {str(g): r for g, r in v.items()} for p, v in run.success.items()}}))
        return 0
    for policy, rates in run.success.items():
        print(f"{policy}: " + " ".join(f"gap{g}={r:.2f}" for g, r in rates.items()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
