# Soccer broadcast cameras, FIFA 105 x 68 m pitch. Each position's `about` says where its
# numbers come from. "Eagle fits": free-centre PTZ fits (sportscal_core.camera_fit) of the
# ground-truth homographies of the DEV part of the Eagle Premier League stills (nreHieW/Eagle,
# 111 labelled dev stills; the held-out third was not looked at), made by
# `sportscal footage cameras eagle_premier_league`.
# A camera and its half-turned twin (the reverse angle of a main camera, the camera behind
# the other goal, a 16 m camera on the far side) see the same markings (prior.half_turn), so
# each pair is held once.
sport: soccer
about: FIFA 105 x 68 m pitch; main, near main, 16 m left and right, high and behind-goal cameras
image_size: [1280, 720]
roll_deg: [-1.0, 1.0]
focal_length_px: [1000.0, 6000.0]
positions:
  - name: main
    share: 0.35
    about: >-
      WorldCup 2014 main camera (as worldcup.yaml): centre mean/std from camera_stats.json,
      angle ranges from PTZ fits of the 209 training homographies, roll +-0.5 deg.
    center_mean_m: [52.366, -45.157, 16.822]
    center_std_m: [2.232, 9.383, 2.949]
    pan_deg: [-45.0, 45.0]
    tilt_deg: [-17.0, -5.0]
    roll_deg: [-0.5, 0.5]
    view_region_m: [-14.0, 11.0, 145.0, 77.0]
  - name: main_near
    share: 0.2
    about: >-
      Main camera of smaller stadiums, close to the touchline. Eagle fits (45 stills):
      centre mean (53.0, -17.9, 12.1) m, std (2.7, 3.0, 2.4), y -26.6..-9.9, z 8.5..19.4;
      pan -44.4..43.6 deg, tilt -15.5..-7.5, f 2523..4029 px at 1280 wide. Std and ranges
      widened a little. Tilt down to -26 deg and the centre's y and z spread widened for
      the steeper main cameras of stadiums with the stand close to the pitch: the Japan
      qualifier clip (dev) fits at (54, -25, 16.5) m, tilt -18.9..-23.9 deg, f 1255..1943 px
      (its tracked poses), outside every position's tilt range before.
    center_mean_m: [53.0, -17.9, 12.1]
    center_std_m: [3.0, 5.0, 3.0]
    pan_deg: [-50.0, 50.0]
    tilt_deg: [-26.0, -6.0]
    view_region_m: [-14.0, 11.0, 145.0, 77.0]
  - name: sixteen_left
    share: 0.1
    about: >-
      Camera level with the left 16 m line. Eagle fits (8 stills): centre mean
      (13.4, -25.9, 12.5) m, std (5.3, 8.6, 1.8), y -38.4..-17.7; pan -14.8..6.5 deg,
      tilt -13.3..-11.0, f 1590..6110 px. Pan range widened to the whole left half.
    center_mean_m: [14.0, -26.0, 12.5]
    center_std_m: [3.0, 8.0, 2.0]
    pan_deg: [-45.0, 35.0]
    tilt_deg: [-20.0, -6.0]
    view_region_m: [-10.0, -5.0, 70.0, 73.0]
  - name: sixteen_right
    share: 0.1
    about: >-
      Camera level with the right 16 m line. Eagle fits (12 stills): centre mean
      (88.7, -28.1, 12.5) m, std (1.0, 10.3, 1.6), y -40.9..-17.4; pan -17.7..11.5 deg,
      tilt -13.5..-10.1, f 1962..3660 px. The mirror image of sixteen_left.
    center_mean_m: [91.0, -26.0, 12.5]
    center_std_m: [3.0, 8.0, 2.0]
    pan_deg: [-35.0, 45.0]
    tilt_deg: [-20.0, -6.0]
    view_region_m: [35.0, -5.0, 115.0, 73.0]
  - name: high
    share: 0.1
    about: >-
      High tactical / high 18-yard cameras. Eagle fits (7 stills): centre z 25.3..27.2 m,
      y -35.8..-32.4, x 18.6..80.8; tilt -27.3..-15.9 deg, f 1622..4688 px. Spread along
      the touchline (x std 20 m) to cover both high 18-yard cameras and a tactical one at
      the halfway line.
    center_mean_m: [52.5, -35.0, 27.0]
    center_std_m: [20.0, 4.0, 3.0]
    pan_deg: [-55.0, 55.0]
    tilt_deg: [-35.0, -12.0]
    view_region_m: [-5.0, -5.0, 110.0, 73.0]
  - name: behind_goal
    share: 0.15
    about: >-
      High camera behind the left goal, looking along the pitch (+X, pan near +90 deg).
      Eagle fits (19 stills): centre mean (-35.7, 32.5, 15.3) m, std (9.1, 3.2, 2.2),
      x -49.3..-16.4, y 24.4..36.6, z 11.8..19.1; f 1139..3703 px.
    center_mean_m: [-36.0, 33.0, 15.5]
    center_std_m: [8.0, 3.0, 2.5]
    pan_deg: [55.0, 125.0]
    tilt_deg: [-30.0, -5.0]
    view_region_m: [-5.0, -5.0, 110.0, 73.0]
