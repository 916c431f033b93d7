"""Policy ensembles: the mean of the members' probabilities, loaded from several checkpoints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
from torch import nn  # noqa: E402

from drystone.agents.codecs import Observations  # noqa: E402
from drystone.agents.ensemble import EnsembleLearner  # noqa: E402


class _Fixed(nn.Module):
    """An actor whose logits are ``logits`` for every state."""

    def __init__(self, logits: list[float]) -> None:
        super().__init__()
        self.logits = nn.Parameter(torch.tensor(logits))

    def forward(self, obs: Observations) -> torch.Tensor:
        return self.logits.expand(obs.mask.shape[0], -1)


class _Member:
    def __init__(self, probs: list[float]) -> None:
        self.actor = _Fixed([float(torch.tensor(p).log()) for p in probs])


def _obs(b: int, mask: list[bool]) -> Observations:
    return Observations(torch.zeros(b, 1), torch.tensor([mask] * b), None)


def test_the_ensemble_acts_by_the_mean_of_its_members_probabilities() -> None:
    a, b = _Member([0.6, 0.4, 1e-9, 1e-9]), _Member([0.05, 0.45, 0.5, 1e-9])
    obs = _obs(3, [True, True, True, False])
    ens = EnsembleLearner([a, b])
    p = ens.probabilities(obs)
    assert p.shape == (3, 4) and torch.allclose(p.sum(-1), torch.ones(3))
    assert torch.allclose(p[0, :3], torch.tensor([0.325, 0.425, 0.25]), atol=1e-6) and p[0, 3] == 0
    # neither member's own choice (0 and 2): their mean prefers 1
    assert EnsembleLearner([a]).act(obs, "greedy").tolist() == [0, 0, 0]
    assert EnsembleLearner([b]).act(obs, "greedy").tolist() == [2, 2, 2]
    assert ens.act(obs, "greedy").tolist() == [1, 1, 1]
    draws = ens.act(_obs(4000, [True, True, True, False]), "sample", torch.Generator().manual_seed(0))
    freq = torch.bincount(draws, minlength=4).float() / 4000
    assert freq[3] == 0 and torch.allclose(freq[:3], torch.tensor([0.325, 0.425, 0.25]), atol=0.03)
    with pytest.raises(TypeError, match="only acts"):
        ens.update(None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one"):
        EnsembleLearner([])


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    from drystone.train.presets import get_preset
    from drystone.train.runs import make_trainer

    out = []
    for seed in (0, 1):
        where = tmp_path_factory.mktemp("ens") / f"seed{seed}"
        cfg = get_preset("quick-exit").with_overrides([f"seed={seed}", "episodes=8", "exit_rollouts=4",
                                                       "exit_updates=10", "eval_every=0", "threads=1"])
        tr = make_trainer(cfg, where, tensorboard=False)
        tr.run()
        tr.close()
        out.append(where)
    return out


def test_an_ensemble_of_checkpoints_acts_as_their_mean(two_runs: list[Path]) -> None:
    from drystone.train.checkpoints import load_ensemble, load_policy

    one, ens = load_policy(two_runs[0]), load_ensemble(two_runs)
    assert isinstance(ens.learners[0], EnsembleLearner) and len(ens.learners[0].members) == 2
    assert type(load_ensemble(two_runs[:1]).learners[0]) is type(one.learners[0])
    obs, _ = ens.env.reset(seed=0, options={"gap": 2})
    batch = ens.observer.codec.collate([ens.observer.observe(obs, ens.env.state)])
    members = [load_policy(r).learners[0] for r in two_runs]
    mean = sum(m.probabilities(batch) for m in members) / 2
    assert torch.allclose(ens.learners[0].probabilities(batch), mean)


def test_eval_of_several_checkpoints_is_their_ensemble(two_runs: list[Path], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from drystone.cli import main
    from drystone.train.checkpoints import load_checkpoint, save_checkpoint

    args = ["eval", *map(str, two_runs), "--episodes", "2", "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ensemble"] == [str(r / "checkpoint.pt") for r in two_runs]
    assert set(report["greedy"]["success_rate"]) == {"1", "2"}
    assert main(["eval", *map(str, two_runs), "--episodes", "0"]) == 0
    assert capsys.readouterr().out.startswith("ensemble of 2 (")
    assert main(["eval", *map(str, two_runs), "--ray"]) == 2
    assert "without --ray" in capsys.readouterr().err
    # a member of another environment: one line naming the entry
    payload = load_checkpoint(two_runs[1])
    payload["config"]["max_blocks"] = 5
    save_checkpoint(tmp_path / "other" / "checkpoint.pt", payload)
    assert main(["eval", str(two_runs[0]), str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err
    assert "max_blocks = 5" in err and "share the environment" in err and len(err.strip().splitlines()) == 1


def test_a_decentralized_ensemble_averages_each_robots_policies(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    from drystone.cli import main
    from drystone.train.checkpoints import load_ensemble, load_policy
    from drystone.train.presets import get_preset
    from drystone.train.runs import make_trainer

    runs = []
    for seed in (0, 1):
        cfg = get_preset("quick-exit").with_overrides([f"seed={seed}", "training=decentral", "episodes=4",
                                                       "exit_rollouts=2", "exit_updates=5", "eval_every=0",
                                                       "threads=1"])
        tr = make_trainer(cfg, tmp_path / f"seed{seed}", tensorboard=False)
        tr.run()
        tr.close()
        runs.append(tmp_path / f"seed{seed}")
    ens = load_ensemble(runs)
    alone = [load_policy(r) for r in runs]
    assert len(ens.learners) == len(alone[0].learners) == 2  # one per robot
    for k, robot in enumerate(ens.learners):
        assert isinstance(robot, EnsembleLearner) and len(robot.members) == 2
        for member, policy in zip(robot.members, alone):  # robot k's members are the runs' robot k
            own = policy.learners[k].state_dict()["actor"]
            assert all(torch.equal(v, own[n]) for n, v in member.state_dict()["actor"].items())
    assert not all(torch.equal(a, b) for a, b in zip(ens.learners[0].members[0].actor.parameters(),
                                                     ens.learners[1].members[0].actor.parameters()))
    assert main(["eval", *map(str, runs), "--episodes", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["ensemble"]) == 2 and set(report["greedy"]["success_rate"]) == {"1", "2"}
