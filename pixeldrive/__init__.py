"""pixeldrive: a driving agent that sees only pixels and acts only through a controller.

Importing the package registers the gymnasium envs (``gymnasium.make("pixeldrive/Race-v0")``).
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

if "pixeldrive/Race-v0" not in registry:
    register(id="pixeldrive/Race-v0", entry_point="pixeldrive.envs.race:RaceEnv")
if "pixeldrive/Screen-v0" not in registry:
    register(id="pixeldrive/Screen-v0", entry_point="pixeldrive.envs.screen:ScreenEnv")
