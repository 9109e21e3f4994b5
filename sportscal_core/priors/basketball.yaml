# Basketball broadcast cameras, FIBA 28 x 15 m court. Pan 0 looks along +Y, positive towards
# +X. The court is symmetric under a half turn (prior.half_turn): a camera behind the right
# baseline is held as its twin behind the left one.
sport: basketball
about: FIBA 28 x 15 m court; side, end and high corner cameras
image_size: [1280, 720]
roll_deg: [-0.5, 0.5]
focal_length_px: [700.0, 3500.0]
# Where the camera aims (optical axis on the ground): the court plus 2 m (assumed: no real
#   footage of this sport calibrates yet).
view_region_m: [-2.0, -2.0, 30.0, 17.0]
positions:
  - name: side
    share: 0.5
    about: >-
      Main camera high in the stands at half court behind the near sideline: 8 m up and 10 m
      back it looks down about 25 deg at the court centre. Keeps at least a half court (14 m)
      in view (assumed).
    center_mean_m: [14.0, -10.0, 8.0]
    center_std_m: [1.5, 2.0, 2.0]
    pan_deg: [-50.0, 50.0]
    tilt_deg: [-35.0, -12.0]
    min_view_width_m: 14.0
  - name: end
    share: 0.3
    about: >-
      Camera behind the left baseline looking along the court (+X). Geometry assumed: 4-8 m
      up, 6-14 m behind the baseline; keeps 10 m in view.
    center_mean_m: [-10.0, 7.5, 6.0]
    center_std_m: [2.0, 1.5, 2.0]
    pan_deg: [70.0, 110.0]
    tilt_deg: [-40.0, -8.0]
    min_view_width_m: 10.0
  - name: corner
    share: 0.2
    about: >-
      High corner camera behind the near-left corner. Geometry assumed: 12 m up, 6-8 m out.
    center_mean_m: [-6.0, -8.0, 12.0]
    center_std_m: [2.0, 2.0, 3.0]
    pan_deg: [25.0, 80.0]
    tilt_deg: [-50.0, -15.0]
    min_view_width_m: 12.0
