# Ice hockey broadcast cameras, IIHF 60 x 30 m rink. Pan 0 looks along +Y, positive towards
# +X. The rink is symmetric under a half turn (prior.half_turn): a camera behind the right end
# boards is held as its twin behind the left ones.
sport: ice_hockey
about: IIHF 60 x 30 m rink; side, end and high corner cameras
image_size: [1280, 720]
roll_deg: [-0.5, 0.5]
focal_length_px: [800.0, 4000.0]
# Where the camera aims (optical axis on the ground): the rink plus 2 m (assumed: no real
#   footage of this sport calibrates yet).
view_region_m: [-2.0, -2.0, 62.0, 32.0]
positions:
  - name: side
    share: 0.5
    about: >-
      Main camera in the upper stands at the centre red line behind the near boards: 12 m up
      and 15 m back it looks down about 22 deg at centre ice. Keeps a quarter of the rink
      (15 m) in view (assumed).
    center_mean_m: [30.0, -15.0, 12.0]
    center_std_m: [2.0, 3.0, 2.0]
    pan_deg: [-55.0, 55.0]
    tilt_deg: [-35.0, -10.0]
    min_view_width_m: 15.0
  - name: end
    share: 0.3
    about: >-
      Camera high behind the left end boards looking along the rink (+X). Geometry assumed:
      8-12 m up, 9-15 m behind the end boards; keeps 15 m in view.
    center_mean_m: [-12.0, 15.0, 10.0]
    center_std_m: [3.0, 2.0, 2.0]
    pan_deg: [70.0, 110.0]
    tilt_deg: [-40.0, -8.0]
    min_view_width_m: 15.0
  - name: corner
    share: 0.2
    about: >-
      High corner camera behind the near-left corner. Geometry assumed: 15 m up, 8-12 m out.
    center_mean_m: [-8.0, -12.0, 15.0]
    center_std_m: [3.0, 3.0, 3.0]
    pan_deg: [25.0, 80.0]
    tilt_deg: [-50.0, -15.0]
    min_view_width_m: 15.0
