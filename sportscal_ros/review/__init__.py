"""Match review: what the nodes did with each frame of a match, measured, scored and drawn.

* :mod:`.recording`: :class:`~.recording.Recording`, the nodes' outputs with their arrival
  times (pure data, JSON), made by the main job's collector or read from a recorded bag;
* :mod:`.input_bag`: the camera frames (and the ground truth, if any) of a bag;
* :mod:`.output_bag`: a :class:`~.recording.Recording` from a bag recorded on match day;
* :mod:`.scoring`: per-frame rows and the summary (pure: no ROS, no files);
* :mod:`.report`: frames.csv, summary.json and the printed summary;
* :mod:`.overlay_video`, :mod:`.ptz_plot`: overlay.mp4 + contact sheet, the pan/tilt/focal
  plot, rendered after the run from the recorded outputs;
* :mod:`.command`: ``sportscal-bag review BAG``.

Importing this package imports nothing heavy.
"""
