# Basketball main camera: high in the stands at half court, behind the near sideline.
# Geometry: court 28 x 15 m; 8 m up and 10 m back, it looks down ~25 deg at the court centre.
sport: basketball
about: FIBA 28 x 15 m court, side camera at half court
image_size: [1280, 720]
center_mean_m: [14.0, -10.0, 8.0]
center_std_m: [1.5, 2.0, 2.0]
pan_deg: [-50.0, 50.0]
tilt_deg: [-35.0, -12.0]
roll_deg: [-0.5, 0.5]
focal_length_px: [700.0, 3500.0]
# Where the camera aims (optical axis on the ground): the court plus 2 m, as a broadcast
#   camera keeps the play in view (assumed: no real footage of this sport is bundled).
view_region_m: [-2.0, -2.0, 30.0, 17.0]
# Framing: a main camera keeps at least the half court where play is in the picture: 14 m of
#   ground across the centre row at the aim point (assumed, like the view region).
min_view_width_m: 14.0
