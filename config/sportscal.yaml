# Parameters of the sportscal nodes (msg_docs/detector.md, msg_docs/calibrator.md).
#   detector   --ros-args --params-file config/sportscal.yaml
#   calibrator --ros-args --params-file config/sportscal.yaml -p database:=/path/db.npz
#   sportscal-bringup --params-file config/sportscal.yaml -p compressed:=false
#   ros2 launch sportscal_ros sportscal.launch.py params_file:=config/sportscal.yaml
#
# One wildcard section (any node name, any namespace, e.g. /camera/calibrator): each node
# takes the parameters it declares and ignores the others. Keeping them all under /** is what
# lets a command-line `-p name:=value` override a value of this file (rcl gives node-specific
# file entries precedence over a plain -p; `-p calibrator:name:=value` targets one node).
/**:
  ros__parameters:
    # ---- both nodes
    # true: the detector subscribes image/compressed (sensor_msgs/CompressedImage) and the
    # calibrator reads image/compressed for its overlay; false: image (sensor_msgs/Image).
    # `ros2 launch` and sportscal-bringup override it with their `compressed` argument
    # (default true, as the bundled bags' /camera/image/compressed).
    compressed: false
    # Period of /diagnostics (s), 0.1..60; a value set at run time takes effect at once.
    diagnostics_period_s: 1.0

    # ---- detector
    # Marking detector (sportscal_core.detect registry name): classical, network (soccer
    # weights), network-<sport> (e.g. network-tennis; network-volleyball
    # for the synthetic volleyball bag) or classical-indoor (also dark lines on ice or wood).
    detector: classical

    # ---- calibrator
    # Field template / sport: soccer, volleyball, basketball, ice_hockey, tennis.
    sport: soccer
    # Venue prior (name or YAML path) for building the default database; "" = the sport's own.
    prior: ""
    # Feature-pose database (.npz from `sportscal build-db`); "" = the sport's cached default
    # database (built once on first use: 100k poses, minutes).
    database: ""
    # Feature of the default database: deep (bundled siamese network), hog, hog-pca (HOG with
    # the bundled PCA projection) or a weights path; "" = the sport's (DEFAULT_FEATURE: deep
    # for soccer and basketball, hog-pca for ice hockey, tennis and volleyball).
    feature: ""
    # Feature of a second database searched when a relocalised answer is not trusted:
    # "default" = the sport's (DEFAULT_FALLBACK: hog-pca for soccer, none for the others; with
    # a given database only if fallback_database is given), a feature name, or "none".
    fallback_feature: "default"
    # Its database (.npz); "" = its cached default (built once on first use).
    fallback_database: ""
    # Frames below this alignment confidence (0..1) publish no pose.
    confidence_threshold: 0.5
    # Edge images that wait while an earlier one is calibrated (1..50; 1: only the newest).
    input_queue_depth: 4
    # An edge image that waited longer than this (ms) is calibrated in a hurry: in a lost
    # stretch, the main database only (0: never).
    hurry_wait_ms: 20.0
    # Database neighbours refined per frame when relocalising (1..256).
    top_k: 16
    # Refine each frame from the previous one (frame-to-frame tracking), retrieving only when
    # that fails; false: every frame by retrieval (slower).
    tracking: true
    # JSON file of this camera's fixed centre, written once estimated and read at start-up
    # ("" = not stored), e.g. ~/.cache/sportscal/camera1_center.json.
    center_file: ""
