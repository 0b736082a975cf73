# TORCS in the near chase view (the car in the middle of the picture, as the sim's "chase"
# camera): the torcs profile with another camera, and the estimator's settings and the
# off-tarmac detector fitted on frames of this view (docs/torcs.md). The road follower's
# settings are for the bumper view: none here.
extends: torcs
name: torcs-chase
description: TORCS 1.3.7 in the near chase view, with the off-tarmac detector fitted for it.

reward:
  # The estimator's view of the near chase camera (`source: estimator` uses it): the camera
  # guessed from the horizon and the car's place in the 640x480 view, the HUD and the car
  # masked. Its pixel-change speed does NOT rank TORCS's speeds (Spearman 0.07 against the
  # HUD, docs/torcs.md): at 10 Hz the ground moves metres per frame over a smooth, tiled
  # asphalt texture, so the flow locks onto wrong steps. The HUD reader (below) has it.
  options:
    camera: {height: 2.2, offset: -5.3, pitch_deg: 15.5, hfov_deg: 83.0}
    mask:
      rects: [[0.0, 0.0, 0.17, 0.14], [0.76, 0.0, 1.0, 0.3], [0.3, 0.75, 0.75, 1.0],
              [0.8, 0.7, 1.0, 1.0], [0.25, 0.33, 0.8, 0.88]]
      car_box: null
    dt: 0.1
  # Off the tarmac (grass, sand, gravel, or pressed against a wall) from the colour and
  # texture of the ground beside, behind and just ahead of the car in the near chase view
  # (x0, y0, x1, y1 fractions of the 640x480 window); the model is fitted by
  # scripts/fit_surface.py on the frames labelled by eye in tests/data/torcs_offroad.
  surface:
    patches: [[0.02, 0.55, 0.28, 0.75], [0.72, 0.55, 0.98, 0.70], [0.30, 0.34, 0.70, 0.44],
              [0.00, 0.75, 0.30, 0.95]]
    model: torcs/surface.npz
    work_width: 64
    threshold: 0.5

launch:
  vars:
    camera: 0
    fov_factor: 2

road_follower: null
