"""Feature-pose database: build, save/load round trip, k-NN queries, errors, default cache, CLI."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import torch

from sportscal_core.cli import main
from sportscal_core.database import (FeatureDatabase, build_database, default_database_path,
                                     load_or_build_default)
from sportscal_core.engine import render_edges
from sportscal_core.features import HogFeature, SiameseBranch, load_feature, save_siamese

N = 300


@pytest.fixture(scope="module")
def feature(tmp_path_factory):
    """A (randomly initialised) siamese feature with a weight file, so describe() has a hash."""
    torch.manual_seed(0)
    path = save_siamese(tmp_path_factory.mktemp("w") / "net.pt", SiameseBranch(), {"t": 1})
    return load_feature(str(path))


@pytest.fixture(scope="module")
def db(feature, prior, template):
    return build_database(feature, prior, template, n=N, seed=3, batch=128, progress=False)


def test_build_contents(db, feature, prior):
    assert len(db) == N and db.features.shape == (N, 16) and db.features.dtype == np.float32
    assert db.cameras.shape == (N, 7) and db.cameras.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(db.features, axis=1), 1.0, atol=1e-5)
    np.testing.assert_array_equal(db.cameras, prior.sample(N, seed=3).as_array())
    assert db.image_size == (1280, 720) and db.sport == "soccer"
    assert db.prior == prior.to_dict() and db.feature_info == feature.describe()
    assert db.meta["seed"] == 3 and db.meta["size"] == N
    cams = db.camera_batch([0, 5])
    assert len(cams) == 2 and cams.image_size == (1280, 720)
    assert cams[1].focal_length == db.cameras[5, 0]


def test_save_load_round_trip(db, tmp_path):
    path = db.save(tmp_path / "db.npz")
    assert path == tmp_path / "db.npz" and path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["db.npz"]  # one file, no leftovers
    back = FeatureDatabase.load(path)
    np.testing.assert_array_equal(back.features, db.features)
    np.testing.assert_array_equal(back.cameras, db.cameras)
    assert back.features.dtype == np.float32 and back.cameras.dtype == np.float64
    assert back.metadata() == db.metadata()
    assert back.image_size == db.image_size and back.sport == db.sport
    assert back.load_feature().describe() == db.feature_info  # reload, hash checked
    with np.load(path, allow_pickle=False) as z:
        assert sorted(z.files) == ["cameras", "features", "meta"]
        assert json.loads(str(z["meta"]))["format"] == "sportscal-feature-db-v2"


def test_query_finds_database_images_first(db, feature, template):
    hs = db.camera_batch().homographies(feature.input_size)
    ids = np.arange(0, N, 7)
    q = feature.embed(render_edges(hs[ids], template, feature.input_size))
    idx, dist = db.query(q, k=5)
    assert idx.shape == dist.shape == (len(ids), 5)
    # entries whose feature is unique (not a blank view shared by several cameras)
    gap = np.sort(np.sum((db.features[ids, None] - db.features[None]) ** 2, axis=2), axis=1)[:, 1]
    unique = gap > 1e-6
    assert unique.sum() > 0.8 * len(ids)
    np.testing.assert_array_equal(idx[unique, 0], ids[unique])
    assert np.all(dist[:, 0] < 1e-4)


def test_knn_sorted_and_exact(db):
    rng = np.random.default_rng(0)
    q = rng.normal(size=(20, 16)).astype(np.float32)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    idx, dist = db.query(q, k=10)
    assert np.all(np.diff(dist, axis=1) >= 0)
    full = np.sum((q[:, None, :] - db.features[None]) ** 2, axis=2)
    np.testing.assert_allclose(dist, np.sort(full, axis=1)[:, :10], atol=1e-5)
    np.testing.assert_allclose(np.take_along_axis(full, idx, axis=1), dist, atol=1e-5)
    i1, d1 = db.query(q[0], k=1)  # a single (D,) query
    assert i1.shape == (1, 1) and i1[0, 0] == idx[0, 0]
    iall, _ = db.query(q[:2], k=10 * N)  # k capped at the database size
    assert iall.shape == (2, N) and sorted(iall[0]) == list(range(N))
    with pytest.raises(ValueError, match="query features"):
        db.query(np.zeros((3, 5), np.float32))


def test_pca_features_are_pre_ranked_on_their_leading_dimensions():
    """A PCA database ranks on LEAD_DIMS dimensions first: the same neighbours as brute force
    for queries near its entries, exact distances, and brute force again for many queries."""
    from sportscal_core.database import LEAD_DIMS
    rng = np.random.default_rng(3)
    n, dim = 20_000, 96
    x = rng.normal(size=(n, dim)) / (1.0 + np.arange(dim)) ** 0.7  # variance-ordered
    x = (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
    db = FeatureDatabase(x, np.zeros((n, 7)), (1280, 720), "soccer", {},
                         {"name": "hog-pca", "kind": "pca"})
    assert db._lead is not None and db._lead.shape == (n, LEAD_DIMS)
    q = x[rng.choice(n, 50)] + rng.normal(0, 0.02, (50, dim)).astype(np.float32)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    full = np.sum((q[:, None, :] - x[None]) ** 2, axis=2)
    want = np.argsort(full, axis=1)[:, :16]
    for k in (1, 16):
        idx = np.concatenate([db.query(row, k)[0] for row in q])  # one query at a time
        same = np.mean([len(set(a) & set(b[:k])) / k for a, b in zip(idx, want)])
        assert same > 0.97, (k, same)
    idx, dist = db.query(q[:3], 16)
    np.testing.assert_allclose(np.take_along_axis(full[:3], idx, axis=1), dist, atol=1e-5)
    many, _ = db.query(np.repeat(q, 1, axis=0), 16)  # >= 16 queries: exact GEMM path
    assert (many == want).mean() > 0.999


def test_load_errors(tmp_path, db):
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        FeatureDatabase.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a zip file")
    with pytest.raises(ValueError, match="junk.npz"):
        FeatureDatabase.load(junk)
    nokeys = tmp_path / "nokeys.npz"
    np.savez(nokeys, features=db.features)
    with pytest.raises(ValueError, match="nokeys.npz.*missing arrays"):
        FeatureDatabase.load(nokeys)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, features=db.features, cameras=db.cameras,
             meta=np.array([{"format": "x"}], dtype=object))
    with pytest.raises(ValueError, match="pickled.npz"):
        FeatureDatabase.load(pickled)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, features=db.features, cameras=db.cameras,
             meta=np.array(json.dumps({"format": "something-else"})))
    with pytest.raises(ValueError, match="wrong.npz.*not a sportscal feature database"):
        FeatureDatabase.load(wrong)
    meta = db.metadata()
    bad_dim = tmp_path / "baddim.npz"
    np.savez(bad_dim, features=db.features[:, :8], cameras=db.cameras,
             meta=np.array(json.dumps(meta)))
    with pytest.raises(ValueError, match="baddim.npz.*do not match"):
        FeatureDatabase.load(bad_dim)
    truncated = tmp_path / "trunc.npz"
    good = db.save(tmp_path / "good.npz")
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ValueError, match="trunc.npz"):
        FeatureDatabase.load(truncated)
    assert zipfile.is_zipfile(good)


def test_default_database_cache(tmp_path, monkeypatch, capsys, feature):
    monkeypatch.setenv("SPORTSCAL_CACHE", str(tmp_path / "cache"))
    hog = HogFeature()
    p = default_database_path("soccer", hog, size=120, seed=1)
    assert p.parent == tmp_path / "cache" and p.suffix == ".npz"
    assert p.name.startswith("db_soccer_soccer-") and "n120" in p.name
    assert p != default_database_path("soccer", hog, size=121, seed=1)
    assert p != default_database_path("soccer", hog, size=120, seed=2)
    assert p != default_database_path("soccer", feature, size=120, seed=1)
    assert p != default_database_path("soccer", HogFeature(truncation_px=5), size=120, seed=1)
    first = load_or_build_default("soccer", hog, size=120, progress=False, seed=1)
    assert "building the default soccer" in capsys.readouterr().err and p.is_file()
    again = load_or_build_default("soccer", hog, size=120, progress=False, seed=1)
    assert capsys.readouterr().err == ""
    np.testing.assert_array_equal(again.features, first.features)
    p.write_bytes(b"corrupt")  # an unreadable cache file is rebuilt
    rebuilt = load_or_build_default("soccer", hog, size=120, progress=False, seed=1)
    assert "rebuilding" in capsys.readouterr().err
    np.testing.assert_array_equal(rebuilt.cameras, first.cameras)


@pytest.fixture
def keep_threads():
    """The CLI sets torch's thread count for the process: restore it afterwards."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_build_db_cli(tmp_path, capsys):
    out = tmp_path / "hog.npz"
    rc = main(["build-db", "--sport", "soccer", "--prior", "worldcup", "--size", "64",
               "--feature", "hog", "--out", str(out), "--seed", "0", "--quiet"])
    assert rc == 0 and "wrote" in capsys.readouterr().out
    db = FeatureDatabase.load(out)
    assert len(db) == 64 and db.feature_info["kind"] == "hog"
    assert main(["build-db", "--size", "10", "--feature", "hog", "--out",
                 str(tmp_path / "x.txt"), "--quiet"]) == 2
    assert main(["build-db", "--size", "10", "--feature", "nosuch", "--quiet"]) == 2
    assert "unknown feature" in capsys.readouterr().err


def test_train_features_cli(tmp_path, capsys, keep_threads):
    out = tmp_path / "tiny.pt"
    args = ["train-features", "--sport", "soccer", "--prior", "worldcup", "--out", str(out),
            "--steps", "2", "--batch", "4", "--seed", "1", "--threads", "1", "--quiet"]
    assert main(args) == 0 and out.is_file()
    assert "final loss" in capsys.readouterr().out
    args[args.index("--steps") + 1] = "3"
    assert main(args + ["--resume"]) == 0
    assert load_feature(str(out)).metadata["steps"] == 3
    assert main(["train-features", "--out", str(tmp_path / "w.bin"), "--quiet"]) == 2
