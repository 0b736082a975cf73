"""The three disjoint sets of sim tracks: training, validation and test, defined once.

- training: what the presets learn on, half of it mirrored (right-hand corners);
- validation: what a run's periodic evaluations drive, so `checkpoints/best` and any tuning
  are chosen here;
- test: driven only to report (`benchmarks/learning.py --preset/--runs`), never to choose.

A mirrored track (`m7020`) is the track of its seed reflected, so the sets are kept apart by
the seed a track is made from, mirrored or not: no geometry of one set reappears in another.
The difficulty is the env's (`env.difficulty`), so a set is made of groups, each one list of
seeds at one difficulty. The test seeds were never driven by any earlier evaluation of the
project (1000-1019 and 2000-2019 were, and chose checkpoints and presets).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackGroup:
    """Seeds as a config writes them (`pixeldrive.sim.seeds`), at one difficulty."""

    name: str
    seeds: str
    difficulty: str = "normal"

    def tracks(self) -> list[int | str]:
        from .sim.seeds import parse_seed_list  # the sim loads only once tracks are wanted

        return parse_seed_list(self.seeds)


@dataclass(frozen=True)
class TrackSet:
    name: str
    groups: tuple[TrackGroup, ...]

    @property
    def seeds(self) -> str:
        """The set's seeds as one config value (every group; difficulties left out)."""
        return ",".join(g.seeds for g in self.groups)

    def tracks(self) -> list[int | str]:
        return [t for g in self.groups for t in g.tracks()]

    def base_seeds(self) -> set[int]:
        return base_seeds(self.tracks())


TRAINING = TrackSet("training", (TrackGroup("normal", "0-49"), TrackGroup("mirrored", "m0-49")))
VALIDATION = TrackSet("validation", (TrackGroup("normal", "2000-2009"),
                                     TrackGroup("mirrored", "m2010-2019")))
TEST = TrackSet("test", (TrackGroup("normal", "7000-7019"), TrackGroup("mirrored", "m7020-7039"),
                         TrackGroup("hard", "7040-7049", "hard")))
TRACK_SETS = {s.name: s for s in (TRAINING, VALIDATION, TEST)}


def base_seeds(tracks: Iterable[int | str]) -> set[int]:
    """The generator seeds `tracks` are made from (`m7020` → 7020); named tracks have none."""
    from .sim.track import mirrored_base

    out = set()
    for t in tracks:
        text = mirrored_base(t) or str(t)
        if text.isdigit():
            out.add(int(text))
    return out


def tracks_in_test_set(tracks: Iterable[int | str]) -> list[int]:
    """The seeds of `tracks` that the test set is made from, sorted (none: [])."""
    return sorted(base_seeds(tracks) & TEST.base_seeds())


def check_not_test(tracks: Iterable[int | str], use: str) -> None:
    """A ValueError if `tracks`, to be `use`d (e.g. "trained on"), hold test-set tracks."""
    if shown := tracks_in_test_set(tracks):
        more = f" and {len(shown) - 5} more" if len(shown) > 5 else ""
        raise ValueError(f"holds tracks of the test set ({', '.join(map(str, shown[:5]))}{more}), "
                         f"which is only reported, never {use} (pixeldrive.track_sets); the "
                         f"validation tracks are {VALIDATION.seeds}")
