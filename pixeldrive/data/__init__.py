"""Frame datasets: record sessions, read them back, verify them, import folders of frames.

A dataset is a folder with a JSON manifest and one HDF5 file per episode, each frame stored
once (gzip-compressed, checksummed) and stacks rebuilt on reading; docs/datasets.md describes
the layout in full, so other tools can read it with h5py alone.

    from pixeldrive.data import Dataset, DatasetWriter, record, import_folder
"""

from .format import (
    FORMAT,
    FORMAT_VERSION,
    RAW_FRAME_BYTES,
    CorruptEpisodeError,
    DatasetError,
    stack_indices,
)
from .importer import PRESETS, Column, import_folder, parse_mapping
from .reader import Dataset, Episode, EpisodeInfo, Step, VerifyReport
from .record import Controller, RecordingBudget, record, writer_for_env
from .writer import DatasetWriter, EpisodeSummary

__all__ = [
    "FORMAT", "FORMAT_VERSION", "PRESETS", "RAW_FRAME_BYTES", "Column", "Controller",
    "CorruptEpisodeError", "Dataset", "DatasetError", "DatasetWriter", "Episode", "EpisodeInfo",
    "EpisodeSummary", "RecordingBudget", "Step", "VerifyReport", "import_folder",
    "parse_mapping", "record", "stack_indices", "writer_for_env",
]
