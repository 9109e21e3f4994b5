"""The evaluation noise model (bench/noise.py) against the statistics it was measured from
(bench/noise_measured.json), its determinism and the order of its levels; the measuring
instrument (bench/edge_statistics.py) on edge images whose content is known."""
from __future__ import annotations

import ast
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.bench import noise as noise_module
from sportscal_core.bench.common import FRAME_SIZE, synthetic_edges
from sportscal_core.bench.edge_statistics import measure_edges
from sportscal_core.bench.noise import LEVELS, MEASURED_DETECTOR, EdgeNoiseModel, load_measured
from sportscal_core.bench.noise_bench import TOLERANCES, level_statistics, within
from sportscal_core.engine import render_edges
from sportscal_core.fields import load_template


@pytest.fixture(scope="module")
def measured() -> dict:
    return load_measured()


@pytest.fixture(scope="module")
def template():
    return load_template("soccer")


@pytest.fixture(scope="module")
def frame(measured):
    """One measured frame's true homography and size (a main-camera view)."""
    fr = measured["frames"][0]
    return np.asarray(fr["h_field_to_image"], np.float64), tuple(fr["size"])


def test_measured_file_holds_real_frames_and_both_detectors(measured):
    assert len(measured["frames"]) >= 100
    eagle = [f["index"] for f in measured["frames"] if f["name"].startswith("eagle")]
    assert len(eagle) >= 100 and all(i % 3 != 0 for i in eagle)   # held-out stills unread
    assert {"classical", "network"} <= set(measured["detectors"])
    head = measured["detectors"][MEASURED_DETECTOR]["headline"]
    assert 0.05 < head["run_missing_mean"] < 0.9      # real detections miss markings ...
    assert head["clutter_per_frame_mean"] > 1.0       # ... and hold clutter


def test_real_level_statistics_come_back_within_tolerance(measured):
    """The real level applied to the measured frames' own homographies, measured the same way,
    gives the measured statistics back (TOLERANCES)."""
    drawn = level_statistics(EdgeNoiseModel("real", measured), measured, seed=0,
                             every=2)["headline"]
    ref = measured["detectors"][MEASURED_DETECTOR]["headline"]
    off = {k: (ref[k], drawn[k]) for k in TOLERANCES if not within(k, ref[k], drawn[k])}
    assert not off, f"measured vs drawn outside tolerance: {off}"


def test_levels_are_ordered_light_real_harsh(measured):
    heads = [level_statistics(EdgeNoiseModel(lv, measured), measured, seed=1, every=6)
             ["headline"] for lv in ("light", "real", "harsh")]
    for key in ("run_missing_mean", "clutter_per_frame_mean", "offset_residual_std_px",
                "clutter_area_share_mean"):
        values = [h[key] for h in heads]
        assert values[0] < values[1] < values[2], (key, values)


@pytest.mark.parametrize("level", list(LEVELS))
def test_levels_are_deterministic_given_a_seed(level, measured, template, frame):
    h, size = frame
    model = EdgeNoiseModel(level, measured)
    a = model.render(h, template, size, np.random.default_rng(5))
    b = model.render(h, template, size, np.random.default_rng(5))
    c = model.render(h, template, size, np.random.default_rng(6))
    assert a.dtype == np.uint8 and a.shape == (size[1], size[0])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_bench_edges_use_the_level(template, frame):
    h, _ = frame
    h = np.diag([FRAME_SIZE[0] / 960, FRAME_SIZE[1] / 540, 1.0]) @ h
    clean = synthetic_edges(h, template)
    noisy = synthetic_edges(h, template, rng=np.random.default_rng(0), noise="real")
    again = synthetic_edges(h, template, rng=np.random.default_rng(0), noise="real")
    assert noisy.shape == clean.shape and np.array_equal(noisy, again)
    assert np.count_nonzero((noisy > 127) != (clean > 127)) > 0.05 * np.count_nonzero(clean > 127)
    with pytest.raises(ValueError, match="unknown noise level"):
        noise_module.noise_model("extreme")


def test_noise_model_shares_nothing_with_the_training_augmentation():
    """Train on one model, test on the other: no import of features.training or synth."""
    for module in ("noise.py", "edge_statistics.py", "noise_bench.py"):
        tree = ast.parse(Path(noise_module.__file__).with_name(module).read_text())
        names = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not [n for n in names if "training" in n or "synth" in n], (module, names)


def test_measuring_clean_edges_finds_no_noise(template, frame):
    h, size = frame
    s = measure_edges(render_edges(h, template, size, line_width_px=4), h, template)
    assert len(s.run_missing) >= 5
    assert max(s.run_missing) < 0.02
    assert len(s.clutter) == 0
    assert np.median(s.width) == pytest.approx(5.4 * 1280 / size[0], abs=1.0)
    assert np.std(s.offset_residual) < 0.5


def test_measuring_finds_a_planted_gap_and_blob(template, frame):
    h, size = frame
    edges = render_edges(h, template, size, line_width_px=4)
    before = measure_edges(edges, h, template)
    # a 30 px gap in the longest visible run, and a 40 x 6 px bar far from every marking
    from sportscal_core.bench.edge_statistics import marking_runs
    run = max(marking_runs(h, template, size), key=lambda r: r.length)
    mid = int(np.searchsorted(run.arc, run.length / 2))
    stop = int(np.searchsorted(run.arc, run.arc[mid] + 30.0))
    for p in run.points[mid:stop]:
        cv2.circle(edges, (int(round(p[0])), int(round(p[1]))), 5, 0, -1)
    far = cv2.distanceTransform(np.where(edges > 0, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    inner = np.zeros_like(far)
    inner[30:-30, 30:-30] = far[30:-30, 30:-30]     # the whole bar inside the frame
    y, x = np.unravel_index(np.argmax(inner), far.shape)
    cv2.rectangle(edges, (int(x) - 20, int(y) - 3), (int(x) + 19, int(y) + 2), 255, -1)
    after = measure_edges(edges, h, template)
    scale = 1280 / size[0]
    new_gaps = sorted(after.gap_length)[len(before.gap_length):] or after.gap_length
    assert max(new_gaps) == pytest.approx((30 + 10) * scale, abs=6 * scale)
    assert len(after.clutter) == 1
    length, thick = after.clutter[0, :2]
    assert length == pytest.approx(40 * scale, rel=0.1)
    assert thick == pytest.approx(6 * scale, rel=0.15)
    assert after.clutter[0, 3] == pytest.approx(x / size[0], abs=0.01)


@pytest.mark.parametrize("argv, expected", [
    (["bench", "worldcup", "--noise", "light", "real", "harsh"], ["light", "real", "harsh"]),
    (["bench", "synthetic", "--noise", "real"], ["real"]),
    (["bench", "video", "--noise", "harsh"], ["harsh"]),
    (["bench", "timing", "--noise", "real"], "real"),
    (["bench", "video"], None),
])
def test_benches_take_noise_levels(argv, expected):
    from sportscal_core.cli import build_parser

    assert build_parser().parse_args(argv).noise == expected


def test_benches_refuse_an_unknown_level(capsys):
    from sportscal_core.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "worldcup", "--noise", "extreme"])
    assert "invalid choice" in capsys.readouterr().err
