"""Frame datasets: sequential read speed and bytes per frame on disk, against the raw 16 KiB.

Records expert driving of the sim into a temporary dataset, then times sequential reading of
the frames (`Dataset.iter_frames`), transitions with rebuilt stacks (`Dataset.iter_steps`) and
playback (`DatasetReplayEnv`). Reads run on a warm page cache (the files were just written),
which is what a training loop reading a dataset again and again sees. `--compare` stores the
same frames in other layouts (uncompressed, gzip 6 and LZF HDF5, compressed npz, and Minari
when it is installed) to show why the dataset uses gzip level 1.

    python benchmarks/dataset_read.py [--episodes 4] [--steps 750] [--compare] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
from host import host

import pixeldrive  # noqa: F401  (registers Race-v0)
from pixeldrive.controllers import sim_controller
from pixeldrive.data import RAW_FRAME_BYTES, Dataset, record, writer_for_env
from pixeldrive.envs.dataset import DatasetReplayEnv
from pixeldrive.episodes import run_episode


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def measure_dataset(root: Path, episodes: int, steps: int, repeats: int) -> dict:
    # one track, random start points: the track texture is painted once, before the clock runs
    env = gym.make("pixeldrive/Race-v0", track_seed=0, start="random", max_steps=steps)
    env.reset(seed=0)
    t = time.perf_counter()
    with writer_for_env(root, env, source="sim") as w:
        summaries = record(env, sim_controller("expert", env, 0), episodes, w, seed=0)
    record_s = time.perf_counter() - t
    ds = Dataset(root)
    frames = sum(s.steps + 1 for s in summaries)
    n_steps = sum(s.steps for s in summaries)

    def read_frames():
        for f in ds.iter_frames():
            f.sum(dtype=np.uint64)  # touch every byte, as a consumer would

    def read_steps():
        for step in ds.iter_steps():
            step.obs.sum()

    def replay():
        env = DatasetReplayEnv(ds)
        for pos in range(len(ds)):
            run_episode(env, lambda obs: None, options={"episode": pos})

    read_s = best_of(read_frames, repeats)
    steps_s = best_of(read_steps, 1)
    replay_s = best_of(replay, 1)
    file_bytes = sum(p.stat().st_size for p in ds.paths)
    return {
        "episodes": len(ds), "steps": n_steps, "frames": frames,
        "record_steps_per_s": n_steps / record_s,
        "read_frames_per_s": frames / read_s,
        "iter_steps_per_s": n_steps / steps_s,
        "replay_env_steps_per_s": n_steps / replay_s,
        "stored_bytes_per_frame": ds.bytes_per_frame(),
        "file_bytes_per_frame": file_bytes / frames,
        "raw_bytes_per_frame": RAW_FRAME_BYTES,
        "compression_ratio": RAW_FRAME_BYTES / ds.bytes_per_frame(),
    }, np.concatenate(list(ds.iter_frames()))


def compare_layouts(frames: np.ndarray, folder: Path, repeats: int) -> dict:
    out = {}
    n = len(frames)
    layouts = {"hdf5 uncompressed": (None, None), "hdf5 gzip 1 (used)": ("gzip", 1),
               "hdf5 gzip 6": ("gzip", 6), "hdf5 lzf (h5py only)": ("lzf", None)}
    for name, (comp, level) in layouts.items():
        path = folder / f"{name.split(' (')[0].replace(' ', '_')}.h5"
        t = time.perf_counter()
        with h5py.File(path, "w") as f:
            f.create_dataset("observations", data=frames, chunks=(32, *frames.shape[1:]),
                             compression=comp, compression_opts=level, fletcher32=True)
        write = time.perf_counter() - t

        def read(path=path):
            with h5py.File(path, "r") as f:
                f["observations"][()]
        out[name] = {"bytes_per_frame": path.stat().st_size / n, "write_frames_per_s": n / write,
                     "read_frames_per_s": n / best_of(read, repeats)}
    path = folder / "frames.npz"
    t = time.perf_counter()
    np.savez_compressed(path, observations=frames)
    write = time.perf_counter() - t
    out["npz deflate"] = {
        "bytes_per_frame": path.stat().st_size / n, "write_frames_per_s": n / write,
        "read_frames_per_s": n / best_of(
            lambda: np.load(path, allow_pickle=False)["observations"], repeats)}
    out.update(compare_minari(frames, folder, repeats))
    return out


def compare_minari(frames: np.ndarray, folder: Path, repeats: int) -> dict:
    """Minari's HDF5 storage, one file for all episodes, lossless or JPEG (its default)."""
    try:
        os.environ["MINARI_DATASETS_PATH"] = str(folder / "minari")
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError:
        return {"minari": "not installed"}
    space = gym.spaces.Box(0, 255, frames.shape[1:], np.uint8)
    actions = gym.spaces.Box(np.array([-1, 0, 0], np.float32), np.ones(3, np.float32))
    k = len(frames) - 1
    buf = EpisodeBuffer(id=0, observations=list(frames), actions=[actions.sample()] * k,
                        rewards=[0.0] * k, terminations=[False] * k,
                        truncations=[False] * (k - 1) + [True])
    out = {}
    for jpeg in (False, True):
        name = f"minari {'jpeg (lossy)' if jpeg else 'lossless'}"
        ds_id = f"bench/frames{int(jpeg)}-v0"
        t = time.perf_counter()
        minari.create_dataset_from_buffers(ds_id, [buf], observation_space=space,
                                           action_space=actions, algorithm_name="bench",
                                           jpeg_encoding=jpeg)
        write = time.perf_counter() - t
        root = folder / "minari" / "bench" / f"frames{int(jpeg)}-v0"
        size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())

        def read(ds_id=ds_id):
            for ep in minari.load_dataset(ds_id).iterate_episodes():
                ep.observations.sum()
        got = next(minari.load_dataset(ds_id).iterate_episodes()).observations
        out[name] = {"bytes_per_frame": size / len(frames),
                     "write_frames_per_s": len(frames) / write,
                     "read_frames_per_s": len(frames) / best_of(read, repeats),
                     "max_pixel_error": int(np.abs(got.astype(int) - frames).max())}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=4, help="episodes to record")
    ap.add_argument("--steps", type=int, default=750, help="steps per episode")
    ap.add_argument("--repeats", type=int, default=3, help="timed reads; the best is kept")
    ap.add_argument("--compare", action="store_true", help="also time other layouts")
    ap.add_argument("--out", default="benchmarks/results/dataset_read.json")
    args = ap.parse_args()

    results: dict = {"machine": host() | {"h5py": h5py.__version__,
                                           "hdf5": h5py.version.hdf5_version},
                     "note": "reads on a warm page cache; frames are sim frames, 128x128 gray"}
    folder = Path(tempfile.mkdtemp(prefix="pixeldrive-bench-"))
    try:
        res, frames = measure_dataset(folder / "ds", args.episodes, args.steps, args.repeats)
        results["dataset"] = res
        print(f"recorded {res['episodes']} episodes, {res['steps']:,} steps "
              f"({res['record_steps_per_s']:,.0f} steps/s, sim + compression + writes)")
        print(f"sequential read: {res['read_frames_per_s']:10,.0f} frames/s")
        print(f"steps with stacks: {res['iter_steps_per_s']:8,.0f} steps/s   replay env: "
              f"{res['replay_env_steps_per_s']:,.0f} steps/s")
        print(f"bytes per frame on disk: {res['stored_bytes_per_frame']:,.0f} stored frame "
              f"({res['file_bytes_per_frame']:,.0f} with every column) vs {RAW_FRAME_BYTES:,} "
              f"raw = {res['compression_ratio']:.2f}x smaller")
        if args.compare:
            results["layouts"] = compare_layouts(frames[:3000], folder, args.repeats)
            for name, r in results["layouts"].items():
                if isinstance(r, str):
                    print(f"  {name:24s} {r}")
                    continue
                extra = f"  max pixel error {r['max_pixel_error']}" if "max_pixel_error" in r \
                    else ""
                print(f"  {name:24s} {r['bytes_per_frame']:8,.0f} B/frame  write "
                      f"{r['write_frames_per_s']:8,.0f} f/s  read {r['read_frames_per_s']:8,.0f}"
                      f" f/s{extra}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    results["targets"] = {"read_frames_per_s": 5000}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
