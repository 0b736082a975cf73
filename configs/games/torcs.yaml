# TORCS 1.3.7 as packaged by Debian/Ubuntu (`apt-get install torcs`), driven with the arrow
# keys of its default human driver. `launch` starts it from nothing on a private Xvfb (see
# docs/screen.md); without --headless, start it and a race yourself.
name: torcs
description: TORCS 1.3.7 (Debian package), a human-driver race driven through XTest arrow keys.

# TORCS names its GLUT window after the program it runs (…/torcs-bin); 640x480 by default.
window: torcs
match: substring
crop: null   # e.g. "0,0,640,400" to leave out the dashboard at the bottom
# TORCS's "G graph" (bottom right) draws the car's own steer, throttle and brake: blanked in
# what the agent sees, or a clone learns to repeat the bars instead of reading the road
mask: ["468,340,172,112"]

actuator: xtest
keys: {left: Left, right: Right, accel: Up, brake: Down, period: 0.1}
max_steer_rate: 8.0

# The same 0.1 s decisions as Race-v0.
control_hz: 10
max_steps: 3000

# Esc opens the race menu; Return on its first entry restarts the race. The car then waits
# for the start lights: `countdown` seconds in which nothing the agent does moves it.
reset:
  keys:
    - {key: Escape, hold: 0.05, after: 0.5}
    - {key: Return, hold: 0.05, after: 0.5}
  settle: 1.0
  countdown: 3.0

# The near chase view (camera 0) with the pixel reward and the off-tarmac detector fitted for it:
# torcs-chase.yaml. TORCS's picture is never perfectly still (the dashboard and smoke animate), so the stuck
# detector allows a little more change than for the built-in window.
reward:
  source: constant
  value: 0.0
  stuck_steps: 50
  stuck_threshold: 1.0
  stuck_speed: 3   # km/h on the HUD: a car against a wall, wheels spinning, still shows a moving picture
  # a car lost on the grass or in a run-off area crawls on for minutes; on the road, past the
  # start, the clones' drives never stayed under 50 km/h for even 1 s
  crawl_speed: 50
  crawl_steps: 100

launch:
  requires: [/usr/lib/x86_64-linux-gnu/torcs/torcs-bin, /usr/share/games/torcs]
  install_hint: sudo apt-get install torcs
  # The game binary itself, not the /usr/games/torcs wrapper: a direct child can be stopped
  # for sure. The wrapper's two jobs are done here: its environment and, in `setup`, its
  # first-start script that fills $HOME/.torcs.
  command: [/usr/lib/x86_64-linux-gnu/torcs/torcs-bin, -l, "{home}/.torcs",
            -L, /usr/lib/x86_64-linux-gnu/torcs, -D, /usr/share/games/torcs]
  cwd: /usr/share/games/torcs
  home: private   # HOME is a fresh folder: the user's ~/.torcs stays untouched
  env:
    LD_LIBRARY_PATH: /usr/lib/x86_64-linux-gnu/torcs/lib
    ALSOFT_DRIVERS: "null"   # no sound device under Xvfb
    # llvmpipe renders on one thread instead of one per core: ~105 % of a core instead of
    # ~150 % and ~30 fps instead of ~37 at 640x480, leaving the agent's loop a core
    LP_NUM_THREADS: "1"
  setup:
    - command: [bash, -c, 'mkdir -p "$HOME/.torcs" && bash /usr/lib/x86_64-linux-gnu/torcs/setup_linux.sh "$HOME/.torcs"']
      cwd: /usr/share/games/torcs
  tracks:
    glob: /usr/share/games/torcs/tracks/*/*
    default: g-track-1
  vars:
    laps: 20
    width: 640
    height: 480
    camera: 4          # bumper (0: near chase, as torcs-chase.yaml uses)
    fov_factor: 0.3
  display_size: 800x600
  timeout: 30
  edits:
    # picture: window size, no sound
    - {file: .torcs/config/screen.xml, section: Screen Properties, attribute: x, value: "{width}", kind: num}
    - {file: .torcs/config/screen.xml, section: Screen Properties, attribute: y, value: "{height}", kind: num}
    - {file: .torcs/config/screen.xml, section: Screen Properties, attribute: fullscreen, value: "no"}
    - {file: .torcs/config/sound.xml, section: Sound Settings, attribute: state, value: disabled}
    - {file: .torcs/config/sound.xml, section: Menu Music, attribute: enable, value: disabled}
    # camera: the bumper view (F2's fifth, no car body): the road ahead fills the picture; the
    # near chase view (camera 0) hides it behind the car. fov factor 0.3 instead of 2 draws
    # less distant scenery: ~45 fps instead of ~14 with llvmpipe at 640x480 (TORCS's counter)
    - {file: .torcs/config/graph.xml, section: Display Mode/Player, attribute: camera, value: "{camera}", kind: num}
    - {file: .torcs/config/graph.xml, section: Display Mode/Player, attribute: camera head list, value: "0", kind: num}
    - {file: .torcs/config/graph.xml, section: Graphic, attribute: fov factor, value: "{fov_factor}", kind: num}
    # the race: one human driver in car7-trb1 on {track}, {laps} laps
    - {file: .torcs/config/raceman/quickrace.xml, section: Tracks/1, attribute: name, value: "{track}"}
    - {file: .torcs/config/raceman/quickrace.xml, section: Tracks/1, attribute: category, value: "{category}"}
    - {file: .torcs/config/raceman/quickrace.xml, section: Quick Race, attribute: laps, value: "{laps}", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, remove: true}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: maximum number, value: "40", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: focused module, value: human}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: focused idx, value: "1", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers/1, attribute: idx, value: "1", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers/1, attribute: module, value: human}
    - {file: .torcs/drivers/human/human.xml, section: Robots/index/1, attribute: car name, value: car7-trb1}
    # Quirk: with the automatic gearbox, braking at standstill engages reverse and the car
    # backs away at up to ~80 km/h; the binary's `auto reverse` switch (absent from the stock
    # file) set to no keeps it standing (measured on g-track-1).
    - {file: .torcs/drivers/human/preferences.xml, section: Preferences/Drivers/1, attribute: auto reverse, value: "no"}
    # Keyboard steering: while a key is held the human driver ramps its steer by
    # dt / `steer sensitivity` per physics step (the binary stores the inverse of the file's
    # value) and drops it to 0 on release. The stock 0.8 (from the "mouse" section, driver 1's
    # default control) ramps 1.25/s, so a 30 ms press per 0.1 s period barely steers; 0.01
    # reaches full lock within one 20 ms step, making the keys bang-bang and the duty cycle an
    # average steer. `steer speed sensitivity` (divided by 100) 0: no fading with speed.
    # Measured on g-track-1 at ~58 km/h, steer 0.3 for 1 s (horizon band shift, 640 px wide):
    # stock 8.8 px (13 px drift while steering 0), 0.01: 86 px (15 px drift); 100: 6.4 px.
    - {file: .torcs/drivers/human/preferences.xml, section: Preferences/Drivers/1, attribute: steer sensitivity, value: "0.01", kind: num}
    - {file: .torcs/drivers/human/preferences.xml, section: Preferences/Drivers/1, attribute: steer speed sensitivity, value: "0", kind: num}
  # `record --controller game`: TORCS's robot inferno (its car7-trb1 slot, 9) races in place
  # of the human, the camera the profile chose following it (TORCS keeps cameras per driver)
  game_driver_edits:
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, remove: true}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: maximum number, value: "40", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: focused module, value: inferno}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers, attribute: focused idx, value: "9", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers/1, attribute: idx, value: "9", kind: num}
    - {file: .torcs/config/raceman/quickrace.xml, section: Drivers/1, attribute: module, value: inferno}
    - {file: .torcs/config/graph.xml, section: Display Mode/inferno 9, attribute: camera, value: "{camera}", kind: num}
    - {file: .torcs/config/graph.xml, section: Display Mode/inferno 9, attribute: camera head list, value: "0", kind: num}
  # splash → Race → Quick Race → New Race
  start_keys:
    - {key: Return, hold: 0.05, after: 2.0}
    - {key: Return, hold: 0.05, after: 1.0}
    - {key: Return, hold: 0.05, after: 1.0}
    - {key: Return, hold: 0.05, after: 6.0}

# The HUD at 640x480: the speed in km/h, blue seven-segment digits in the speedometer, and the
# lap counter ("2 / 20") on the board top-left. Glyph sets built by scripts/learn_hud_glyphs.py
# from the labelled crops in tests/data/torcs_hud.
# The G graph's bars at 640x480 (TORCS draws boards on an 800x600 plane: 0.8 px a unit): from
# the corner (560, 400), steer 100 units to the left for full left lock, throttle 50 up,
# brake 50 down, 4 units thick, pure blue. What `record --controller game` stores as the robot's controls.
control_gauge: {origin: [560, 400], steer_px: 80, pedal_px: 40, ink: [0, 0, 255], tolerance: 60}

hud:
  speed: {region: [350, 452, 50, 24], ink: [0, 0, 255], tolerance: 80, glyphs: torcs/glyphs/speed.npz}
  lap: {region: [58, 22, 38, 10], ink: [255, 255, 255], tolerance: 90, pattern: '(\d+)/\d+', glyphs: torcs/glyphs/lap.npz}

# The HUD's speed redrawn as a bar inside the blanked G graph (pixels 96-124 x 100-109 of the
# 128x128 frame): the dials' needles are a few pixels at that size, and a clone that cannot
# tell its speed cannot learn when to brake (docs/torcs.md).
speed_bar: {box: [0.75, 0.78, 0.23, 0.08], full_scale_kmh: 300}

# The scripted teacher (pixeldrive.road_follower) for this view: asphalt is gray (saturation
# under 40, V 55-160) and smooth; walls are textured, edge lines and grass saturated. Rows are
# fractions of the 480-pixel height: the horizon of the bumper view is at ~0.5. The yellow and
# white edge lines (the defaults' colours match TORCS's) cut the mask; no width prior is set.
road_follower:
  max_saturation: 40
  min_value: 55
  max_value: 160
  max_texture: 6.0
  near_row: 0.72
  far_row: 0.54
  horizon_row: 0.5
  kp: 1.2
  kh: 1.5
  kd: 0.5
  # with the bang-bang keys (launch.edits) these gains hold the lane on g-track-1; 120 km/h
  # with the bend slow-down from a far/near gap of 0.3 drove 2 laps in 200 s once (mean 88
  # km/h, ~1:32 a lap) and once 1 lap (1:32.9) before hitting the pit-straight wall; 100 km/h
  # with bend_slow 0.5 drove 1 lap in ~1:47, 120 with 0.5 crashed in the first bend after the
  # line. It still strays into the pit lane at times.
  max_speed: 120
  min_speed: 50
  bend_slow: 0.3

# The DAgger teacher built from the robot's drives (pixeldrive.line_teacher, `pixeldrive dataset
# relabel`): a frame is registered against the robot's frames of the same track by the
# flat-road warp (the bumper view's horizon at half the height), then labelled with the robot's
# steer there plus 3.8 x the yaw and 0.6 x the offset (fractions of the width), and the pedals
# for 0.6 x the robot's speed there. The gains follow the Stanley controller for this camera
# (about 82 degrees across, 21 degrees of lock): a yaw of 0.01 of the width is 0.8 degrees of
# heading, 0.04 of lock; an offset of 0.1 at the bottom row is about 0.16 m (the camera ~0.6 m
# up), which at 72 km/h and a gain of 2.5/s wants 1.1 degrees of wheel. On the robot's later
# laps against its first ones the matched place's speed correlates 0.98 with the car's.
line_teacher:
  horizon_row: 0.5
  max_offset: 0.6
  offsets: 25
  max_yaw: 0.16
  yaws: 17
  steer_per_yaw: 3.8
  steer_per_offset: 0.6
  offset_speed_kmh: 72
  speed_scale: 0.6
  # off the robot's road (a run-off area, the grass) no place matches: frames matched on the
  # road cost 0.001-0.007, the grid slot and the run-off 0.01-0.05, so an episode is cut
  # where the median over 3 s first rises above 0.01, and starts where it first drops below
  lost_cost: 0.01
  lost_steps: 30

start_hint: start TORCS on this display (`torcs &`) and begin a race (Race > Quick Race > New
  Race), or run with --headless to have it started; see docs/screen.md
