"""Edge features: the siamese network (architecture, loss, training, pairs) and HOG."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from sportscal_core.camera import CameraBatch
from sportscal_core.engine import render_edges
from sportscal_core.features import (DEFAULT_FEATURE, EdgeFeature, HogFeature, SiameseBranch,
                                     SiameseFeature, bundled_projection, bundled_weights,
                                     fit_pca, load_feature, load_pca, load_siamese, save_pca,
                                     save_siamese)
from sportscal_core.features.siamese_net import images_to_tensor, siamese_feature, to_branch
from sportscal_core.features.training import (PairSampler, TrainConfig, augment_edges,
                                              checkpoint_path, contrastive_loss, similar,
                                              train_siamese)

SIZE = (320, 180)


def _cams(a: np.ndarray) -> CameraBatch:
    return CameraBatch.from_array(a, (1280, 720))


def _render(a: np.ndarray, template) -> np.ndarray:
    return render_edges(_cams(a).homographies(SIZE), template, SIZE)


def _near_far(prior, n=48, seed=3):
    """Base cameras, near partners (0.4 deg pan) and far ones (6 deg pan, 1.5 deg tilt)."""
    base = prior.sample(n, seed=seed).as_array()
    near, far = base.copy(), base.copy()
    near[:, 1] += np.radians(0.4)
    far[:, 1] += np.radians(6.0)
    far[:, 2] += np.radians(1.5)
    return base, near, far


def _mean_sq_dist(feature, a, b, template):
    fa, fb = feature.embed(_render(a, template)), feature.embed(_render(b, template))
    return float(np.mean(np.sum((fa - fb) ** 2, axis=1)))


# --------------------------------------------------------------------------- network


def test_branch_output_shape_and_unit_norm():
    torch.manual_seed(0)
    net = SiameseBranch()
    y = net(torch.rand(5, 1, 180, 320))
    assert y.shape == (5, 16)
    np.testing.assert_allclose(y.norm(dim=1).detach().numpy(), 1.0, atol=1e-5)


def test_architecture_matches_paper():
    net = SiameseBranch()
    convs = [m for m in net.modules() if isinstance(m, nn.Conv2d)]
    assert len(convs) == 6
    assert [c.kernel_size for c in convs[:5]] == [(7, 7), (5, 5), (3, 3), (3, 3), (3, 3)]
    assert all(c.stride == (2, 2) for c in convs[:5])
    assert convs[5].kernel_size == (6, 10) and convs[5].out_channels == 16
    assert [c.out_channels for c in convs[:5]] == [4, 8, 16, 32, 16]
    assert not any(isinstance(m, (nn.BatchNorm2d, nn.MaxPool2d, nn.Linear))
                   for m in net.modules())
    assert sum(isinstance(m, nn.ReLU) for m in net.features) == 5
    x = torch.zeros(2, 1, 180, 320)
    fmap = net.features(x)
    assert fmap.shape == (2, 16, 6, 10)  # 180x320 -> 6x10 by five stride-2 convolutions
    assert net.head(fmap).shape == (2, 16, 1, 1)  # the 6x10 convolution -> 1x1
    arch = net.architecture()
    assert arch["kernels"] == [7, 5, 3, 3, 3] and arch["final_kernel"] == [6, 10]
    assert sum(p.numel() for p in net.parameters()) < 50_000


def test_siamese_feature_protocol_and_any_input_size(template, prior):
    torch.manual_seed(1)
    f = siamese_feature(SiameseBranch())
    assert isinstance(f, EdgeFeature)
    cam = prior.sample(1, seed=0)
    big = render_edges(cam.homographies((1280, 720)), template, (1280, 720))  # 4 px lines
    small = render_edges(cam.homographies(SIZE), template, SIZE)
    fb, fs = f.embed(big), f.embed(small[0])
    assert fb.shape == (1, 16) and fs.shape == (1, 16) and fb.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(fb, axis=1), 1.0, atol=1e-5)
    assert np.sum((fb - fs) ** 2) < 0.05  # resized 1280x720 ~ native 320x180
    with pytest.raises(ValueError, match="uint8"):
        f.embed(np.zeros((180, 320), np.float32))
    with pytest.raises(ValueError, match="shape"):
        f.embed(np.zeros((2, 3, 180, 320), np.uint8))


@pytest.mark.parametrize("sport", ["soccer", "tennis"])
def test_numpy_inference_equals_torch_on_real_edges(sport, prior, template):
    """The numpy forward pass of every bundled network gives torch's features (< 1e-5) on
    real edges (the classical detector on the bundled WorldCup frame, and its mirror image),
    rendered and corrupted edges, batches longer than one numpy pass and any input size."""
    import cv2

    from sportscal_core.detect import load_detector
    from sportscal_core.features.base import prepare_edges
    frame = cv2.imread(str(Path(__file__).resolve().parent.parent / "sportscal_core" / "data"
                           / "worldcup_train_val_16.jpg"))
    real = load_detector("classical").detect(frame).edges
    rendered = render_edges(prior.sample(9, seed=4).homographies((1280, 720)), template,
                            (1280, 720))
    for im in rendered[::2]:
        augment_edges(im, np.random.default_rng(1))
    edges = np.concatenate([real[None], real[None, :, ::-1], rendered])
    feature = load_feature("deep", sport)
    assert len(edges) > feature.batch
    with torch.inference_mode():
        want = to_branch(feature)(images_to_tensor(prepare_edges(edges, SIZE))).numpy()
    got = feature.embed(edges)
    assert got.dtype == np.float32 and np.abs(got - want).max() < 1e-5
    assert np.abs(feature.embed(real) - want[:1]).max() < 1e-5
    net = SiameseBranch((3, 5, 7, 9, 11), 12, (160, 96))  # other shapes, random weights
    x = np.random.default_rng(2).integers(0, 256, (3, 96, 160), dtype=np.uint8)
    with torch.inference_mode():
        want = net.eval()(images_to_tensor(x)).numpy()
    assert np.abs(siamese_feature(net).embed(x) - want).max() < 1e-5


def test_siamese_weights_refused_when_they_do_not_fit(tmp_path):
    net = SiameseBranch()
    arch = net.architecture()
    state = siamese_feature(net).state
    with pytest.raises(ValueError, match="do not fit"):
        SiameseFeature({**state, "head.bias": np.zeros(3, np.float32)}, arch)
    with pytest.raises(ValueError, match="do not fit"):
        SiameseFeature({k: v for k, v in state.items() if k != "head.bias"}, arch)
    wrong = tmp_path / "wrong.pt"
    torch.save({"format": "sportscal-siamese-v1", "architecture": {**arch, "kernels": [3] * 5},
                "state_dict": net.state_dict(), "metadata": {}}, wrong)
    with pytest.raises(ValueError, match="wrong.pt.*kernels"):
        load_siamese(wrong)


# --------------------------------------------------------------------------- loss


def test_contrastive_loss_known_values():
    e0 = torch.tensor([[1.0, 0.0]])
    s = math.sqrt(0.5)
    e45 = torch.tensor([[s, s]])
    e90 = torch.tensor([[0.0, 1.0]])
    one, zero = torch.ones(1), torch.zeros(1)
    assert float(contrastive_loss(e0, e0, one)) == 0.0  # similar at distance 0
    assert float(contrastive_loss(e0, e90, zero)) == 0.0  # dissimilar, D = 2 > margin
    assert float(contrastive_loss(e0, e0, zero)) == pytest.approx(1.0)  # dissimilar at 0: m
    assert float(contrastive_loss(e0, e90, one)) == pytest.approx(2.0)  # similar: D
    d45 = 2.0 - 2.0 * s  # squared distance of unit vectors 45 deg apart
    assert float(contrastive_loss(e0, e45, one)) == pytest.approx(d45, abs=1e-6)
    assert float(contrastive_loss(e0, e45, zero)) == pytest.approx(1.0 - d45, abs=1e-6)
    f1, f2 = torch.cat([e0, e0, e0]), torch.cat([e0, e45, e90])
    y = torch.tensor([1.0, 0.0, 0.0])
    assert float(contrastive_loss(f1, f2, y)) == pytest.approx((1.0 - d45) / 3, abs=1e-6)
    assert float(contrastive_loss(f1, f2, y, margin=3.0, reduction="sum")) == \
        pytest.approx(3.0 - d45 + 1.0, abs=1e-6)
    np.testing.assert_allclose(contrastive_loss(f1, f2, y, reduction="none").numpy(),
                               [0.0, 1.0 - d45, 0.0], atol=1e-6)


# --------------------------------------------------------------------------- pairs


def test_similar_thresholds():
    a = np.array([[3000.0, 0.1, -0.2, 0.0, 52.0, -45.0, 17.0]])

    def moved(df=0.0, dpan=0.0, dtilt=0.0, dc=0.0):
        b = a.copy()
        b[0, 0] += df
        b[0, 1] += np.radians(dpan)
        b[0, 2] += np.radians(dtilt)
        b[0, 4:] += dc
        return b

    assert similar(a, moved(29.0, 0.99, 0.49))[0]
    assert similar(a, moved(dc=10.0))[0]  # centres do not enter the definition
    assert not similar(a, moved(df=31.0))[0]
    assert not similar(a, moved(dpan=-1.01))[0]
    assert not similar(a, moved(dtilt=0.51))[0]
    assert similar(a, moved(df=14.0), image_width=640)[0]  # 30 px at 1280 = 15 px at 640
    assert not similar(a, moved(df=16.0), image_width=640)[0]


def test_pair_sampler_labels_follow_thresholds(prior, template):
    sampler = PairSampler(prior, template)
    rng = np.random.default_rng(7)
    a, b, kind = sampler.cameras(2000, rng)
    dpan = np.degrees(np.abs(a[:, 1] - b[:, 1]))
    dtilt = np.degrees(np.abs(a[:, 2] - b[:, 2]))
    df = np.abs(a[:, 0] - b[:, 0])
    expected = (dpan < 1.0) & (dtilt < 0.5) & (df < 30.0)
    assert np.array_equal(similar(a, b), expected)
    assert expected[kind == 0].all()  # drawn positives are inside the thresholds
    assert np.mean(kind == 0) == pytest.approx(0.5, abs=0.01)
    assert 0.2 < np.mean(kind == 1) < 0.3 and 0.2 < np.mean(kind == 2) < 0.3
    hard = kind == 1
    assert np.mean(expected[hard]) < 0.05  # hard negatives: near but (almost always) outside
    assert np.median(dpan[hard]) < 4.0 and np.median(dpan[kind == 2]) > 10.0

    batch = sampler.sample(24, np.random.default_rng(8))
    assert batch.x1.shape == batch.x2.shape == (24, 180, 320) and batch.x1.dtype == np.uint8
    assert np.array_equal(batch.labels, similar(batch.cams1, batch.cams2).astype(np.float32))
    assert 0.3 < batch.labels.mean() < 0.7


def test_augmentation_changes_but_keeps_most_markings(prior, template):
    imgs = _render(prior.sample(40, seed=2).as_array(), template)
    aug = imgs.copy()
    rng = np.random.default_rng(0)
    for im in aug:
        augment_edges(im, rng)
    changed = np.mean([not np.array_equal(x, y) for x, y in zip(imgs, aug)])
    assert changed > 0.8
    kept = np.sum((aug > 127) & (imgs > 127)) / np.sum(imgs > 127)
    assert 0.5 < kept < 1.0


# --------------------------------------------------------------------------- training


def _val_loss(net, val):
    with torch.inference_mode():
        f1 = net(torch.from_numpy(val.x1).unsqueeze(1).float() / 255)
        f2 = net(torch.from_numpy(val.x2).unsqueeze(1).float() / 255)
        return float(contrastive_loss(f1, f2, torch.from_numpy(val.labels)))


@pytest.fixture
def one_thread():
    """Tiny training runs on one torch thread: as fast here, and robust on a busy machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_tiny_training_lowers_loss_and_resumes(tmp_path, prior, template, one_thread):
    val = PairSampler(prior, template, augment=False).sample(64, np.random.default_rng(99))
    # 30 steps from a near-collapsed start (all features alike) need the faster rate
    cfg = TrainConfig(steps=30, batch=16, seed=0, warmup_steps=3, checkpoint_every=10,
                      val_pairs=16, lr=3e-3)
    torch.manual_seed(cfg.seed)
    before = _val_loss(SiameseBranch().eval(), val)
    out = tmp_path / "w.pt"
    res = train_siamese(out, cfg, prior, template, progress=False)
    trained = load_siamese(out)
    after = _val_loss(to_branch(trained), val)
    assert after < before - 0.03, (before, after)
    assert res.steps == 30 and len(res.history) == 3 and math.isfinite(res.final_loss)
    meta = trained.metadata
    assert meta["steps"] == 30 and meta["seed"] == 0 and meta["sport"] == "soccer"
    assert meta["final_loss"] == pytest.approx(res.final_loss)

    # resumable: interrupted after step 20, then resumed, equals 30 steps in one go
    out2 = tmp_path / "r.pt"

    def interrupt(msg):
        if msg.startswith("step 20"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_siamese(out2, cfg, prior, template, progress=False, log=interrupt)
    assert checkpoint_path(out2).is_file() and not out2.exists()
    train_siamese(out2, cfg, prior, template, resume=True, progress=False)
    a, b = load_siamese(out).state, load_siamese(out2).state
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-4, atol=1e-5)
    other = TrainConfig(**{**cfg.__dict__, "seed": 5})
    with pytest.raises(ValueError, match="another configuration"):
        train_siamese(out2, other, prior, template, resume=True, progress=False)


def test_weight_files_load_safely(tmp_path):
    net = SiameseBranch()
    p = save_siamese(tmp_path / "x.pt", net, {"sport": "soccer", "note": "t"})
    f = load_siamese(p)
    assert f.metadata["note"] == "t" and len(f.sha256) == 64
    assert f.describe()["sha256"] == f.sha256
    assert load_feature(f.describe()).sha256 == f.sha256
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        load_siamese(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="bad.pt"):
        load_siamese(bad)
    other = tmp_path / "other.pt"
    torch.save({"state_dict": net.state_dict()}, other)
    with pytest.raises(ValueError, match="not a sportscal siamese"):
        load_siamese(other)
    with pytest.raises(ValueError, match="unknown feature"):
        load_feature("sift")


# --------------------------------------------------------------------------- HOG


def test_hog_shape_norm_and_locality(prior, template):
    hog = HogFeature()
    assert isinstance(hog, EdgeFeature) and hog.dim == 15 * 8 * 36
    base, near, far = _near_far(prior)
    imgs = _render(base, template)
    seen = imgs.reshape(len(imgs), -1).max(axis=1) > 0  # views with markings in them
    assert seen.mean() > 0.8
    base, near, far = base[seen], near[seen], far[seen]
    f = hog.embed(imgs[seen])
    assert f.shape == (len(base), hog.dim) and f.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert _mean_sq_dist(hog, base, near, template) < \
        0.7 * _mean_sq_dist(hog, base, far, template)
    assert load_feature(hog.describe()).describe() == hog.describe()
    assert load_feature("hog").dim == hog.dim


def test_pca_fit_save_load_and_locality(tmp_path, prior, template):
    hog = HogFeature()
    pca = fit_pca(hog, prior, template, samples=300, dim=24, seed=2, progress=False)
    assert isinstance(pca, EdgeFeature) and pca.name == "hog-pca" and pca.dim == 24
    assert 0.3 < pca.metadata["explained_variance"] < 1.0
    path = save_pca(tmp_path / "p.npz", pca)
    loaded = load_pca(path, hog)
    base, near, far = _near_far(prior)
    imgs = _render(base, template)
    f = loaded.embed(imgs)
    np.testing.assert_allclose(f, pca.embed(imgs), atol=2e-3)  # float16 basis on disk
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert _mean_sq_dist(loaded, base, near, template) < \
        0.5 * _mean_sq_dist(loaded, base, far, template)
    again = load_feature(loaded.describe())
    assert again.describe() == loaded.describe()
    assert load_feature(str(path)).describe() == loaded.describe()
    # a projection fitted on another HOG, or a changed file, is refused
    with pytest.raises(ValueError, match="fitted on"):
        load_pca(path, HogFeature(truncation_px=5.0))
    info = dict(loaded.describe(), sha256="0" * 64)
    with pytest.raises(ValueError, match="differ"):
        load_feature(info)
    (tmp_path / "bad.npz").write_bytes(b"not a projection")
    with pytest.raises(ValueError, match="not a sportscal PCA projection"):
        load_pca(tmp_path / "bad.npz", hog)
    with pytest.raises(FileNotFoundError):
        load_pca(tmp_path / "missing.npz", hog)


def test_each_sport_default_feature_is_bundled():
    for sport, name in DEFAULT_FEATURE.items():
        feature = load_feature(None, sport)
        assert feature.name == name
        if name == "hog-pca":
            path = bundled_projection(sport)
            assert path.stat().st_size < 1_200_000
            assert feature.describe()["projection"] == f"bundled:{path.name}"
            assert feature.metadata["sport"] == sport and feature.dim == 128
    assert load_feature("hog-pca", "soccer").metadata["prior"] == "worldcup"
    with pytest.raises(ValueError, match="fit-pca"):
        load_feature("hog-pca", "basketball")


# --------------------------------------------------------------------------- bundled weights


@pytest.fixture(scope="module")
def deep():
    path = bundled_weights("soccer")
    assert path.is_file(), f"bundled weights missing: {path}"
    assert path.stat().st_size < 1_000_000
    return load_feature("deep")


def test_bundled_weights_load_with_weights_only(deep):
    blob = torch.load(bundled_weights("soccer"), map_location="cpu", weights_only=True)
    assert blob["format"] == "sportscal-siamese-v1"
    meta = blob["metadata"]
    assert meta["sport"] == "soccer" and meta["prior"] == "worldcup" and meta["steps"] > 0
    assert deep.dim == 16 and deep.input_size == SIZE
    assert deep.describe()["weights"] == "bundled:siamese_soccer.pt"


BUNDLED_SPORTS = ("basketball", "volleyball", "ice_hockey", "tennis")
"""Sports besides soccer with bundled siamese weights (models/README.md)."""


@pytest.mark.parametrize("sport", BUNDLED_SPORTS)
def test_other_sports_bundled_weights(sport):
    from sportscal_core.fields import load_template
    from sportscal_core.prior import DEFAULT_PRIOR, load_prior

    blob = torch.load(bundled_weights(sport), map_location="cpu", weights_only=True)
    assert blob["metadata"]["sport"] == sport
    assert blob["metadata"]["prior"] == DEFAULT_PRIOR[sport]
    feature = load_feature("deep", sport)
    prior, template = load_prior(DEFAULT_PRIOR[sport]), load_template(sport)
    base, near, far = _near_far(prior)
    assert _mean_sq_dist(feature, base, near, template) < \
        0.5 * _mean_sq_dist(feature, base, far, template)


def test_bundled_weights_nearer_poses_nearer_features(deep, prior, template):
    base, near, far = _near_far(prior)
    assert _mean_sq_dist(deep, base, near, template) < \
        0.5 * _mean_sq_dist(deep, base, far, template)


def test_bundled_weights_retrieve_better_than_chance(deep, prior, template, one_thread):
    from sportscal_core.database import build_database
    from sportscal_core.metrics import iou_part

    db = build_database(deep, prior, template, n=1500, seed=4, progress=False)
    q = prior.sample(60, seed=77)
    idx, _ = db.query(deep.embed(_render(q.as_array(), template)), k=1)
    rect = (0.0, 0.0, template.length, template.width)
    hq = q.homographies()
    hn = db.camera_batch(idx[:, 0]).homographies()
    hr = db.camera_batch(np.random.default_rng(0).integers(len(db), size=60)).homographies()
    iou_nn = np.mean([iou_part(hn[i], hq[i], (1280, 720), rect) for i in range(60)])
    iou_rand = np.mean([iou_part(hr[i], hq[i], (1280, 720), rect) for i in range(60)])
    assert iou_nn > 0.4 and iou_nn > iou_rand + 0.3, (iou_nn, iou_rand)  # here: 0.55, 0.11
