"""Venue priors: bundled files, sampling, validation."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from sportscal_core.camera import aim_points
from sportscal_core.fields import available_sports
from sportscal_core.metrics import load_worldcup_homographies
from sportscal_core.prior import (DEFAULT_PRIOR, VenuePrior, available_priors, load_prior,
                                  view_widths)

WORLDCUP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "worldcup2014"


def test_every_sport_has_a_bundled_prior():
    assert set(DEFAULT_PRIOR) == set(available_sports())
    for sport, name in DEFAULT_PRIOR.items():
        prior = load_prior(name)
        assert prior.sport == sport and prior.image_size == (1280, 720)
    assert set(DEFAULT_PRIOR.values()) <= set(available_priors())


def test_worldcup_prior_matches_the_paper_and_the_data():
    p = load_prior("worldcup").main
    np.testing.assert_allclose(p.center_mean, [52.4, -45.2, 16.8], atol=0.1)
    np.testing.assert_allclose(p.center_std, [2.2, 9.4, 2.9], atol=0.1)
    assert p.focal_range == (1000.0, 6000.0)
    # covers the paper's ranges (pan +-35, tilt -15..-5 deg)
    assert p.pan_range[0] <= np.radians(-35) and p.pan_range[1] >= np.radians(35)
    assert p.tilt_range[0] <= np.radians(-15) and p.tilt_range[1] >= np.radians(-5)
    stats_file = WORLDCUP / "camera_stats.json"
    if stats_file.is_file():
        stats = json.loads(stats_file.read_text())
        np.testing.assert_allclose(p.center_mean, stats["cc_mean"], atol=1e-3)
        np.testing.assert_allclose(p.center_std, stats["cc_std"], atol=1e-3)
        assert p.focal_range[0] <= stats["fl_min"][0] and p.focal_range[1] >= stats["fl_max"][0]


def test_sampling_is_seeded_and_inside_the_ranges():
    p = dataclasses.replace(load_prior("worldcup").main, view_region=None)
    a, b, c = p.sample(2000, seed=3), p.sample(2000, seed=3), p.sample(2000, seed=4)
    np.testing.assert_array_equal(a.as_array(), b.as_array())
    assert not np.array_equal(a.as_array(), c.as_array())
    for values, (lo, hi) in ((a.pan, p.pan_range), (a.tilt, p.tilt_range),
                             (a.roll, p.roll_range), (a.focal_length, p.focal_range)):
        assert values.min() >= lo and values.max() <= hi
        assert values.max() - values.min() > 0.9 * (hi - lo)
    assert np.all(np.abs(a.center.mean(0) - p.center_mean) < 4 * p.center_std / np.sqrt(2000))
    np.testing.assert_allclose(a.center.std(0), p.center_std, rtol=0.1)
    pinned = p.sample(10, seed=0, center=[50.0, -40.0, 15.0])
    np.testing.assert_array_equal(pinned.center, np.tile([50.0, -40.0, 15.0], (10, 1)))


def _aims(cams) -> np.ndarray:
    return aim_points(cams.pan, cams.tilt, cams.roll, cams.center, cams.base_tilt)


def test_cameras_aim_into_the_view_region():
    p = load_prior("worldcup").main
    x0, y0, x1, y1 = p.view_region
    free = _aims(dataclasses.replace(p, view_region=None).sample(2000, seed=3))
    inside = (free[:, 0] >= x0) & (free[:, 0] <= x1) & (free[:, 1] >= y0) & (free[:, 1] <= y1)
    assert 0.3 < inside.mean() < 0.8  # the ranges alone aim many views off the pitch
    cams = p.sample(2000, seed=3)
    g = _aims(cams)
    assert np.all((g[:, 0] >= x0) & (g[:, 0] <= x1) & (g[:, 1] >= y0) & (g[:, 1] <= y1))
    np.testing.assert_array_equal(cams.as_array(), p.sample(2000, seed=3).as_array())
    assert np.all(np.abs(cams.center.mean(0) - p.center_mean) < [0.5, 3.0, 0.5])
    centers = np.tile([52.0, -45.0, 17.0], (50, 1)) + np.linspace(0, 5, 50)[:, None]
    np.testing.assert_array_equal(p.sample(50, seed=1, center=centers).center, centers)


def test_worldcup_view_region_holds_the_real_views():
    f = WORLDCUP / "train_val_homographies.json"
    if not f.is_file():
        pytest.skip("no WorldCup data")
    x0, y0, x1, y1 = load_prior("worldcup").main.view_region
    for h in load_worldcup_homographies(f).values():
        g = np.linalg.solve(h, [640.0, 360.0, 1.0])  # the image centre on the ground
        assert x0 < g[0] / g[2] < x1 and y0 < g[1] / g[2] < y1


def _centre_row_widths(cams) -> np.ndarray:
    """Ground distance (m) between the left and right ends of the picture's centre row."""
    out = []
    for i in range(len(cams)):
        w, h = cams[i].image_size
        g = np.linalg.solve(cams[i].homography, [[0.0, w], [h / 2, h / 2], [1.0, 1.0]])
        g = g[:2] / g[2]
        out.append(np.linalg.norm(g[:, 0] - g[:, 1]))
    return np.array(out)


def test_cameras_frame_at_least_the_minimum_width():
    p = load_prior("volleyball").main
    assert p.min_view_width == 18.0
    free = dataclasses.replace(p, min_view_width=None).sample(500, seed=3)
    assert (_centre_row_widths(free) < 18.0).mean() > 0.5  # the ranges alone zoom closer
    cams = p.sample(500, seed=3)
    widths = _centre_row_widths(cams)
    assert widths.min() >= 18.0 * 0.99  # exact for a level horizon; roll here <= 0.5 deg
    np.testing.assert_allclose(
        view_widths(cams.focal_length, _aims(cams), cams.center, p.image_size), widths,
        rtol=0.01)
    x0, y0, x1, y1 = p.view_region
    g = _aims(cams)
    assert np.all((g[:, 0] >= x0) & (g[:, 0] <= x1) & (g[:, 1] >= y0) & (g[:, 1] <= y1))


def test_real_worldcup_views_span_at_least_22_m():
    f = WORLDCUP / "train_val_homographies.json"
    if not f.is_file():
        pytest.skip("no WorldCup data")
    widths = []
    for h in load_worldcup_homographies(f).values():
        g = np.linalg.solve(h, [[0.0, 1280.0], [360.0, 360.0], [1.0, 1.0]])
        widths.append(np.linalg.norm(g[:2, 0] / g[2, 0] - g[:2, 1] / g[2, 1]))
    assert 21.5 < min(widths) < 23.0


def test_a_region_no_camera_can_aim_into_is_refused():
    p = dataclasses.replace(load_prior("worldcup").main, view_region=(0.0, -80.0, 10.0, -70.0))
    with pytest.raises(ValueError, match="view_region_m"):
        p.sample(10, seed=0, center=[52.0, -45.0, 17.0])


def test_round_trip_through_dict_and_yaml_file(tmp_path):
    p = load_prior("volleyball")
    q = VenuePrior.from_dict(p.to_dict(), "copy")
    assert q.position_names == p.position_names == ("side", "end", "corner")
    for a, b in zip(p.positions, q.positions):
        np.testing.assert_allclose(b.center_mean, a.center_mean)
        np.testing.assert_allclose(b.pan_range, a.pan_range)
        assert b.view_region == a.view_region is not None
        assert b.min_view_width == a.min_view_width is not None
        assert b.share == a.share and b.about == a.about != ""
    f = tmp_path / "venue.yaml"
    f.write_text((Path(__file__).resolve().parents[1] / "sportscal_core/priors/volleyball.yaml")
                 .read_text())
    assert load_prior(str(f)).sport == "volleyball"


@pytest.mark.parametrize("text, match", [
    ("sport: soccer\nimage_size: [1280, 720]\n", "pan_deg"),
    ("[1, 2]", "mapping"),
    ("sport: soccer\nimage_size: [0, 720]\n", "image_size"),
    ("a: [unclosed", "cannot read"),
    ("sport: soccer\nimage_size: [1280, 720]\npan_deg: [-1, 1]\ntilt_deg: [-9, -5]\n"
     "roll_deg: [0, 0]\nfocal_length_px: [900, 5000]\ncenter_mean_m: [0, 0, 9]\n"
     "center_std_m: [1, 1, 1]\nview_region_m: [5, 0, 1, 9]\n", "view_region_m"),
    ("sport: soccer\nimage_size: [1280, 720]\npan_deg: [-1, 1]\ntilt_deg: [-9, -5]\n"
     "roll_deg: [0, 0]\nfocal_length_px: [900, 5000]\ncenter_mean_m: [0, 0, 9]\n"
     "center_std_m: [1, 1, 1]\nmin_view_width_m: -3\n", "min_view_width_m"),
])
def test_bad_prior_files_are_refused_with_the_path(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_prior(str(f))


def test_a_prior_without_positions_is_one_main_position():
    p = load_prior("worldcup")
    assert p.position_names == ("main",) and p.main.share == 1.0
    np.testing.assert_array_equal(p.sample(300, seed=5).as_array(),
                                  p.main.sample(300, seed=5).as_array())


def test_positions_share_the_draws_and_are_told_apart_by_their_centres():
    p = load_prior("soccer")
    assert {"main", "main_near", "sixteen_left", "sixteen_right", "high",
            "behind_goal"} == set(p.position_names)
    counts = p.counts(100_000)
    assert counts.sum() == 100_000
    np.testing.assert_allclose(counts / 1e5, [q.share for q in p.positions], atol=1e-4)
    cams, where = p.sample_positions(4000, seed=2)
    assert np.bincount(where).tolist() == p.counts(4000).tolist()
    for i, q in enumerate(p.positions):  # every draw inside its own position's ranges
        a = cams.as_array()[where == i]
        assert np.all((a[:, 1] >= q.pan_range[0]) & (a[:, 1] <= q.pan_range[1]))
        assert np.all((a[:, 2] >= q.tilt_range[0]) & (a[:, 2] <= q.tilt_range[1]))
        assert np.all(q.keeps(a))
    assert (p.position_of(cams.center) == where).mean() > 0.95
    behind = p.positions[p.position_names.index("behind_goal")]
    assert p.position_names[p.position_of(behind.center_mean)[0]] == "behind_goal"
    assert behind.center_mean[0] < 0 and np.all(np.degrees(behind.pan_range) > 50)


def test_every_bundled_position_states_where_its_numbers_come_from():
    for name in available_priors():
        for q in load_prior(name).positions:
            assert len(q.about) > 40, (name, q.name)


def test_at_center_pins_one_position():
    p = load_prior("soccer").at_center("behind_goal", [-30.0, 34.0, 14.0])
    assert p.position_names == ("behind_goal",)
    np.testing.assert_array_equal(p.sample(20, seed=1).center, np.tile([-30.0, 34.0, 14.0],
                                                                       (20, 1)))


def test_duplicate_or_empty_positions_are_refused(tmp_path):
    base = load_prior("tennis").to_dict()
    for positions, match in (([], "positions"), ([base["positions"][0]] * 2, "differ")):
        with pytest.raises(ValueError, match=match):
            VenuePrior.from_dict({**base, "positions": positions}, "bad")


def test_unknown_prior_name_lists_the_bundled_ones():
    with pytest.raises(ValueError, match="worldcup"):
        load_prior("no_such_venue")
