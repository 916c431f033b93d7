"""Regenerate the shipped episodes of this folder: ``python examples/episodes/generate.py``.

* ``arch-gap3.json`` — two robots alternate with the thesis's last-block macro-action (release your
  block, place the next one against the block the other robot holds, hold it) and build the
  linkh–hexagon–linkh arch across gap 3 of ``examples/arch-links-gap3.json``; it ends in a success.
  (With the thesis physics no arch of three hexagons stands unheld across gap 3, so the three-hexagon
  arch the rendering issue mentions cannot end an episode.)
* ``cantilever-fails.json`` — robot 1 holds a hexagon cantilevered off the right-hand pillar and then
  tries to place another block: it cannot let go, the structure would fall (thesis Fig. 9, second line).

Both are checked by replaying them before they are written.
"""

from __future__ import annotations

from pathlib import Path

from drystone.game import replay
from drystone.sim import EpisodeRecorder, Structure, catalogue, write_episode

HERE = Path(__file__).resolve().parent
HEX, LINKH = catalogue("hexagon"), catalogue("linkh")


def gap3() -> Structure:
    """The layout of ``examples/arch-links-gap3.json``: two ground triangles 3 side lengths apart."""
    return Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])


def arch_gap3() -> EpisodeRecorder:
    rec = EpisodeRecorder(gap3())
    rec.place(0, LINKH, (8, 0))  # on the right-hand ground triangle
    rec.place(1, HEX, (7, 0))  # against the link robot 0 holds
    rec.place(0, LINKH, (5, 0))  # robot 0 lets go of its link, closes the arch on the left ground
    return rec


def cantilever_fails() -> EpisodeRecorder:
    rec = EpisodeRecorder(gap3())
    rec.place_relative(0, 1, 0, HEX, 0, 0)  # a hexagon on the right-hand ground triangle
    rec.place_relative(1, 2, 0, HEX, 0, 4)  # robot 1: a hexagon up and to the right of it, held
    rec.place_relative(0, 2, 0, HEX, 0, 5)  # robot 0 lets go of the pillar (it stands), places up-left
    rec.place_relative(1, 4, 0, HEX, 0, 5)  # robot 1 must let go of the cantilever first: it falls
    return rec


def main() -> None:
    episodes = {
        "arch-gap3.json": arch_gap3().spec(
            title="Two robots build the linkh-hexagon-linkh arch across gap 3",
            source="examples/episodes/generate.py",
            gap=3,
            outcome="success",
        ),
        "cantilever-fails.json": cantilever_fails().spec(
            title="Robot 1 cannot let go of its cantilevered hexagon",
            source="examples/episodes/generate.py",
            gap=3,
            outcome="failure",
        ),
    }
    for name, spec in episodes.items():
        rep = replay(spec, strict=False)
        assert rep.outcome.value == spec.meta["outcome"], (name, rep.outcome, rep.message)
        write_episode(spec, HERE / name)
        print(f"wrote examples/episodes/{name}: {rep.outcome.value} {rep.message}".rstrip())


if __name__ == "__main__":
    main()
