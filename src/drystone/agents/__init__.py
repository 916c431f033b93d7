"""Learners of the thesis (§4): networks, discrete SAC, A2C, replay buffers, the masked distribution.

Building blocks:

* :mod:`~drystone.agents.distributions` — :class:`MaskedCategorical`, the one masked categorical.
* :mod:`~drystone.agents.networks` — the CNN trunk, actor, (dueling) critics, A2C value network, GNN.
* :mod:`~drystone.agents.sac` / :mod:`~drystone.agents.a2c` — thesis Alg. 8 and Alg. 6.
* :mod:`~drystone.agents.exit` — expert iteration's apprentice (policy and value fitted to a planner's
  labels; the loop is :mod:`drystone.train.exit`).
* :mod:`~drystone.agents.codecs` / :mod:`~drystone.agents.replay` — observations, compact storage,
  batching, replay buffers.

:func:`build_learner` puts them together for an observation codec::

    >>> import numpy as np
    >>> from drystone.agents import GridCodec, GridObservation, LearnerConfig, NetworkConfig, build_learner
    >>> codec = GridCodec((14, 11, 9), n_actions=384)
    >>> sac = build_learner("sac", codec, NetworkConfig(channels=8, conv_layers=1, fc_width=16), LearnerConfig())
    >>> mask = np.zeros(384, np.int8); mask[[3, 7]] = 1
    >>> obs = codec.collate([GridObservation(np.zeros((14, 11, 9), np.float32), mask)])
    >>> k = int(sac.act(obs, "greedy")[0])          # a position among the legal actions
    >>> int(obs.actions[0, k]) in (3, 7)             # the base action it stands for
    True
"""

from __future__ import annotations

from typing import Literal

from drystone.agents.a2c import A2C
from drystone.agents.codecs import (
    GraphArrays,
    GraphCodec,
    GridCodec,
    GridObservation,
    Observations,
    grid_channel_scale,
)
from drystone.agents.common import ActMode, Learner, soft_update
from drystone.agents.config import LearnerConfig, NetworkConfig
from drystone.agents.distributions import MaskedCategorical, epsilon_greedy, masked_logits
from drystone.agents.exit import ExItBatch, ExpertIteration
from drystone.agents.networks import QCNN, GraphNet, PolicyCNN, ValueCNN
from drystone.agents.replay import GraphReplayBuffer, GridReplayBuffer, ReplayBuffer, TransitionBatch
from drystone.agents.sac import SAC

Algorithm = Literal["sac", "a2c", "exit"]


def build_learner(algo: Algorithm, codec: GridCodec | GraphCodec, net: NetworkConfig,
                  cfg: LearnerConfig) -> SAC | A2C | ExpertIteration:
    """A freshly initialised learner for observations of ``codec`` (uses torch's global generator):
    ``"sac"``, ``"a2c"`` or ``"exit"`` (expert iteration's apprentice: an actor and a value network).

    Raises:
        ValueError: unknown algorithm, or A2C with graph observations (the thesis used the GNN with
            SAC only; a graph-level value network is not implemented).
    """
    if isinstance(codec, GraphCodec):
        graph = codec

        def make() -> GraphNet:
            return GraphNet(graph.feature_dims, graph.metadata, net)

        if algo == "exit":
            return ExpertIteration(make(), make(), cfg)
        if algo != "sac":
            raise ValueError("the graph encoder works with algo='sac' or 'exit' only")
        return SAC(make(), make(), make(), cfg)
    shape, n = codec.obs_shape, codec.n_actions
    if algo == "sac":
        return SAC(PolicyCNN(shape, n, net), QCNN(shape, n, net), QCNN(shape, n, net), cfg)
    if algo == "a2c":
        return A2C(PolicyCNN(shape, n, net), ValueCNN(shape, net), cfg)
    if algo == "exit":
        return ExpertIteration(PolicyCNN(shape, n, net), ValueCNN(shape, net), cfg)
    raise ValueError(f"unknown algorithm {algo!r}; use 'sac', 'a2c' or 'exit'")


__all__ = [
    "A2C",
    "ExItBatch",
    "ExpertIteration",
    "QCNN",
    "SAC",
    "ActMode",
    "Algorithm",
    "GraphArrays",
    "GraphCodec",
    "GraphNet",
    "GraphReplayBuffer",
    "GridCodec",
    "GridObservation",
    "GridReplayBuffer",
    "Learner",
    "LearnerConfig",
    "MaskedCategorical",
    "NetworkConfig",
    "Observations",
    "PolicyCNN",
    "ReplayBuffer",
    "TransitionBatch",
    "ValueCNN",
    "build_learner",
    "epsilon_greedy",
    "grid_channel_scale",
    "masked_logits",
    "soft_update",
]
