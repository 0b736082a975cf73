"""pixeldrive: a driving agent that sees only pixels and acts only through a controller.

Importing the package registers the gymnasium envs (``gymnasium.make("pixeldrive/Race-v0")``).
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

#: Race-v0's episode limit: `RaceEnv(max_steps=...)`'s default and the registered
#: `spec.max_episode_steps` (what SB3, rl-zoo and Minari read). A `gym.make` with another
#: `max_steps` should pass `max_episode_steps` alike; the env truncates at the sooner of the two.
RACE_MAX_STEPS = 3000

if "pixeldrive/Race-v0" not in registry:
    register(id="pixeldrive/Race-v0", entry_point="pixeldrive.envs.race:RaceEnv",
             max_episode_steps=RACE_MAX_STEPS)
if "pixeldrive/Screen-v0" not in registry:
    register(id="pixeldrive/Screen-v0", entry_point="pixeldrive.envs.screen:ScreenEnv")
