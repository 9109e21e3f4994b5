# Indoor volleyball main camera: in the stands behind the near sideline, level with the net.
# Geometry: court 18 x 9 m; a camera 7 m up and 12 m behind the sideline sees the whole court
# at about f = 1200 px (1280 px wide) and looks down about 23 deg.
sport: volleyball
about: FIVB 18 x 9 m court, side camera at the net line
image_size: [1280, 720]
center_mean_m: [9.0, -12.0, 7.0]
center_std_m: [1.0, 2.0, 1.5]
pan_deg: [-45.0, 45.0]
tilt_deg: [-35.0, -12.0]
roll_deg: [-0.5, 0.5]
focal_length_px: [800.0, 3500.0]
# Where the camera aims (optical axis on the ground): the court plus 2 m, as a broadcast
#   camera keeps the play in view (assumed: no real footage of this sport is bundled).
view_region_m: [-2.0, -2.0, 20.0, 11.0]
# Framing: the paper's volleyball frames (the group-activity dataset of Ibrahim et al., CVPR
#   2016) annotate all 12 players in every frame, so its main camera keeps the court's whole
#   18 m length in the picture: at least 18 m of ground across the centre row at the aim point.
min_view_width_m: 18.0
