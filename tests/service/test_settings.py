"""Settings: environment parsing, the thread share, and docs that list every setting."""

from model.compute import DCOG_THREADS
from service.settings import Settings
from tests.harness import REPO


def test_environment_and_thread_share(monkeypatch):
    monkeypatch.setenv("GRAINGRASP_API_KEYS", " k1, k2 ,,")
    monkeypatch.setenv("GRAINGRASP_WORKERS", "3")
    monkeypatch.setenv("GRAINGRASP_QUEUE_DEPTH", "5")
    s = Settings()
    assert s.api_keys == ["k1", "k2"] and s.workers == 3 and s.queue_depth == 5
    monkeypatch.setattr("os.cpu_count", lambda: 8)
    # A DCoG job gains nothing from a second thread: spare cores are left to other work.
    assert Settings(workers=3).torch_threads == 1 == DCOG_THREADS and Settings(workers=16).torch_threads == 1
    assert Settings(workers=3, threads_per_worker=4).torch_threads == 4
    # Flags (init arguments) win over the environment.
    assert Settings(queue_depth=7).queue_depth == 7


def test_docs_list_every_setting():
    doc = (REPO / "docs" / "service.md").read_text()
    missing = [name for name in Settings.model_fields if f"| `{name}` |" not in doc]
    assert not missing, f"docs/service.md lacks settings {missing}"


def test_a_left_hand_file_is_the_services_left_hand(tmp_path):
    import dataclasses

    import numpy as np

    from model.hand.asset import load_hand_asset
    from model.hand.mirror import mirror_asset
    from service.learned import load_pipeline

    right = load_hand_asset("builtin")
    # A left hand of its own: the mirrored built-in hand, a little larger.
    left = mirror_asset(dataclasses.replace(right, v_template=right.v_template * 1.05))
    arrays = {
        "v_template": left.v_template, "f": left.faces, "weights": left.weights,
        "kintree_table": np.stack([np.r_[-1, left.parents[1:]], np.arange(16)]),
        "J_regressor": left.J_regressor, "shapedirs": left.shapedirs, "posedirs": left.posedirs,
    }  # fmt: skip
    np.savez(tmp_path / "MANO_LEFT.npz", **arrays)
    pipe = load_pipeline(Settings(mano_left_model=str(tmp_path / "MANO_LEFT.npz"), cvae_weights="none"))
    assert (
        pipe.left_asset.side == "left"
        and pipe.left_asset.hash == load_hand_asset(tmp_path / "MANO_LEFT.npz", side="left").hash
    )
    assert pipe.hand("left").hash != mirror_asset(right).hash and pipe.hand("right").hash == right.hash
    assert (
        Settings().mano_left_model == ""
        and load_pipeline(Settings(cvae_weights="none")).left_asset.hash == mirror_asset(right).hash
    )


def test_the_shape_prior_setting_wraps_the_services_completion(monkeypatch):
    from model.completion.shape_prior import ShapePriorCompletion
    from model.completion.weights import LearnedCompletion
    from service.learned import load_pipeline

    assert Settings().shape_prior == "rays"  # the default: the rays' exits from a fitted shape
    pipe = load_pipeline(Settings(cvae_weights="none", classifier_weights="none"))
    assert isinstance(pipe.completion, ShapePriorCompletion)
    assert isinstance(pipe.completion.fallback, LearnedCompletion)
    monkeypatch.setenv("GRAINGRASP_SHAPE_PRIOR", "off")
    plain = load_pipeline(Settings(cvae_weights="none", classifier_weights="none"))
    assert isinstance(plain.completion, LearnedCompletion)
