# Indoor volleyball broadcast cameras, FIVB 18 x 9 m court. Pan 0 looks along +Y, positive
# towards +X. The court is symmetric under a half turn (prior.half_turn): a camera behind the
# right end line is held as its twin behind the left one.
sport: volleyball
about: FIVB 18 x 9 m court; side, end and high corner cameras
image_size: [1280, 720]
roll_deg: [-0.5, 0.5]
focal_length_px: [800.0, 3500.0]
# Where the camera aims (optical axis on the ground): the court plus 2 m (assumed).
view_region_m: [-2.0, -2.0, 20.0, 11.0]
positions:
  - name: side
    share: 0.5
    about: >-
      Main camera in the stands behind the near sideline, level with the net: 7 m up and 12 m
      behind the sideline it sees the whole court at about f = 1200 px and looks down about
      23 deg. Minimum width 18 m, the court's length: the paper's volleyball frames (the
      group-activity dataset of Ibrahim et al., CVPR 2016) annotate all 12 players in every
      frame.
    center_mean_m: [9.0, -12.0, 7.0]
    center_std_m: [1.0, 2.0, 1.5]
    pan_deg: [-45.0, 45.0]
    tilt_deg: [-35.0, -12.0]
    min_view_width_m: 18.0
  - name: end
    share: 0.3
    about: >-
      Camera high behind the left end line looking along the court (+X), as in the PlusLiga
      clip of the dev set (openvolley/ovideo). Geometry assumed: 5-9 m up, 8-16 m behind the
      end line; it keeps the court's 9 m width in view.
    center_mean_m: [-12.0, 4.5, 7.0]
    center_std_m: [3.0, 1.5, 2.0]
    pan_deg: [70.0, 110.0]
    tilt_deg: [-40.0, -8.0]
    min_view_width_m: 9.0
  - name: corner
    share: 0.2
    about: >-
      High corner camera behind the near-left corner, looking diagonally over the court.
      Geometry assumed: 12 m up, 8 m out on both sides.
    center_mean_m: [-8.0, -8.0, 12.0]
    center_std_m: [2.0, 2.0, 3.0]
    pan_deg: [25.0, 80.0]
    tilt_deg: [-50.0, -15.0]
    min_view_width_m: 12.0
