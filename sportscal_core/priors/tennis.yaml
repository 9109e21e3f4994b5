# Tennis main camera: high behind the left baseline, looking along the court (+X), so pan is
# near +90 deg (pan 0 looks along +Y). Court 23.77 x 10.97 m (doubles).
sport: tennis
about: ITF 23.77 x 10.97 m court, end camera behind the left baseline
image_size: [1280, 720]
center_mean_m: [-18.0, 5.485, 12.0]
center_std_m: [2.0, 0.5, 2.0]
pan_deg: [80.0, 100.0]
tilt_deg: [-35.0, -15.0]
roll_deg: [-0.5, 0.5]
focal_length_px: [1000.0, 3500.0]
# Where the camera aims (optical axis on the ground): the court plus 2 m, as a broadcast
#   camera keeps the play in view (assumed: no real footage of this sport is bundled).
view_region_m: [-2.0, -2.0, 25.77, 12.97]
