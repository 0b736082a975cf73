"""Training with many env actors and one learner, on Ray (the `distributed` extra).

`pixeldrive train --workers N` runs N Ray actors (`actor.EnvActor`), each with its own env and
a copy of the policy, and one learner in the driver process (`learner.DistributedTrainer`),
which owns the replay memory, the optimizers, the run folder and its checkpoints. Actors send
pieces of episodes as `segments.Segment` (every frame once, as the replay stores them); the
learner publishes the policy's weights to them every `distributed.publish_interval` updates.

Ray is imported only here and in the modules below, never by the one-process trainer.
"""

from __future__ import annotations

from types import ModuleType

INSTALL_HINT = "pip install 'pixeldrive[distributed]'"


def require_ray() -> ModuleType:
    """The `ray` module, or one clear ImportError naming the extra that installs it."""
    try:
        import ray
    except ImportError:
        raise ImportError(f"--workers needs Ray, which is not installed: {INSTALL_HINT}") from None
    return ray
