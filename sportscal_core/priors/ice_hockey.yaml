# Ice hockey main camera: upper stands at the centre red line, behind the near boards.
# Geometry: rink 60 x 30 m; 12 m up and 15 m back, it looks down ~22 deg at centre ice.
sport: ice_hockey
about: IIHF 60 x 30 m rink, side camera at the centre line
image_size: [1280, 720]
center_mean_m: [30.0, -15.0, 12.0]
center_std_m: [2.0, 3.0, 2.0]
pan_deg: [-55.0, 55.0]
tilt_deg: [-35.0, -10.0]
roll_deg: [-0.5, 0.5]
focal_length_px: [800.0, 4000.0]
# Where the camera aims (optical axis on the ground): the rink plus 2 m, as a broadcast
#   camera keeps the play in view (assumed: no real footage of this sport is bundled).
view_region_m: [-2.0, -2.0, 62.0, 32.0]
# Framing: a main camera keeps a stretch of play in the picture, at least a quarter of the
#   rink's length (15 m) across the centre row at the aim point (assumed, like the view region).
min_view_width_m: 15.0
