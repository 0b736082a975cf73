# TORCS 1.3.7 as packaged by Debian/Ubuntu (`apt-get install torcs`), driven with the arrow
# keys of its default human driver. See docs/screen.md for running it under Xvfb.
name: torcs
description: TORCS 1.3.7 (Debian package), a human-driver race driven through XTest arrow keys.

# TORCS names its GLUT window after the program it runs (…/torcs-bin); 640x480 by default.
window: torcs
match: substring
crop: null   # e.g. "0,0,640,400" to leave out the dashboard at the bottom

actuator: xtest
keys: {left: Left, right: Right, accel: Up, brake: Down, period: 0.1}
max_steer_rate: 8.0

# The same 0.1 s decisions as Race-v0.
control_hz: 10
max_steps: 3000

# Esc opens the race menu; Return on its first entry restarts the race.
reset:
  keys:
    - {key: Escape, hold: 0.05, after: 0.5}
    - {key: Return, hold: 0.05, after: 0.5}
  settle: 3.0

# TORCS's picture is never perfectly still (the dashboard and smoke animate), so the stuck
# detector allows a little more change than for the built-in window.
reward:
  source: constant
  value: 0.0
  stuck_steps: 50
  stuck_threshold: 1.0

start_hint: start TORCS on this display (`torcs &`) and begin a race (Race > Quick Race > New
  Race); see docs/screen.md
