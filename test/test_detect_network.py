"""Tests of the two-stage network detector (``sportscal_core.detect.network``) and its training
loop (``sportscal_core.detect.train``); small networks and frames, so they run in seconds."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from sportscal_core.cli import main as cli_main
from sportscal_core.detect import MarkingDetector, available_detectors, validate_image
from sportscal_core.detect.network import (DEFAULT_WEIGHTS, NetworkConfig, NetworkDetector,
                                           TwoStageNet, load_network)
from sportscal_core.detect import train as train_mod
from sportscal_core.detect.train import (FramePool, PatchDiscriminator, TrainConfig, _losses,
                                         _slot_ids, checkpoint_path, train_detector)
from sportscal_core.prior import load_prior

SMALL = NetworkConfig(surface_size=(64, 36), marking_size=(128, 72), channels=(4, 8, 16),
                      surface_channels=(4, 8, 16))


@pytest.fixture(scope="module")
def detector() -> NetworkDetector:
    torch.manual_seed(0)
    return NetworkDetector(model=TwoStageNet(SMALL))


def small_cfg(**kw) -> TrainConfig:
    base = dict(steps=4, batch=2, pool=3, refresh_every=2, save_every=2, val_frames=2,
                network=SMALL, seed=3)
    base.update(kw)
    return TrainConfig(**base)


def test_registered_and_protocol(detector):
    assert "network" in available_detectors()
    assert isinstance(detector, MarkingDetector) and detector.name == "network"


@pytest.mark.parametrize("shape", [(720, 1280, 3), (37, 65, 3), (101, 203), (77, 131, 1),
                                   (36, 64, 3)])
def test_output_shapes_and_dtypes(detector, shape):
    img = np.random.default_rng(0).integers(0, 256, shape, dtype=np.uint8)
    d = detector.detect(img)
    assert d.edges.shape == d.surface.shape == shape[:2]
    assert d.edges.dtype == d.surface.dtype == np.uint8
    assert set(np.unique(d.edges)) <= {0, 255}
    assert {"resize", "surface", "markings", "upsample", "total"} <= set(d.timing_ms)


def test_default_size_network_runs_on_odd_sizes():
    d = NetworkDetector(model=TwoStageNet()).detect(np.zeros((721, 1279, 3), np.uint8))
    assert d.edges.shape == (721, 1279)


@pytest.mark.parametrize("bad, match", [
    (np.zeros((0, 0, 3), np.uint8), "empty"),
    (np.zeros((36, 63, 3), np.uint8), "too small"),
    (np.zeros((40, 8193), np.uint8), "too large"),
    (np.zeros((72, 128, 3), np.float32), "uint8"),
    (np.full((72, 128, 3), np.nan, np.float32), "NaN"),
    (np.zeros((72, 128, 4), np.uint8), r"\(h, w, 3\)"),
    ([[0] * 128] * 72, "numpy array"),
])
def test_bad_input_is_refused_like_classical(detector, bad, match):
    with pytest.raises(ValueError, match=match):
        validate_image(bad)
    with pytest.raises(ValueError, match=match):
        detector.detect(bad)


def test_bad_weights_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="no detector weights"):
        NetworkDetector(weights=tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="cannot load"):
        load_network(junk)
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a sportscal detector weights"):
        load_network(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="threshold"):
        NetworkDetector(model=TwoStageNet(SMALL), threshold=1.5)
    with pytest.raises(ValueError, match="multiple"):
        NetworkConfig(surface_size=(65, 36))


@pytest.mark.parametrize("gan", [False, True])
def test_a_few_steps_lower_the_loss(gan):
    torch.manual_seed(0)
    cfg = small_cfg(gan=gan)
    pool = FramePool(cfg, load_prior("worldcup"), [0, 1])
    net = TwoStageNet(cfg.network)
    disc = PatchDiscriminator() if gan else None
    opt = torch.optim.Adam(net.parameters(), lr=5e-3)
    b = pool.batch(np.array([0, 1]), np.array([False, True]))
    rows = torch.tensor([True, False])

    def loss() -> float:
        with torch.no_grad():  # BCE: comparable with and without GAN
            s, m, _, _ = _losses(net, b, cfg, None, rows)
        return float(s + m)

    net.train()
    before = loss()
    for _ in range(15):
        s, m, _, _ = _losses(net, b, cfg, disc, rows)
        opt.zero_grad()
        (s + m).backward()
        opt.step()
    assert loss() < 0.9 * before


def test_slot_ids_follow_refreshes():
    cfg = small_cfg(pool=3, refresh_every=2)
    assert _slot_ids(cfg, 0) == [0, 1, 2] and _slot_ids(cfg, 1) == [0, 1, 2]
    assert _slot_ids(cfg, 2) == [3, 1, 2]  # refresh 0 at step 2: slot 0 <- frame 3
    assert _slot_ids(cfg, 8) == [6, 4, 5]  # refreshes 0..3: slot 0 got frames 3 and 6


def test_train_writes_loadable_weights_and_resumes(tmp_path):
    torch.set_num_threads(1)
    prior = load_prior("worldcup")
    out = tmp_path / "d.pt"
    r = train_detector(out, small_cfg(steps=3), prior, progress=False)
    assert r.steps == 3 and out.is_file() and checkpoint_path(out).is_file()
    blob = torch.load(out, map_location="cpu", weights_only=True)
    assert blob["meta"]["steps"] == 3
    assert out.stat().st_size < 20e6
    d = NetworkDetector(weights=out)
    assert d.detect(np.zeros((72, 128, 3), np.uint8)).edges.shape == (72, 128)
    r2 = train_detector(out, small_cfg(steps=5), prior, resume=True, progress=False)
    assert r2.steps == 5 and [h["step"] for h in r2.history] == [1, 2, 3, 4, 5]


def test_resume_replays_an_interrupted_run_exactly(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    prior = load_prior("worldcup")
    cfg = small_cfg(steps=5)
    straight = train_detector(tmp_path / "s.pt", cfg, prior, progress=False)
    calls = {"n": 0}
    real = train_mod._losses

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] == 4:  # step 4 (after the step-2 checkpoint)
            raise KeyboardInterrupt
        return real(*a, **k)

    out = tmp_path / "i.pt"
    monkeypatch.setattr(train_mod, "_losses", flaky)
    with pytest.raises(KeyboardInterrupt):
        train_detector(out, cfg, prior, progress=False)
    monkeypatch.setattr(train_mod, "_losses", real)
    assert torch.load(checkpoint_path(out), weights_only=True)["step"] == 2
    resumed = train_detector(out, cfg, prior, resume=True, progress=False)
    np.testing.assert_allclose([h["loss"] for h in resumed.history],
                               [h["loss"] for h in straight.history], rtol=1e-5)
    with pytest.raises(ValueError, match="options differ"):
        train_detector(out, small_cfg(steps=6, batch=3), prior, resume=True, progress=False)


def test_cli_train_detector(tmp_path, capsys):
    out = tmp_path / "c.pt"
    assert cli_main(["train-detector", "--out", str(out), "--steps", "2", "--batch", "1",
                     "--pool", "2", "--quiet"]) == 0
    assert "wrote" in capsys.readouterr().out and out.is_file()
    assert cli_main(["train-detector", "--out", str(tmp_path / "x.txt"), "--steps", "1"]) == 2


@pytest.mark.skipif(not DEFAULT_WEIGHTS.is_file(), reason="no bundled detector weights")
def test_bundled_weights_load_with_weights_only():
    assert DEFAULT_WEIGHTS.stat().st_size < 20e6
    torch.load(DEFAULT_WEIGHTS, map_location="cpu", weights_only=True)
    d = NetworkDetector()
    assert d.detect(np.zeros((720, 1280, 3), np.uint8)).edges.shape == (720, 1280)


def test_surface_net_depth_comes_from_its_own_setting():
    deep = TwoStageNet(NetworkConfig(surface_size=(128, 72), marking_size=(128, 72),
                                     channels=(4, 8), surface_channels=(4, 8, 16, 16)))
    assert len(deep.surface.down) == 3 and len(deep.markings.down) == 1
    old = {k: v for k, v in SMALL.items() if k != "surface_channels"}  # files before the key
    net = TwoStageNet(old)
    assert len(net.surface.down) == len(net.markings.down) == 2
    with pytest.raises(ValueError, match="down levels"):
        NetworkConfig(surface_size=(64, 36), surface_channels=(4, 8, 16, 16, 16))


def test_grey_share_turns_that_share_of_pool_frames_grey():
    prior = load_prior("worldcup")
    pool = FramePool(small_cfg(grey_share=1.0), prior, [0, 1])
    assert np.array_equal(pool.big[..., 0], pool.big[..., 2])
    colour = FramePool(small_cfg(grey_share=0.0), prior, [0, 1])
    assert not np.array_equal(colour.big[..., 0], colour.big[..., 2])


def test_network_weights_of_other_sports_are_registered(tmp_path, monkeypatch):
    import shutil

    import sportscal_core.detect as detect_mod
    from sportscal_core.detect import available_detectors, load_detector, register_network_weights

    monkeypatch.setattr(detect_mod, "_FACTORIES", dict(detect_mod._FACTORIES))

    shutil.copy(DEFAULT_WEIGHTS, tmp_path / "detector_testsport.pt")
    shutil.copy(DEFAULT_WEIGHTS, tmp_path / "detector_soccer.pt")  # soccer's stays "network"
    assert register_network_weights(tmp_path) == ["network-testsport"]
    assert "network-testsport" in available_detectors()
    det = load_detector("network-testsport")
    assert det.path == tmp_path / "detector_testsport.pt"
    assert det.detect(np.zeros((72, 128, 3), np.uint8)).edges.shape == (72, 128)


def test_threshold_recorded_with_the_weights_is_the_default(tmp_path):
    out = tmp_path / "det.pt"
    train_detector(out, small_cfg(steps=2, threshold=0.3), load_prior("worldcup"),
                   progress=False)
    assert NetworkDetector(weights=out).threshold == pytest.approx(0.3)
    assert NetworkDetector(weights=out, threshold=0.6).threshold == pytest.approx(0.6)
    assert NetworkDetector(weights=DEFAULT_WEIGHTS).threshold == pytest.approx(0.5)


@pytest.mark.parametrize("sport", ["volleyball", "basketball", "ice_hockey", "tennis"])
def test_bundled_sport_detectors(sport):
    from sportscal_core.detect import load_detector

    det = load_detector(f"network-{sport}")
    assert det.path == DEFAULT_WEIGHTS.with_name(f"detector_{sport}.pt")
    assert det.meta["sport"] == sport and det.threshold == pytest.approx(0.3)
    assert det.path.stat().st_size < 20_000_000


def test_the_tennis_network_finds_a_clay_courts_lines():
    """``network-tennis``: the white lines of a clay court painted by
    ``test_detect_surfaces`` (not the training generator)."""
    from test_detect_surfaces import SURFACES, scores, tennis_frame

    from sportscal_core.detect import load_detector
    img, truth, _ = tennis_frame(*SURFACES["clay"])
    p, r = scores(load_detector("network-tennis").detect(img).edges, truth)
    assert p >= 0.8 and r >= 0.8, f"precision {p:.2f} recall {r:.2f}"
