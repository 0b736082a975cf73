"""Track seed lists as configs and command lines give them: `0-49`, `1,5,9`, `oval`, `m0-49`."""

from __future__ import annotations

from .track import MIRROR_PREFIX, NAMED_TRACKS


def parse_seed_list(value: int | str | list[int]) -> list[int | str]:
    """`7`, `"0-49"`, `"1,5,9"`, `"0-9,20-29"`, `"oval"` or a list of ints → track seeds.

    Named tracks (circle, oval, classic) may stand among the seeds, and `m` before a seed, a
    range or a name gives the mirrored tracks (right-hand corners): `"0-49,m0-49"`.
    """
    if isinstance(value, bool):
        raise ValueError("track seeds must be integers, not a boolean")
    max_seeds = 100_000
    if isinstance(value, int):
        return [value]
    if isinstance(value, list):
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise ValueError("a list of track seeds must hold integers only")
        return list(value)
    out: list[int | str] = []
    for part in str(value).split(","):
        part = part.strip()
        if not part:
            continue
        if part in NAMED_TRACKS:
            out.append(part)
        elif part.startswith(MIRROR_PREFIX) and ((rest := part[len(MIRROR_PREFIX):])[:1].isdigit()
                                                 or rest in NAMED_TRACKS):
            out.extend(f"{MIRROR_PREFIX}{t}" for t in parse_seed_list(rest))
        elif "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else part.rsplit("-", 1)
            a, b = _seed(lo, part), _seed(hi, part)
            if b < a:
                raise ValueError(f"range {part!r} runs backwards")
            if b - a >= max_seeds:
                raise ValueError(f"range {part!r} holds more than {max_seeds:,} tracks")
            out.extend(range(a, b + 1))
        else:
            out.append(_seed(part, part))
    if not out:
        raise ValueError(f"no track seeds in {value!r}")
    return out


def _seed(text: str, part: str) -> int:
    """One seed of a list, or an error that says what a list may hold."""
    text = text.strip()
    if not text.isdigit():
        raise ValueError(f"{part!r} is not a track seed: give seeds (0 or more), ranges such "
                         f"as 0-49, names ({', '.join(NAMED_TRACKS)}) or {MIRROR_PREFIX} before "
                         "any of them, separated by commas")
    return int(text)
