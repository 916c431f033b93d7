"""``drystone train`` and ``drystone eval``: train a learner from a preset, evaluate a checkpoint per gap.

Every command returns an exit status: 0 success, 2 a usage or configuration error (one line on stderr),
130 a run stopped by Ctrl-C (after writing its checkpoint).  torch is imported only when a command runs.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from typing import Any

from drystone.commands.perturb_args import add_perturbation_options, perturbation_from

TRAIN_HELP = """\
Train a learner on an assembly task (thesis §4–5).

  drystone train --preset exp5.1-oi-cpu
  drystone train --preset exp5.3-sac --set seed=1 --set batch_size=128 --out runs/sac-1
  drystone train --out runs/sac-1 --resume                 (continue after Ctrl-C or a crash)
  drystone train --list-presets | --list-keys

--set KEY=VALUE overrides a field of the configuration (bare or dotted: lr=3e-4, net.channels=16,
episodes=200, gaps=1,4); unknown keys are an error.  The run directory (default runs/PRESET-seedN)
receives config.json, train.csv, episodes.csv, eval.csv, tb/ (TensorBoard, when installed) and
checkpoint.pt (model, optimisers, replay buffers, generator states; written atomically every
checkpoint_every episodes and at the end).  Ctrl-C stops after the current episode and writes a
checkpoint (a second Ctrl-C aborts at once, without one).
"""

EVAL_HELP = """\
Evaluate a checkpoint on every gap of its task: the greedy policy (deterministic: one episode per gap)
and the stochastic behaviour policy (--episodes per gap), success rate and mean return, with the gap
buckets of the thesis (1-4, 5-7, 8-10, 11-19).  Each gap's stochastic episodes draw from a generator
seeded from (--seed, gap), so a gap's numbers do not depend on the other gaps evaluated.

  drystone eval runs/quick-sac-seed0
  drystone eval runs/exp5.3-sac-cpu-seed0 --ray --episodes 100      (one Ray task per gap, same numbers)
  drystone eval CHECKPOINT --ray --address auto                    (on a running Ray cluster)
  drystone eval runs/A-seed0 runs/A-seed1 runs/A-seed2             (an ensemble: the mean of their policies)

Several checkpoints are evaluated as one policy that acts by the mean of their probabilities (runs of
one environment and encoder, e.g. one preset with different seeds; docs/algorithms.md, "Ensembles").

--ray needs pip install 'drystone[ray]'; every Ray node must read the checkpoint at the same path.
"""


def _error(cmd: str, msg: str) -> int:
    sys.stderr.write(f"drystone {cmd}: error: {msg}\n")
    return 2


def _needs_torch(cmd: str) -> int | None:
    try:
        import torch  # noqa: F401
    except ImportError as exc:
        return _error(cmd, f"{exc.name} is not installed; install the learners with pip install 'drystone[learn]'")
    return None


def _missing(cmd: str, exc: ImportError) -> int:
    """The one-line error of a learner whose optional package is missing (the graph encoder's
    torch_geometric: a CNN run never needs it)."""
    extra = "graph" if (exc.name or "").startswith("torch_geometric") else "learn"
    return _error(cmd, f"{exc.name} is not installed (needed by this run's encoder or learner); "
                       f"pip install 'drystone[{extra}]'")


def add_commands(subparsers: Any) -> None:
    """Register ``train`` and ``eval`` on an ``argparse`` subparsers object (``set_defaults(func=...)``)."""
    train = subparsers.add_parser("train", help="train a learner (SAC, A2C or expert iteration) from a preset",
                                  description=TRAIN_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    train.add_argument("--preset", metavar="NAME", help="a preset (see --list-presets)")
    train.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override a configuration field (repeatable)")
    train.add_argument("-o", "--out", metavar="DIR", help="run directory (default runs/PRESET-seedN)")
    train.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.add_argument("--no-tensorboard", action="store_true", help="CSV logs only")
    train.add_argument("--list-presets", action="store_true", help="list the presets and exit")
    train.add_argument("--list-keys", action="store_true", help="list the configuration keys and exit")
    train.set_defaults(func=cmd_train)

    ev = subparsers.add_parser("eval", help="evaluate a training checkpoint per gap",
                               description=EVAL_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    ev.add_argument("checkpoint", metavar="CHECKPOINT", nargs="+",
                    help="a checkpoint.pt (or the run directory holding it); several: their ensemble")
    ev.add_argument("--episodes", type=int, default=10, metavar="N",
                    help="stochastic-policy episodes per gap (default 10)")
    ev.add_argument("--seed", type=int, default=0, help="seed of the stochastic policy (default 0)")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument("--gaps", metavar="LIST", help="evaluate only these gaps (e.g. 1-4,7; default all)")
    ev.add_argument("--ray", action="store_true", help="one Ray task per gap (local Ray unless --address)")
    ev.add_argument("--address", metavar="ADDR", help="with --ray: a Ray cluster's address (e.g. auto)")
    ev.add_argument("--ray-temp", metavar="DIR", help="with --ray: Ray's temporary folder for a local Ray (short)")
    perturb = ev.add_argument_group(
        "perturbations (robustness, docs/robustness.md): with any of them the greedy policy also plays "
        "--episodes episodes per gap")
    add_perturbation_options(perturb)
    perturb.add_argument("--record", metavar="DIR",
                         help="write the failed episodes (centralized runs) to DIR as drystone.episode/1 files "
                              "whose meta names the perturbation (drystone render draws them)")
    perturb.add_argument("--record-all", action="store_true", help="with --record: the successes too")
    ev.set_defaults(func=cmd_eval)


# ---------------------------------------------------------------------------------------------- train
def _list_presets() -> int:
    from drystone.train.presets import PRESETS, describe

    width = max(len(n) for n in PRESETS)
    for name in PRESETS:
        sys.stdout.write(f"{name:<{width}}  {describe(name)}\n")
    return 0


def _list_keys() -> int:
    import textwrap

    from drystone.train.config import TrainConfig, describe_key, known_keys

    default = TrainConfig()
    for key, section in known_keys().items():
        obj = getattr(default, section) if section else default
        full = f"{section}.{key}" if section else key
        sys.stdout.write(f"{full} = {getattr(obj, key)!r}\n")
        text = describe_key(full)
        if text:
            sys.stdout.write(textwrap.fill(text, 100, initial_indent="    ", subsequent_indent="    ") + "\n")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """``drystone train``: train (or resume) a run and print its summary; returns the exit status (0
    finished, 130 stopped by Ctrl-C, 2 a usage or configuration error)."""
    if (status := _needs_torch("train")) is not None:
        return status
    from drystone.train.checkpoints import CHECKPOINT_NAME
    from drystone.train.config import ConfigError
    from drystone.train.presets import get_preset
    from drystone.train.runs import make_trainer, resume_trainer

    if args.list_presets:
        return _list_presets()
    if args.list_keys:
        return _list_keys()
    try:
        if args.resume:
            if not args.out:
                if not args.preset:
                    return _error("train", "--resume needs --out DIR (or --preset NAME for runs/NAME-seed0)")
                args.out = f"runs/{args.preset}-seed0"
            trainer = resume_trainer(args.out, args.overrides, tensorboard=not args.no_tensorboard)
            if args.preset and trainer.cfg.preset != args.preset:
                trainer.close()
                return _error("train", f"{args.out} holds a run of preset {trainer.cfg.preset!r}, not {args.preset!r}")
        else:
            if not args.preset:
                return _error("train", "give --preset NAME (see --list-presets), or --out DIR --resume")
            cfg = get_preset(args.preset).with_overrides(args.overrides)
            out = Path(args.out or f"runs/{cfg.preset}-seed{cfg.seed}")
            if (out / CHECKPOINT_NAME).exists():
                return _error("train", f"{out} already holds a run; continue it with --resume or choose another --out")
            from drystone.commands.outputs import prepare_output

            if (problem := prepare_output(out, folder=True)) is not None:
                return _error("train", f"--out {out}: {problem}")
            trainer = make_trainer(cfg, out, tensorboard=not args.no_tensorboard)
    except (ConfigError, FileNotFoundError) as exc:
        return _error("train", str(exc))
    except ImportError as exc:
        return _missing("train", exc)
    except OSError as exc:
        return _error("train", f"{exc.filename or args.out}: {exc.strerror or exc}")

    if not args.no_tensorboard and trainer.recorder.writer is None:
        sys.stderr.write("drystone train: note: TensorBoard is not installed, so the run writes its CSV logs "
                         "only; pip install 'drystone[learn]' for TensorBoard event files\n")
    progress = None
    if not args.no_progress:
        from drystone.train.progress import Progress

        steps = trainer.cfg.total_steps
        progress = (Progress(steps, initial=trainer.env_steps, unit="step") if steps is not None
                    else Progress(trainer.cfg.episodes, initial=trainer.episode, unit="ep"))

    def on_episode(t: Any) -> None:
        if progress is None:
            return
        info: dict[str, Any] = {"phase": t.phase} if getattr(t, "phase", "") else {}
        if hasattr(t, "ema"):
            ema = list(t.ema.values())
            info["success"] = float(sum(ema) / len(ema)) if ema else 0.0  # mean per-gap training success (EMA)
        if hasattr(t, "labels"):  # expert iteration: the labelling's progress
            info.update({"labelled": len(t.data), "planned": t.labels.planned})
        if progress.unit == "step":
            progress.update(t.env_steps, {"episodes": t.episode, "updates": t.updates, **info})
        else:
            progress.update(t.episode, {"steps": t.env_steps, "updates": t.updates, **info})

    def on_sigint(signum: int, frame: Any) -> None:
        sys.stderr.write("\ndrystone train: stopping after this episode (or planned state) and writing a "
                         "checkpoint (Ctrl-C again to abort without one)\n")
        trainer.request_stop()
        signal.signal(signal.SIGINT, signal.default_int_handler)

    previous = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, on_sigint)
    except ValueError:  # not the main thread
        previous = None
    try:
        result = trainer.run(on_episode)
    except ConfigError as exc:  # e.g. losses that stopped being finite: the run stops with a clear status
        sys.stderr.write(f"drystone train: stopped: {exc}\n")
        trainer.close()
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        if progress is not None:
            progress.close()
        trainer.close()
    summary = {"status": result.status, "episodes": result.episodes, "env_steps": result.env_steps,
               "updates": result.updates, "wall_s": round(result.wall_s, 1), "checkpoint": str(result.checkpoint)}
    sys.stdout.write(" ".join(f"{k}={v}" for k, v in summary.items()) + "\n")
    if result.last_eval:
        sys.stdout.write(f"last evaluation during training (episode {trainer.last_eval_episode}; "
                         f"`drystone eval {result.checkpoint}` evaluates the checkpoint):\n")
    for policy, rates in result.last_eval.items():
        sys.stdout.write(f"  {policy}: " + " ".join(f"gap{g}={r:.2f}" for g, r in rates.items()) + "\n")
    return 0 if result.status == "finished" else 130


# ---------------------------------------------------------------------------------------------- eval
def cmd_eval(args: argparse.Namespace) -> int:
    """``drystone eval``: evaluate a checkpoint per gap and print the table (or JSON); exit 0, or 2 errors."""
    if (status := _needs_torch("eval")) is not None:
        return status
    from drystone.train.checkpoints import CHECKPOINT_NAME, load_ensemble
    from drystone.train.config import ConfigError
    from drystone.train.evaluation import bucket_rates

    paths = [Path(c) / CHECKPOINT_NAME if Path(c).is_dir() else Path(c) for c in args.checkpoint]
    path = paths[0]
    ensemble = len(paths) > 1
    if ensemble and args.ray:
        return _error("eval", "an ensemble of checkpoints runs without --ray (one process)")
    if args.episodes < 0:
        return _error("eval", f"--episodes must be >= 0, got {args.episodes}")
    want: list[int] | None = None
    if args.gaps is not None:
        from drystone.train.experiments import parse_seeds

        try:
            want = parse_seeds(args.gaps)
        except ValueError:
            return _error("eval", f"--gaps {args.gaps!r}: write N, LO-HI or a comma-separated list (e.g. 1-4,7)")
    try:
        policy = load_ensemble(paths)
    except (ConfigError, FileNotFoundError) as exc:
        return _error("eval", str(exc))
    except ImportError as exc:
        return _missing("eval", exc)
    if not policy.gaps:
        return _error("eval", "the checkpoint's layout has no gaps to evaluate")
    gaps = list(policy.gaps) if want is None else want
    bad = [g for g in gaps if g not in policy.gaps]
    if bad:
        return _error("eval", f"--gaps {args.gaps}: the checkpoint's gaps are {policy.gaps[0]}..{policy.gaps[-1]}")
    if (args.address or args.ray_temp) and not args.ray:
        return _error("eval", "--address and --ray-temp go with --ray")
    try:
        perturbation = perturbation_from(args)
    except ValueError as exc:
        return _error("eval", str(exc))
    perturbed = perturbation.acts or perturbation.physical
    if (perturbed or args.record) and args.ray:
        return _error("eval", "perturbations and --record run without --ray (one process)")
    if args.record_all and not args.record:
        return _error("eval", "--record-all goes with --record DIR")
    greedy_n = args.episodes if perturbed else 1
    results: dict[str, Any]
    recorded: list[str] = []
    if args.ray:
        from drystone.scale import RayNotInstalled, evaluate_checkpoint

        try:
            results = evaluate_checkpoint(path, args.episodes, args.seed, gaps, use_ray=True, address=args.address,
                                          temp_dir=args.ray_temp)
        except (RayNotInstalled, ValueError) as exc:
            return _error("eval", str(exc))
    else:  # one process; the perturbation (if any) and the recorder act inside the one episode loop
        from drystone.train.evaluation import evaluate_learners
        from drystone.train.robustness import episode_recorder, perturbed_env

        if args.record:
            from drystone.commands.outputs import prepare_output

            if (problem := prepare_output(args.record, folder=True)) is not None:
                return _error("eval", f"--record {args.record}: {problem}")
        try:
            env = perturbed_env(policy.env, perturbation)
            sink = episode_recorder(env, perturbation, "ensemble" if ensemble else Path(path).parent.name or "agent",
                                    ("all" if args.record_all else "failures") if args.record else "none",
                                    Path(args.record) if args.record else None, recorded)
        except ValueError as exc:
            return _error("eval", str(exc))
        results = evaluate_learners(env, policy.observer, policy.learners, gaps,
                                    {"greedy": greedy_n, "stochastic": args.episodes}, args.seed,
                                    perturbation=perturbation if perturbed else None, on_episode=sink)
    report: dict[str, Any] = {"checkpoint": str(path), "preset": policy.cfg.preset, "episode": policy.episode}
    if ensemble:
        report["ensemble"] = [str(p) for p in paths]
    decays = [float(getattr(lr, "average", 0.0)) for lr in policy.learners if getattr(lr, "averaged", None) is not None]
    if decays and not ensemble:  # expert iteration with exit_average: the averaged networks act
        report["weight_average"] = decays[0]
    if perturbed:
        report["perturbation"] = perturbation.to_meta()
    if args.record:
        report["recorded"] = recorded
    for name, n in (("greedy", greedy_n), ("stochastic", args.episodes)):
        if n == 0:
            continue
        stats = results[name]
        report[name] = {
            "episodes_per_gap": n,
            "success_rate": {str(g): s.success_rate for g, s in stats.items()},
            "mean_return": {str(g): s.mean_return for g, s in stats.items()},
            "buckets": bucket_rates(stats),
        }
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    out = sys.stdout
    name = f"ensemble of {len(paths)} ({', '.join(map(str, paths))})" if ensemble else str(path)
    out.write(f"{name}: preset {policy.cfg.preset}, after {policy.episode} episodes"
              + (f"; its weight average (exit_average={report['weight_average']:g})" if "weight_average" in report else "")
              + (f"; perturbed: {perturbation.label()}" if perturbed else "") + "\n")
    policies = [p for p in ("greedy", "stochastic") if p in report]
    out.write("gap   " + "  ".join(f"{p:>10} {'return':>7}" for p in policies) + "\n")
    for g in gaps:
        cells = [f"{report[p]['success_rate'][str(g)]:>10.2f} {report[p]['mean_return'][str(g)]:>7.2f}"
                 for p in policies]
        out.write(f"{g:<5} " + "  ".join(cells) + "\n")
    for bucket in report[policies[0]]["buckets"] if policies else []:
        cells = [f"{report[p]['buckets'][bucket]:>10.2f} {'':>7}" for p in policies]
        out.write(f"{bucket:<5} " + "  ".join(cells) + "\n")
    if args.record:
        out.write(f"recorded {len(recorded)} episode(s) in {args.record}\n")
    return 0


__all__ = ["EVAL_HELP", "TRAIN_HELP", "add_commands", "cmd_eval", "cmd_train"]
