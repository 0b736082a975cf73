"""Every column of an episode file carries a fletcher32 checksum, and a flipped bit is caught.

The damage here is what only a checksum can see: one bit of a column's stored chunk is
flipped while the chunk stays well formed (a compressed chunk is decompressed, flipped and
compressed again, its stored checksum kept), so no decompression check fails on it.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import h5py
import pytest

from pixeldrive.cli import main
from pixeldrive.data import CorruptEpisodeError, Dataset

COLUMNS = ("observations", "actions", "rewards", "terminations", "truncations", "timestamps")
CHECKSUM_BYTES = 4  # fletcher32 appends four bytes to every stored chunk


def flip_stored_bit(path: Path, column: str, byte: int = 0) -> None:
    """Flips the lowest bit of `byte` of the first chunk's data, leaving its checksum stale."""
    with h5py.File(path, "r+") as f:
        ds = f[column]
        if ds.chunks is None:  # stored contiguous (so without a checksum): flip it in place
            at = ds.id.get_offset() + byte
            f.close()
            with open(path, "r+b") as raw:
                raw.seek(at)
                value = raw.read(1)[0] ^ 1
                raw.seek(at)
                raw.write(bytes([value]))
            return
        offset = (0,) * ds.ndim
        mask, stored = ds.id.read_direct_chunk(offset)
        checksummed = "fletcher32" in ds._filters
        body = stored[:-CHECKSUM_BYTES] if checksummed else stored
        tail = stored[-CHECKSUM_BYTES:] if checksummed else b""
        data = bytearray(zlib.decompress(body) if ds.compression == "gzip" else body)
        data[byte] ^= 1
        body = zlib.compress(bytes(data)) if ds.compression == "gzip" else bytes(data)
        ds.id.write_direct_chunk(offset, body + tail, mask)


@pytest.mark.parametrize("column", COLUMNS)
def test_every_column_is_stored_with_a_checksum(sim_dataset, column) -> None:
    path, _ = sim_dataset
    with h5py.File(Dataset(path).paths[0], "r") as f:
        assert "fletcher32" in f[column]._filters, f"{column} has no checksum"


@pytest.mark.parametrize("column", COLUMNS)
def test_a_flipped_bit_that_decompresses_cleanly_fails_the_checksum(sim_dataset, column,
                                                                   capsys) -> None:
    path, captured = sim_dataset
    ds = Dataset(path)
    bad = ds.paths[1]
    flip_stored_bit(bad, column)
    with pytest.raises(CorruptEpisodeError) as exc:
        ds.episode(1)
    message = str(exc.value)
    assert "episode 1" in message and "checksum" in message
    assert exc.value.index == 1 and exc.value.path == bad
    assert len(ds.episode(0).actions) == len(captured[0]["actions"]), "others stay readable"

    report = ds.verify()
    assert report.episodes == 2 and len(report.problems) == 1
    assert "episode 1" in report.problems[0] and "checksum" in report.problems[0]

    assert main(["dataset", "verify", str(path)]) == 1
    printed = capsys.readouterr()
    out = " ".join((printed.out + printed.err).split())
    assert "checksum" in out and "1 problem(s)" in out
