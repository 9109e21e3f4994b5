"""Tests for sportscal_core.fields: templates as data, geometry, reference agreement."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sportscal_core.fields import FieldTemplate, available_sports, load_template
from sportscal_core.fields import template as tmod

REF_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "worldcup2014"
SPORTS = ("soccer", "volleyball", "basketball", "ice_hockey", "tennis")
SIZES = {"soccer": (105.0, 68.0), "volleyball": (18.0, 9.0), "basketball": (28.0, 15.0),
         "ice_hockey": (60.0, 30.0), "tennis": (23.77, 10.97)}


def point_segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """(N,) distance from each point (N, 2) to the nearest of the segments (S, 2, 2)."""
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    dd = np.maximum((d * d).sum(1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * d[None]).sum(2) / dd, 0.0, 1.0)
    q = a[None] + t[..., None] * d[None]
    return np.sqrt(((p[:, None, :] - q) ** 2).sum(2)).min(1)


def inside_or_on(poly: np.ndarray, p: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(N,) bool: points inside the closed polygon (M, 2) or within tol of its boundary."""
    a, b = poly, np.roll(poly, -1, axis=0)
    px, py = p[:, 0:1], p[:, 1:2]
    crosses = (a[None, :, 1] > py) != (b[None, :, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[None, :, 0] + (py - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (b[None, :, 1] - a[None, :, 1])
    inside = (crosses & (px < xi)).sum(1) % 2 == 1
    return inside | (point_segment_distance(p, np.stack([a, b], axis=1)) <= tol)


def named(t: FieldTemplate, word: str, exclude: str = "\0") -> list[int]:
    """Indices of the polylines whose marking name (in the data file) contains word."""
    names = [m.get("name", "") for m in json.loads((tmod._DATA / f"{t.sport}.json").read_text())["markings"]]
    return [i for i, n in enumerate(names) if word in n and exclude not in n]


def polylines_named(t: FieldTemplate, sport: str, word: str, exclude: str = "\0") -> list[np.ndarray]:
    assert t.sport == sport
    return [t.polylines[i] for i in named(t, word, exclude)]


def test_available_sports() -> None:
    assert set(SPORTS) <= set(available_sports())
    assert list(available_sports()) == sorted(available_sports())


@pytest.mark.parametrize("sport", SPORTS)
def test_loads_with_consistent_arrays(sport: str) -> None:
    t = load_template(sport)
    assert isinstance(t, FieldTemplate) and t.sport == sport
    assert (t.length, t.width) == SIZES[sport]
    assert len(t.polylines) == len(t.line_widths) > 4
    for p in t.polylines:
        assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 2 and len(p) >= 2
        assert not p.flags.writeable
        assert np.isfinite(p).all()
    assert not t.line_widths.flags.writeable and not t.surface.flags.writeable
    assert (t.line_widths > 0).all() and (t.line_widths <= 0.3).all()
    assert t.surface.shape[1] == 2 and not np.allclose(t.surface[0], t.surface[-1])
    # surface is counter-clockwise (positive shoelace area) and contains the playing area
    x, y = t.surface[:, 0], t.surface[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    np.testing.assert_array_equal(t.rectangle, [[0, 0], [t.length, 0], [t.length, t.width], [0, t.width]])
    seg = t.segments()
    assert seg.shape == (sum(len(p) - 1 for p in t.polylines), 2, 2)
    # all markings are on the playing surface
    assert inside_or_on(t.surface, t.sample_points(0.25), tol=tmod.MAX_SAGITTA_M).all()   # arcs are chords
    # the outer lines bound the playing area
    pts = np.concatenate(t.polylines)
    lo, hi = pts.min(0), pts.max(0)
    assert lo[0] == pytest.approx(0.0, abs=1e-9) and hi[0] == pytest.approx(t.length, abs=1e-9)
    assert lo[1] >= -1.8 and hi[1] <= t.width + 1.8   # only short marks (e.g. volleyball dashes) stick out


def test_cached_and_read_only() -> None:
    t = load_template("soccer")
    assert load_template("soccer") is t
    assert load_template("soccer", 105.0, 68.0) is t
    with pytest.raises(ValueError):
        t.polylines[0][0, 0] = 1.0
    with pytest.raises(AttributeError):
        t.length = 1.0  # type: ignore[misc]


def test_unknown_sport_and_bad_sizes() -> None:
    with pytest.raises(ValueError, match="known sports: .*soccer"):
        load_template("quidditch")
    with pytest.raises(ValueError):
        load_template("../soccer")
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            load_template("soccer", length=bad)
    with pytest.raises(ValueError):
        load_template("ice_hockey", width=10.0)   # too narrow for 8.5 m corners


def test_malformed_file_names_path_and_reason(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    good = json.loads((tmod._DATA / "tennis.json").read_text())
    cases = {
        "not json {": "malformed",
        json.dumps({**good, "markings": [{"type": "polygon", "p0": [0, 0]}]}): "type",
        json.dumps({**good, "markings": [{"type": "line", "p0": [0, 0], "p1": [0, "x"]}]}): "markings\\[0\\].p1",
        json.dumps({**good, "markings": [{"type": "arc", "center": [0, 0], "radius_m": 1,
                                          "start_deg": 10, "end_deg": 5}]}): "end_deg",
        json.dumps({k: v for k, v in good.items() if k != "surface"}): "surface",
    }
    monkeypatch.setattr(tmod, "_DATA", tmp_path)
    for text, reason in cases.items():
        (tmp_path / "tennis.json").write_text(text)
        tmod._read_spec.cache_clear()
        tmod._build.cache_clear()
        tmod.available_sports.cache_clear()
        with pytest.raises(ValueError, match=reason) as err:
            load_template("tennis")
        assert str(tmp_path / "tennis.json") in str(err.value)
    tmod._read_spec.cache_clear()
    tmod._build.cache_clear()
    tmod.available_sports.cache_clear()


@pytest.mark.parametrize("spacing", [0.05, 0.5, 3.0])
def test_sample_points_spacing(spacing: float) -> None:
    for sport in SPORTS:
        t = load_template(sport)
        parts = []
        for p, w in zip(t.polylines, t.line_widths):
            one = FieldTemplate(t.sport, t.length, t.width, (p,), np.array([w]), t.surface)
            q = one.sample_points(spacing)
            parts.append(q)
            # starts and ends on the polyline's ends, consecutive samples at most spacing apart
            np.testing.assert_allclose(q[[0, -1]], p[[0, -1]], atol=1e-12)
            assert np.hypot(*np.diff(q, axis=0).T).max() <= spacing + 1e-9
            # every vertex is a sample and every sample lies on the polyline
            seg = np.stack([p[:-1], p[1:]], axis=1)
            assert point_segment_distance(p, np.stack([q, q], axis=1)).max() < 1e-9
            assert point_segment_distance(q, seg).max() < 1e-9
        # the whole template's samples are these, polyline by polyline
        np.testing.assert_array_equal(t.sample_points(spacing), np.concatenate(parts))
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            load_template("soccer").sample_points(bad)


@pytest.mark.parametrize("sport", SPORTS)
def test_arc_sagitta_and_step(sport: str) -> None:
    t = load_template(sport)
    for p in t.polylines:
        if len(p) <= 2:
            continue
        # fit the circle through first / middle / last point, then check every chord
        chord = np.hypot(*np.diff(p, axis=0).T)
        centre, r = _circle_through(p[0], p[len(p) // 3], p[2 * len(p) // 3])
        np.testing.assert_allclose(np.hypot(*(p - centre).T), r, atol=1e-9)
        sagitta = r - np.sqrt(np.maximum(r * r - (chord / 2) ** 2, 0.0))
        assert sagitta.max() <= tmod.MAX_SAGITTA_M + 1e-12
        step_deg = np.degrees(2 * np.arcsin(np.minimum(chord / (2 * r), 1.0)))
        assert step_deg.max() <= 1.0 + 1e-9
    # at 40 m and 6000 px focal length, 1 m ~ 150 px: the sagitta is far below a pixel
    assert tmod.MAX_SAGITTA_M * 6000 / 40 < 0.5


def _circle_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    m = np.array([[b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]]) * 2
    rhs = np.array([b @ b - a @ a, c @ c - a @ a])
    centre = np.linalg.solve(m, rhs)
    return centre, float(np.hypot(*(a - centre)))


def test_soccer_scales_with_length_and_width() -> None:
    for L, W in ((105.0, 68.0), (100.0, 64.0), (110.0, 75.0)):
        t = load_template("soccer", L, W)
        assert (t.length, t.width) == (L, W)
        # penalty-area front lines stay 16.5 m from each goal line; centre circle stays r 9.15
        fronts = polylines_named(t, "soccer", "penalty area front")
        assert sorted(float(p[0, 0]) for p in fronts) == pytest.approx([16.5, L - 16.5])
        for p in fronts:
            assert abs(p[1, 1] - p[0, 1]) == pytest.approx(40.32)
            assert (p[0, 1] + p[1, 1]) / 2 == pytest.approx(W / 2)
        (cc,) = polylines_named(t, "soccer", "centre circle")
        np.testing.assert_allclose(np.hypot(*(cc - [L / 2, W / 2]).T), 9.15, atol=1e-9)
        # penalty arcs: r 9.15 about the marks 11 m out, only the part outside the penalty area
        for p, (mx, sgn) in zip(polylines_named(t, "soccer", "penalty arc"), ((11.0, 1), (L - 11.0, -1))):
            np.testing.assert_allclose(np.hypot(*(p - [mx, W / 2]).T), 9.15, atol=1e-9)
            np.testing.assert_allclose(p[[0, -1], 0], mx + sgn * 5.5, atol=1e-5)
            assert np.all(sgn * (p[:, 0] - (mx + sgn * 5.5)) >= -1e-5)
        assert t.surface[:, 0].min() < 0 and t.surface[:, 0].max() > L


def test_sport_specific_numbers() -> None:
    vb = load_template("volleyball")
    attack = polylines_named(vb, "volleyball", "attack line", exclude="extension")
    assert sorted(float(p[0, 0]) for p in attack) == pytest.approx([6.0, 12.0])
    assert np.all(vb.line_widths == 0.05)
    bb = load_template("basketball")
    arcs3 = polylines_named(bb, "basketball", "three-point arc")
    np.testing.assert_allclose(np.hypot(*(arcs3[0] - [1.575, 7.5]).T), 6.75, atol=1e-9)
    for p in polylines_named(bb, "basketball", "three-point near straight"):
        assert p[0, 1] == pytest.approx(0.9)
    ih = load_template("ice_hockey")
    blue = sorted(float(p[0, 0]) for p in polylines_named(ih, "ice_hockey", "blue line"))
    assert blue == pytest.approx([22.86, 60 - 22.86])
    assert sorted(float(p[0, 0]) for p in polylines_named(ih, "ice_hockey", "goal line")) == pytest.approx([4.0, 56.0])
    # goal lines end on the rounded boards
    for p in polylines_named(ih, "ice_hockey", "goal line"):
        for q in p:
            cx = 8.5 if q[0] < 30 else 60 - 8.5
            cy = 8.5 if q[1] < 15 else 30 - 8.5
            assert math.hypot(q[0] - cx, q[1] - cy) == pytest.approx(8.5, abs=1e-5)
    assert inside_or_on(ih.surface, np.array([[0.3, 0.3]])).tolist() == [False]   # rounded corner
    thick = named(ih, "red line") + named(ih, "blue line")
    assert len(thick) == 3 and np.all(ih.line_widths[thick] == 0.3)
    assert np.all(ih.line_widths[named(ih, "goal line")] == 0.05)
    tn = load_template("tennis")
    svc = sorted(float(p[0, 0]) for p in polylines_named(tn, "tennis", "service line", exclude="centre"))
    assert svc == pytest.approx([23.77 / 2 - 6.4, 23.77 / 2 + 6.4])
    singles = sorted(float(p[0, 1]) for p in polylines_named(tn, "tennis", "singles sideline"))
    assert singles == pytest.approx([1.37, 10.97 - 1.37])


def test_soccer_matches_worldcup_reference() -> None:
    path = REF_DIR / "reference_field_segments_m.json"
    if not path.is_file():
        pytest.skip(f"WorldCup reference field not found at {path}")
    ref = json.loads(path.read_text())
    seg_ref = np.asarray(ref["segments_m"], dtype=np.float64)
    L, W = float(seg_ref[..., 0].max()), float(seg_ref[..., 1].max())
    assert (L, W) == pytest.approx((105.0006, 68.0039), abs=1e-3)
    t = load_template("soccer", L, W)
    tseg = t.segments()
    k = np.linspace(0.0, 1.0, 9)
    means = []
    for a, b in seg_ref:
        pts = a + k[:, None] * (b - a)
        means.append(point_segment_distance(pts, tseg).mean())
    means = np.asarray(means)
    assert means.max() < 0.05, f"worst reference segment is {means.max():.3f} m off"
    assert means.mean() < 0.03
