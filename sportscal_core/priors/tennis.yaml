# Tennis broadcast and club-streaming cameras, ITF 23.77 x 10.97 m court (doubles). Pan 0 looks along +Y,
# positive towards +X. The court is symmetric under a half turn (prior.half_turn): the camera
# behind the right baseline is held as its twin behind the left one.
sport: tennis
about: ITF 23.77 x 10.97 m court; end camera high behind a baseline, side camera,
  club camera on the back fence
image_size: [1280, 720]
roll_deg: [-0.5, 0.5]
# Where the camera aims (optical axis on the ground): the court plus 2 m.
view_region_m: [-2.0, -2.0, 25.77, 12.97]
positions:
  - name: end
    share: 0.55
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
    share: 0.25
    about: >-
      Side camera in the stands level with the net, behind the near sideline (looking along
      +Y). Geometry assumed: 8 m up, 15 m behind the sideline; no dev footage of it.
    center_mean_m: [11.885, -15.0, 8.0]
    center_std_m: [3.0, 5.0, 3.0]
    pan_deg: [-50.0, 50.0]
    tilt_deg: [-35.0, -10.0]
    focal_length_px: [800.0, 3500.0]
    min_view_width_m: 11.0
  - name: club_end
    share: 0.2
    about: >-
      The fixed camera of a club court's match stream, on the back fence or a pole just
      behind the left baseline, looking along the court (+X) with a wide lens that keeps the
      whole court in view. Geometry: the ITF's recommended run-back behind the baseline is
      6.40 m (5.49 m at least), and such cameras hang 2-7 m up; from there the court's
      10.97 m width fills the picture at f = 500-900 px (a 70-100 deg wide lens at 1280 px).
      The club-clay clip of the dev set (yuyaox122/Tennis_ML_Analysis) is such a camera,
      which the broadcast end camera above, 16-24 m back, does not hold.
    center_mean_m: [-5.5, 5.485, 4.5]
    center_std_m: [2.0, 2.0, 1.5]
    pan_deg: [70.0, 110.0]
    tilt_deg: [-40.0, -5.0]
    focal_length_px: [450.0, 1600.0]
    min_view_width_m: 11.0
