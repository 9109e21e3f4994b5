# Soccer main camera, fitted to the WorldCup 2014 training split (../shared/data/worldcup2014).
# Centre mean/std: camera_stats.json (SCCvSD's 2014 WorldCup camera parameters).
# Angle ranges: `sportscal` PTZ fits (free centre) of the 209 ground-truth homographies:
#   pan -43.8..43.4 deg (p1 -35.3, p99 38.4), tilt -16.0..-6.3 deg, focal 1503..6180 px,
#   roll std 0.38 deg. The paper's ranges (pan +-35, tilt -15..-5, roll +-0.1) miss ~3 % of
#   the frames, so pan and tilt are widened to cover them all.
sport: soccer
about: FIFA 105 x 68 m pitch, main broadcast camera behind the near touchline at midfield
image_size: [1280, 720]
center_mean_m: [52.366, -45.157, 16.822]
center_std_m: [2.232, 9.383, 2.949]
pan_deg: [-45.0, 45.0]
tilt_deg: [-17.0, -5.0]
roll_deg: [-0.5, 0.5]
focal_length_px: [1000.0, 6000.0]
# Where the camera aims (optical axis on the ground): the 209 ground-truth views aim at
#   x -9.0..139.8, y 16.3..72.3 m; this box adds 5 m. The ranges alone aim 45 % of draws
#   off the pitch (mostly tilts beyond the far touchline).
view_region_m: [-14.0, 11.0, 145.0, 77.0]
