import numpy as np
import pytest
import torch
import trimesh

from model.completion.calibration import Calibration, calibrate
from model.completion.features import radial_bands, view_features
from model.completion.network import BackDepthNet, CompletionConfig
from model.completion.weights import LearnedCompletion, save_weights
from model.dcog.occlusion import MIN_THICKNESS_M, camera_frame
from model.errors import InputError
from model.objects.views import camera_view
from model.weights.completion_card import CALIBRATED, publish_calibration

TINY = CompletionConfig(point_dims=(8, 16), global_dims=(16,), head_dims=(16,))


def _views():
    """Real meshes seen by one camera each: (object_id, mesh, seen, camera), metres."""
    shapes = [
        (trimesh.creation.icosphere(3, 0.04), [0.0, 0.0, 0.3]),
        (trimesh.creation.box((0.08, 0.05, 0.04)), [0.2, 0.15, 0.1]),
        (trimesh.creation.cylinder(0.03, 0.1), [0.25, 0.05, 0.05]),
    ]
    out = []
    for k, (mesh, camera) in enumerate(shapes):
        v = camera_view(mesh, 2000, seed=k, camera=np.array(camera))
        out.append((f"shape_{k}", mesh, v.points, v.camera))
    return out


def _model():
    torch.manual_seed(0)
    return BackDepthNet(TINY).eval()


def test_radial_bands_split_a_view_into_thirds_from_its_outline_inwards():
    v = camera_view(trimesh.creation.icosphere(3, 0.04), 3000, seed=0, camera=np.array([0.0, 0.0, 0.3]))
    _, q = camera_frame(v.points, v.camera)
    band = radial_bands(q)
    np.testing.assert_allclose(np.bincount(band, minlength=3) / len(q), 1 / 3, atol=0.02)
    # Seen square on, a sphere's centre is the middle of the image: the bands are rings about it.
    r = np.linalg.norm(q[:, :2] / q[:, 2:], axis=1)
    assert np.median(r[band == 0]) > np.median(r[band == 1]) > np.median(r[band == 2])
    assert np.percentile(r[band == 0], 5) > np.percentile(r[band == 2], 95)


def test_a_band_shift_moves_each_band_by_its_shift_in_view_radii():
    model = _model()
    _, _, seen, camera = _views()[1]
    _, q = camera_frame(seen, camera)
    plain = LearnedCompletion(model).back_depths(q)
    shift = (-0.05, 0.02, 0.1)
    shifted = LearnedCompletion(model, band_shift=shift).back_depths(q)
    s, dist, band = view_features(q).scale, np.linalg.norm(q, axis=1), radial_bands(q)
    want = np.maximum(plain + np.asarray(shift)[band] * s, dist + MIN_THICKNESS_M)
    np.testing.assert_allclose(shifted, want, rtol=1e-9)
    assert np.all(shifted - dist >= MIN_THICKNESS_M - 1e-12)
    for bad in ((0.1, 0.2), (0.0, float("nan"), 0.0), (0.0, 0.0, 2.0)):
        with pytest.raises(InputError) as exc:
            LearnedCompletion(model, band_shift=bad)
        assert exc.value.field == "band_shift"


def test_calibrating_takes_off_the_median_error_of_each_band(tmp_path):
    model = _model()
    views = _views()
    cal = calibrate(LearnedCompletion(model), views)
    assert cal.views == 3 and all(r > 100 for r in cal.rays)
    assert cal.shift == tuple(round(-e, 3) + 0.0 for e in cal.errors)
    # An untrained network is far off; once calibrated its median error in each band is about 0
    # on the same views (not exactly: the minimum thickness clips some rays).
    assert max(abs(e) for e in cal.errors) > 0.05
    again = calibrate(LearnedCompletion(model, band_shift=cal.shift), views)
    assert max(abs(e) for e in again.errors) < 0.25 * max(abs(e) for e in cal.errors)
    # Published: the file carries the shift and the card says what was measured.
    path = tmp_path / "in.pt"
    save_weights(path, model, {"turns": 1})
    (tmp_path / "dest").mkdir()
    (tmp_path / "dest" / "COMPLETION_CARD.md").write_text("# Model card\n\nMade by: ...\n")
    card = publish_calibration(path, cal, "graingrasp train calibrate-completion ...", tmp_path / "dest")
    loaded = LearnedCompletion.load(tmp_path / "dest" / "completion.pt")
    assert loaded.band_shift == cal.shift and loaded.turns == 1
    text = card.read_text()
    assert text.startswith("# Model card") and text.count(CALIBRATED) == 1 and f"{cal.errors[2]:+.3f}" in text
    publish_calibration(path, Calibration((0.0, 0.0, 0.01), (1, 1, 1), 1), "again", tmp_path / "dest")
    assert card.read_text().count(CALIBRATED) == 1  # replaced, not added
    assert LearnedCompletion.load(tmp_path / "dest" / "completion.pt", band_shift=(0, 0, 0)).band_shift == (0, 0, 0)


def test_calibrating_on_no_views_is_refused():
    with pytest.raises(InputError, match="no ray"):
        calibrate(LearnedCompletion(_model()), [])
