# The built-in sim in a window: `pixeldrive window` (or `pixeldrive play --source screen
# --game pixeldrive --headless`, which starts one on a virtual display). Every field of a game
# profile appears here; copy this file to describe another game.
name: pixeldrive
description: The built-in racing sim shown by `pixeldrive window`, driven with the arrow keys.

# What to capture: a window title (matched as `substring`, `exact` or `regex`) or a fixed
# screen `region` ("x,y,w,h" or "monitor:N"). `crop` ("x,y,w,h" inside the window's client
# area) leaves out a HUD or a dashboard.
window: pixeldrive
match: exact
region: null
crop: null

# How to drive: xtest (keyboard, duty-cycled for analog values), uinput (Linux virtual Xbox
# 360 pad), vjoy or vgamepad (Windows), null (send nothing: watch a human drive).
actuator: xtest
keys: {left: Left, right: Right, accel: Up, brake: Down, period: 0.1}
gamepad: {name: pixeldrive virtual gamepad, device_id: 1, steer_axis: X, accel_axis: RZ,
          brake_axis: Z}
max_steer_rate: 8.0   # steer units per second (full left to full right in 0.25 s); null: none

# Decisions per second. Race-v0 decides every 0.1 s (5 physics steps of 0.02 s), so a policy
# trained there sees the same timing at 10 Hz.
control_hz: 10
max_steps: 3000

# Keys pressed at every reset, then `settle` seconds of waiting. Esc puts the car back on the
# grid in `pixeldrive window`.
reset:
  keys:
    - {key: Escape, hold: 0.05, after: 0.1}
  settle: 0.3

# constant: `value` per step, and the episode ends when the picture barely changes (mean
# gray change below `stuck_threshold`) for `stuck_steps` steps. estimator: the pixel reward
# estimator (pixeldrive.reward.RewardEstimator, with `options` as its keyword arguments).
reward:
  source: constant
  value: 0.0
  stuck_steps: 50
  stuck_threshold: 0.5
  offroad_grace: 0
  offroad_penalty: 20.0
  options: {}

# XTest keys go to the window with the keyboard focus; give it to the game at every reset.
focus: true

# The HUD's speed (needs a `hud.speed` field) drawn as a white bar into a box of the agent's
# frames, x, y, width, height as fractions of the frame, `full_scale_kmh` filling it: for a
# game whose speedometer is too small for the CNN at 128x128 (configs/games/torcs.yaml).
speed_bar: null

# --headless starts a virtual display and runs this on it.
launch:
  builtin: true
  args: [--size, 640x480, --camera, chase, --fps, "30"]
  timeout: 20
start_hint: run `pixeldrive window` on this display, or add --headless
