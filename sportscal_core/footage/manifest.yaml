# Real broadcast footage used to judge sportscal. The footage itself is copyrighted broadcast
# material and never enters this repository: `sportscal footage fetch` materialises these
# entries into a cache folder (see sportscal_core/footage/materialise.py).
#
# split: dev (tune and look), held_out (final check only, reported apart), thirds (a folder:
# every third still held out). licence: the source repository's licence file, if any; the
# broadcast pictures themselves belong to their broadcasters.
#
# Reserved to judge the product and never used here: lood339/SCCvSD, lood339/CalibMe,
# zakerytclarke/sports_analysis, Rubi-co/soccer_AI, Dhruvil5995/Football_player-detection,
# Heejae-L/YOLOv10_with_cocodataset, DonsetPG/narya, vcg-uvic/sportsfield_release,
# ArtLabss/tennis-tracking, and the WorldCup 2014 test split.
sources:
  - id: eagle_premier_league
    repo: nreHieW/Eagle
    commit: 0968a6fd1c50b3ec7f9f4f7a3c113fef9162ce21
    path: eagle/models/weights/datasets/images/test
    labels: eagle/models/weights/datasets/labels/test
    sport: soccer
    camera: mixed
    surface: grass
    licence: not stated
    split: thirds
    notes: ~200 Premier League stills, 960x540, main camera mostly, some behind-goal and
      close views; 57 pitch keypoints labelled per frame (ground-truth homographies).
  - id: soccer_japan_qualifier
    repo: osasasasa/soccer-highlights-using-YOLO
    commit: 4cf9352aa8bd2bc02bdcfa4ada6dc55aeb8e648c
    path: data/soccer.mp4
    sport: soccer
    camera: main
    surface: grass (striped)
    licence: not stated
    split: dev
    shots: [[0, main], [480, close_up], [586, main]]
    notes: 2022 World Cup Asian qualifier, 640x360 30 fps, 661 frames, main camera, score bug
      and broadcaster watermark; a close-up of a player (frames 480-585, cuts found by a
      histogram jump and checked by eye).
  - id: soccer_bundesliga_08fd33
    repo: PranjalSrivastava361/Football_analysis_system
    commit: 3b22212772c6191056de3d3e64bcbb90f5b64066
    path: input_videos/08fd33_4.mp4
    sport: soccer
    camera: main
    surface: grass (striped)
    licence: MIT (repository)
    split: dev
    notes: Bundesliga, 848x478 25 fps, 169 frames, high main camera, centre circle in view.
  - id: soccer_premier_league_yolo9
    repo: arpn0z/YOLOv9-object-tracking
    commit: 4f7404751408550bb61718aaad5f04da20a0b0c5
    path: football.mp4
    sport: soccer
    camera: mixed
    surface: grass (striped)
    licence: GPL-3.0 (repository)
    split: held_out
    shots: [[0, main], [157, close_up], [208, close_up], [256, main]]
    notes: Premier League, 1280x574 24.5 fps, 369 frames; main camera, a player close-up
      (157-207), a tight low camera on a player at the touchline (208-255), the main camera
      on a goal mouth (cuts by a histogram jump, camera kinds by eye on one frame a shot).
  - id: soccer_still_champions_league
    repo: mradovic38/football_analysis
    commit: 1aaac243cc41924f80c0fc904cb0f1ce8c9ecc7d
    path: output_videos/frame.jpg
    sport: soccer
    camera: main
    surface: grass (striped)
    licence: MIT (repository)
    split: dev
    notes: 1920x1080 still, main camera on a penalty area.
  - id: soccer_still_messi
    repo: mguti97/PnLCalib
    commit: 8c87391d6f4ea40c5e4d65e61529916c7a49ce62
    path: examples/messi_sample.png
    sport: soccer
    camera: main
    surface: grass
    licence: GPL-3.0 (repository)
    split: held_out
    notes: 1073x603 still, 2009 Champions League final, near a penalty area.
  - id: tennis_paris_indoor
    repo: antoineedy/tennis_analyzer
    commit: 6f0ee165c14d5d5131244c02bb7374241b80d1fe
    path: tennis.mp4
    sport: tennis
    camera: main
    surface: green hard (grey surround), indoor
    licence: MIT (repository)
    split: dev
    notes: Paris Masters, 1280x720 25 fps, 324 frames, end-on high camera.
  - id: tennis_us_open
    repo: IshveerS/AL-ML_Tennis-Analysis-System
    commit: 7f1c0505b04501b2f8e043ee15c7b056299270ab
    path: input_videos/input_video.mp4
    frames: [0, 2687, 4]
    sport: tennis
    camera: main
    surface: blue hard (green surround)
    licence: not stated
    split: held_out
    shots: [[0, main], [2335, close_up], [2387, graphics]]
    notes: US Open, 640x360 29.97 fps, 2687 frames (every 4th used); a close-up of the winner
      (2335-2386), then a "#USOpen" end card.
  - id: basketball_still_bulls
    repo: stephanj/basketballVideoAnalysis
    commit: 0fe58a3f45c5dd3d356a342b87cc0e70247bf893
    path: court-detection/input/bulls_court.png
    sport: basketball
    camera: main
    surface: wood
    licence: Apache-2.0 (repository)
    split: dev
    notes: NBA still, 500x313, side camera, score bug.
  - id: soccer_poland_night_turf
    repo: karlosos/pitchmap
    commit: 8464ddb2839bd04eda4916dbb6d510d736c6b9ea
    path: data/baltyk_kotwica_1.mp4
    sport: soccer
    camera: main
    surface: artificial grass with orange secondary-pitch lines, night
    licence: not stated
    split: dev
    notes: Polish lower league, 1280x720 25 fps, 176 frames, high side camera around the
      centre circle; orange extra lines are a distractor.
  - id: soccer_israel_day
    repo: karlosos/pitchmap
    commit: 8464ddb2839bd04eda4916dbb6d510d736c6b9ea
    path: data/continous_israel.mp4
    sport: soccer
    camera: mixed
    surface: grass
    licence: not stated
    split: held_out
    notes: Israeli league, 1280x720 25 fps, 404 frames; a lower, closer camera panning from the
      centre circle to a penalty area.
  - id: soccer_poland_night_stills
    repo: karlosos/pitchmap
    commit: 8464ddb2839bd04eda4916dbb6d510d736c6b9ea
    path: data/experiments/movement_analysis/frame_*.png
    sport: soccer
    camera: main
    surface: artificial grass with orange lines, night
    licence: not stated
    split: thirds
    notes: 10 stills 1280x720 of a night match, penalty area to centre, small score bug.
  - id: tennis_australian_open_final
    repo: yuyaox122/Tennis_ML_Analysis
    commit: 429a75a461774bf0c5bf0f82af2856b7029b7c7b
    path: input_videos/short_clip.mp4
    sport: tennis
    camera: main
    surface: blue hard (dark blue surround)
    licence: not stated
    split: dev
    notes: Australian Open 2024 final, 1280x720, 329 frames, end-on high camera.
  - id: tennis_club_clay
    repo: yuyaox122/Tennis_ML_Analysis
    commit: 429a75a461774bf0c5bf0f82af2856b7029b7c7b
    path: input_videos/clay.mp4
    sport: tennis
    camera: high
    surface: clay
    licence: not stated
    split: dev
    notes: Club clay match, 1280x720, 160 frames, fixed elevated camera behind a baseline,
      stream score graphic (not a TV broadcast).
  - id: tennis_vienna_indoor
    repo: mashaal03/Tennis-Analysis-System
    commit: 84d2f0798738c37f5305bac97a03e0e579a8b63b
    path: input_videos/input_video4.mp4
    sport: tennis
    camera: main
    surface: blue hard, indoor
    licence: not stated
    split: dev
    notes: Vienna, 1920x1080 60 fps, 359 frames.
  - id: tennis_australian_open_older
    repo: 0001Henry/TennisProject
    commit: b01740a7c5fe98df6ea062c962b037e875238d65
    path: input_videos/input_video2.mp4
    sport: tennis
    camera: main
    surface: blue hard
    licence: not stated
    split: dev
    notes: Australian Open (Djokovic v Murray), 1280x720, 198 frames.
  - id: tennis_us_open_nadal
    repo: 0001Henry/TennisProject
    commit: b01740a7c5fe98df6ea062c962b037e875238d65
    path: input_videos/input_video3.mp4
    sport: tennis
    camera: main
    surface: blue hard (green surround)
    licence: not stated
    split: held_out
    notes: US Open (Nadal), 1280x720, 183 frames.
  - id: tennis_shanghai
    repo: antosistacp/tennis-tracker
    commit: 896112ac384995b113700eb7a87ed8910a0011ff
    path: input_videos/input_video2.mp4
    sport: tennis
    camera: main
    surface: blue hard (green surround)
    licence: not stated
    split: dev
    notes: Shanghai, 1280x720, 100 frames.
  - id: tennis_us_open_2021_final
    repo: antosistacp/tennis-tracker
    commit: 896112ac384995b113700eb7a87ed8910a0011ff
    path: input_videos/input_video3.mp4
    sport: tennis
    camera: main
    surface: blue hard (green surround)
    licence: not stated
    split: held_out
    shots: [[0, main], [86, graphics]]
    notes: US Open 2021 final, 1280x720, 87 frames, the last one black.
  - id: tennis_roland_garros_stills
    repo: abdullahtarek/tennis_analysis
    commit: d557527793820f1e6b06872256824255facd47fd
    path: training/tennis-ball-detection-6/tennis-ball-detection-6/*/images/clay*_jpg.rf.*.jpg
    sport: tennis
    camera: main
    surface: clay
    licence: CC BY 4.0 (Roboflow export viren-dhanwani/tennis-ball-detection v6)
    split: thirds
    notes: 25 stills 1280x720, Roland-Garros main camera (Djokovic v Murray).
  - id: tennis_wimbledon_stills
    repo: abdullahtarek/tennis_analysis
    commit: d557527793820f1e6b06872256824255facd47fd
    path: training/tennis-ball-detection-6/tennis-ball-detection-6/*/images/fed*_jpg.rf.*.jpg
    sport: tennis
    camera: main
    surface: grass
    licence: CC BY 4.0 (Roboflow export viren-dhanwani/tennis-ball-detection v6)
    split: thirds
    notes: 25 stills 1280x720, Wimbledon Centre Court main camera (Federer).
  - id: tennis_indian_wells_stills
    repo: maschill/tennis_balltracking
    commit: bc4175f1c3a778950f0c9b3d8eaad56a5c32d13d
    path: data/raw/images/ObjectDetectionExamples/image_TC_*.png
    sport: tennis
    camera: main
    surface: purple hard (green-blue surround)
    licence: not stated
    split: thirds
    notes: 4 stills 1280x720, Indian Wells main camera.
  - id: volleyball_plusliga
    repo: openvolley/ovideo
    commit: 38c318a8c8362c34f44ef14e4f9766c44240e840
    path: inst/extdata/2019_03_01-KATS-BEDS-clip.mp4
    sport: volleyball
    camera: high
    surface: orange court, teal surround (taraflex)
    licence: MIT (repository)
    split: dev
    notes: Polish PlusLiga, 1280x720, 476 frames, high camera behind the end line.
  - id: volleyball_superlega_still
    repo: shukkkur/VolleyVision
    commit: 1a7c5faf6ef375a5c2e19d9239edaae28d27a692
    path: Stage III - Court Detection/assets/modena_court.jpg
    sport: volleyball
    camera: high
    surface: orange court, blue surround
    licence: AGPL-3.0 (repository)
    split: held_out
    notes: Italian SuperLega still, 1280x720.
  - id: basketball_nba_clip
    repo: WuPedin/Multi-class_Yolov5_DeepSort_Pytorch
    commit: 507e0cec465fa2e01d88827abfa88708c7250392
    path: nba.mp4
    sport: basketball
    camera: main
    surface: wood
    licence: not stated
    split: dev
    notes: Lakers v Warriors, 854x480, 165 frames, main camera with video-site overlays.
  - id: ice_hockey_nhl_stills
    repo: chema-mengibar/icehockey-tracking
    commit: 3568f439ea080aa3be518d64423498f7e3a4e68f
    path: data/games-captures/game-*.png
    sport: ice_hockey
    camera: main
    surface: ice
    licence: not stated
    split: thirds
    notes: 4 NHL main-camera stills (1275x717, ~860x475).
