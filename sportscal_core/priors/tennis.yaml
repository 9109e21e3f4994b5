# Tennis broadcast cameras, ITF 23.77 x 10.97 m court (doubles). Pan 0 looks along +Y,
# positive towards +X. The court is symmetric under a half turn (prior.half_turn): the camera
# behind the right baseline is held as its twin behind the left one.
sport: tennis
about: ITF 23.77 x 10.97 m court; end camera high behind a baseline, side camera
image_size: [1280, 720]
roll_deg: [-0.5, 0.5]
# Where the camera aims (optical axis on the ground): the court plus 2 m.
view_region_m: [-2.0, -2.0, 25.77, 12.97]
positions:
  - name: end
    share: 0.7
    about: >-
      The main camera, high behind the left baseline looking along the court (+X, pan near
      +90 deg). Geometry assumed: 12-14 m up, 16-24 m behind the baseline; the spread (std
      4 m back and up) also covers the higher, farther camera of the Roland-Garros stills of
      the dev set, which the earlier 2 m spread missed.
    center_mean_m: [-20.0, 5.485, 13.0]
    center_std_m: [4.0, 1.0, 4.0]
    pan_deg: [75.0, 105.0]
    tilt_deg: [-38.0, -12.0]
    focal_length_px: [1000.0, 3500.0]
  - name: side
    share: 0.3
    about: >-
      Side camera in the stands level with the net, behind the near sideline (looking along
      +Y). Geometry assumed: 8 m up, 15 m behind the sideline; no dev footage of it.
    center_mean_m: [11.885, -15.0, 8.0]
    center_std_m: [3.0, 5.0, 3.0]
    pan_deg: [-50.0, 50.0]
    tilt_deg: [-35.0, -10.0]
    focal_length_px: [800.0, 3500.0]
    min_view_width_m: 11.0
