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
    notes: 2022 World Cup Asian qualifier, 640x360 30 fps, 711 frames, main camera, score bug
      and broadcaster watermark.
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
    notes: Premier League, 1280x574 24.5 fps, 369 frames; main camera, a player close-up,
      a goal-mouth view.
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
    notes: US Open, 640x360 29.97 fps, 2687 frames (every 4th used); ends on a graphics wipe.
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
