"""Venue priors: bundled files, sampling, validation."""
import json
from pathlib import Path

import numpy as np
import pytest

from sportscal_core.fields import available_sports
from sportscal_core.prior import DEFAULT_PRIOR, VenuePrior, available_priors, load_prior

WORLDCUP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "worldcup2014"


def test_every_sport_has_a_bundled_prior():
    assert set(DEFAULT_PRIOR) == set(available_sports())
    for sport, name in DEFAULT_PRIOR.items():
        prior = load_prior(name)
        assert prior.sport == sport and prior.image_size == (1280, 720)
    assert set(DEFAULT_PRIOR.values()) <= set(available_priors())


def test_worldcup_prior_matches_the_paper_and_the_data():
    p = load_prior("worldcup")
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
    p = load_prior("worldcup")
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


def test_round_trip_through_dict_and_yaml_file(tmp_path):
    p = load_prior("volleyball")
    q = VenuePrior.from_dict(p.to_dict(), "copy")
    np.testing.assert_allclose(q.center_mean, p.center_mean)
    np.testing.assert_allclose(q.pan_range, p.pan_range)
    f = tmp_path / "venue.yaml"
    f.write_text((Path(__file__).resolve().parents[1] / "sportscal_core/priors/volleyball.yaml")
                 .read_text())
    assert load_prior(str(f)).sport == "volleyball"


@pytest.mark.parametrize("text, match", [
    ("sport: soccer\nimage_size: [1280, 720]\n", "pan_deg"),
    ("[1, 2]", "mapping"),
    ("sport: soccer\nimage_size: [0, 720]\n", "image_size"),
    ("a: [unclosed", "cannot read"),
])
def test_bad_prior_files_are_refused_with_the_path(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_prior(str(f))


def test_unknown_prior_name_lists_the_bundled_ones():
    with pytest.raises(ValueError, match="worldcup"):
        load_prior("no_such_venue")
