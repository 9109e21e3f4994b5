"""Smoke test of ``sportscal bench detect``: a tiny run prints every figure."""
from __future__ import annotations

import argparse
import re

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


def test_bench_detect_figures(tmp_path, capsys, shared_data_dir):
    """A tiny run: figures within their bounds, the classical detector far above an untrained
    network, and the real WorldCup frames calibrated through the classical detector."""
    from sportscal_core.database import build_database
    from sportscal_core.features import load_feature

    db = tmp_path / "db.npz"
    build_database(load_feature("hog"), "worldcup", n=3000, seed=1, progress=False).save(db)
    register_detector("untrained-net", _untrained)
    parser = build_parser()
    args = parser.parse_args(["bench", "detect", "--n", "3", "--detectors", "classical",
                              "untrained-net", "--database", str(db),
                              "--data", str(shared_data_dir / "worldcup2014")])
    assert isinstance(args, argparse.Namespace)
    assert args.run(args) == 0
    out = capsys.readouterr().out
    pct = r"([\d.]+)%"
    scores = {m[0]: [float(v) for v in m[1:]] for m in re.findall(
        rf"^ *(classical|untrained-net) +{pct} +{pct} +{pct} +{pct}", out, re.M)}
    assert set(scores) == {"classical", "untrained-net"}, out
    for name, values in scores.items():
        assert all(0 <= v <= 100 for v in values), (name, out)
    precision, recall, f1, surface = scores["classical"]
    assert f1 >= 40 and precision >= 30 and recall >= 30 and surface >= 40, out
    assert scores["untrained-net"][2] < f1 - 20, out
    timings = re.findall(r"^ +total +([\d.]+) +([\d.]+)$", out, re.M)
    assert len(timings) == 2 and all(0 < float(a) <= float(b) for a, b in timings), out
    real = re.search(r"^ *classical +([\d.]+)% +([\d.]+)% +(\d+)/2 ", out, re.M)
    assert real, out
    iou16, iou17, ok = float(real[1]), float(real[2]), int(real[3])
    assert 0 <= iou16 <= 100 and 0 <= iou17 <= 100, out
    assert all(iou >= 80 for iou in (iou16, iou17)), out  # both real frames calibrated
    assert ok >= 1, out
