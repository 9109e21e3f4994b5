"""Smoke test of ``sportscal bench detect``: a tiny run prints every figure."""
from __future__ import annotations

import argparse

import numpy as np
import torch

from sportscal_core.bench import detect as bench_detect
from sportscal_core.cli import build_parser
from sportscal_core.detect import register_detector
from sportscal_core.detect.network import NetworkConfig, NetworkDetector, TwoStageNet


def _untrained(**kw):
    torch.manual_seed(0)
    cfg = NetworkConfig(surface_size=(64, 36), marking_size=(128, 72), channels=(4, 8, 16),
                      surface_channels=(4, 8, 16))
    return NetworkDetector(model=TwoStageNet(cfg))


def test_marking_scores_tolerance():
    truth = np.zeros((50, 50), bool)
    truth[20, :] = True
    pred = np.zeros_like(truth)
    pred[23, :10] = True  # 3 px away: counts
    pred[30, :10] = True  # 10 px away: does not
    tp_p, n_p, tp_r, n_t = bench_detect.marking_scores(pred, truth, 3.0)
    assert (tp_p, n_p, n_t) == (10, 20, 50) and 10 <= tp_r <= 17
    assert bench_detect.marking_scores(np.zeros_like(truth), truth, 3.0) == (0, 0, 0, 50)


def test_bench_detect_smoke(tmp_path, capsys):
    from sportscal_core.database import build_database
    from sportscal_core.features import load_feature

    db = tmp_path / "db.npz"
    build_database(load_feature("hog"), "worldcup", n=3000, seed=1, progress=False).save(db)
    register_detector("untrained-net", _untrained)
    parser = build_parser()
    args = parser.parse_args(["bench", "detect", "--n", "3", "--detectors", "classical",
                              "untrained-net", "--database", str(db)])
    assert isinstance(args, argparse.Namespace)
    assert args.run(args) == 0
    out = capsys.readouterr().out
    for word in ("precision", "recall", "F1", "surface IoU", "median ms", "p95 ms",
                 "IoU_part 16", "IoU_part 17", "classical", "untrained-net"):
        assert word in out, word
