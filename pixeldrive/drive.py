"""The `pixeldrive sim` demo: a scripted driver on the sim, and the video of it."""

from __future__ import annotations

from collections.abc import Callable

from .controllers import sim_controller
from .envs.race import RaceEnv
from .episodes import EpisodeStats, run_episodes
from .video import VideoWriter


def sim_demo(controller: str = "expert", episodes: int = 1, video: str | None = None,
             track_seed: int | str = 0, difficulty: str = "normal", camera: str = "chase",
             seed: int | None = 0, laps: int = 1, max_steps: int = 3000,
             on_episode: Callable[[EpisodeStats], None] | None = None) -> list[EpisodeStats]:
    """Drive the sim with a scripted controller; write a video of every episode if asked."""
    env = RaceEnv(track_seed=track_seed, difficulty=difficulty, camera=camera, laps=laps,
                  max_steps=max_steps, render_mode="rgb_array" if video else None)
    act = sim_controller(controller, env, seed)
    writer = VideoWriter(video, env.metadata["render_fps"], env.render_size) if video else None
    try:
        results = run_episodes(env, act, episodes, seed=seed, on_episode=on_episode,
                               on_frame=writer.write if writer else None)
    except BaseException:
        if writer:
            writer.close(keep=writer.frames > 0)
        raise
    if writer:
        writer.close()
    return results
