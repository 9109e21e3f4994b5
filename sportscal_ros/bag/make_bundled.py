"""``sportscal-bag make-bundled``: render the bundled synthetic match bags of ``bags/``.

Each clip is a camera operator at a fixed camera centre (sampled from the sport's venue prior)
following a moving point of interest with pan, tilt and zoom that are smooth functions of time
within the prior's ranges, rendered frame by frame by the synthetic broadcast generator
(``sportscal_core.synth``), JPEG-encoded as ``sensor_msgs/CompressedImage`` on
``/camera/image/compressed`` (frame_id ``camera``), with the true camera of every frame on
``/ground_truth/camera_pose`` (geometry_msgs/PoseStamped, frame ``field``: the optical frame's
pose, rotation R^T, position C) and ``/ground_truth/camera_info`` (sensor_msgs/CameraInfo),
all three with the same header stamp. Stamps start at 2024-06-15 12:00:00 UTC; bag time =
header stamp. Deterministic for a given seed.
"""
from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .store import BagError, BagWriter

REPO = Path(__file__).resolve().parents[2]
START_NS = 1_718_452_800_000_000_000  # 2024-06-15T12:00:00Z
IMAGE_TOPIC = "/camera/image/compressed"
GT_POSE_TOPIC = "/ground_truth/camera_pose"
GT_INFO_TOPIC = "/ground_truth/camera_info"
FRAME_ID = "camera"


@dataclass(frozen=True)
class Clip:
    """One bundled clip."""

    name: str
    sport: str
    prior: str
    seconds: float
    fps: float
    size: tuple[int, int]
    quality: int
    seed: int
    """Camera centre and operator path."""
    style_seed: int
    """The look (``FrameStyle.sample``) and the scene (players, crowd, textures)."""
    focal_range: tuple[float, float]
    """Zoom range (px at the prior's image width) the operator uses, inside the prior's."""
    poi_box: tuple[float, float, float, float]
    """Where the point of interest moves (x0, y0, x1, y1), field metres."""


CLIPS = (
    # 250 frames at 1280x720; JPEG q75 keeps the two bags under 20 MB (the crowd is most of it)
    Clip("soccer_synthetic", "soccer", "worldcup", 10.0, 25.0, (1280, 720), 75, 2031, 6,
         (1700.0, 3200.0), (22.0, 12.0, 83.0, 56.0)),
    Clip("volleyball_synthetic", "volleyball", "volleyball", 4.0, 25.0, (960, 540), 60, 7, 5,
         (850.0, 1300.0), (3.0, 1.5, 15.0, 7.5)),
)


# --------------------------------------------------------------------------- the operator


def _smooth_path(rng: np.random.Generator, n_terms: int = 3, fmax: float = 0.12):
    """A smooth function of time (s) with values in [0, 1]: a few slow sinusoids."""
    freqs = rng.uniform(0.3 * fmax, fmax, n_terms)
    phases = rng.uniform(0, 2 * np.pi, n_terms)
    amps = rng.uniform(0.5, 1.0, n_terms)
    amps /= amps.sum()

    def f(t):
        return 0.5 + 0.5 * np.sum(amps * np.sin(2 * np.pi * freqs * t + phases))
    return f


def operator_cameras(clip: Clip):
    """The clip's true cameras (PTZCamera per frame), the fixed centre and the point of
    interest (field XY, m) of every frame."""
    from sportscal_core.camera import PTZCamera
    from sportscal_core.prior import load_prior
    prior = load_prior(clip.prior).main
    rng = np.random.default_rng(clip.seed)
    center = rng.normal(prior.center_mean, prior.center_std)
    roll = float(rng.uniform(*prior.roll_range))
    # the point of interest (the ball, roughly) runs along the field faster than across it
    px, py, pz = _smooth_path(rng, fmax=0.15), _smooth_path(rng), _smooth_path(rng)
    x0, y0, x1, y1 = clip.poi_box
    n = int(round(clip.seconds * clip.fps))
    cams, pois = [], []
    for k in range(n):
        t = k / clip.fps
        poi = np.array([x0 + (x1 - x0) * px(t), y0 + (y1 - y0) * py(t)])
        pois.append(poi)
        d = poi - center[:2]
        pan = math.atan2(d[0], d[1])              # 0: along +Y; positive: towards +X
        tilt = -math.atan2(center[2], float(np.hypot(*d)))  # negative: looking down
        f = clip.focal_range[0] + (clip.focal_range[1] - clip.focal_range[0]) * pz(t)
        pan = float(np.clip(pan, *prior.pan_range))
        tilt = float(np.clip(tilt, *prior.tilt_range))
        f = float(np.clip(f, *prior.focal_range)) * clip.size[0] / prior.image_size[0]
        cams.append(PTZCamera(f, pan, tilt, center, clip.size, roll))
    return cams, center, np.array(pois)


# --------------------------------------------------------------------------- rendering


class ClipRenderer:
    """Renders a clip's frames with ``sportscal_core.synth.render_broadcast_frame``: one
    style and one scene for the whole clip (the same generator seed every frame, so the
    textures, crowd and boards stay put), players that move smoothly (they follow the point of
    interest, drift, and run: their gait swings), from frame to frame.

    ``render_broadcast_frame`` samples its players itself and draws the broadcaster graphics
    from the generator state left after the view-dependent layers (the logo would change from
    frame to frame); until it takes figures and a graphics seed as arguments, two functions of
    ``synth`` are wrapped during each call: ``actors.sample_figures`` returns this clip's moved
    players, and ``stadium.draw_overlay`` gets a generator seeded once per clip.
    """

    def __init__(self, clip: Clip, template, first_camera, pois: np.ndarray):
        from dataclasses import replace

        from sportscal_core.synth import FrameStyle, actors
        self.clip, self.template, self.pois = clip, template, pois
        rng = np.random.default_rng(clip.style_seed)
        style = FrameStyle.sample(clip.sport, rng)
        # no second JPEG round trip (the bag's JPEG is the transmission); mild sensor noise
        self.style = replace(style, jpeg_quality=0, noise_sigma=min(2.0, style.noise_sigma))
        self.scene_seed = int(rng.integers(2**31))
        self.figures = actors.sample_figures(template, self.style, first_camera, rng)
        n = len(self.figures)
        self.follow = rng.uniform(0.3, 0.8, n)
        self.drift = rng.normal(0.0, 0.8, (n, 2))
        self.sway = rng.normal(0.0, 1.0, (n, 2))
        self.sway_hz = rng.uniform(0.1, 0.3, n)
        self.gait_hz = rng.uniform(1.3, 1.9, n)
        self.phase = rng.uniform(0, 2 * np.pi, (n, 2))

    def figures_at(self, k: int) -> list:
        from dataclasses import replace
        t = k / self.clip.fps
        L, W = self.template.length, self.template.width
        moved = []
        for i, f in enumerate(self.figures):
            d = self.pois[k] - self.pois[0]
            moving_referee = f.role == "referee" and self.clip.sport != "volleyball"
            if f.role == "player" or moving_referee:
                foot = f.foot + self.follow[i] * d + self.drift[i] * t \
                    + self.sway[i] * np.sin(2 * np.pi * self.sway_hz[i] * t + self.phase[i, 0])
                if self.clip.sport == "volleyball":  # each team stays on its side of the net
                    lo, hi = (0.5, L / 2 - 0.5) if f.foot[0] < L / 2 else (L / 2 + 0.5, L - 0.5)
                    foot = np.array([np.clip(foot[0], lo, hi), np.clip(foot[1], 0.5, W - 0.5)])
                else:
                    foot = np.clip(foot, [0.5, 0.5], [L - 0.5, W - 0.5])
                stride = 0.13 * np.sin(2 * np.pi * self.gait_hz[i] * t + self.phase[i, 1])
            elif f.role == "assistant":  # along the touchline, level with play
                foot = np.array([np.clip(f.foot[0] + 0.7 * d[0], 0.0, L), f.foot[1]])
                stride = 0.1 * np.sin(2 * np.pi * self.gait_hz[i] * t + self.phase[i, 1])
            else:  # goalkeepers, umpires: small movements
                foot = f.foot + 0.5 * np.sin(2 * np.pi * self.sway_hz[i] * t + self.phase[i])
                stride = f.stride
            moved.append(replace(f, foot=np.asarray(foot, dtype=np.float64),
                                 stride=float(stride)))
        return moved

    def render(self, k: int, camera) -> np.ndarray:
        from unittest import mock

        from sportscal_core import synth
        from sportscal_core.synth import actors, stadium
        figures = self.figures_at(k)
        draw_overlay = stadium.draw_overlay
        graphics_seed = self.scene_seed + 1

        def steady_overlay(img, occ, style, _rng, *args, **kwargs):
            return draw_overlay(img, occ, style, np.random.default_rng(graphics_seed),
                                *args, **kwargs)
        with mock.patch.object(actors, "sample_figures", lambda *a, **kw: figures), \
                mock.patch.object(stadium, "draw_overlay", steady_overlay):
            frame = synth.render_broadcast_frame(camera, self.template,
                                                 np.random.default_rng(self.scene_seed),
                                                 self.style)
        return frame.image


def make_clip(clip: Clip, out_dir: Path, force: bool = False, log=print) -> Path:
    """Render and write one clip's bag; returns its folder."""
    import cv2
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    from sportscal_ros.conversions import camera_info_msg, pose_msg
    from sportscal_ros.image_conversion import array_to_compressed
    path = out_dir / clip.name
    if path.exists():
        if not force:
            raise BagError(f"{path} exists; use --force to regenerate it")
        shutil.rmtree(path)
    from sportscal_core.fields import load_template
    cams, center, pois = operator_cameras(clip)
    render = ClipRenderer(clip, load_template(clip.sport), cams[0], pois).render
    t0 = time.perf_counter()
    custom = {"generator": "sportscal-bag make-bundled (sportscal_core.synth)",
              "sport": clip.sport, "prior": clip.prior, "seed": str(clip.seed),
              "style_seed": str(clip.style_seed),
              "fps": f"{clip.fps:g}", "jpeg_quality": str(clip.quality),
              "image_size": f"{clip.size[0]}x{clip.size[1]}",
              "camera_center_m": ",".join(f"{v:.3f}" for v in center)}
    jpeg_bytes = 0
    with BagWriter(path, custom_data=custom) as writer:
        writer.add_topic(IMAGE_TOPIC, "sensor_msgs/msg/CompressedImage")
        writer.add_topic(GT_POSE_TOPIC, "geometry_msgs/msg/PoseStamped")
        writer.add_topic(GT_INFO_TOPIC, "sensor_msgs/msg/CameraInfo")
        for k, cam in enumerate(cams):
            stamp = START_NS + round(k * 1e9 / clip.fps)
            header = Header(stamp=Time(sec=stamp // 1_000_000_000,
                                       nanosec=stamp % 1_000_000_000), frame_id=FRAME_ID)
            image = render(k, cam)
            if image.shape[:2] != (clip.size[1], clip.size[0]):
                image = cv2.resize(image, clip.size, interpolation=cv2.INTER_AREA)
            msg = array_to_compressed(image, clip.quality, header)
            jpeg_bytes += len(msg.data)
            writer.write_msg(IMAGE_TOPIC, stamp, msg)
            writer.write_msg(GT_POSE_TOPIC, stamp, pose_msg(cam, header))
            writer.write_msg(GT_INFO_TOPIC, stamp,
                             camera_info_msg(cam.focal_length, clip.size[0], clip.size[1],
                                             header))
    size = sum(f.stat().st_size for f in path.iterdir())
    log(f"make-bundled: {path}: {len(cams)} frames {clip.size[0]}x{clip.size[1]} at "
        f"{clip.fps:g} fps, JPEG q{clip.quality} (mean {jpeg_bytes / len(cams) / 1e3:.0f} kB), "
        f"{size / 1e6:.2f} MB, rendered in {time.perf_counter() - t0:.0f} s")
    return path


def make_bundled(out: str | Path | None = None, force: bool = False, only: str | None = None,
                 log=print) -> int:
    out_dir = Path(out) if out else REPO / "bags"
    out_dir.mkdir(parents=True, exist_ok=True)
    total = 0
    for clip in CLIPS:
        if only and clip.sport != only:
            continue
        path = make_clip(clip, out_dir, force, log)
        total += sum(f.stat().st_size for f in path.iterdir())
    log(f"make-bundled: {total / 1e6:.2f} MB in total")
    return 0


def main_args(args) -> int:
    return make_bundled(args.out, args.force, args.only,
                        log=lambda s: print(s, file=sys.stderr, flush=True))
